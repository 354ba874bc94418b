#include "occplan/train/trainer.h"

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <memory>
#include <mutex>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include <ATen/CPUGeneratorImpl.h>

#include "occplan/scene/atomic_file.h"
#include "occplan/train/checkpoint.h"

namespace occplan::train {
namespace {

constexpr const char* kCsvHeader =
    "kind,step,learning_rate,total,classification,position,heading,trajectory,mode,grad_norm,"
    "predicted_positives,hidden_agents,positives_per_hidden_agent,samples,elapsed_s";

std::string Number(double value) {
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, "%.9g", value);
  return buffer;
}

std::string LossCsv(const LossValues& v) {
  return Number(v.total) + "," + Number(v.classification) + "," + Number(v.position) + "," +
         Number(v.heading) + "," + Number(v.trajectory) + "," + Number(v.mode);
}

/// "1h02m" / "3m05s" / "12s".
std::string Duration(double seconds) {
  if (!std::isfinite(seconds) || seconds < 0) return "?";
  const auto s = static_cast<long long>(seconds + 0.5);
  char buffer[32];
  if (s >= 3600)
    std::snprintf(buffer, sizeof buffer, "%lldh%02lldm", s / 3600, (s / 60) % 60);
  else if (s >= 60)
    std::snprintf(buffer, sizeof buffer, "%lldm%02llds", s / 60, s % 60);
  else
    std::snprintf(buffer, sizeof buffer, "%llds", s);
  return buffer;
}

/// Appends lines to the CSV log, flushing each (a crash loses at most the line being written).
class CsvLog {
 public:
  /// Fresh: writes the header. Resume: keeps the header and the rows of steps <= `keep_step`
  /// (rows written after the checkpoint by an interrupted run are dropped).
  CsvLog(std::string path, bool resume, std::int64_t keep_step) : path_(std::move(path)) {
    std::string kept = std::string(kCsvHeader) + "\n";
    if (resume && std::filesystem::exists(path_)) {
      std::istringstream in(ReadWholeFile(path_));
      std::string line;
      std::getline(in, line);  // header
      while (std::getline(in, line)) {
        const std::size_t a = line.find(',');
        const std::size_t b = line.find(',', a + 1);
        if (a == std::string::npos || b == std::string::npos) continue;
        try {
          if (std::stoll(line.substr(a + 1, b - a - 1)) <= keep_step) kept += line + "\n";
        } catch (const std::exception&) {
          // An unreadable (half-written) row: dropped.
        }
      }
    }
    WriteFileAtomically(path_, kept);
    out_.open(path_, std::ios::app);
    if (!out_) throw std::runtime_error("train log " + path_ + ": cannot be opened for writing");
  }
  void Row(const std::string& row) {
    out_ << row << '\n';
    out_.flush();
    if (!out_) throw std::runtime_error("train log " + path_ + ": write failed");
  }

 private:
  std::string path_;
  std::ofstream out_;
};

/// The progress display on stderr.
class Progress {
 public:
  Progress(bool enabled, std::int64_t log_interval)
      : enabled_(enabled), tty_(isatty(fileno(stderr)) != 0), log_interval_(log_interval) {}

  void Step(std::int64_t step, std::int64_t total, double samples_per_second, const StepResult& r,
            double eta_seconds) {
    if (!enabled_) return;
    if (!tty_ && step % log_interval_ != 0 && step != total) return;
    const LossValues& l = r.loss;
    std::fprintf(stderr,
                 "%sstep %lld/%lld | %.2f samples/s | loss %.4f (cls %.4f pos %.4f head %.4f "
                 "traj %.4f mode %.4f) | lr %.2e | ETA %s%s",
                 tty_ ? "\r\033[K" : "", static_cast<long long>(step),
                 static_cast<long long>(total), samples_per_second, l.total, l.classification,
                 l.position, l.heading, l.trajectory, l.mode, r.learning_rate,
                 Duration(eta_seconds).c_str(), tty_ ? "" : "\n");
    std::fflush(stderr);
    pending_newline_ = tty_;
  }
  void Line(const std::string& text) {
    if (!enabled_) return;
    std::fprintf(stderr, "%s%s\n", pending_newline_ ? "\n" : "", text.c_str());
    pending_newline_ = false;
  }
  void Finish() {
    if (enabled_ && pending_newline_) std::fprintf(stderr, "\n");
    pending_newline_ = false;
  }

