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

/// Which part of a comparison a run computes: scene k (in the order the scenes are given)
/// belongs to shard k mod count, and every predictor runs on each of a shard's scenes, so that
/// a shard holds whole scenario rows.
struct ComparisonShard {
  int index = 0;  ///< In [0, count).
  int count = 1;  ///< >= 1; 1: the whole comparison.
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
  /// The part this run computes (ComparePartial; Compare needs the whole, count 1).
  ComparisonShard shard;
  /// Names the comparison's settings (scenes, predictors, checkpoints, occlusion level, planner
  /// configuration) in partial results, so that MergeComparisons refuses shards of different
  /// comparisons. Informative only: the caller builds it.
  std::string settings_label;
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
  /// The parts of the planning time, each its own median over the cycles [ms]: the collision
  /// world's construction, the sampler, and the refinement (its obstacle selection and the
  /// refiner). Medians of parts do not add up to the median of the whole.
  double world_build_ms_median = 0.0, sampling_ms_median = 0.0, refinement_ms_median = 0.0;
  /// Refiner iterations per cycle (Ipopt's iterations, NLopt's evaluations), mean.
  double refinement_iterations_mean = 0.0;
  double prediction_ms_median = 0.0;
  double fallback_rate = 0.0;  ///< Share of cycles that fell back.
  /// Mean over episodes of the most any true agent fell behind its log [s]
  /// (EpisodeResult::max_agent_delay_s; 0 in replay).
  double agent_delay_mean_s = 0.0;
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
/// without a checkpoint, threads < 1, no scenes, a shard other than the whole); a scene the
/// closed loop cannot run (its time step) is an error naming the scene. It is
/// MergeComparisons of the one part ComparePartial gives, so that merged shards equal it bit
/// for bit.
ComparisonResult Compare(const std::vector<ComparisonScene>& scenes,
                         const ComparisonOptions& options);

/// One shard's part of a comparison: everything MergeComparisons needs to give exactly what
/// one run gives.
struct PartialComparison {
  std::vector<std::string> predictors;  ///< options.predictors.
  std::vector<std::string> scenes;      ///< Names of every scene of the whole comparison.
  std::string settings;                 ///< options.settings_label.
  ComparisonShard shard;
  /// The shard's episodes: its scenes in order, each with every predictor. An episode keeps
  /// the figures of EpisodeResult but not its trajectory, and of each cycle only the status,
  /// planning_ms and the load counts and prediction_ms (what the rows are made of).
  std::vector<ComparisonEpisode> episodes;
};

/// Runs the episodes of options.shard only (see ComparisonShard); throws as Compare.
PartialComparison ComparePartial(const std::vector<ComparisonScene>& scenes,
                                 const ComparisonOptions& options);

/// Combines the parts of every shard (any order) into the result of the whole comparison.
/// Throws std::invalid_argument naming the part for parts of different comparisons (other
/// predictors, scenes or settings), a shard given twice or missing, or episodes outside a part.
ComparisonResult MergeComparisons(const std::vector<PartialComparison>& parts);

/// partial.json of `occplan compare --shard` (docs/distributed.md). Numbers are written so
/// that they read back bit for bit.
std::string PartialComparisonToJson(const PartialComparison& partial);

/// Reads PartialComparisonToJson's output; throws std::invalid_argument "<source>: <what>" for
/// anything else.
PartialComparison PartialComparisonFromJson(const std::string& text, const std::string& source);

/// compare.json (docs/simulation.md): `agents` (the agent behaviour), `rows`, `scenarios`, and
/// `episodes` (scenario, predictor, collision, progress, min distance, expectations).
std::string ComparisonToJson(const ComparisonResult& result);

/// compare.csv: one line per row, predictors first, then scenarios.
std::string ComparisonToCsv(const ComparisonResult& result);

/// The keys of compare.json's rows (and columns of compare.csv) that are measured wall times,
/// which differ from run to run of the same episodes: what a check of reproducibility leaves
/// out. Of these, an episode of compare.json records planning_ms_median only.
const std::vector<std::string>& MeasuredTimeKeys();

}  // namespace occplan::sim
