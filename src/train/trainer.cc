#include "occplan/train/trainer.h"

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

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

}  // namespace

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
  if (config.variant == model::Variant::kMatchInformer) {
    MatchInformerLossOptions options;
    options.matching.lambda_pos = config.lambda_pos;
    options.matching.lambda_class = config.lambda_class;
    options.omega_class = config.omega_class;
    options.omega_pos = config.omega_pos;
    options.omega_traj = config.omega_traj;
    options.no_class_weight = config.no_class_weight;
    options.trajectory_loss = config.trajectory_loss;
    const torch::Tensor sigma =
        HungarianMatch(output, input.anchor_mask, targets, options.matching);
    return MatchInformerLoss(output, input.anchor_mask, targets, sigma, options);
  }
  SceneInformerLossOptions options;
  if (config.sceneinformer_class_weights.size() != 2) {
    throw std::invalid_argument("sceneinformer_class_weights must have 2 entries, has " +
                                std::to_string(config.sceneinformer_class_weights.size()));
  }
  options.free_weight = config.sceneinformer_class_weights[0];
  options.occupied_weight = config.sceneinformer_class_weights[1];
  const torch::Tensor sigma = SceneInformerAssignment(input.anchors, input.anchor_mask, targets);
  return SceneInformerLoss(output, input.anchor_mask, targets, sigma, options);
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
  Require(batch_size >= 1, "validation batch size must be >= 1, is " + std::to_string(batch_size));
  ValidationResult result;
  const bool was_training = model->is_training();
  model->eval();
  torch::NoGradGuard no_grad;
  double weight = 0.0;
  for (int first = 0; first < num_samples; first += batch_size) {
    const int size = std::min(batch_size, num_samples - first);
    const Batch batch = MakeBatch(source, first, size, threads);
    const model::ModelOutput output = model->forward(batch.input);
    const LossValues v = ToValues(ComputeLoss(config, output, batch.input, batch.targets));
    result.loss.total += size * v.total;
    result.loss.classification += size * v.classification;
    result.loss.position += size * v.position;
    result.loss.heading += size * v.heading;
    result.loss.trajectory += size * v.trajectory;
    result.loss.mode += size * v.mode;
    weight += size;
    const torch::Tensor grid = batch.input.anchor_mask.logical_and(batch.input.anchor_is_grid);
    const torch::Tensor positive = output.OccupancyProbability().gt(0.5).logical_and(grid);
    result.predicted_positives += positive.sum().item<std::int64_t>();
    result.hidden_agents +=
        batch.targets.gt_hidden.logical_and(batch.targets.gt_mask).sum().item<std::int64_t>();
    result.samples += size;
  }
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
  if (was_training) model->train();
  return result;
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
  const std::int64_t validation_interval = options.validation_interval > 0
                                               ? options.validation_interval
                                               : config.train.validation_interval;
  const std::int64_t checkpoint_interval = options.checkpoint_interval > 0
                                               ? options.checkpoint_interval
                                               : config.train.checkpoint_interval;
  const std::int64_t end = options.stop_at_step > 0 ? std::min(options.stop_at_step, total) : total;
  const int batch_size = static_cast<int>(config.train.batch_size);

  model::SetComputeThreads(options.threads);
  // Training allocates the same multi-megabyte activation buffers every step: keep them in the
  // process instead of faulting them in from the kernel each time (docs/model.md, 4-5x here).
  model::TuneAllocatorForModel();
  std::filesystem::create_directories(options.out_dir);
  TrainResult result;
  result.checkpoint_path = (std::filesystem::path(options.out_dir) / "checkpoint.pt").string();
  result.log_path = (std::filesystem::path(options.out_dir) / "train_log.csv").string();
  const std::string config_path = (std::filesystem::path(options.out_dir) / "config.yaml").string();

  torch::manual_seed(config.train.seed);
  model::Informer network(config);
  torch::optim::AdamW optimizer = MakeOptimizer(config, network);
  TrainingProgress progress;
  if (options.resume) {
    const model::ModelConfig stored = ReadCheckpointConfig(result.checkpoint_path);
    model::TrainConfig stored_schedule = stored.train, schedule = config.train;
    stored_schedule.steps = schedule.steps = 0;
    if (!(stored_schedule == schedule)) {
      throw std::runtime_error("checkpoint " + result.checkpoint_path +
                               ": its training schedule differs from the configuration's (only "
                               "train.steps may change on --resume)");
    }
    progress = LoadCheckpoint(result.checkpoint_path, config, network, &optimizer);
    if (progress.step > total) {
      throw std::runtime_error("checkpoint " + result.checkpoint_path + ": already at step " +
                               std::to_string(progress.step) + ", beyond the run's " +
                               std::to_string(total) + " steps");
    }
  } else if (std::filesystem::exists(result.checkpoint_path)) {
    throw std::runtime_error("train: " + result.checkpoint_path +
                             " exists; pass --resume to continue that run or choose another --out");
  }
  WriteFileAtomically(config_path, model::ModelConfigToYaml(config));
  CsvLog log(result.log_path, options.resume, progress.step);
  result.first_step = progress.step;

  const SampleSource train_source(Split::kTrain, options.data);
  std::optional<SampleSource> validation_source;
  if (options.validation_samples > 0) validation_source.emplace(Split::kValidation, options.data);

  Progress display(options.progress, options.log_interval);
  display.Line("training " + model::VariantName(config.variant) + " (" +
               std::to_string(model::CountParameters(*network)) + " parameters) for " +
               std::to_string(total) + " steps of " + std::to_string(batch_size) +
               " samples into " + options.out_dir +
               (options.resume ? ", resumed at step " + std::to_string(progress.step) : ""));

  const auto start = std::chrono::steady_clock::now();
  const auto elapsed = [&] {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  };
  const auto validate = [&](std::int64_t step) {
    if (!validation_source) return;
    const ValidationResult v = Validate(network, config, *validation_source,
                                        options.validation_samples, batch_size, options.threads);
    log.Row("validation," + std::to_string(step) + ",," + LossCsv(v.loss) + ",," +
            std::to_string(v.predicted_positives) + "," + std::to_string(v.hidden_agents) + "," +
            Number(v.positives_per_hidden_agent) + "," + std::to_string(v.samples) + "," +
            Number(elapsed()));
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

  std::int64_t samples_this_run = 0;
  while (progress.step < end) {
    const Batch batch = MakeBatch(train_source, progress.next_sample, batch_size, options.threads);
    const double lr = LearningRate(config.train, total, progress.step);
    const StepResult step = TrainStep(network, optimizer, config, batch, lr);
    progress.step += 1;
    progress.next_sample += batch_size;
    samples_this_run += batch_size;
    result.last_loss = step.loss;
    log.Row("train," + std::to_string(progress.step) + "," + Number(lr) + "," + LossCsv(step.loss) +
            "," + Number(step.grad_norm) + ",,,," + std::to_string(batch_size) + "," +
            Number(elapsed()));
    const double rate = samples_this_run / std::max(1e-9, elapsed());
    display.Step(progress.step, total, rate, step,
                 static_cast<double>((end - progress.step) * batch_size) / rate);
    if (progress.step % validation_interval == 0 || progress.step == total) validate(progress.step);
    if (progress.step % checkpoint_interval == 0 && progress.step != end)
      SaveCheckpoint(result.checkpoint_path, config, network, &optimizer, progress);
  }
  SaveCheckpoint(result.checkpoint_path, config, network, &optimizer, progress);
  display.Finish();
  display.Line("wrote " + result.checkpoint_path + " (step " + std::to_string(progress.step) +
               ") and " + result.log_path);
  result.steps_done = progress.step;
  result.samples_per_second = samples_this_run / std::max(1e-9, elapsed());
  return result;
}

}  // namespace occplan::train