 private:
  bool enabled_;
  bool tty_;
  std::int64_t log_interval_;
  bool pending_newline_ = false;
};

void Require(bool ok, const std::string& what) {
  if (!ok) throw std::invalid_argument("train: " + what);
}

MatchInformerLossOptions MatchLossOptions(const model::ModelConfig& config) {
  MatchInformerLossOptions options;
  options.matching.lambda_pos = config.lambda_pos;
  options.matching.lambda_class = config.lambda_class;
  options.omega_class = config.omega_class;
  options.omega_pos = config.omega_pos;
  options.omega_traj = config.omega_traj;
  options.no_class_weight = config.no_class_weight;
  options.trajectory_loss = config.trajectory_loss;
  return options;
}

SceneInformerLossOptions SceneLossOptions(const model::ModelConfig& config) {
  SceneInformerLossOptions options;
  if (config.sceneinformer_class_weights.size() != 2) {
    throw std::invalid_argument("sceneinformer_class_weights must have 2 entries, has " +
                                std::to_string(config.sceneinformer_class_weights.size()));
  }
  options.free_weight = config.sceneinformer_class_weights[0];
  options.occupied_weight = config.sceneinformer_class_weights[1];
  return options;
}

/// The loss terms as a tensor [6] of doubles (total first, in LossValues' order).
torch::Tensor ValuesTensor(const LossValues& v) {
  return torch::tensor(
      {v.total, v.classification, v.position, v.heading, v.trajectory, v.mode}, torch::kDouble);
}

LossValues ValuesFrom(const torch::Tensor& t) {
  const auto a = t.accessor<double, 1>();
  LossValues v;
  v.total = a[0];
  v.classification = a[1];
  v.position = a[2];
  v.heading = a[3];
  v.trajectory = a[4];
  v.mode = a[5];
  return v;
}

/// The loss of `output` (its own matching or labels) and, with ModelConfig::auxiliary_losses, of
/// each earlier decoder layer's output (`output.auxiliary`): the terms are the last layer's,
/// `total` is summed over the layers. MatchInformer matches each layer on its own, as DETR does;
/// SceneInformer's labels do not depend on the outputs, so every layer shares one assignment and
/// one set of counts. `normalize(local)` turns an assignment's own counts into the ones the loss
/// divides by (nullopt: its own).
template <typename Normalize>
LossTerms LossOverLayers(const model::ModelConfig& config, const model::ModelOutput& output,
                         const model::SceneBatch& input, const model::TargetBatch& targets,
                         Normalize normalize) {
  LossTerms terms;
  if (config.variant == model::Variant::kMatchInformer) {
    const MatchInformerLossOptions options = MatchLossOptions(config);
    const auto one_layer = [&](const model::ModelOutput& layer) {
      const torch::Tensor sigma =
          HungarianMatch(layer, input.anchor_mask, targets, options.matching);
      const std::optional<LossNormalizers> n =
          normalize(MatchInformerLossNormalizers(input.anchor_mask, targets, sigma, options));
      return MatchInformerLoss(layer, input.anchor_mask, targets, sigma, options,
                               n ? &*n : nullptr);
    };
    terms = one_layer(output);
    for (const model::ModelOutput& layer : output.auxiliary)
      terms.total = terms.total + one_layer(layer).total;
    return terms;
  }
  const SceneInformerLossOptions options = SceneLossOptions(config);
  const torch::Tensor sigma = SceneInformerAssignment(input.anchors, input.anchor_mask, targets);
  const std::optional<LossNormalizers> n =
      normalize(SceneInformerLossNormalizers(input.anchor_mask, targets, sigma, options));
  const LossNormalizers* normalizers = n ? &*n : nullptr;
  terms = SceneInformerLoss(output, input.anchor_mask, targets, sigma, options, normalizers);
  for (const model::ModelOutput& layer : output.auxiliary) {
    terms.total = terms.total +
                  SceneInformerLoss(layer, input.anchor_mask, targets, sigma, options, normalizers)
                      .total;
  }
  return terms;
}

/// The loss of this rank's share of the global batch: the normalising counts (class weight,
/// paired anchors, paired anchors with a future) are summed over the ranks first, and every
/// term is scaled by the world size, so the mean over the ranks of these losses (and of their
/// gradients) is the loss of the global batch.
LossTerms ComputeLossInGroup(const model::ModelConfig& config, const model::ModelOutput& output,
                             const model::SceneBatch& input, const model::TargetBatch& targets,
                             ProcessGroup& group) {
  const auto reduce = [&](const LossNormalizers& local) {
    torch::Tensor counts = torch::tensor(
        {local.class_weight, local.assigned_anchors, local.anchors_with_future}, torch::kDouble);
    group.AllReduceSum(counts, "the loss normalisers");
    LossNormalizers global;
    global.class_weight = counts[0].item<double>();
    global.assigned_anchors = counts[1].item<double>();
    global.anchors_with_future = counts[2].item<double>();
    global.scale = static_cast<double>(group.world_size());
    return global;
  };
  return LossOverLayers(config, output, input, targets, [&](const LossNormalizers& local) {
    return std::optional<LossNormalizers>(reduce(local));
  });
}

/// Points torch's CPU generator (dropout) at a stream of its own for this step and rank, so
/// that ranks draw different masks and a resumed group draws what an uninterrupted one would.
void SeedStepGenerator(std::uint64_t seed, std::int64_t step, int rank) {
  const std::uint64_t mixed =
      SplitMix64(SplitMix64(seed + 0x9E3779B97F4A7C15ULL * static_cast<std::uint64_t>(step + 1)) ^
                 static_cast<std::uint64_t>(rank));
  at::Generator generator = at::detail::getDefaultCPUGenerator();
  std::lock_guard<std::mutex> lock(generator.mutex());
  generator.set_current_seed(mixed);
}

/// TrainStep of one rank: the same step, with the loss normalised over the global batch and
/// the gradients averaged over the ranks before the clipping. The returned loss and gradient
/// norm are the global batch's (the same on every rank).
StepResult TrainStepInGroup(model::Informer& model, torch::optim::Optimizer& optimizer,
                            const model::ModelConfig& config, const Batch& batch,
                            double learning_rate, ProcessGroup& group,
                            std::int64_t global_first_index) {
  model->train();
  for (auto& group_params : optimizer.param_groups())
    for (torch::Tensor& p : group_params.params()) p.mutable_grad().reset();
  const model::ModelOutput output = model->forward(batch.input);
  const LossTerms terms = ComputeLossInGroup(config, output, batch.input, batch.targets, group);
  terms.total.backward();
  torch::Tensor loss = ValuesTensor(ToValues(terms));
  group.AllReduceSum(loss, "the loss");
  StepResult result;
  result.loss = ValuesFrom(loss / static_cast<double>(group.world_size()));
  if (!std::isfinite(result.loss.total)) {
    throw std::runtime_error("train: the loss is not finite (" + Number(result.loss.total) +
                             ") at the global batch of samples from " +
                             std::to_string(global_first_index) + "; lower lr_peak?");
  }
  group.AverageGradients(model->parameters());
  const double max_norm = config.train.grad_clip_norm > 0.0
                              ? config.train.grad_clip_norm
                              : std::numeric_limits<double>::infinity();
  result.grad_norm = torch::nn::utils::clip_grad_norm_(model->parameters(), max_norm);
  for (auto& group_params : optimizer.param_groups()) group_params.options().set_lr(learning_rate);
  optimizer.step();
  result.learning_rate = learning_rate;
  return result;
}

/// Σ over a set of validation batches, before the means are taken.
struct ValidationSums {
  LossValues loss;  ///< Σ batch size · batch loss, per term.
  double weight = 0.0;
  std::int64_t predicted_positives = 0;
  std::int64_t hidden_agents = 0;
  int samples = 0;
};

/// The validation batches k (samples k·B .. k·B + B − 1, the last one shorter) with
/// k mod num_shards == shard.
ValidationSums ValidateShard(model::Informer& model, const model::ModelConfig& config,
                             const SampleSource& source, int num_samples, int batch_size,
                             int threads, int shard, int num_shards) {
  Require(batch_size >= 1, "validation batch size must be >= 1, is " + std::to_string(batch_size));
  ValidationSums result;
  const bool was_training = model->is_training();
  model->eval();
  torch::NoGradGuard no_grad;
  const torch::Device device = model->parameters().empty() ? torch::Device(torch::kCPU)
                                                           : model->parameters().front().device();
  int k = 0;
  for (int first = 0; first < num_samples; first += batch_size, ++k) {
    if (k % num_shards != shard) continue;
    const int size = std::min(batch_size, num_samples - first);
    Batch batch = MakeBatch(source, first, size, threads);
    if (!device.is_cpu()) {
      batch.input = batch.input.To(device);
      batch.targets = batch.targets.To(device);
    }
    const model::ModelOutput output = model->forward(batch.input);
    const LossValues v = ToValues(ComputeLoss(config, output, batch.input, batch.targets));
    result.loss.total += size * v.total;
    result.loss.classification += size * v.classification;
    result.loss.position += size * v.position;
    result.loss.heading += size * v.heading;
    result.loss.trajectory += size * v.trajectory;
    result.loss.mode += size * v.mode;
    result.weight += size;
    const torch::Tensor grid = batch.input.anchor_mask.logical_and(batch.input.anchor_is_grid);
    const torch::Tensor positive = output.OccupancyProbability().gt(0.5).logical_and(grid);
    result.predicted_positives += positive.sum().item<std::int64_t>();
    result.hidden_agents +=
        batch.targets.gt_hidden.logical_and(batch.targets.gt_mask).sum().item<std::int64_t>();
    result.samples += size;
  }
  if (was_training) model->train();
  return result;
}

ValidationResult FinishValidation(const ValidationSums& sums) {
  ValidationResult result;
  result.loss = sums.loss;
  result.predicted_positives = sums.predicted_positives;
  result.hidden_agents = sums.hidden_agents;
  result.samples = sums.samples;
  const double weight = sums.weight;
  if (weight > 0) {
    result.loss.total /= weight;
    result.loss.classification /= weight;
    result.loss.position /= weight;
    result.loss.heading /= weight;
    result.loss.trajectory /= weight;
    result.loss.mode /= weight;
  }
  result.positives_per_hidden_agent =
      result.hidden_agents > 0
          ? static_cast<double>(result.predicted_positives) / result.hidden_agents
          : std::numeric_limits<double>::quiet_NaN();
  return result;
}

/// Validation shared by the ranks: rank r evaluates the batches k with k mod N == r and the
/// sums are added over the ranks, so every rank gets the result one process would compute
/// (up to the order of the additions).
ValidationResult ValidateInGroup(model::Informer& model, const model::ModelConfig& config,
                                 const SampleSource& source, int num_samples, int batch_size,
                                 int threads, ProcessGroup& group) {
  ValidationSums sums = ValidateShard(model, config, source, num_samples, batch_size, threads,
                                      group.rank(), group.world_size());
  torch::Tensor t = torch::tensor(
      {sums.loss.total, sums.loss.classification, sums.loss.position, sums.loss.heading,
       sums.loss.trajectory, sums.loss.mode, sums.weight,
       static_cast<double>(sums.predicted_positives), static_cast<double>(sums.hidden_agents),
       static_cast<double>(sums.samples)},
      torch::kDouble);
  group.AllReduceSum(t, "the validation sums");
  const auto a = t.accessor<double, 1>();
  sums.loss = ValuesFrom(t.narrow(0, 0, 6).contiguous());
  sums.weight = a[6];
  sums.predicted_positives = static_cast<std::int64_t>(a[7]);
  sums.hidden_agents = static_cast<std::int64_t>(a[8]);
  sums.samples = static_cast<int>(a[9]);
  return FinishValidation(sums);
}

/// What every rank of a run must share, one setting a line: the configuration as run and the
/// options that decide which samples a step takes and when it validates or stops.
std::string RunSettings(const model::ModelConfig& config, const TrainOptions& o) {
  std::string text = model::ModelConfigToYaml(config);
  text += "stop_at_step: " + std::to_string(o.stop_at_step) + "\n";
  text += "resume: " + std::string(o.resume ? "true" : "false") + "\n";
  text += "init_from: " + o.init_from + "\n";
  text += "validation_samples: " + std::to_string(o.validation_samples) + "\n";
  text += "validation_interval (option): " + std::to_string(o.validation_interval) + "\n";
  text += "checkpoint_interval (option): " + std::to_string(o.checkpoint_interval) + "\n";
  text += "data source: " +
          std::string(o.data.source == DataOptions::Source::kWomd ? "womd" : "generated") + "\n";
  for (const std::string& f : o.data.womd_files) text += "womd file: " + f + "\n";
  text += "device: " + std::string(TrainDeviceName(o.device)) + "\n";
  return text;
}

/// Stops every rank, before anything is written, when some rank's RunSettings differ from
/// rank 0's; a differing rank names its first differing line.
void CheckRanksShareSettings(const std::string& settings, ProcessGroup& group) {
  const std::string reference = group.BroadcastBytes(settings, "the run's settings");
  torch::Tensor differing = torch::tensor({settings == reference ? 0.0 : 1.0}, torch::kDouble);
  group.AllReduceSum(differing, "the settings check");
  const auto count = static_cast<long long>(differing.item<double>());
  if (count == 0) return;
  const std::string prefix = "train: rank " + std::to_string(group.rank()) + " of " +
                             std::to_string(group.world_size()) + ": ";
  if (settings == reference) {
    throw std::invalid_argument(prefix + std::to_string(count) +
                                " rank(s) run other settings than rank 0 (each names the "
                                "difference): give every rank the same configuration and flags");
  }
  std::istringstream mine(settings), theirs(reference);
  std::string a, b;
  while (true) {
    const bool more_a = static_cast<bool>(std::getline(mine, a));
    const bool more_b = static_cast<bool>(std::getline(theirs, b));
    if (!more_a) a = "(nothing)";
    if (!more_b) b = "(nothing)";
    if (a != b || (!more_a && !more_b)) break;
  }
  throw std::invalid_argument(prefix + "this rank's settings differ from rank 0's: '" + a +
                              "' here, '" + b + "' on rank 0");
}

/// Stops the run when the ranks' parameters differ (they must stay bit-identical: each rank
/// applies the same averaged gradients to the same weights).
void CheckRanksAgree(model::Informer& model, ProcessGroup& group, std::int64_t step) {
  torch::NoGradGuard no_grad;
  double sum = 0.0;
  for (const torch::Tensor& p : model->parameters())
    sum += p.to(torch::kCPU, torch::kDouble).sum().item<double>();
  torch::Tensor t = torch::tensor({sum, -sum}, torch::kDouble);
  group.AllReduceMax(t, "the parameter checksums");
  const double highest = t[0].item<double>(), lowest = -t[1].item<double>();
  if (highest != lowest) {
    throw std::runtime_error("train: rank " + std::to_string(group.rank()) + " of " +
                             std::to_string(group.world_size()) +
                             ": the ranks' parameters differ at step " + std::to_string(step) +
                             " (checksums " + Number(lowest) + " .. " + Number(highest) + ")");
  }
}

}  // namespace

