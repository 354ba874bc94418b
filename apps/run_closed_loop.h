// The closed-loop part of `occplan run`, the main job: the default scene driven closed loop by
// each predictor, their planner load side by side, and the pictures.
#pragma once

#include <string>
#include <vector>

#include "occplan/scene/scene.h"

namespace occplan::cli {

/// What `occplan run` asks of the closed loop.
struct RunClosedLoopFlags {
  /// Predictors, in the order of the printed table; the first one's re-plans are drawn as
  /// frames. Empty: no closed loop.
  std::vector<std::string> predictors;
  /// Directory of the learned predictors' NAME-small.pt checkpoints.
  std::string models_dir = "models";
  /// Seconds to simulate, >= 0 (0: the scene's whole logged future).
  double duration_s = 0.0;
  /// Occluder draw of the observation, as for the scene's picture.
  double occlusion_level = 1.0;
  std::uint64_t seed = 0;
  double sensor_range_m = 50.0;
  /// How the true agents move: "replay" or "reactive" (docs/simulation.md).
  std::string agents = "replay";
};

/// Throws naming the flag or the file for an unknown predictor, a missing checkpoint, one that
/// does not load or holds the other model, an unknown agent behaviour, or a negative duration
/// (before anything runs).
void CheckRunClosedLoopFlags(const RunClosedLoopFlags& flags);

/// Simulates `scene` closed loop once per predictor (deterministic episodes, docs/simulation.md)
/// and writes out_dir/episode-NAME.json and .png for each, out_dir/frames-FIRST/ (frame_NNN.png
/// and index.html) for the first predictor, and out_dir/load.md, the table it prints: outcome,
/// progress and planner load per cycle, one row per predictor. Returns the files written.
std::vector<std::string> RunClosedLoop(const Scene& scene, const RunClosedLoopFlags& flags,
                                       const std::string& out_dir);

}  // namespace occplan::cli
