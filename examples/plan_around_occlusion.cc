// Plans one cycle around an occlusion with the one-call API (docs/planner.md).
//
// The built-in default scene (the one `occplan run` starts from) is generated, the ego looks at
// it, the worst-case predictor places phantom agents at the edges of what the ego cannot see,
// and the planner finds a trajectory that keeps clear of them. Run it without arguments; it
// prints the plan's status, its progress and the planner-load figures, and exits non-zero only
// when the returned trajectory breaks the motion model (which must never happen).
#include <cstdio>
#include <string>

#include "occplan/planners/planner.h"
#include "occplan/scenario/generator.h"

namespace {
/// "-" for a stage that did not run.
const char* Or(const std::string& text) {
  return text.empty() ? "-" : text.c_str();
}
}  // namespace

int main() {
  // 1. A scene: the generator's default layout from seed 1 (same seed, same scene).
  const occplan::Scene scene = occplan::GenerateScene(occplan::GeneratorOptions{}, 1);

  // 2. What one planning cycle does: observe at full occlusion, predict with the conservative
  //    worst-case rule, plan within 50 ms and refine with Ipopt.
  occplan::planners::PlanningCycleOptions options;
  options.occlusion_level = 1.0;
  options.seed = 0;
  options.predictor = "worst-case";
  options.planner.refiner = "ipopt";
  options.planner.deadline_ms = 50.0;

  // 3. One call: observe → predict → plan. Only bad options throw; a cycle that finds nothing
  //    in time answers with a braking trajectory and status "fallback". Worst-case phantoms
  //    exist with certainty and drive at each class's top speed, so at full occlusion they
  //    often leave no safe way ahead: the "fallback" this example then prints is the
  //    conservative rule's known cost, the one that non-redundant learned predictions reduce.
  const occplan::planners::PlanningCycleResult cycle =
      occplan::planners::RunPlanningCycle(scene, options);
  const occplan::planners::PlanResult& plan = cycle.plan;

  // 4. The outcome.
  std::printf("scene %s: %zu agents observed, %zu hidden from the ego\n",
              scene.scenario_id().c_str(), cycle.observation.observed_agents.size(),
              cycle.observation.hidden_agents.size());
  std::printf("plan: %s (sampler %s, refinement %s) %s\n",
              occplan::planners::PlanStatusName(plan.status), Or(plan.sampler_status),
              Or(plan.refinement_status), plan.reason.c_str());
  std::printf("progress %.1f m in %.1f s, end speed %.1f m/s\n", plan.progress_m,
              plan.trajectory.duration_s(), plan.trajectory.states.back().speed_mps);

  // 5. The planner load: what the hypotheses cost the planner.
  const occplan::planners::PlanLoad& load = plan.load;
  std::printf(
      "load: %d hypotheses (%d hidden), %d trajectories, %lld collision objects, %lld "
      "collision checks\n",
      load.hypotheses, load.hidden_hypotheses, load.trajectories,
      static_cast<long long>(load.collision_objects),
      static_cast<long long>(load.collision_checks));
  std::printf(
      "times [ms]: prediction %.1f, world %.1f, sampling %.1f, refinement %.1f (%d "
      "iterations), total %.1f\n",
      load.prediction_ms, load.world_build_ms, load.sampling_ms, load.refinement_ms,
      load.refinement_iterations, load.total_ms);

  // 6. Whatever the status, the trajectory satisfies the dynamics and the bounds.
  const auto issues =
      occplan::planners::CheckTrajectory(plan.trajectory, options.planner.sampler.limits);
  for (const auto& issue : issues) std::printf("trajectory breaks: %s\n", issue.c_str());
  return issues.empty() ? 0 : 1;
}
