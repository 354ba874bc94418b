#include "plan_command.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "cli_common.h"
#include "occplan/planners/planner.h"
#include "occplan/planners/planner_config.h"
#include "occplan/predict/hypothesis_predictor.h"
#include "occplan/render/layers.h"
#include "occplan/render/picture.h"
#include "occplan/render/prediction_layers.h"
#include "occplan/scene/atomic_file.h"
#include "scene_input.h"

namespace occplan::cli {
namespace {

struct PlanFlags {
  std::string input;
  std::string predictor;
  std::string model_path;
  std::string refiner = "ipopt";
  double deadline_ms = 50.0;
  std::string out_path;
  std::string picture_path;
  std::string config_path;
  bool print_config = false;
  bool deadline_given = false;  ///< --deadline-ms was on the command line.
  bool refiner_given = false;   ///< --refiner was on the command line.
  ObserveFlags observe;
  InputFlags input_flags;
};

bool IsLearned(const std::string& predictor) {
  return predictor == "matchinformer" || predictor == "sceneinformer";
}

std::string JoinNames(const std::vector<std::string>& names) {
  std::string list;
  for (const std::string& name : names) list += (list.empty() ? "" : ", ") + name;
  return list;
}

/// The planned trajectory as a line coloured by speed (blue at rest, red at the top speed),
/// with the ego's box at its end.
class PlanLayer : public Layer {
 public:
  PlanLayer(planners::EgoTrajectory trajectory, double max_speed_mps, double ego_length_m,
            double ego_width_m, std::string label)
      : trajectory_(std::move(trajectory)),
        max_speed_mps_(max_speed_mps),
        ego_length_m_(ego_length_m),
        ego_width_m_(ego_width_m),
        label_(std::move(label)) {}

  static Color SpeedColor(double fraction) {
    const Color slow = Color::Rgb(40, 70, 220), middle = Color::Rgb(40, 180, 80),
                fast = Color::Rgb(220, 40, 40);
    return fraction < 0.5 ? Lerp(slow, middle, 2.0 * fraction)
                          : Lerp(middle, fast, 2.0 * fraction - 1.0);
  }

  void Draw(Painter& painter) const override {
    const std::vector<planners::EgoState>& states = trajectory_.states;
    if (states.empty()) return;
    painter.Box(planners::EgoBox(states.back(), ego_length_m_, ego_width_m_), std::nullopt,
                Stroke(Color::Rgb(20, 20, 20, 0.6), 1.0, LengthUnit::kPixels, {4.0, 3.0}));
    for (std::size_t k = 1; k < states.size(); ++k) {
      const double speed = 0.5 * (states[k - 1].speed_mps + states[k].speed_mps);
      const double fraction =
          max_speed_mps_ > 0.0 ? std::clamp(speed / max_speed_mps_, 0.0, 1.0) : 0.0;
      painter.Polyline({states[k - 1].position(), states[k].position()},
                       Stroke(SpeedColor(fraction), 4.0, LengthUnit::kPixels, {}, true));
    }
  }

  std::vector<LegendEntry> Legend() const override {
    LegendEntry entry;
    entry.label = label_;
    entry.symbol = LegendSymbol::kGradient;
    entry.fill = SpeedColor(0.0);
    entry.fill_end = SpeedColor(1.0);
    return {entry};
  }
  std::string name() const override { return "plan"; }

