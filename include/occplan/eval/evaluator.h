// Runs trained models over the same test samples and gathers the paper's metrics per model and
// occlusion level (metrics.h holds the definitions; docs/evaluation.md the interpretation).
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "occplan/eval/metrics.h"
#include "occplan/train/dataset.h"

namespace occplan::eval {

/// What to evaluate on.
struct EvaluationOptions {
  /// Occlusion levels, each in [0, 1]; every model sees samples 0 … samples − 1 of the split at
  /// each level (same scenes, same occlusion draws, same anchors).
  std::vector<double> levels = {0.0, 0.25, 0.5, 0.75, 1.0};
  int samples = 2000;  ///< Samples per level (>= 1).
  /// Matching tolerances d [m] of the MCC table (each >= 0). Duplicates and the 2 m figures use
  /// 2 m, which is always evaluated.
  std::vector<double> tolerances_m = {0.0, 1.0, 2.0, 3.0, 4.0};
  double threshold = 0.5;  ///< τ: occupancy above which an anchor is a predicted positive.
  /// Samples per network pass. Fixed whatever `threads` is, so results do not depend on it.
  int batch_size = 8;
  int threads = 1;  ///< Worker threads over batches (>= 1), each running LibTorch on one thread.
  train::Split split = train::Split::kTest;  ///< Which seeds.
  /// Scene source and sample making; `occlusion_levels` is replaced by each level in turn.
  train::DataOptions data;
  /// Called after each finished batch with (samples done, samples in all), from one thread.
  std::function<void(std::int64_t, std::int64_t)> progress;
};

/// A model that was evaluated.
struct EvaluatedModel {
  std::string name;     ///< The checkpoint's file stem ("matchinformer-small").
  std::string file;     ///< The checkpoint path.
  std::string variant;  ///< "matchinformer" or "sceneinformer".
  std::int64_t parameters = 0;
  std::int64_t trained_steps = 0;
};

/// One model at one occlusion level.
struct LevelResult {
  std::string model;  ///< EvaluatedModel::name.
  double level = 0.0;
  int samples = 0;
  std::vector<double> tolerances_m;  ///< As EvaluationOptions::tolerances_m.
  std::vector<Confusion> confusion;  ///< Summed over the samples, one per tolerance.
  Confusion confusion_2m;            ///< At 2 m.
  std::int64_t positives = 0;        ///< Σ |P|.
  std::int64_t hidden_agents = 0;    ///< Σ |G|.
  std::int64_t duplicates = 0;       ///< Σ duplicates at 2 m.
  /// minADE / minFDE sums and counts, occluded (hidden) and observed agents separately.
  double ade_occluded_sum = 0.0, ade_observed_sum = 0.0;
  double fde_occluded_sum = 0.0, fde_observed_sum = 0.0;
  std::int64_t ade_occluded_count = 0, ade_observed_count = 0;
  std::int64_t fde_occluded_count = 0, fde_observed_count = 0;

  double PositivesPerHidden() const;   ///< positives / hidden agents (0 without hidden agents).
  double DuplicatesPerHidden() const;  ///< duplicates / hidden agents.
  double MinAdeOccluded() const;       ///< Means; NaN when no agent counted.
  double MinAdeObserved() const;
  double MinFdeOccluded() const;
  double MinFdeObserved() const;
};

struct EvaluationResult {
  std::vector<EvaluatedModel> models;
  std::vector<LevelResult> rows;  ///< Model-major, then level, in the order given.
};

/// Loads every checkpoint and evaluates it (see EvaluationOptions). Throws std::invalid_argument
/// for bad options (naming the field and value) and std::runtime_error naming the file for a
/// checkpoint that does not load.
EvaluationResult Evaluate(const std::vector<std::string>& checkpoints,
                          const EvaluationOptions& options);

}  // namespace occplan::eval