const char* TrainDeviceName(TrainDevice device) {
  switch (device) {
    case TrainDevice::kCpu:
      return "cpu";
    case TrainDevice::kCuda:
      return "cuda";
  }
  return "unknown";
}

LossValues ToValues(const LossTerms& terms) {
  LossValues v;
  v.total = terms.total.item<double>();
  v.classification = terms.classification.item<double>();
  v.position = terms.position.item<double>();
  v.heading = terms.heading.item<double>();
  v.trajectory = terms.trajectory.item<double>();
  v.mode = terms.mode.item<double>();
  return v;
}

double LearningRate(const model::TrainConfig& schedule, std::int64_t total_steps,
                    std::int64_t steps_done) {
  const std::int64_t k = steps_done + 1;  // the step being taken, 1-based
  const std::int64_t warmup = schedule.warmup_steps;
  if (warmup > 0 && k <= warmup)
    return schedule.lr_peak * static_cast<double>(k) / static_cast<double>(warmup);
  const std::int64_t decay = total_steps - warmup;
  if (decay <= 0) return schedule.lr_peak;
  const std::int64_t remaining = std::max<std::int64_t>(1, total_steps - k + 1);
  return schedule.lr_peak * static_cast<double>(std::min(remaining, decay)) /
         static_cast<double>(decay);
}