 private:
  planners::EgoTrajectory trajectory_;
  double max_speed_mps_;
  double ego_length_m_;
  double ego_width_m_;
  std::string label_;
};

/// Scene, occlusion, (learned predictors) occupancy of the hidden hypotheses, hypotheses with
/// their modes (opacity by existence × mode probability) and the plan coloured by speed.
void SavePlanPicture(const Scene& scene, const planners::PlanningCycleResult& cycle,
                     const planners::PlanningCycleOptions& options,
                     const std::string& picture_path) {
  RenderOptions render;
  render.title = fmt::format(
      "{}  —  {}: {} hypotheses ({} hidden), plan {} ({:.1f} m, {:.1f} ms)", scene.scenario_id(),
      options.predictor, cycle.plan.load.hypotheses, cycle.plan.load.hidden_hypotheses,
      planners::PlanStatusName(cycle.plan.status), cycle.plan.progress_m, cycle.plan.load.total_ms);
  const AgentState& ego = scene.ego().states[scene.current_index()];
  render.view_center = ego.position();
  Picture picture(render);
  picture.Add(std::make_unique<MapLayer>(scene));
  picture.Add(std::make_unique<OcclusionLayer>(cycle.observation));
  if (IsLearned(options.predictor)) {
    // The hidden hypotheses are the anchors whose occupancy passed the threshold: their
    // existence probability is that occupancy.
    std::vector<OccupancyPoint> occupancy;
    for (const Hypothesis& h : cycle.hypotheses.hypotheses)
      if (h.hidden) occupancy.push_back({h.position, h.existence_probability});
    picture.Add(std::make_unique<OccupancyLayer>(std::move(occupancy),
                                                 options.observation.anchor_spacing_m * 0.5));
  }
  picture.Add(std::make_unique<AgentLayer>(scene, scene.current_index(), &cycle.observation));
  std::vector<TrajectoryPath> observed, hidden;
  for (const Hypothesis& h : cycle.hypotheses.hypotheses) {
    if (h.track_index == scene.sdc_index()) continue;
    for (const HypothesisMode& mode : h.modes) {
      TrajectoryPath path;
      path.points.push_back(h.position);
      path.points.insert(path.points.end(), mode.positions.begin(), mode.positions.end());
      path.weight = h.existence_probability * mode.probability;
      path.heading = h.heading;
      (h.hidden ? hidden : observed).push_back(std::move(path));
    }
  }
  picture.Add(std::make_unique<TrajectoryLayer>(std::move(observed), Color::Rgb(90, 90, 90),
                                                "observed agents: predicted modes"));
  picture.Add(
      std::make_unique<TrajectoryLayer>(std::move(hidden), Color::Rgb(150, 40, 180),
                                        "hidden hypotheses: modes (opacity = probability)"));
  picture.Add(std::make_unique<PlanLayer>(
      cycle.plan.trajectory, options.planner.sampler.limits.max_speed_mps, ego.length, ego.width,
      fmt::format("plan: speed 0 → {:.0f} m/s", options.planner.sampler.limits.max_speed_mps)));
  picture.Save(picture_path);
}

int RunPlan(const PlanFlags& flags) {
  // The configuration file, then the flags given on the command line over it.
  planners::PlannerConfig config;
  if (!flags.config_path.empty()) config = planners::LoadPlannerConfig(flags.config_path);
  if (flags.refiner_given) config.planner.refiner = flags.refiner;
  if (flags.deadline_given) {
    if (!(flags.deadline_ms > 0.0) || !std::isfinite(flags.deadline_ms))
      throw std::runtime_error(fmt::format("--deadline-ms {} must be > 0", flags.deadline_ms));
    config.planner.deadline_ms = flags.deadline_ms;
    // The refinement keeps 40 % of the deadline (20 of the default 50 ms).
    config.planner.refinement_reserve_ms = 0.4 * flags.deadline_ms;
  }
  if (flags.print_config) {
    std::fputs(planners::PlannerConfigToYaml(config).c_str(), stdout);
    return 0;
  }
  if (flags.input.empty()) throw std::runtime_error("INPUT is required (a scene; see --help)");
  if (flags.out_path.empty()) throw std::runtime_error("--out FILE.json is required");
  if (flags.predictor.empty()) throw std::runtime_error("--predictor NAME is required");
  // Every flag is checked before anything is computed or written.
  CheckOutputExtension(flags.out_path, {".json"});
  if (!flags.picture_path.empty()) CheckOutputExtension(flags.picture_path, {".png", ".svg"});
  const std::vector<std::string> predictors = HypothesisPredictorNames();
  if (std::find(predictors.begin(), predictors.end(), flags.predictor) == predictors.end())
    throw std::runtime_error(fmt::format("--predictor '{}' is unknown (use {})", flags.predictor,
                                         JoinNames(predictors)));
  if (IsLearned(flags.predictor) && flags.model_path.empty())
    throw std::runtime_error(
        fmt::format("--predictor {} needs --model FILE (a checkpoint written by occplan train)",
                    flags.predictor));
  const std::vector<std::string> refiners = planners::RefinerNames();
  if (std::find(refiners.begin(), refiners.end(), config.planner.refiner) == refiners.end())
    throw std::runtime_error(fmt::format("--refiner '{}' is unknown (use {})",
                                         config.planner.refiner, JoinNames(refiners)));
  if (!(flags.observe.occlusion_level >= 0.0 && flags.observe.occlusion_level <= 1.0))
    throw std::runtime_error(
        fmt::format("--occlusion-level {} must be in [0, 1]", flags.observe.occlusion_level));

  planners::PlanningCycleOptions options;
  options.observation = flags.observe.ToOptions();
  options.occlusion_level = flags.observe.occlusion_level;
  options.seed = flags.observe.seed;
  options.predictor = flags.predictor;
  options.predictor_options.checkpoint = flags.model_path;
  options.predictor_options.hypotheses = config.hypotheses;
  options.predictor_options.worst_case = config.worst_case;
  options.planner = config.planner;
  planners::ValidatePlannerOptions(options.planner);

  const Scene scene = LoadSceneInput(flags.input, flags.input_flags.options);
  const planners::PlanningCycleResult cycle = planners::RunPlanningCycle(scene, options);
  const planners::PlanResult& plan = cycle.plan;
  WriteFileAtomically(flags.out_path,
                      planners::PlanResultToJson(
                          plan, {scene.scenario_id(), flags.predictor, options.planner.refiner,
                                 options.planner.deadline_ms}));
  if (!flags.picture_path.empty()) SavePlanPicture(scene, cycle, options, flags.picture_path);

  const planners::PlanLoad& load = plan.load;
  std::printf("%s: %s (sampler %s, refinement %s)%s%s\n", scene.scenario_id().c_str(),
              planners::PlanStatusName(plan.status),
              plan.sampler_status.empty() ? "-" : plan.sampler_status.c_str(),
              plan.refinement_status.empty() ? "-" : plan.refinement_status.c_str(),
              plan.reason.empty() ? "" : ": ", plan.reason.c_str());
  std::printf("progress %.1f m, end speed %.1f m/s, cost %.3f (%s)\n", plan.progress_m,
              plan.trajectory.states.back().speed_mps, plan.cost, plan.cost_source.c_str());
  std::printf(
      "load: %d hypotheses (%d hidden), %d trajectories, %lld objects, %lld checks, %d "
      "refinement iterations\n",
      load.hypotheses, load.hidden_hypotheses, load.trajectories,
      static_cast<long long>(load.collision_objects), static_cast<long long>(load.collision_checks),
      load.refinement_iterations);
  std::printf(
      "times: prediction %.1f ms, world %.1f ms, sampling %.1f ms, refinement %.1f ms, total "
      "%.1f ms\n",
      load.prediction_ms, load.world_build_ms, load.sampling_ms, load.refinement_ms, load.total_ms);
  std::printf("wrote %s%s%s\n", flags.out_path.c_str(), flags.picture_path.empty() ? "" : ", ",
              flags.picture_path.c_str());
  return 0;
}

}  // namespace

CLI::App* AddPlanCommand(CLI::App& app, std::function<int()>* handler) {
  auto flags = std::make_shared<PlanFlags>();
  CLI::App* cmd = app.add_subcommand(
      "plan", "Plan the ego's trajectory around occlusions: observe, predict and plan one cycle");
  cmd->add_option("INPUT", flags->input, kInputHelp);
  cmd->add_option("--predictor", flags->predictor,
                  "none, oracle, worst-case, matchinformer or sceneinformer (required)");
  cmd->add_option("--model", flags->model_path,
                  "Checkpoint of the learned predictors (models/*.pt)");
  CLI::Option* deadline = cmd->add_option(
      "--deadline-ms", flags->deadline_ms,
      "Budget of the whole cycle in milliseconds (over the configuration's; the refinement "
      "keeps 40 % of it)");
  deadline->capture_default_str();
  CLI::Option* refiner = cmd->add_option("--refiner", flags->refiner,
                                         "ipopt, nlopt or none (over the configuration's)");
  refiner->capture_default_str();
  cmd->add_option("--config", flags->config_path,
                  "Planner configuration YAML (configs/planner.yaml: every key and its default)");
  cmd->add_flag("--print-config", flags->print_config,
                "Print the configuration in effect (file and flags) as YAML and exit");
  cmd->add_option("--out", flags->out_path, "Plan JSON (docs/planner.md) (required)");
  cmd->add_option("--picture", flags->picture_path,
                  "Also draw the scene, hypotheses and plan (.png or .svg)");
  flags->observe.AddTo(cmd);
  flags->input_flags.AddTo(cmd);
  cmd->callback([flags, handler, deadline, refiner] {
    flags->deadline_given = deadline->count() > 0;
    flags->refiner_given = refiner->count() > 0;
    *handler = [flags] { return RunPlan(*flags); };
  });
  return cmd;
}

}  // namespace occplan::cli
