// Fuzz target for the scenario file reader: the input bytes are read as a scenario YAML document
// of either kind (scenario spec or explicit `scene:`), the way `occplan` reads a file given on the
// command line (ParseSceneFile: a spec is parsed and compiled into a Scene). A spec that parses
// is also written back (ScenarioSpecToYaml) and re-read, which must give the same spec; a scene
// that parses is written back (SceneToYaml) and re-read, which must give the same scene. The
// library documents ScenarioFileError for every bad file, and std::invalid_argument from the
// writer for a spec the format cannot hold; they are caught here. Anything else (a crash, a
// sanitizer report, any other exception escaping) is a bug.
//
// Seeds: tests/fuzz/corpus/scenario/ (trimmed copies of scenarios/*.yaml, a small explicit
// scene, and a few invalid files).
// Built with -DOCCPLAN_FUZZ_STANDALONE_MAIN the file has its own main() that runs the target
// once per file named on the command line (to replay a corpus without libFuzzer).
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <stdexcept>
#include <string>

#include "occplan/scenario/io.h"

namespace {

void RoundTripSpec(const std::string& text) {
  occplan::ScenarioSpec spec;
  try {
    spec = occplan::ParseScenarioSpecYaml(text, "fuzz.yaml");
  } catch (const occplan::ScenarioFileError&) {
    return;  // Documented: not a spec.
  }
  std::string written;
  try {
    written = occplan::ScenarioSpecToYaml(spec);
  } catch (const std::invalid_argument&) {
    return;  // Documented: a spec the format cannot hold (e.g. text that is not UTF-8).
  }
  // What the writer writes, the reader reads back as the same spec.
  if (!(occplan::ParseScenarioSpecYaml(written, "fuzz-written.yaml") == spec)) std::abort();
}

void RoundTripScene(const std::string& text) {
  try {
    const occplan::Scene scene = occplan::ParseSceneYaml(text, "fuzz.yaml");
    if (!(occplan::ParseSceneYaml(occplan::SceneToYaml(scene), "fuzz-written.yaml") == scene))
      std::abort();
  } catch (const occplan::ScenarioFileError&) {
    // Documented: not an explicit scene, or one that breaks the Scene model.
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  occplan::ScenarioFileKind kind;
  try {
    kind = occplan::DetectScenarioFileKind(text, "fuzz.yaml");
  } catch (const occplan::ScenarioFileError&) {
    return 0;  // Documented: not YAML.
  }
  try {
    const occplan::Scene scene = occplan::ParseSceneFile(text, "fuzz.yaml");
    // A returned scene is valid.
    occplan::Scene::Validate(scene.data());
  } catch (const occplan::ScenarioFileError&) {
    // Documented: breaks the schema, or the spec does not compile.
  }
  if (kind == occplan::ScenarioFileKind::kSpec) {
    RoundTripSpec(text);
  } else {
    RoundTripScene(text);
  }
  return 0;
}

#include "standalone_main.h"
