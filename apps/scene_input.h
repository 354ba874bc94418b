// Turns a CLI INPUT argument into a Scene: a file chosen by its extension, or a generated scene.
#pragma once

#include <string>

#include "occplan/scene/scene.h"

namespace occplan::cli {

/// How to read INPUT where the format leaves a choice.
struct SceneInputOptions {
  int record = 0;              ///< WOMD shards: index of the record (scenario) to read.
  bool global_frame = false;   ///< WOMD: keep the file's global frame instead of ego-centring.
};

/// INPUT is one of:
///   FILE.yaml / FILE.yml      a scenario file (behaviours, or an explicit `scene:`);
///   FILE.tfrecord             a Waymo Open Motion Dataset shard (record `options.record`);
///   FILE.xml                  a CommonRoad 2020a scenario;
///   generated:LAYOUT:SEED     a scene from the procedural generator (LAYOUT: straight,
///                             t-junction, intersection, parking-lot, or random).
/// Throws std::runtime_error with one line naming the input and what is wrong.
Scene LoadSceneInput(const std::string& input, const SceneInputOptions& options = {});

/// Lower-case extension of a path, with its dot ("" when none).
std::string LowerExtension(const std::string& path);

}  // namespace occplan::cli
