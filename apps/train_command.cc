#include "train_command.h"

#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "occplan/model/config.h"
#include "occplan/train/trainer.h"

namespace occplan::cli {
namespace {

/// What the command line says.
struct TrainFlags {
  std::string config_path;
  std::string out_dir;
  std::int64_t steps = 0;
  std::int64_t stop_at = 0;
  bool resume = false;
  int threads = 1;
  std::uint64_t seed = 0;
  bool seed_given = false;
  int validation_samples = 64;
  std::vector<std::string> womd_files;
};

int RunTrain(const TrainFlags& flags) {
  train::TrainOptions options;
  options.config = model::LoadModelConfigYaml(flags.config_path);
  options.out_dir = flags.out_dir.empty()
                        ? "runs/" + std::filesystem::path(flags.config_path).stem().string()
                        : flags.out_dir;
  options.steps = flags.steps;
  options.stop_at_step = flags.stop_at;
  options.resume = flags.resume;
  options.threads = flags.threads;
  if (flags.seed_given) options.seed = flags.seed;
  options.validation_samples = flags.validation_samples;
  if (!flags.womd_files.empty()) {
    options.data.source = train::DataOptions::Source::kWomd;
    options.data.womd_files = flags.womd_files;
  }
  const train::TrainResult result = train::Train(options);
  std::printf("trained steps %lld..%lld of %s; checkpoint %s, log %s (%.2f samples/s)\n",
              static_cast<long long>(result.first_step), static_cast<long long>(result.steps_done),
              flags.config_path.c_str(), result.checkpoint_path.c_str(), result.log_path.c_str(),
              result.samples_per_second);
  if (result.last_validation) {
    std::printf("validation: loss %.4f, positives per hidden agent %.3f\n",
                result.last_validation->loss.total,
                result.last_validation->positives_per_hidden_agent);
  }
  return 0;
}

}  // namespace

CLI::App* AddTrainCommand(CLI::App& app, std::function<int()>* handler) {
  auto flags = std::make_shared<TrainFlags>();
  CLI::App* cmd = app.add_subcommand(
      "train",
      "Train a MatchInformer or SceneInformer configuration (AdamW, checkpoints, CSV log)");
  cmd->add_option("--config", flags->config_path, "Model configuration (configs/*.yaml)")
      ->required()
      ->check(CLI::ExistingFile);
  cmd->add_option("--steps", flags->steps,
                  "Total optimiser steps (default: the config's train.steps)")
      ->check(CLI::PositiveNumber);
  cmd->add_option("--out", flags->out_dir,
                  "Output directory: checkpoint.pt, train_log.csv, config.yaml "
                  "(default: runs/<config name>)");
  cmd->add_flag("--resume", flags->resume,
                "Continue the run in --out from its checkpoint (same data, optimiser and step)");
  cmd->add_option("--threads", flags->threads, "Torch and sample-making threads")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  cmd->add_option("--seed", flags->seed, "Replace the config's train.seed")
      ->each([flags](const std::string&) { flags->seed_given = true; });
  cmd->add_option("--stop-at", flags->stop_at,
                  "Stop with a checkpoint after this many steps (continue later with --resume)")
      ->check(CLI::PositiveNumber);
  cmd->add_option("--validation-samples", flags->validation_samples,
                  "Validation samples evaluated at each validation step (0: none)")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  cmd->add_option("--womd", flags->womd_files,
                  "Train on WOMD TFRecord shards (files or glob patterns) instead of generated "
                  "scenes");
  cmd->callback([flags, handler] { *handler = [flags] { return RunTrain(*flags); }; });
  return cmd;
}

}  // namespace occplan::cli
