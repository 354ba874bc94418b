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

/// Which part of an evaluation a run computes: batch k of every level belongs to shard
/// k mod count (round robin, so shards get about equal work).
struct EvaluationShard {
  int index = 0;  ///< In [0, count).
  int count = 1;  ///< >= 1; 1: the whole evaluation.
};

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
  /// The part this run computes (EvaluatePartial; Evaluate needs the whole, count 1).
  EvaluationShard shard;
  /// Names the data in partial results so that MergeEvaluations refuses shards of different
  /// data ("generated", or the WOMD files); informative only.
  std::string data_label = "generated";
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
/// for bad options (naming the field and value; a shard count other than 1 included) and
/// std::runtime_error naming the file for a checkpoint that does not load. The same as
/// MergeEvaluations of every shard's EvaluatePartial, bit for bit.
EvaluationResult Evaluate(const std::vector<std::string>& checkpoints,
                          const EvaluationOptions& options);

/// The figures of one batch of samples for one model at one level.
struct BatchFigures {
  int model = 0;  ///< Index into PartialEvaluation::models.
  int level = 0;  ///< Index into PartialEvaluation::levels.
  int batch = 0;  ///< Samples batch·batch_size … (batch + 1)·batch_size − 1 of the level.
  LevelResult figures;  ///< Summed over the batch's samples (model, level, samples unset).
};

/// One shard's part of an evaluation: everything MergeEvaluations needs to give exactly the
/// result of the whole run (the figures are kept per batch and summed in batch order).
struct PartialEvaluation {
  std::vector<EvaluatedModel> models;
  std::vector<double> levels;
  int samples = 0;
  std::vector<double> tolerances_m;
  double threshold = 0.5;
  int batch_size = 8;
  std::string split;  ///< "test" or "validation".
  std::string data_label;
  EvaluationShard shard;
  std::vector<BatchFigures> batches;  ///< This shard's batches, model-major, level, batch.
};

/// Evaluates the batches of options.shard only (see EvaluationShard); throws as Evaluate.
PartialEvaluation EvaluatePartial(const std::vector<std::string>& checkpoints,
                                  const EvaluationOptions& options);

/// Combines every shard of one evaluation into its result: the same as the whole run's, bit for
/// bit. Throws std::invalid_argument naming what is wrong when the parts disagree (models,
/// levels, samples, tolerances, threshold, batch size, split, data, shard count), a shard is
/// missing or given twice, or a batch is missing or duplicated.
EvaluationResult MergeEvaluations(const std::vector<PartialEvaluation>& parts);

/// A partial evaluation as one JSON object ({"kind": "occplan partial evaluation", ...}; every
/// double written so that it reads back exactly).
std::string PartialEvaluationToJson(const PartialEvaluation& partial);

/// Reads PartialEvaluationToJson's output; throws std::invalid_argument "<source>: <what>" for
/// anything else.
PartialEvaluation PartialEvaluationFromJson(const std::string& text, const std::string& source);

}  // namespace occplan::eval
