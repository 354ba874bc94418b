#include "train_command.h"

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "cli_common.h"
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
  std::string init_from;
  int threads = 1;
  std::uint64_t seed = 0;
  bool seed_given = false;
  int validation_samples = 64;
  std::vector<std::string> womd_files;
  // Data-parallel training: empty = not given (the environment, then the default, decides).
  std::string world_size;
  std::string rank;
  std::string master;
  double dist_timeout_s = train::DistributedOptions{}.timeout_s;
  std::string device = "cpu";
};

/// A value and where it came from ("--rank 1", "RANK=1" or "rank 0 (default)"), for messages.
struct Sourced {
  std::string text;
  std::string origin;
};

/// The flag's value when given, else the environment variable's when set, else `fallback`.
Sourced Pick(const std::string& flag_value, const char* flag, const char* variable,
             const std::string& fallback, const char* what) {
  if (!flag_value.empty()) return {flag_value, std::string(flag) + " " + flag_value};
  const char* env = std::getenv(variable);
  if (env != nullptr && *env != '\0') return {env, std::string(variable) + "=" + env};
  return {fallback, std::string(what) + " " + fallback + " (default)"};
}

int ParseInteger(const Sourced& value) {
  std::size_t used = 0;
  long parsed = 0;
  try {
    parsed = std::stol(value.text, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used == 0 || used != value.text.size() || parsed < -1000000000L || parsed > 1000000000L)
    throw std::invalid_argument(value.origin + ": not an integer");
  return static_cast<int>(parsed);
}

/// The rank, world size and master of this process: each from its flag when given, else from
/// the torchrun-style environment (RANK, WORLD_SIZE, MASTER_ADDR, MASTER_PORT), else the
/// default (one process). Throws std::invalid_argument with one line naming the flag or the
/// variable for a bad or contradictory value.
train::DistributedOptions ResolveDistributed(const TrainFlags& flags) {
  train::DistributedOptions d;
  const Sourced world = Pick(flags.world_size, "--world-size", "WORLD_SIZE", "1", "world size");
  const Sourced rank = Pick(flags.rank, "--rank", "RANK", "0", "rank");
  d.world_size = ParseInteger(world);
  d.rank = ParseInteger(rank);
  if (d.world_size < 1)
    throw std::invalid_argument(world.origin + ": the world size must be >= 1");
  if (d.rank < 0 || d.rank >= d.world_size) {
    throw std::invalid_argument(rank.origin + ": the rank must be in [0, " +
                                std::to_string(d.world_size) + ") (" + world.origin + ")");
  }
  if (!flags.master.empty()) {
    try {
      train::ParseMasterAddress(flags.master, &d.master_addr, &d.master_port);
    } catch (const std::invalid_argument& e) {
      // "master address 'TEXT': why" → "--master 'TEXT': why".
      std::string message = e.what();
      const std::string subject = "master address ";
      if (message.rfind(subject, 0) == 0) message = message.substr(subject.size());
      throw std::invalid_argument("--master " + message);
    }
  } else {
    const Sourced addr = Pick("", "--master", "MASTER_ADDR", d.master_addr, "master address");
    const Sourced port =
        Pick("", "--master", "MASTER_PORT", std::to_string(d.master_port), "master port");
    d.master_addr = addr.text;
    int parsed = -1;
    try {
      parsed = ParseInteger(port);
    } catch (const std::invalid_argument&) {
    }
    if (parsed < 1 || parsed > 65535)
      throw std::invalid_argument(port.origin + ": the port must be an integer in [1, 65535]");
    d.master_port = parsed;
  }
  if (!std::isfinite(flags.dist_timeout_s) || flags.dist_timeout_s <= 0.0) {
    throw std::invalid_argument("--dist-timeout " + std::to_string(flags.dist_timeout_s) +
                                ": must be > 0 seconds");
  }
  d.timeout_s = flags.dist_timeout_s;
  train::ValidateDistributedOptions(d);
  return d;
}

/// --device, checked against this LibTorch and the world size.
train::TrainDevice ResolveDevice(const std::string& device, int world_size) {
  if (device == "cpu") return train::TrainDevice::kCpu;
  if (device != "cuda")
    throw std::invalid_argument("--device " + device + ": expected cpu or cuda");
  if (!torch::cuda::is_available())
    throw std::invalid_argument("--device cuda: this LibTorch build has no CUDA");
  if (world_size > 1) {
    throw std::invalid_argument(
        "--device cuda with a world size of " + std::to_string(world_size) +
        ": data-parallel training on CUDA would use NCCL (ProcessGroupNCCL), which this build "
        "does not include; use --device cpu (Gloo)");
  }
  return train::TrainDevice::kCuda;
}

int RunTrain(const TrainFlags& flags) {
  train::TrainOptions options;
  // Rank, world size, master and device are checked before anything is read or written.
  options.distributed = ResolveDistributed(flags);
  options.device = ResolveDevice(flags.device, options.distributed.world_size);
  options.config = model::LoadModelConfigYaml(flags.config_path);
  options.out_dir = flags.out_dir.empty()
                        ? "runs/" + std::filesystem::path(flags.config_path).stem().string()
                        : flags.out_dir;
  options.steps = flags.steps;
  options.stop_at_step = flags.stop_at;
  options.resume = flags.resume;
  options.init_from = flags.init_from;
  options.threads = flags.threads;
  if (flags.seed_given) options.seed = flags.seed;
  options.validation_samples = flags.validation_samples;
  if (!flags.womd_files.empty()) {
    options.data.source = train::DataOptions::Source::kWomd;
    options.data.womd_files = flags.womd_files;
  }
  const train::TrainResult result = train::Train(options);
  const train::DistributedOptions& d = options.distributed;
  if (d.world_size > 1 && d.rank != 0) {
    std::printf("rank %d of %d: trained steps %lld..%lld of %s with rank 0, which wrote %s\n",
                d.rank, d.world_size, static_cast<long long>(result.first_step),
                static_cast<long long>(result.steps_done), flags.config_path.c_str(),
                result.checkpoint_path.c_str());
    return 0;
  }
  std::printf("trained steps %lld..%lld of %s; checkpoint %s, log %s (%.2f samples/s)\n",
              static_cast<long long>(result.first_step), static_cast<long long>(result.steps_done),
              flags.config_path.c_str(), result.checkpoint_path.c_str(), result.log_path.c_str(),
              result.samples_per_second);
  if (d.world_size > 1) {
    std::printf("as rank 0 of %d (%.2f samples/s over all ranks)\n", d.world_size,
                result.samples_per_second);
  }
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
      ->check(kPositive);
  cmd->add_option("--out", flags->out_dir,
                  "Output directory: checkpoint.pt, train_log.csv, config.yaml "
                  "(default: runs/<config name>)");
  cmd->add_flag("--resume", flags->resume,
                "Continue the run in --out from its checkpoint (same data, optimiser and step)");
  cmd->add_option("--init-from", flags->init_from,
                  "Fine-tune: start from this checkpoint's weights with a fresh optimiser and "
                  "schedule, on the training samples after those it saw; its network must be "
                  "--config's, its loss settings may differ")
      ->check(CLI::ExistingFile)
      ->excludes("--resume");
  cmd->add_option("--threads", flags->threads, "Torch and sample-making threads")
      ->capture_default_str()
      ->check(kPositive);
  cmd->add_option("--seed", flags->seed, "Replace the config's train.seed")
      ->check(kNonNegative)
      ->each([flags](const std::string&) { flags->seed_given = true; });
  cmd->add_option("--stop-at", flags->stop_at,
                  "Stop with a checkpoint after this many steps (continue later with --resume)")
      ->check(kPositive);
  cmd->add_option("--validation-samples", flags->validation_samples,
                  "Validation samples evaluated at each validation step (0: none)")
      ->capture_default_str()
      ->check(kNonNegative);
  cmd->add_option("--womd", flags->womd_files,
                  "Train on WOMD TFRecord shards (files or glob patterns) instead of generated "
                  "scenes");
  cmd->add_option("--world-size", flags->world_size,
                  "Data-parallel training: number of ranks (default: $WORLD_SIZE, else 1)");
  cmd->add_option("--rank", flags->rank,
                  "Data-parallel training: this process's rank in [0, world size) "
                  "(default: $RANK, else 0); rank 0 writes the outputs");
  cmd->add_option("--master", flags->master,
                  "Data-parallel training: ADDR:PORT of rank 0's rendezvous store "
                  "(default: $MASTER_ADDR:$MASTER_PORT, else 127.0.0.1:29500)");
  cmd->add_option("--dist-timeout", flags->dist_timeout_s,
                  "Data-parallel training: seconds to wait for a peer before stopping with an "
                  "error")
      ->capture_default_str();
  cmd->add_option("--device", flags->device, "cpu, or cuda where this LibTorch has CUDA")
      ->capture_default_str();
  cmd->callback([flags, handler] { *handler = [flags] { return RunTrain(*flags); }; });
  return cmd;
}

}  // namespace occplan::cli
