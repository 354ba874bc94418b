// Fuzz target for the CommonRoad scene source: the input bytes are parsed as a CommonRoad XML
// document under two option sets (the defaults, and a coarser clock with few history and future
// steps and no speed limits). The library documents one exception type for bad input,
// CommonRoadError; it is caught here. Anything else (a crash, a sanitizer report, any other
// exception escaping) is a bug.
//
// Seeds: tests/fuzz/corpus/commonroad/ (small hand-written XML documents, valid and invalid).
// Built with -DOCCPLAN_FUZZ_STANDALONE_MAIN the file has its own main() that runs the target
// once per file named on the command line (to replay a corpus without libFuzzer).
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>

#include "occplan/commonroad/commonroad.h"

namespace {

void ParseWith(const std::string& text, const occplan::CommonRoadOptions& options) {
  try {
    const occplan::Scene scene = occplan::ParseCommonRoadXml(text, "fuzz.xml", options);
    // A returned scene is valid, and parsing is deterministic.
    occplan::Scene::Validate(scene.data());
    if (!(occplan::ParseCommonRoadXml(text, "fuzz.xml", options) == scene)) std::abort();
  } catch (const occplan::CommonRoadError&) {
    // Documented: not a CommonRoad 2020a scenario occplan can read.
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  occplan::CommonRoadOptions defaults;
  // Bounded so that a time step of 1e8 in the input cannot make one input take seconds.
  defaults.max_future_steps = 200;
  ParseWith(text, defaults);
  occplan::CommonRoadOptions coarse;
  coarse.output_step_s = 0.25;
  coarse.max_history_steps = 3;
  coarse.max_future_steps = 50;
  coarse.read_speed_limits = false;
  ParseWith(text, coarse);
  return 0;
}

#include "standalone_main.h"
