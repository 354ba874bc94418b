// Scenario files (YAML): reading and writing ScenarioSpecs and explicit Scenes.
//
// Two kinds of file share the .yaml / .yml extension (docs/scenario-format.md documents both):
//   - a scenario spec: top-level keys name, description, layout, obstacles, ego, agents,
//     expectations — road layout plus agent behaviours, compiled into a Scene by
//     CompileScenario();
//   - an explicit scene: a single top-level key `scene:` holding the Scene's data as it is
//     (timestamps, tracks with their states, map features, goal), for scenes that come from
//     recorded data rather than behaviours.
//
// The schema is strict: an unknown key, a missing required key, a value of the wrong type, a
// non-finite number or an out-of-range size is an error. Every error is a ScenarioFileError whose
// message reads "FILE:LINE:COLUMN: FIELD: what is wrong" (LINE and COLUMN 1-based), e.g.
//   scenarios/x.yaml:14:7: agents[2].speed_mps: expected a number, got 'fast'
//
// Writing is exact: doubles are written in their shortest form that reads back bit-identically,
// so Parse(ToYaml(x)) == x for every spec and scene the writer accepts. Files are written
// atomically (a reader never sees a partial file).
#pragma once

#include <stdexcept>
#include <string>

#include "occplan/scenario/spec.h"
#include "occplan/scene/scene.h"

namespace occplan {

/// Any problem with a scenario file: unreadable, not YAML, breaks the schema, does not compile.
/// The message starts with the file name and, when known, the line and column.
class ScenarioFileError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Which of the two file kinds a YAML document holds.
enum class ScenarioFileKind : int {
  kSpec = 1,   ///< A ScenarioSpec (layout + behaviours).
  kScene = 2,  ///< An explicit Scene under the top-level key `scene`.
};

/// The kind of a YAML document: kScene when its top level is a mapping with the key `scene`,
/// kSpec otherwise. Throws ScenarioFileError for text that is not YAML (naming `source_name`).
ScenarioFileKind DetectScenarioFileKind(const std::string& text, const std::string& source_name);

/// Parses a scenario spec. `source_name` (usually the path) starts every error message.
/// Checks the schema and the ranges that need no map (positive sizes, finite numbers, unique
/// ids, increasing stops); lane names and positions on the map are checked by CompileScenario.
ScenarioSpec ParseScenarioSpecYaml(const std::string& text, const std::string& source_name);
/// Reads and parses a scenario spec file; a missing or unreadable file is a ScenarioFileError.
ScenarioSpec LoadScenarioSpecYaml(const std::string& path);

/// The spec as YAML text. Throws std::invalid_argument for a spec the format cannot hold
/// (a non-finite number where the format needs a finite one, a field that its agent's behaviour
/// does not use set to a non-default value, a route with both lanes and points).
std::string ScenarioSpecToYaml(const ScenarioSpec& spec);
/// Writes ScenarioSpecToYaml(spec) atomically; throws std::runtime_error naming the path.
void SaveScenarioSpecYaml(const ScenarioSpec& spec, const std::string& path);

/// Parses an explicit-scene file (top-level `scene:`) and validates the Scene; validation
/// errors are ScenarioFileErrors pointing at the offending track / state / feature.
Scene ParseSceneYaml(const std::string& text, const std::string& source_name);
/// The scene as an explicit-scene YAML document (every state of every track).
std::string SceneToYaml(const Scene& scene);
/// Writes SceneToYaml(scene) atomically; throws std::runtime_error naming the path.
void SaveSceneYaml(const Scene& scene, const std::string& path);

/// A Scene from YAML text of either kind: a spec is parsed and compiled (compiler errors are
/// re-thrown as ScenarioFileErrors prefixed with `source_name` and, where the compiler names an
/// agent, obstacle, the ego or the layout, with that entry's line); a `scene:` file is parsed
/// directly.
Scene ParseSceneFile(const std::string& text, const std::string& source_name);
/// Reads a .yaml / .yml file of either kind (see ParseSceneFile). Any other extension, a missing
/// file or an unreadable one is a ScenarioFileError naming the path.
Scene LoadSceneFile(const std::string& path);

}  // namespace occplan
