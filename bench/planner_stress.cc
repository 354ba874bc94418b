// planner_stress: the planner's fault figures (docs/reliability.md, "Planner under stress").
//
//   planner_stress [--cycles N] [--seed S] [--models DIR] [--json FILE] [--from K]
//
// N randomised cycles: generated scene S + i, predictor none / oracle / worst-case /
// matchinformer in turn (matchinformer when DIR/matchinformer-small.pt exists), a deadline drawn
// uniformly from 10 to 100 ms, real time (not the closed loop's deterministic mode). Each cycle's
// PlanTrajectory wall time is compared with its deadline; every returned trajectory is checked
// against the dynamics and bounds (CheckTrajectory); exceptions are counted. Then four edge
// cases, each of which must come back as a status: no hypotheses, 10,000 hypotheses, NaN in a
// prediction, and an ego that starts inside an obstacle. Prints a summary and, with --json, the
// figures. Exit code 1 when a cycle threw or returned a trajectory that breaks the dynamics or
// bounds (the hard failures); overruns are reported, not failed, because they depend on the
// machine's load.
#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include <sys/resource.h>
#include <time.h>

#include "occplan/model/informer.h"
#include "occplan/perception/observation.h"
#include "occplan/planners/planner.h"
#include "occplan/predict/hypothesis_predictor.h"
#include "occplan/scenario/generator.h"
#include "occplan/scene/atomic_file.h"

namespace {

using namespace occplan;
using Clock = std::chrono::steady_clock;

double Quantile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const double at = q * static_cast<double>(v.size() - 1);
  const std::size_t lo = static_cast<std::size_t>(std::floor(at));
  const std::size_t hi = std::min(lo + 1, v.size() - 1);
  return v[lo] + (at - static_cast<double>(lo)) * (v[hi] - v[lo]);
}

/// CPU time this thread (the planner runs on it alone) has used, in milliseconds.
double ThreadCpuMs() {
  timespec t{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return 1e3 * static_cast<double>(t.tv_sec) + 1e-6 * static_cast<double>(t.tv_nsec);
}

/// Times this process was taken off the CPU against its will (another process ran).
long InvoluntarySwitches() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return u.ru_nivcsw;
}

/// One PlanTrajectory call, timed; `error` holds an exception's text (a hard failure).
struct Timed {
  planners::PlanResult plan;
  /// Wall-clock time of the call (what the deadline is about).
  double wall_ms = 0.0;
  /// CPU time of the call on this thread: the planner's own work. Wall − CPU is time the machine gave to
  /// other processes (a loaded machine), which no planner can make up.
  double cpu_ms = 0.0;
  /// Involuntary context switches during the call.
  long preemptions = 0;
  std::string error;
};

Timed TimedPlan(const Scene& scene, const HypothesisSet& set,
                const planners::PlannerOptions& options) {
  Timed t;
  const long switches = InvoluntarySwitches();
  const double cpu = ThreadCpuMs();
  const Clock::time_point start = Clock::now();
  try {
    t.plan = planners::PlanTrajectory(scene, set, options);
  } catch (const std::exception& e) {
    t.error = e.what();
  } catch (...) {
    t.error = "unknown exception";
  }
  t.wall_ms = std::chrono::duration<double, std::milli>(Clock::now() - start).count();
  t.cpu_ms = ThreadCpuMs() - cpu;
  t.preemptions = InvoluntarySwitches() - switches;
  return t;
}

