// Turns a CLI INPUT argument into a Scene: a file chosen by its extension, or a generated scene.
#pragma once

#include <cstdint>
#include <functional>
#include <string>

#include "occplan/scene/scene.h"

namespace occplan::cli {

/// How to read INPUT where the format leaves a choice.
struct SceneInputOptions {
  int record = 0;             ///< WOMD shards: index of the record (scenario) to read.
  bool global_frame = false;  ///< WOMD: keep the file's global frame instead of ego-centring.
  /// WOMD: skip damaged records (the rest of a damaged file) instead of failing; the count of
  /// skipped records is reported on stderr. Record indices then count intact records only.
  bool skip_bad = false;
};

/// True for a WOMD input: FILE.tfrecord, or a glob of shards such as 'dir/*.tfrecord*'.
bool IsWomdInput(const std::string& input);

/// Streams every scenario of a WOMD input (file or glob) to `sink` one at a time (bounded
/// memory), honouring `options.skip_bad`; returns the number of scenes passed on. Skipped
/// records are reported on stderr.
std::int64_t ForEachWomdScene(const std::string& input, const SceneInputOptions& options,
                              const std::function<void(const std::string& record)>& sink);

/// INPUT is one of:
///   FILE.yaml / FILE.yml      a scenario file (behaviours, or an explicit `scene:`);
///   FILE.tfrecord, GLOB       a Waymo Open Motion Dataset shard or shards (record
///                             `options.record`, counted across the shards in sorted order);
///   FILE.xml                  a CommonRoad 2020a scenario;
///   generated:LAYOUT:SEED     a scene from the procedural generator (LAYOUT: straight,
///                             t-junction, intersection, parking-lot, or random).
/// Throws std::runtime_error with one line naming the input and what is wrong, also when a
/// WOMD-only option (record, global_frame, skip_bad) is set for an input that is not WOMD.
Scene LoadSceneInput(const std::string& input, const SceneInputOptions& options = {});

/// Lower-case extension of a path, with its dot ("" when none).
std::string LowerExtension(const std::string& path);

}  // namespace occplan::cli
