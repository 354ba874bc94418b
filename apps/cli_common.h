// Flags and helpers shared by the occplan subcommands.
#pragma once

#include <CLI/CLI.hpp>

#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <initializer_list>
#include <stdexcept>
#include <string>

#include "occplan/perception/observation.h"
#include "occplan/sim/reactive_agents.h"
#include "scene_input.h"

namespace occplan::cli {

/// A check that the value is a number > 0 (or >= 0 when `or_zero`), whose message names the rule
/// and the value ("--threads: must be > 0, got '0'"); CLI11's own PositiveNumber and
/// NonNegativeNumber print their range up to the largest double instead.
inline CLI::Validator SignCheck(bool or_zero, const std::string& name) {
  return CLI::Validator(
      [or_zero](std::string& text) -> std::string {
        char* end = nullptr;
        const double v = std::strtod(text.c_str(), &end);
        if (text.empty() || end != text.c_str() + text.size())
          return "expected a number, got '" + text + "'";
        if (!(or_zero ? v >= 0.0 : v > 0.0))
          return std::string(or_zero ? "must be >= 0" : "must be > 0") + ", got '" + text + "'";
        return "";
      },
      name);
}
/// Numbers > 0 (counts, thread numbers) and >= 0 (seeds, indices).
inline const CLI::Validator kPositive = SignCheck(false, "POSITIVE");
inline const CLI::Validator kNonNegative = SignCheck(true, "NON-NEGATIVE");

/// Options shared by the commands that observe a scene.
struct ObserveFlags {
  double occlusion_level = 1.0;
  std::uint64_t seed = 0;
  double sensor_range_m = 50.0;

  void AddTo(CLI::App* app) {
    app->add_option("--occlusion-level", occlusion_level,
                    "Probability in [0, 1] that an agent other than the focal occluder occludes")
        ->capture_default_str();
    app->add_option("--seed", seed, "Seed of the draw of which agents occlude")
        ->capture_default_str()
        ->check(kNonNegative);
    app->add_option("--range", sensor_range_m, "Sensor range in metres")->capture_default_str();
  }
  ObservationOptions ToOptions() const {
    ObservationOptions options;
    options.occlusion_level = occlusion_level;
    options.sensor_range_m = sensor_range_m;
    ValidateObservationOptions(options);
    return options;
  }
};

/// Flags that say how to read INPUT.
struct InputFlags {
  SceneInputOptions options;
  void AddTo(CLI::App* app) {
    app->add_option("--record", options.record, "WOMD shards: index of the scenario record to read")
        ->capture_default_str()
        ->check(kNonNegative);
    app->add_flag("--global-frame", options.global_frame,
                  "WOMD: keep the file's global frame (default: ego-centred at the current step)");
    app->add_flag("--skip-bad", options.skip_bad,
                  "WOMD: skip damaged records instead of failing (the count is reported)");
  }
};

/// Throws std::runtime_error naming `path` unless its extension (any case) is one of `allowed`
/// and the directory it goes in exists. Checked before any work, so that a typo in a
/// directory does not throw away a long run when the result is written (decision:
/// docs/bad-input-catalogue.md, after the missing-flag rows).
inline void CheckOutputFile(const std::string& path, std::initializer_list<const char*> allowed) {
  const std::string ext = LowerExtension(path);
  std::string list;
  bool known = false;
  for (const char* a : allowed) {
    known = known || ext == a;
    list += std::string(list.empty() ? "" : ", ") + a;
  }
  if (!known)
    throw std::runtime_error(path + ": unsupported output extension '" + ext + "' (use " + list +
                             ")");
  const std::filesystem::path parent = std::filesystem::path(path).parent_path();
  std::error_code error;
  if (!parent.empty() && !std::filesystem::is_directory(parent, error))
    throw std::runtime_error(path + ": the directory '" + parent.string() +
                             "' does not exist (occplan does not create it)");
}

/// A `--shard I/N` flag: part I of N of a job that runs in pieces (evaluate, compare).
struct ShardFlag {
  int index = 0;  ///< In [0, count).
  int count = 1;  ///< >= 1.
};

/// "I/N" with 0 <= I < N; throws std::runtime_error naming the flag otherwise.
inline ShardFlag ParseShardFlag(const std::string& text) {
  ShardFlag shard;
  const std::size_t slash = text.find('/');
  std::size_t end_index = 0, end_count = 0;
  try {
    if (slash == std::string::npos) throw std::invalid_argument("no slash");
    shard.index = std::stoi(text.substr(0, slash), &end_index);
    shard.count = std::stoi(text.substr(slash + 1), &end_count);
  } catch (const std::exception&) {
    throw std::runtime_error("--shard '" + text + "' is not I/N (e.g. 0/4)");
  }
  if (end_index != slash || end_count != text.size() - slash - 1 || shard.count < 1 ||
      shard.index < 0 || shard.index >= shard.count)
    throw std::runtime_error("--shard '" + text + "' is not I/N with 0 <= I < N (e.g. 0/4)");
  return shard;
}

/// The value of --agents (replay or reactive); throws std::runtime_error naming the flag
/// otherwise.
inline sim::AgentBehaviour ParseAgentsFlag(const std::string& name) {
  try {
    return sim::AgentBehaviourFromName(name);
  } catch (const std::invalid_argument& e) {
    throw std::runtime_error(std::string("--agents: ") + e.what());
  }
}

inline constexpr const char* kAgentsHelp =
    "How the true agents move: replay (their logs) or reactive (their logged paths, braking for "
    "the ego they see and for held-up traffic; docs/simulation.md)";

inline constexpr const char* kInputHelp =
    "Scene: FILE.yaml, FILE.tfrecord (WOMD), FILE.xml (CommonRoad) or generated:LAYOUT:SEED";

}  // namespace occplan::cli