LossTerms ComputeLoss(const model::ModelConfig& config, const model::ModelOutput& output,
                      const model::SceneBatch& input, const model::TargetBatch& targets) {
  return LossOverLayers(config, output, input, targets,
                        [](const LossNormalizers&) { return std::optional<LossNormalizers>(); });
}

torch::optim::AdamW MakeOptimizer(const model::ModelConfig& config, model::Informer& model) {
  return torch::optim::AdamW(
      model->parameters(),
      torch::optim::AdamWOptions(config.train.lr_peak).weight_decay(config.train.weight_decay));
}

StepResult TrainStep(model::Informer& model, torch::optim::Optimizer& optimizer,
                     const model::ModelConfig& config, const Batch& batch, double learning_rate) {
  model->train();
  // Gradients are reset to undefined, not to zero: a parameter this batch does not use (the
  // cyclist MLP in a batch without cyclists) then gets no AdamW update at all, whatever earlier
  // batches did. With zeroed gradients it would keep moving on its momentum after it was once
  // used, but not after a resume (a fresh process has undefined gradients): resumed runs would
  // differ from uninterrupted ones.
  for (auto& group : optimizer.param_groups())
    for (torch::Tensor& p : group.params()) p.mutable_grad().reset();
  const model::ModelOutput output = model->forward(batch.input);
  const LossTerms terms = ComputeLoss(config, output, batch.input, batch.targets);
  StepResult result;
  result.loss = ToValues(terms);
  if (!std::isfinite(result.loss.total)) {
    throw std::runtime_error("train: the loss is not finite (" + Number(result.loss.total) +
                             ") at the batch of samples from " + std::to_string(batch.first_index) +
                             "; lower lr_peak?");
  }
  terms.total.backward();
  const double max_norm = config.train.grad_clip_norm > 0.0
                              ? config.train.grad_clip_norm
                              : std::numeric_limits<double>::infinity();
  result.grad_norm = torch::nn::utils::clip_grad_norm_(model->parameters(), max_norm);
  for (auto& group : optimizer.param_groups()) group.options().set_lr(learning_rate);
  optimizer.step();
  result.learning_rate = learning_rate;
  return result;
}

