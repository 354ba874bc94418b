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
#include "plan_picture.h"
#include "occplan/model/informer.h"
#include "occplan/planners/planner.h"
#include "occplan/planners/planner_config.h"
#include "occplan/predict/hypothesis_predictor.h"
#include "occplan/render/layers.h"
#include "occplan/render/picture.h"
#include "occplan/render/prediction_layers.h"
#include "occplan/scene/atomic_file.h"
#include "occplan/sim/closed_loop.h"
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
  bool deterministic = false;
  bool deadline_given = false;  ///< --deadline-ms was on the command line.
  bool refiner_given = false;   ///< --refiner was on the command line.
  ObserveFlags observe;
  InputFlags input_flags;
};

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
  if (flags.deterministic) {
    if (flags.deadline_given)
      throw std::runtime_error("--deterministic and --deadline-ms exclude each other");
    // As the closed loop's deterministic cycles (docs/simulation.md): the deadline lifted, so
    // the sampler's iteration budget and stall rule and the refiner's iteration limit end the
    // stages, whatever the machine's speed.
    config.planner.deadline_ms = sim::SimulationOptions{}.deterministic_deadline_ms;
    config.planner.refinement.max_wall_time_s = 1e-3 * config.planner.deadline_ms;
  }
  if (flags.print_config) {
    std::fputs(planners::PlannerConfigToYaml(config).c_str(), stdout);
    return 0;
  }
  if (flags.input.empty()) throw std::runtime_error("INPUT is required (a scene; see --help)");
  if (flags.out_path.empty()) throw std::runtime_error("--out FILE.json is required");
  if (flags.predictor.empty()) throw std::runtime_error("--predictor NAME is required");
  // Every flag is checked before anything is computed or written.
  CheckOutputFile(flags.out_path, {".json"});
  if (!flags.picture_path.empty()) CheckOutputFile(flags.picture_path, {".png", ".svg"});
  CheckPredictorFlags(flags.predictor, flags.model_path, flags.observe.occlusion_level);
  const std::vector<std::string> refiners = planners::RefinerNames();
  if (std::find(refiners.begin(), refiners.end(), config.planner.refiner) == refiners.end())
    throw std::runtime_error(fmt::format("--refiner '{}' is unknown (use {})",
                                         config.planner.refiner, JoinNames(refiners)));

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
  // A learned predictor's floating-point sums depend on LibTorch's intra-op thread count
  // (by default one per core, or OMP_NUM_THREADS), and a last-bit change can change the plan:
  // one thread, as in occplan simulate and compare, so the plan is the same on any machine.
  model::SetComputeThreads(1);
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
  cmd->add_flag("--deterministic", flags->deterministic,
                "Lift the deadline (as occplan simulate's deterministic cycles): iteration "
                "budgets end every stage, so the plan is the same on any machine and load");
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