nlohmann::ordered_json EdgeCase(const std::string& name, const Timed& t, double deadline_ms,
                                const planners::VehicleLimits& limits) {
  const std::vector<std::string> issues =
      t.error.empty() ? planners::CheckTrajectory(t.plan.trajectory, limits)
                      : std::vector<std::string>{};
  std::printf("  %-34s %s in %.1f ms (deadline %.0f ms)%s%s\n", name.c_str(),
              t.error.empty() ? planners::PlanStatusName(t.plan.status) : "EXCEPTION",
              t.wall_ms, deadline_ms, t.error.empty() ? "" : ": ",
              t.error.empty() ? (" — " + t.plan.reason.substr(0, 90)).c_str() : t.error.c_str());
  return {{"case", name},
          {"status", t.error.empty() ? planners::PlanStatusName(t.plan.status) : "exception"},
          {"reason", t.error.empty() ? t.plan.reason : t.error},
          {"wall_ms", t.wall_ms},
          {"deadline_ms", deadline_ms},
          {"collision_objects", t.plan.load.collision_objects},
          {"trajectory_issues", issues.size()}};
}

HypothesisSet EmptySetFor(const Scene& scene) {
  HypothesisSet set;
  set.predictor = "stress";
  set.scenario_id = scene.scenario_id();
  set.current_step = scene.current_index();
  return set;
}

/// A pedestrian standing at `position` for the whole horizon.
Hypothesis StandingPedestrian(const Vec2& position) {
  Hypothesis h;
  h.type = AgentType::kPedestrian;
  h.position = position;
  h.length_m = h.width_m = 0.6;
  h.hidden = true;
  HypothesisMode mode;
  mode.positions.assign(kHypothesisSteps, position);
  mode.headings.assign(kHypothesisSteps, 0.0);
  h.modes.push_back(mode);
  return h;
}

}  // namespace

