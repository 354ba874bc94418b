// The training loop of both model configurations (docs/training.md).
//
// Train() runs AdamW with a linear warm-up and linear decay, global gradient-norm clipping,
// batches of consecutive training samples (step s uses samples s·B .. s·B + B − 1, so a resumed
// run sees the same data), validation on a fixed set of validation samples, a CSV log, a
// progress line on stderr and atomic checkpoints. The pieces are free functions too, so a test
// or a tool can take single steps. With TrainOptions::distributed, the process is one rank of
// a data-parallel group (docs/distributed.md): rank r of N takes samples s·B·N + r·B ..
// s·B·N + r·B + B − 1 at step s, and the gradients are averaged over the ranks before the
// clipping, so N ranks of batch B train as one process of batch N·B.
#pragma once

#include <torch/torch.h>

#include <cstdint>
#include <optional>
#include <string>

#include "occplan/model/config.h"
#include "occplan/model/informer.h"
#include "occplan/train/dataset.h"
#include "occplan/train/distributed.h"
#include "occplan/train/losses.h"

namespace occplan::train {

/// Where the model trains.
enum class TrainDevice {
  kCpu,   ///< The CPU.
  kCuda,  ///< The first CUDA device; only where torch::cuda::is_available(), one process.
};

/// "cpu" or "cuda".
const char* TrainDeviceName(TrainDevice device);

/// Options of one training run. Zero intervals and steps mean "take the config's value".
struct TrainOptions {
  /// The model and its schedule (ModelConfig::train).
  model::ModelConfig config;
  /// Where the samples come from (train split for steps, validation split for validation).
  DataOptions data;
  /// Output directory: checkpoint.pt, train_log.csv, config.yaml. Created when absent.
  std::string out_dir = "runs/train";
  /// Total optimiser steps of the run; 0 = config.train.steps. The schedule decays to this.
  std::int64_t steps = 0;
  /// Stop (with a checkpoint) once this many steps are done, before `steps`; 0 = run to the
  /// end. An interrupted run continued with `resume` equals an uninterrupted one.
  std::int64_t stop_at_step = 0;
  /// Torch intra-op threads and sample-making threads (>= 1).
  int threads = 1;
  /// Replaces config.train.seed (torch's seed: initial weights and dropout).
  std::optional<std::uint64_t> seed;
  /// Continue from out_dir/checkpoint.pt (its model, optimiser, step, data position and
  /// generator state); the configuration must match it but for train.steps.
  bool resume = false;
  /// A fine-tune: start from the weights (parameters and buffers) of this checkpoint instead of
  /// the seed's initial weights, with a fresh optimiser, this run's schedule from step 0, and
  /// the training data continuing after the samples that checkpoint's run took (its
  /// next_sample), so the fine-tune sees new scenes. The checkpoint's network settings must
  /// equal `config`'s; its loss and matching settings (model::CopyLossSettings) and schedule
  /// may differ. Empty = a fresh start. Excludes `resume` (a fine-tune that was interrupted is
  /// continued with `resume` alone).
  std::string init_from;
  /// Steps between progress lines on a non-TTY stderr (>= 1); a TTY gets one updating line.
  std::int64_t log_interval = 10;
  /// Steps between validation passes; 0 = config.train.validation_interval.
  std::int64_t validation_interval = 0;
  /// Steps between checkpoints; 0 = config.train.checkpoint_interval. One is always written at
  /// the end (or at stop_at_step).
  std::int64_t checkpoint_interval = 0;
  /// Validation samples 0 .. validation_samples − 1 of the validation split (>= 0; 0 = none).
  int validation_samples = 64;
  /// Whether to print progress to stderr (rank 0 only in a distributed run).
  bool progress = true;
  /// This process's place in a data-parallel run; the default (world size 1) is a plain run.
  /// config.train.batch_size is per rank: a step trains on world_size · batch_size samples.
  DistributedOptions distributed;
  /// Where the model trains. kCuda throws std::invalid_argument where this LibTorch has no
  /// CUDA, and with a world size above 1 (that would need ProcessGroupNCCL, not built here).
  TrainDevice device = TrainDevice::kCpu;
};

/// Loss terms as plain numbers (for logs and results).
struct LossValues {
  double total = 0.0;           ///< Weighted total that is minimised.
  double classification = 0.0;  ///< Class cross-entropy (nats).
  double position = 0.0;        ///< Position MSE (m²).
  double heading = 0.0;         ///< 1 − û·u.
  double trajectory = 0.0;      ///< WTA trajectory MSE (m²).
  double mode = 0.0;            ///< Mode cross-entropy (nats).
};

/// Reads the values of `terms`.
LossValues ToValues(const LossTerms& terms);

/// One validation pass.
struct ValidationResult {
  LossValues loss;                       ///< Mean of the batch losses (weighted by batch size).
  std::int64_t predicted_positives = 0;  ///< Real grid anchors with occupancy > 0.5.
  std::int64_t hidden_agents = 0;        ///< Hidden ground-truth agents.
  /// predicted_positives / hidden_agents (NaN when there is no hidden agent): 1 is ideal,
  /// SceneInformer's redundancy shows as values far above 1.
  double positives_per_hidden_agent = 0.0;
  int samples = 0;  ///< Validation samples evaluated.
};

/// What one optimiser step did.
struct StepResult {
  LossValues loss;         ///< Loss terms before the update.
  double grad_norm = 0.0;  ///< Global gradient norm before clipping.
  double learning_rate = 0.0;
};

/// What Train() did.
struct TrainResult {
  std::int64_t first_step = 0;  ///< Steps already done when the run started (resume).
  std::int64_t steps_done = 0;  ///< Steps completed at the end (== the checkpoint's step).
  LossValues last_loss;         ///< Training loss of the last step taken.
  std::optional<ValidationResult> last_validation;  ///< The last validation pass, if any.
  double samples_per_second = 0.0;                  ///< Training throughput of this run.
  std::string checkpoint_path;                      ///< The final checkpoint.
  std::string log_path;                             ///< The CSV log.
};

/// The learning rate of the step that makes `steps_done` + 1 steps (linear warm-up from
/// lr_peak / warmup to lr_peak over `warmup_steps`, then linear decay that reaches
/// lr_peak / (total − warmup) on the last step).
double LearningRate(const model::TrainConfig& schedule, std::int64_t total_steps,
                    std::int64_t steps_done);

/// The loss of `output` for `batch` under `config` (Hungarian matching + MatchInformer loss,
/// or label anchors + SceneInformer loss). With auxiliary outputs (ModelConfig::
/// auxiliary_losses, training mode) each gets the same loss on its own matching and `total` is
/// the sum over the layers; the other terms are the last layer's.
LossTerms ComputeLoss(const model::ModelConfig& config, const model::ModelOutput& output,
                      const model::SceneBatch& input, const model::TargetBatch& targets);

/// AdamW with the config's weight decay over every parameter of `model` (lr set per step).
torch::optim::AdamW MakeOptimizer(const model::ModelConfig& config, model::Informer& model);

/// One optimiser step on `batch` (model in train mode): forward, loss, backward, clipping at
/// config.train.grad_clip_norm, update with `learning_rate`.
StepResult TrainStep(model::Informer& model, torch::optim::Optimizer& optimizer,
                     const model::ModelConfig& config, const Batch& batch, double learning_rate);

/// Evaluates `num_samples` validation samples (indices 0 .. num_samples − 1 of `source`) in
/// batches of `batch_size`, in eval mode without gradients; restores the previous mode.
ValidationResult Validate(model::Informer& model, const model::ModelConfig& config,
                          const SampleSource& source, int num_samples, int batch_size, int threads);

/// Runs (or resumes) a training run. Throws std::invalid_argument for bad options and
/// std::runtime_error for unreadable checkpoints or unwritable outputs (naming the path), and,
/// in a distributed run, when a peer does not join or stops answering within the timeout.
TrainResult Train(const TrainOptions& options);

}  // namespace occplan::train