ValidationResult Validate(model::Informer& model, const model::ModelConfig& config,
                          const SampleSource& source, int num_samples, int batch_size,
                          int threads) {
  return FinishValidation(
      ValidateShard(model, config, source, num_samples, batch_size, threads, 0, 1));
}

TrainResult Train(const TrainOptions& options) {
  model::ModelConfig config = options.config;
  if (options.seed) config.train.seed = *options.seed;
  if (options.steps != 0) config.train.steps = options.steps;
  model::ValidateModelConfig(config);
  const std::int64_t total = config.train.steps;
  Require(options.threads >= 1, "threads must be >= 1, is " + std::to_string(options.threads));
  Require(options.log_interval >= 1,
          "log_interval must be >= 1, is " + std::to_string(options.log_interval));
  Require(options.validation_interval >= 0, "validation_interval must be >= 0");
  Require(options.checkpoint_interval >= 0, "checkpoint_interval must be >= 0");
  Require(options.stop_at_step >= 0, "stop_at_step must be >= 0");
  Require(options.validation_samples >= 0, "validation_samples must be >= 0");
  Require(!options.out_dir.empty(), "out_dir is empty");
  Require(options.init_from.empty() || !options.resume,
          "init_from " + options.init_from +
              " and resume exclude each other (an interrupted fine-tune resumes alone)");
  ValidateDistributedOptions(options.distributed);
  const int world = options.distributed.world_size;
  const int rank = options.distributed.rank;
  if (options.device == TrainDevice::kCuda) {
    Require(torch::cuda::is_available(), "device cuda: this LibTorch build has no CUDA");
    Require(world == 1, "device cuda with world_size " + std::to_string(world) +
                            ": data-parallel training on CUDA would use ProcessGroupNCCL, "
                            "which this build does not include (use device cpu: Gloo)");
  }
  const torch::Device device(options.device == TrainDevice::kCuda ? torch::kCUDA : torch::kCPU);
  const std::int64_t validation_interval = options.validation_interval > 0
                                               ? options.validation_interval
                                               : config.train.validation_interval;
  const std::int64_t checkpoint_interval = options.checkpoint_interval > 0
                                               ? options.checkpoint_interval
                                               : config.train.checkpoint_interval;
  const std::int64_t end = options.stop_at_step > 0 ? std::min(options.stop_at_step, total) : total;
  const int batch_size = static_cast<int>(config.train.batch_size);
  // The samples of one step over all ranks: rank r takes the r-th run of batch_size of them.
  const std::int64_t global_batch = static_cast<std::int64_t>(batch_size) * world;

  model::SetComputeThreads(options.threads);
  // Training allocates the same multi-megabyte activation buffers every step: keep them in the
  // process instead of faulting them in from the kernel each time (docs/model.md, 4-5x here).
  model::TuneAllocatorForModel();
  // A distributed run meets its peers before it writes anything.
  std::unique_ptr<ProcessGroup> group;
  if (world > 1) group = ProcessGroup::Connect(options.distributed);
  const bool writer = rank == 0;  // rank 0 alone writes into out_dir
  TrainResult result;
  result.checkpoint_path = (std::filesystem::path(options.out_dir) / "checkpoint.pt").string();
  result.log_path = (std::filesystem::path(options.out_dir) / "train_log.csv").string();
  const std::string config_path = (std::filesystem::path(options.out_dir) / "config.yaml").string();

  torch::manual_seed(config.train.seed);
  model::Informer network(config);
  if (!device.is_cpu()) network->to(device);
  torch::optim::AdamW optimizer = MakeOptimizer(config, network);
  TrainingProgress progress;
  const auto check_schedule = [&](const model::ModelConfig& stored) {
    model::TrainConfig stored_schedule = stored.train, schedule = config.train;
    stored_schedule.steps = schedule.steps = 0;
    if (!(stored_schedule == schedule)) {
      throw std::runtime_error("checkpoint " + result.checkpoint_path +
                               ": its training schedule differs from the configuration's (only "
                               "train.steps may change on --resume)");
    }
  };
  const auto check_step = [&] {
    if (progress.step > total) {
      throw std::runtime_error("checkpoint " + result.checkpoint_path + ": already at step " +
                               std::to_string(progress.step) + ", beyond the run's " +
                               std::to_string(total) + " steps");
    }
  };
  // A fine-tune loads the weights only: the stored network must be this run's, the loss and
  // matching settings may differ. The data continues after the samples the source run took;
  // the generator is this run's seed, not the stored one.
  const auto init_from_bytes = [&](const std::string& bytes) {
    model::ModelConfig expected = config;
    CopyLossSettings(ReadCheckpointConfigFromBytes(bytes, options.init_from), &expected);
    const TrainingProgress source =
        LoadCheckpointFromBytes(bytes, options.init_from, expected, network, nullptr);
    torch::manual_seed(config.train.seed);
    progress.step = 0;
    progress.next_sample = source.next_sample;
  };
  const std::string exists_message = "train: " + result.checkpoint_path +
                                     " exists; pass --resume to continue that run or choose "
                                     "another --out";
  if (group) CheckRanksShareSettings(RunSettings(config, options), *group);
  // The data is read and the checkpoint checked before out_dir is made: a bad shard or a
  // missing checkpoint leaves nothing behind.
  const SampleSource train_source(Split::kTrain, options.data);
  std::optional<SampleSource> validation_source;
  if (options.validation_samples > 0) validation_source.emplace(Split::kValidation, options.data);
  if (!group) {
    if (options.resume) {
      check_schedule(ReadCheckpointConfig(result.checkpoint_path));
      progress = LoadCheckpoint(result.checkpoint_path, config, network, &optimizer);
      check_step();
    } else if (std::filesystem::exists(result.checkpoint_path)) {
      throw std::runtime_error(exists_message);
    } else if (!options.init_from.empty()) {
      init_from_bytes(ReadWholeFile(options.init_from));
    }
    std::filesystem::create_directories(options.out_dir);
  } else {
    // Rank 0 prepares the output directory and reads the checkpoint; every rank then starts
    // from the same bytes. The first byte says how: F fresh, R resume (the checkpoint
    // follows), I fine-tune (the init_from checkpoint follows), E rank 0 failed (its message
    // follows).
    std::string start;
    std::exception_ptr failure;
    if (writer) {
      try {
        if (options.resume) {
          if (!std::filesystem::exists(result.checkpoint_path))
            throw std::runtime_error("checkpoint " + result.checkpoint_path +
                                     ": file does not exist");
          start = "R" + ReadWholeFile(result.checkpoint_path);
        } else if (std::filesystem::exists(result.checkpoint_path)) {
          throw std::runtime_error(exists_message);
        } else if (!options.init_from.empty()) {
          start = "I" + ReadWholeFile(options.init_from);
        } else {
          start = "F";
        }
        std::filesystem::create_directories(options.out_dir);
      } catch (const std::exception& e) {
        failure = std::current_exception();
        std::string message = e.what();
        start = "E" + message.substr(0, message.find('\n'));
      }
    }
    start = group->BroadcastBytes(start, "the start of the run");
    if (start.empty() || start[0] == 'E') {
      if (failure) std::rethrow_exception(failure);
      throw std::runtime_error("train: rank " + std::to_string(rank) + " of " +
                               std::to_string(world) + ": rank 0 could not start the run: " +
                               (start.empty() ? std::string("?") : start.substr(1)));
    }
    if (start[0] == 'R') {
      const std::string bytes = start.substr(1);
      check_schedule(ReadCheckpointConfigFromBytes(bytes, result.checkpoint_path));
      progress =
          LoadCheckpointFromBytes(bytes, result.checkpoint_path, config, network, &optimizer);
      check_step();
    } else if (start[0] == 'I') {
      init_from_bytes(start.substr(1));
    }
    // Every rank starts from rank 0's weights.
    std::vector<torch::Tensor> state = network->parameters();
    for (const torch::Tensor& b : network->buffers()) state.push_back(b);
    group->Broadcast(state, "the initial parameters");
  }
  if (writer) WriteFileAtomically(config_path, model::ModelConfigToYaml(config));
  std::optional<CsvLog> log;
  if (writer) log.emplace(result.log_path, options.resume, progress.step);
  result.first_step = progress.step;

  Progress display(options.progress && writer, options.log_interval);
  const std::string batch_text =
      group ? std::to_string(global_batch) + " samples (" + std::to_string(world) + " ranks x " +
                  std::to_string(batch_size) + ")"
            : std::to_string(batch_size) + " samples";
  display.Line("training " + model::VariantName(config.variant) + " (" +
               std::to_string(model::CountParameters(*network)) + " parameters) for " +
               std::to_string(total) + " steps of " + batch_text + " into " + options.out_dir +
               (options.resume ? ", resumed at step " + std::to_string(progress.step) : "") +
               (options.init_from.empty()
                    ? ""
                    : ", from the weights of " + options.init_from + ", training samples from " +
                          std::to_string(progress.next_sample)));
  if (group && !writer && options.progress) {
    std::fprintf(stderr, "rank %d of %d: joined %s:%d; rank 0 writes the log and checkpoints\n",
                 rank, world, options.distributed.master_addr.c_str(),
                 options.distributed.master_port);
  }

  const auto start_time = std::chrono::steady_clock::now();
  const auto elapsed = [&] {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - start_time).count();
  };
  const auto validate = [&](std::int64_t step) {
    if (!validation_source) return;
    const ValidationResult v =
        group ? ValidateInGroup(network, config, *validation_source, options.validation_samples,
                                batch_size, options.threads, *group)
              : Validate(network, config, *validation_source, options.validation_samples,
                         batch_size, options.threads);
    if (log) {
      log->Row("validation," + std::to_string(step) + ",," + LossCsv(v.loss) + ",," +
               std::to_string(v.predicted_positives) + "," + std::to_string(v.hidden_agents) +
               "," + Number(v.positives_per_hidden_agent) + "," + std::to_string(v.samples) +
               "," + Number(elapsed()));
    }
    char line[256];
    std::snprintf(line, sizeof line,
                  "validation at step %lld: loss %.4f (cls %.4f pos %.4f traj %.4f) | "
                  "positives per hidden agent %.3f (%lld / %lld)",
                  static_cast<long long>(step), v.loss.total, v.loss.classification,
                  v.loss.position, v.loss.trajectory, v.positives_per_hidden_agent,
                  static_cast<long long>(v.predicted_positives),
                  static_cast<long long>(v.hidden_agents));
    display.Line(line);
    result.last_validation = v;
  };
  const auto save = [&] {
    if (group) CheckRanksAgree(network, *group, progress.step);
    if (writer) SaveCheckpoint(result.checkpoint_path, config, network, &optimizer, progress);
  };

  std::int64_t samples_this_run = 0;
  while (progress.step < end) {
    Batch batch = MakeBatch(train_source, progress.next_sample + rank * std::int64_t{batch_size},
                            batch_size, options.threads);
    if (!device.is_cpu()) {
      batch.input = batch.input.To(device);
      batch.targets = batch.targets.To(device);
    }
    const double lr = LearningRate(config.train, total, progress.step);
    StepResult step;
    if (group) {
      SeedStepGenerator(config.train.seed, progress.step, rank);
      step = TrainStepInGroup(network, optimizer, config, batch, lr, *group, progress.next_sample);
    } else {
      step = TrainStep(network, optimizer, config, batch, lr);
    }
    progress.step += 1;
    progress.next_sample += global_batch;
    samples_this_run += global_batch;
    result.last_loss = step.loss;
    if (log) {
      log->Row("train," + std::to_string(progress.step) + "," + Number(lr) + "," +
               LossCsv(step.loss) + "," + Number(step.grad_norm) + ",,,," +
               std::to_string(global_batch) + "," + Number(elapsed()));
    }
    const double rate = samples_this_run / std::max(1e-9, elapsed());
    display.Step(progress.step, total, rate, step,
                 static_cast<double>((end - progress.step) * global_batch) / rate);
    if (progress.step % validation_interval == 0 || progress.step == total) validate(progress.step);
    if (progress.step % checkpoint_interval == 0 && progress.step != end) save();
  }
  save();
  // The other ranks finish once rank 0's checkpoint is written.
  if (group) group->Barrier("at the end of the run");
  display.Finish();
  display.Line("wrote " + result.checkpoint_path + " (step " + std::to_string(progress.step) +
               ") and " + result.log_path);
  result.steps_done = progress.step;
  result.samples_per_second = samples_this_run / std::max(1e-9, elapsed());
  return result;
}

}  // namespace occplan::train
