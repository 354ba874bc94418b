// The planner-load comparison (docs/simulation.md, "Comparison"): the same closed-loop episodes
// for every predictor, summed up per predictor and per scenario.
#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include "occplan/sim/closed_loop.h"

namespace occplan::sim {

/// One scene of a comparison, with the expectations its scenario file declares (if any).
struct ComparisonScene {
  std::string name;  ///< Scenario name (the file's stem, or "gen-LAYOUT-SEED").
  Scene scene;
  std::optional<ExpectationsSpec> expectations;
};

/// Settings of a comparison.
struct ComparisonOptions {
  /// Predictors, in the order of the output rows (HypothesisPredictorNames()).
  std::vector<std::string> predictors;
  /// Checkpoint per learned predictor name ("matchinformer" → models/matchinformer-small.pt).
  std::map<std::string, std::string> checkpoints;
  /// Every episode's settings; its cycle.predictor and checkpoint are set per predictor.
  SimulationOptions simulation;
  /// Episodes run in parallel on this many threads, >= 1 (results do not depend on it, but
  /// for the measured times).
  int threads = 1;
  /// Called after each finished episode with the count done and the total.
  std::function<void(int done, int total)> progress;
};

/// The figures of a group of episodes (one predictor, or one scenario × predictor). Per-cycle
/// figures are over every re-plan of the group's episodes.
struct ComparisonRow {
  std::string predictor;
  std::string scenario;  ///< "" for a predictor's row over every scenario.
  int episodes = 0;
  int cycles = 0;
  double collision_rate = 0.0;       ///< Share of episodes with a collision.
  double mean_progress_m = 0.0;      ///< Mean over episodes.
  /// Mean time to goal over the episodes that reached it [s]; −1 when none did.
  double time_to_goal_mean_s = -1.0;
  int goals_reached = 0;
  double min_clearance_mean_m = 0.0;  ///< Mean over episodes of the episode's min distance.
  double min_clearance_m = 0.0;       ///< Least min distance over the episodes.
  double hypotheses_mean = 0.0, hypotheses_p95 = 0.0;
  double hidden_hypotheses_mean = 0.0;
  double trajectories_mean = 0.0, trajectories_p95 = 0.0;
  double collision_objects_mean = 0.0, collision_objects_p95 = 0.0;
  double collision_checks_mean = 0.0, collision_checks_p95 = 0.0;
  /// World build + sampling + refinement + verification per cycle [ms].
  double planning_ms_median = 0.0, planning_ms_p95 = 0.0;
  double prediction_ms_median = 0.0;
  double fallback_rate = 0.0;  ///< Share of cycles that fell back.
  /// Episodes whose scenario expectations applied and held / applied.
  int expectations_met = 0, expectations_checked = 0;
};

/// One episode's summary.
struct ComparisonEpisode {
  std::string scenario;
  std::string predictor;
  EpisodeResult result;                 ///< Without per-cycle details.
  std::vector<std::string> broken;      ///< Broken expectations ([] when none or not checked).
  bool expectations_checked = false;
};

struct ComparisonResult {
  std::vector<ComparisonRow> rows;       ///< One per predictor, in options.predictors order.
  std::vector<ComparisonRow> scenarios;  ///< One per scenario × predictor, scenario-major.
  std::vector<ComparisonEpisode> episodes;  ///< Scenario-major, then predictor.
};

/// Runs every scene with every predictor (SimulateEpisode with options.simulation) and sums
/// up. Throws std::invalid_argument for bad options (an unknown predictor, a learned one
/// without a checkpoint, threads < 1, no scenes); a scene the closed loop cannot run (its
/// time step) is an error naming the scene.
ComparisonResult Compare(const std::vector<ComparisonScene>& scenes,
                         const ComparisonOptions& options);

/// compare.json (docs/simulation.md): `rows`, `scenarios`, and `episodes` (scenario,
/// predictor, collision, progress, min distance, expectations).
std::string ComparisonToJson(const ComparisonResult& result);

/// compare.csv: one line per row, predictors first, then scenarios.
std::string ComparisonToCsv(const ComparisonResult& result);

}  // namespace occplan::sim
