#include "simulate_command.h"

#include <fmt/format.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "cli_common.h"
#include "occplan/model/informer.h"
#include "occplan/planners/planner_config.h"
#include "occplan/scenario/io.h"
#include "occplan/scene/atomic_file.h"
#include "occplan/sim/closed_loop.h"
#include "plan_picture.h"
#include "scene_input.h"

namespace occplan::cli {
namespace {

struct SimulateFlags {
  std::string input;
  std::string predictor;
  std::string model_path;
  std::string config_path;
  double replan_every_s = 0.2;
  double duration_s = 0.0;
  std::string agents = "replay";
  std::string out_path;
  std::string picture_path;
  std::string frames_dir;
  ObserveFlags observe;
  InputFlags input_flags;
};

/// An HTML page that plays frame_NNN.png (a slider, play / pause, and the cycle's caption).
std::string FramesPage(const std::string& title, const std::vector<std::string>& captions) {
  std::string list, text;
  for (std::size_t i = 0; i < captions.size(); ++i) {
    list += fmt::format("{}\"frame_{:03d}.png\"", i ? "," : "", i);
    std::string escaped;
    for (char c : captions[i]) escaped += c == '"' || c == '\\' ? std::string("\\") + c : std::string(1, c);
    text += fmt::format("{}\"{}\"", i ? "," : "", escaped);
  }
  return fmt::format(R"(<!DOCTYPE html>
<html><head><meta charset="utf-8"><title>{0}</title>
<style>body{{font-family:sans-serif;margin:16px}} img{{max-width:100%;border:1px solid #ccc}}</style>
</head><body>
<h3>{0}</h3>
<div><button id="play">play</button> <input id="slider" type="range" min="0" max="{1}" value="0" style="width:60%">
<span id="caption"></span></div>
<img id="frame" src="frame_000.png">
<script>
const frames=[{2}], captions=[{3}];
const img=document.getElementById('frame'), slider=document.getElementById('slider'),
      caption=document.getElementById('caption'), play=document.getElementById('play');
let timer=null;
function show(i){{slider.value=i; img.src=frames[i]; caption.textContent=captions[i];}}
slider.oninput=()=>show(+slider.value);
play.onclick=()=>{{ if(timer){{clearInterval(timer); timer=null; play.textContent='play'; return;}}
  play.textContent='pause'; timer=setInterval(()=>show((+slider.value+1)%frames.length), 200); }};
show(0);
</script></body></html>
)",
                     title, captions.empty() ? 0 : captions.size() - 1, list, text);
}

int RunSimulate(const SimulateFlags& flags) {
  // Every flag is checked before anything is computed or written.
  CheckOutputFile(flags.out_path, {".json"});
  if (!flags.picture_path.empty()) CheckOutputFile(flags.picture_path, {".png", ".svg"});
  CheckPredictorFlags(flags.predictor, flags.model_path, flags.observe.occlusion_level);
  if (!(flags.replan_every_s > 0.0) || !std::isfinite(flags.replan_every_s))
    throw std::runtime_error(fmt::format("--replan-every {} must be > 0", flags.replan_every_s));
  if (!(flags.duration_s >= 0.0) || !std::isfinite(flags.duration_s))
    throw std::runtime_error(
        fmt::format("--duration {} must be >= 0 (0: the whole logged future)", flags.duration_s));

  planners::PlannerConfig config;
  if (!flags.config_path.empty()) config = planners::LoadPlannerConfig(flags.config_path);
  sim::SimulationOptions options;
  options.cycle.observation = flags.observe.ToOptions();
  options.cycle.occlusion_level = flags.observe.occlusion_level;
  options.cycle.seed = flags.observe.seed;
  options.cycle.predictor = flags.predictor;
  options.cycle.predictor_options.checkpoint = flags.model_path;
  options.cycle.predictor_options.hypotheses = config.hypotheses;
  options.cycle.predictor_options.worst_case = config.worst_case;
  options.cycle.planner = config.planner;
  options.replan_every_s = flags.replan_every_s;
  options.duration_s = flags.duration_s;
  options.keep_cycles = !flags.frames_dir.empty();
  options.agents = ParseAgentsFlag(flags.agents);

  const Scene scene = LoadSceneInput(flags.input, flags.input_flags.options);
  // Deterministic episodes must not depend on the machine's core count: a learned predictor's
  // floating-point sums depend on LibTorch's thread count (docs/simulation.md).
  model::SetComputeThreads(1);
  try {
    sim::ValidateSimulationOptions(options, scene);
  } catch (const std::invalid_argument& e) {
    throw std::runtime_error(e.what());
  }
  const bool tty = isatty(fileno(stderr)) != 0;
  const auto started = std::chrono::steady_clock::now();
  options.progress = [&](int done, int total) {
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
    std::fprintf(stderr, "%ssimulate %d/%d re-plans | %.1f s | ETA %.0f s%s", tty ? "\r\033[K" : "",
                 done, total, s, (total - done) * s / std::max(1, done), tty ? "" : "\n");
    std::fflush(stderr);
  };
  const sim::EpisodeResult episode = sim::SimulateEpisode(scene, options);
  if (tty) std::fprintf(stderr, "\n");

  // A scenario file's own expectations, when it declares them.
  std::optional<std::vector<std::string>> broken;
  const std::string ext = LowerExtension(flags.input);
  if (ext == ".yaml" || ext == ".yml") {
    std::optional<ScenarioSpec> spec;
    try {
      spec = LoadScenarioSpecYaml(flags.input);
    } catch (const std::exception&) {
      // An explicit scene file: no behaviours, no expectations.
    }
    if (spec && spec->expectations) broken = sim::CheckExpectations(*spec->expectations, episode);
  }
  nlohmann::ordered_json json = nlohmann::ordered_json::parse(sim::EpisodeToJson(episode));
  if (broken) json["expectations"] = {{"met", broken->empty()}, {"broken", *broken}};
  else json["expectations"] = nullptr;
  WriteFileAtomically(flags.out_path, json.dump(2) + "\n");
  std::vector<std::string> written = {flags.out_path};
  if (!flags.picture_path.empty()) {
    SaveEpisodePicture(sim::DrivenScene(scene, episode), episode,
                       options.cycle.planner.sampler.limits, flags.picture_path);
    written.push_back(flags.picture_path);
  }
  if (!flags.frames_dir.empty()) {
    const int frames = SaveEpisodeFrames(scene, episode, options.cycle, flags.predictor,
                                         flags.frames_dir);
    written.push_back(flags.frames_dir + "/index.html (" + std::to_string(frames) + " frames)");
  }

  std::printf("%s with %s: %s after %.1f s (%s)\n", scene.scenario_id().c_str(),
              flags.predictor.c_str(),
              episode.collision
                  ? fmt::format("collision with {} {} at {:.1f} s{}, on the ego's {} at {:.1f} "
                                "m/s (the {}'s speed {:.1f} m/s)",
                                episode.collision_agent_type, episode.collision_agent_id,
                                episode.collision_time_s,
                                episode.collision_agent_hidden ? " (hidden at the last re-plan)" : "",
                                episode.collision_ego_face, episode.collision_ego_speed_mps,
                                episode.collision_agent_type, episode.collision_agent_speed_mps)
                        .c_str()
                  : "no collision",
              episode.duration_s, episode.end_reason.c_str());
  std::printf("progress %.1f m, min distance %.2f m, mean speed %.1f m/s, max deceleration %.1f "
              "m/s², max jerk %.1f m/s³%s\n",
              episode.progress_m, std::isfinite(episode.min_distance_m) ? episode.min_distance_m : -1.0,
              episode.mean_speed_mps, episode.max_deceleration_mps2, episode.max_jerk_mps3,
              episode.time_to_goal_s >= 0.0
                  ? fmt::format(", goal at {:.1f} s", episode.time_to_goal_s).c_str()
                  : "");
  double hypotheses = 0.0, objects = 0.0;
  for (const sim::EpisodeCycle& c : episode.cycles) {
    hypotheses += c.load.hypotheses;
    objects += static_cast<double>(c.load.collision_objects);
  }
  const double cycles = std::max<std::size_t>(1, episode.cycles.size());
  std::printf("%zu re-plans: %.1f hypotheses and %.0f collision objects per cycle, planning %.1f "
              "ms median (p95 %.1f, max %.1f), prediction %.1f ms median, fallback rate %.2f\n",
              episode.cycles.size(), hypotheses / cycles, objects / cycles,
              episode.planning_ms_median, episode.planning_ms_p95, episode.planning_ms_max,
              episode.prediction_ms_median, episode.fallback_rate);
  if (options.agents == sim::AgentBehaviour::kReactive)
    std::printf("reactive agents: the most any agent fell behind its log is %.1f s\n",
                episode.max_agent_delay_s);
  if (broken) {
    std::string lines;
    for (const std::string& b : *broken) lines += (lines.empty() ? "" : "; ") + b;
    std::printf("scenario expectations: %s\n", broken->empty() ? "met" : ("broken: " + lines).c_str());
  }
  std::string list;
  for (const std::string& w : written) list += (list.empty() ? "" : ", ") + w;
  std::printf("wrote %s\n", list.c_str());
  return 0;
}

}  // namespace

int SaveEpisodeFrames(const Scene& scene, const sim::EpisodeResult& episode,
                      const planners::PlanningCycleOptions& cycle_options,
                      const std::string& predictor, const std::string& frames_dir) {
  std::filesystem::create_directories(frames_dir);
  std::vector<std::string> captions;
  const std::vector<AgentState> ego_states = sim::DrivenEgoStates(scene, episode);
  const Scene driven = sim::DrivenScene(scene, episode);
  for (std::size_t i = 0; i < episode.cycles.size(); ++i) {
    const sim::EpisodeCycle& c = episode.cycles[i];
    if (!c.detail) continue;
    const std::vector<AgentState> upto(ego_states.begin(), ego_states.begin() + c.step + 1);
    const Scene at = sim::SceneAtStep(driven, c.step, upto);
    const std::string caption =
        fmt::format("t = {:.1f} s: {} hypotheses ({} hidden), {} objects, plan {} ({:.1f} ms)",
                    c.t_s, c.load.hypotheses, c.load.hidden_hypotheses, c.load.collision_objects,
                    planners::PlanStatusName(c.status), c.planning_ms);
    SavePlanPicture(at, *c.detail, cycle_options, fmt::format("{}/frame_{:03d}.png", frames_dir, i),
                    fmt::format("{}  —  {}  —  {}", scene.scenario_id(), predictor, caption));
    captions.push_back(caption);
  }
  WriteFileAtomically(frames_dir + "/index.html",
                      FramesPage(scene.scenario_id() + " — " + predictor, captions));
  return static_cast<int>(captions.size());
}

CLI::App* AddSimulateCommand(CLI::App& app, std::function<int()>* handler) {
  auto flags = std::make_shared<SimulateFlags>();
  CLI::App* cmd = app.add_subcommand(
      "simulate", "Closed loop on one scene: the ego drives its plans, re-observes and re-plans "
                  "while the true agents replay");
  cmd->add_option("INPUT", flags->input, kInputHelp)->required();
  cmd->add_option("--predictor", flags->predictor,
                  "none, oracle, worst-case, matchinformer or sceneinformer")
      ->required();
  cmd->add_option("--model", flags->model_path,
                  "Checkpoint of the learned predictors (models/*.pt)");
  cmd->add_option("--replan-every", flags->replan_every_s,
                  "Seconds between re-plans (a whole number of 0.1 s steps)")
      ->capture_default_str();
  cmd->add_option("--duration", flags->duration_s,
                  "Seconds to simulate (0: the whole logged future)")
      ->capture_default_str();
  cmd->add_option("--agents", flags->agents, kAgentsHelp)->capture_default_str();
  cmd->add_option("--config", flags->config_path,
                  "Planner configuration YAML (configs/planner.yaml)");
  cmd->add_option("--out", flags->out_path, "Episode JSON (docs/simulation.md)")->required();
  cmd->add_option("--picture", flags->picture_path,
                  "Also draw the episode: agents' paths and the driven path (.png or .svg)");
  cmd->add_option("--frames", flags->frames_dir,
                  "Also draw every re-plan into DIR/frame_NNN.png with DIR/index.html to play them");
  flags->observe.AddTo(cmd);
  flags->input_flags.AddTo(cmd);
  cmd->callback([flags, handler] { *handler = [flags] { return RunSimulate(*flags); }; });
  return cmd;
}

}  // namespace occplan::cli
