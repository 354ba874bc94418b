#include "run_closed_loop.h"

#include <fmt/format.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <stdexcept>

#include "occplan/model/informer.h"
#include "occplan/predict/hypothesis_predictor.h"
#include "occplan/scene/atomic_file.h"
#include "occplan/sim/closed_loop.h"
#include "cli_common.h"
#include "plan_picture.h"
#include "simulate_command.h"

namespace occplan::cli {
namespace {

std::string Checkpoint(const RunClosedLoopFlags& flags, const std::string& predictor) {
  return flags.models_dir + "/" + predictor + "-small.pt";
}

/// Mean of a per-cycle load figure.
template <typename Get>
double CycleMean(const sim::EpisodeResult& episode, Get get) {
  if (episode.cycles.empty()) return 0.0;
  double sum = 0.0;
  for (const sim::EpisodeCycle& c : episode.cycles) sum += get(c);
  return sum / static_cast<double>(episode.cycles.size());
}

}  // namespace

void CheckRunClosedLoopFlags(const RunClosedLoopFlags& flags) {
  const std::vector<std::string> known = HypothesisPredictorNames();
  for (const std::string& p : flags.predictors) {
    if (std::find(known.begin(), known.end(), p) == known.end())
      throw std::runtime_error(
          fmt::format("--predictors: '{}' is unknown (use {})", p, JoinNames(known)));
    if (!IsLearned(p)) continue;
    if (!std::filesystem::is_regular_file(Checkpoint(flags, p)))
      throw std::runtime_error(fmt::format(
          "--predictors {} needs {} (--models DIR holds NAME-small.pt checkpoints)", p,
          Checkpoint(flags, p)));
    // A checkpoint that does not load, or holds the other model, fails here: before anything
    // is written.
    HypothesisPredictorOptions options;
    options.checkpoint = Checkpoint(flags, p);
    MakeHypothesisPredictor(p, options);
  }
  ParseAgentsFlag(flags.agents);
  if (!(flags.duration_s >= 0.0) || !std::isfinite(flags.duration_s))
    throw std::runtime_error(
        fmt::format("--duration {} must be >= 0 (0: the whole logged future)", flags.duration_s));
}

std::vector<std::string> RunClosedLoop(const Scene& scene, const RunClosedLoopFlags& flags,
                                       const std::string& out_dir) {
  CheckRunClosedLoopFlags(flags);
  model::SetComputeThreads(1);  // as `occplan simulate`: the same episodes on any machine
  std::vector<std::string> written;
  std::string table =
      "| predictor | outcome | progress [m] | min distance [m] | hypotheses (hidden) | "
      "trajectories | collision objects | collision checks | planning ms median (p95) | "
      "prediction ms median | fallback rate |\n|---|---|---|---|---|---|---|---|---|---|---|\n";
  const bool tty = isatty(fileno(stderr)) != 0;
  for (std::size_t i = 0; i < flags.predictors.size(); ++i) {
    const std::string& predictor = flags.predictors[i];
    sim::SimulationOptions options;
    options.cycle.observation.sensor_range_m = flags.sensor_range_m;
    options.cycle.occlusion_level = flags.occlusion_level;
    options.cycle.seed = flags.seed;
    options.cycle.predictor = predictor;
    if (IsLearned(predictor)) options.cycle.predictor_options.checkpoint = Checkpoint(flags, predictor);
    options.duration_s = flags.duration_s;
    options.agents = ParseAgentsFlag(flags.agents);
    options.keep_cycles = i == 0;
    sim::ValidateSimulationOptions(options, scene);
    const auto started = std::chrono::steady_clock::now();
    options.progress = [&](int done, int total) {
      const double s =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
      std::fprintf(stderr, "%sclosed loop with %s: %d/%d re-plans | %.1f s | ETA %.0f s%s",
                   tty ? "\r\033[K" : "", predictor.c_str(), done, total, s,
                   (total - done) * s / std::max(1, done), tty ? "" : "\n");
      std::fflush(stderr);
    };
    const sim::EpisodeResult episode = sim::SimulateEpisode(scene, options);
    if (tty) std::fprintf(stderr, "\n");

    const std::string stem = out_dir + "/episode-" + predictor;
    WriteFileAtomically(stem + ".json", sim::EpisodeToJson(episode) + "\n");
    SaveEpisodePicture(sim::DrivenScene(scene, episode), episode,
                       options.cycle.planner.sampler.limits, stem + ".png");
    written.push_back(stem + ".json");
    written.push_back(stem + ".png");
    if (i == 0) {
      const std::string frames = out_dir + "/frames-" + predictor;
      const int n = SaveEpisodeFrames(scene, episode, options.cycle, predictor, frames);
      written.push_back(frames + "/index.html (" + std::to_string(n) + " frames)");
    }
    const std::string outcome =
        episode.collision ? fmt::format("collision with {} {} at {:.1f} s",
                                        episode.collision_agent_type, episode.collision_agent_id,
                                        episode.collision_time_s)
                          : "no collision (" + episode.end_reason + ")";
    table += fmt::format(
        "| {} | {} | {:.1f} | {:.2f} | {:.1f} ({:.1f}) | {:.1f} | {:.0f} | {:.0f} | {:.1f} ({:.1f}) | "
        "{:.1f} | {:.2f} |\n",
        predictor, outcome, episode.progress_m,
        std::isfinite(episode.min_distance_m) ? episode.min_distance_m : -1.0,
        CycleMean(episode, [](const sim::EpisodeCycle& c) { return c.load.hypotheses; }),
        CycleMean(episode, [](const sim::EpisodeCycle& c) { return c.load.hidden_hypotheses; }),
        CycleMean(episode, [](const sim::EpisodeCycle& c) { return c.load.trajectories; }),
        CycleMean(episode,
                  [](const sim::EpisodeCycle& c) { return double(c.load.collision_objects); }),
        CycleMean(episode,
                  [](const sim::EpisodeCycle& c) { return double(c.load.collision_checks); }),
        episode.planning_ms_median, episode.planning_ms_p95, episode.prediction_ms_median,
        episode.fallback_rate);
  }
  if (!flags.predictors.empty()) {
    const std::string doc =
        fmt::format("# {} closed loop\n\nPer re-plan means; planning = world build + sampling + "
                    "refinement + verification (docs/simulation.md). True agents: {}.\n\n{}",
                    scene.scenario_id(), flags.agents, table);
    WriteFileAtomically(out_dir + "/load.md", doc);
    written.push_back(out_dir + "/load.md");
    std::printf("\n%s\n", table.c_str());
  }
  return written;
}

}  // namespace occplan::cli