int main(int argc, char** argv) {
  int cycles = 1000;
  std::uint64_t seed = 1;
  std::string models = std::string(OCCPLAN_SOURCE_DIR) + "/models";
  std::string json_path;
  int from = 0;  // --from K: run only cycles K.. (the deadlines drawn as in the whole run)
  for (int i = 1; i < argc; ++i) {
    const std::string flag = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "planner_stress: %s needs a value\n", flag.c_str());
        std::exit(2);
      }
      return argv[++i];
    };
    try {
      if (flag == "--cycles") {
        cycles = std::stoi(value());
      } else if (flag == "--seed") {
        seed = std::stoull(value());
      } else if (flag == "--models") {
        models = value();
      } else if (flag == "--from") {
        from = std::stoi(value());
      } else if (flag == "--json") {
        json_path = value();
      } else {
        std::fprintf(stderr, "planner_stress: unknown flag '%s'\n", flag.c_str());
        return 2;
      }
    } catch (const std::exception&) {
      std::fprintf(stderr, "planner_stress: %s: not a number\n", flag.c_str());
      return 2;
    }
  }
  if (cycles < 1) {
    std::fprintf(stderr, "planner_stress: --cycles %d must be >= 1\n", cycles);
    return 2;
  }
  model::SetComputeThreads(1);

  std::vector<std::string> names = {"none", "oracle", "worst-case"};
  const std::string checkpoint = models + "/matchinformer-small.pt";
  if (std::filesystem::exists(checkpoint)) names.push_back("matchinformer");
  std::vector<std::unique_ptr<HypothesisPredictor>> predictors;
  for (const std::string& name : names) {
    HypothesisPredictorOptions options;
    if (name == "matchinformer") options.checkpoint = checkpoint;
    predictors.push_back(MakeHypothesisPredictor(name, options));
  }

  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> deadline_draw(10.0, 100.0);
  const planners::PlannerOptions defaults;
  const planners::VehicleLimits& limits = defaults.sampler.limits;
  std::vector<double> overrun_ms, wall_ms, cpu_overrun_ms;
  /// The cycles over deadline + 5 ms, with their stage times (where the time went).
  nlohmann::ordered_json late_cycles = nlohmann::ordered_json::array();
  int exceptions = 0, bad_trajectories = 0, fallbacks = 0, late = 0, cpu_late = 0;
  double worst_overrun_ms = -std::numeric_limits<double>::infinity();
  std::string worst_overrun_case, first_failure;
  const Clock::time_point started = Clock::now();
  for (int i = 0; i < cycles; ++i) {
    if (i < from) {  // replaying part of a run: the same scenes, predictors and deadlines
      deadline_draw(rng);
      continue;
    }
    const std::uint64_t scene_seed = seed + static_cast<std::uint64_t>(i);
    const Scene scene = GenerateScene(GeneratorOptions{}, scene_seed);
    const std::size_t which = static_cast<std::size_t>(i) % predictors.size();
    ObservationOptions observation_options;
    const Observation observation = Observe(scene, observation_options, scene_seed);
    const HypothesisSet set = predictors[which]->Predict(scene, observation);
    planners::PlannerOptions options = defaults;
    options.deadline_ms = deadline_draw(rng);
    const Timed t = TimedPlan(scene, set, options);
    wall_ms.push_back(t.wall_ms);
    const double over = t.wall_ms - options.deadline_ms;
    overrun_ms.push_back(over);
    cpu_overrun_ms.push_back(t.cpu_ms - options.deadline_ms);
    cpu_late += t.cpu_ms - options.deadline_ms > 5.0;
    if (over > 5.0) {
      ++late;
      const planners::PlanLoad& l = t.plan.load;
      late_cycles.push_back({{"scene", scene_seed},
                             {"predictor", names[which]},
                             {"deadline_ms", options.deadline_ms},
                             {"wall_ms", t.wall_ms},
                             {"cpu_ms", t.cpu_ms},
                             {"preemptions", t.preemptions},
                             {"status", planners::PlanStatusName(t.plan.status)},
                             {"collision_objects", l.collision_objects},
                             {"world_build_ms", l.world_build_ms},
                             {"sampling_ms", l.sampling_ms},
                             {"refinement_ms", l.refinement_ms},
                             {"total_ms", l.total_ms},
                             {"refinement_iterations", l.refinement_iterations},
                             {"refinement_status", t.plan.refinement_status},
                             {"reason", t.plan.reason}});
    }
    if (over > worst_overrun_ms) {
      worst_overrun_ms = over;
      worst_overrun_case = "scene " + std::to_string(scene_seed) + ", " + names[which] +
                           ", deadline " + std::to_string(options.deadline_ms) + " ms";
    }
    if (!t.error.empty()) {
      ++exceptions;
      if (first_failure.empty()) first_failure = "scene " + std::to_string(scene_seed) + ": " + t.error;
      continue;
    }
    fallbacks += t.plan.status == planners::PlanStatus::kFallback;
    const std::vector<std::string> issues = planners::CheckTrajectory(t.plan.trajectory, limits);
    if (!issues.empty()) {
      ++bad_trajectories;
      if (first_failure.empty())
        first_failure = "scene " + std::to_string(scene_seed) + ": " + issues.front();
    }
    if ((i + 1) % 50 == 0 || i + 1 == cycles) {
      const double s = std::chrono::duration<double>(Clock::now() - started).count();
      std::fprintf(stderr, "planner_stress %d/%d cycles | %.0f s | ETA %.0f s\n", i + 1, cycles, s,
                   s / (i + 1) * (cycles - i - 1));
    }
  }
  std::printf("%d randomised cycles (scenes %llu..%llu; predictors", cycles,
              static_cast<unsigned long long>(seed),
              static_cast<unsigned long long>(seed + cycles - 1));
  for (const std::string& n : names) std::printf(" %s", n.c_str());
  std::printf("; deadlines uniform in [10, 100] ms)\n");
  std::printf("  exceptions %d, trajectories breaking dynamics or bounds %d, fallbacks %d\n",
              exceptions, bad_trajectories, fallbacks);
  std::printf("  wall time − deadline: median %.2f ms, p99 %.2f ms, max %.2f ms (%s); "
              "%d cycles over deadline + 5 ms\n",
              Quantile(overrun_ms, 0.5), Quantile(overrun_ms, 0.99), worst_overrun_ms,
              worst_overrun_case.c_str(), late);
  std::printf("  CPU time − deadline: median %.2f ms, p99 %.2f ms, max %.2f ms; %d cycles over "
              "deadline + 5 ms in CPU time alone\n",
              Quantile(cpu_overrun_ms, 0.5), Quantile(cpu_overrun_ms, 0.99),
              *std::max_element(cpu_overrun_ms.begin(), cpu_overrun_ms.end()), cpu_late);
  if (!first_failure.empty()) std::printf("  first hard failure: %s\n", first_failure.c_str());

  // The edge cases, on the default scene (generator seed 1), deadline 100 ms.
  std::printf("edge cases (generated scene 1, deadline 100 ms):\n");
  const Scene scene = GenerateScene(GeneratorOptions{}, 1);
  planners::PlannerOptions options = defaults;
  options.deadline_ms = 100.0;
  nlohmann::ordered_json edges = nlohmann::ordered_json::array();
  edges.push_back(EdgeCase("no hypotheses", TimedPlan(scene, EmptySetFor(scene), options),
                           options.deadline_ms, limits));
  {
    HypothesisSet crowd = EmptySetFor(scene);
    std::mt19937_64 place(seed);
    std::uniform_real_distribution<double> coordinate(-60.0, 60.0);
    for (int k = 0; k < 10000; ++k)
      crowd.hypotheses.push_back(StandingPedestrian({coordinate(place), coordinate(place)}));
    edges.push_back(EdgeCase("10,000 hypotheses", TimedPlan(scene, crowd, options),
                             options.deadline_ms, limits));
  }
  {
    HypothesisSet nan_set = EmptySetFor(scene);
    nan_set.hypotheses.push_back(StandingPedestrian({20.0, 0.0}));
    nan_set.hypotheses.back().modes[0].positions[7].x = std::nan("");
    edges.push_back(EdgeCase("NaN in a prediction", TimedPlan(scene, nan_set, options),
                             options.deadline_ms, limits));
  }
  {
    // The ego inside a pedestrian that stands on it.
    const AgentState& ego = scene.ego().states[scene.current_index()];
    HypothesisSet on_ego = EmptySetFor(scene);
    on_ego.hypotheses.push_back(StandingPedestrian({ego.x, ego.y}));
    on_ego.hypotheses.back().existence_probability = 1.0;
    edges.push_back(EdgeCase("ego starts in collision", TimedPlan(scene, on_ego, options),
                             options.deadline_ms, limits));
  }
  int edge_failures = 0;
  for (const auto& e : edges)
    edge_failures += e["status"] == "exception" || e["trajectory_issues"].get<std::size_t>() > 0;

  if (!json_path.empty()) {
    nlohmann::ordered_json j;
    j["cycles"] = cycles;
    j["seed"] = seed;
    j["predictors"] = names;
    j["exceptions"] = exceptions;
    j["bad_trajectories"] = bad_trajectories;
    j["fallbacks"] = fallbacks;
    j["overrun_ms"] = {{"median", Quantile(overrun_ms, 0.5)},
                       {"p99", Quantile(overrun_ms, 0.99)},
                       {"max", worst_overrun_ms},
                       {"max_case", worst_overrun_case}};
    j["cycles_over_deadline_plus_5ms"] = late;
    j["cpu_overrun_ms"] = {{"median", Quantile(cpu_overrun_ms, 0.5)},
                           {"p99", Quantile(cpu_overrun_ms, 0.99)},
                           {"max", *std::max_element(cpu_overrun_ms.begin(), cpu_overrun_ms.end())}};
    j["cycles_over_deadline_plus_5ms_cpu"] = cpu_late;
    j["wall_ms_median"] = Quantile(wall_ms, 0.5);
    j["late_cycles"] = late_cycles;
    j["edge_cases"] = edges;
    WriteFileAtomically(json_path, j.dump(1) + "\n");
  }
  return exceptions + bad_trajectories + edge_failures > 0 ? 1 : 0;
}
