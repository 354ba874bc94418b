// The closed loop: re-plan, drive, check against the true agents, repeat.
#include "occplan/sim/closed_loop.h"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <limits>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "occplan/scene/geometry.h"

namespace occplan::sim {
namespace {

using planners::EgoControl;
using planners::EgoState;
using planners::EgoTrajectory;

constexpr double kInfinity = std::numeric_limits<double>::infinity();

/// Time step of the scene [s] (uniform: the closed loop needs the planner's step).
double SceneStep(const Scene& scene) {
  const std::vector<double>& t = scene.timestamps_s();
  return t.size() >= 2 ? t[1] - t[0] : 0.0;
}

int StepsOf(double seconds, double step_s) { return static_cast<int>(std::lround(seconds / step_s)); }

AgentState ToAgentState(const EgoState& s, double length_m, double width_m) {
  AgentState a;
  a.x = s.x_m;
  a.y = s.y_m;
  a.heading = s.heading_rad;
  a.vx = s.speed_mps * std::cos(s.heading_rad);
  a.vy = s.speed_mps * std::sin(s.heading_rad);
  a.length = length_m;
  a.width = width_m;
  a.valid = true;
  return a;
}

bool ReachedGoal(const PlanningGoal& goal, const Vec2& p) {
  if (!goal.has_position_goal) return false;  // No place to reach: time to goal stays unset.
  if (!goal.regions.empty()) {
    for (const std::vector<Vec2>& region : goal.regions)
      if (PointInPolygon(p, region)) return true;
    return false;
  }
  return Distance(p, goal.position) <= goal.tolerance_m;
}

/// Replaces every track of `data` but the ego's by `tracks` (one per track); throws naming
/// `caller` for a wrong count.
void ReplaceAgentTracks(const std::vector<Track>& tracks, const char* caller, SceneData* data) {
  if (tracks.size() != data->tracks.size())
    throw std::invalid_argument(std::string(caller) + ": " + std::to_string(tracks.size()) +
                                " agent tracks for a scene of " +
                                std::to_string(data->tracks.size()));
  for (std::size_t i = 0; i < tracks.size(); ++i)
    if (static_cast<int>(i) != data->sdc_index) data->tracks[i] = tracks[i];
}

}  // namespace

double Quantile(std::vector<double> values, double q) {
  if (values.empty()) return 0.0;
  std::sort(values.begin(), values.end());
  const double position = q * static_cast<double>(values.size() - 1);
  const std::size_t lo = static_cast<std::size_t>(std::floor(position));
  const std::size_t hi = std::min(values.size() - 1, lo + 1);
  return values[lo] + (position - static_cast<double>(lo)) * (values[hi] - values[lo]);
}

double BoxDistance(const OrientedBox& a, const OrientedBox& b) {
  if (BoxesOverlap(a, b)) return 0.0;
  const std::array<Vec2, 4> ca = a.Corners(), cb = b.Corners();
  double best = kInfinity;
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j) {
      best = std::min(best, PointSegmentDistance(ca[i], cb[j], cb[(j + 1) % 4]));
      best = std::min(best, PointSegmentDistance(cb[i], ca[j], ca[(j + 1) % 4]));
    }
  return best;
}

std::string CollisionFace(const OrientedBox& ego, const OrientedBox& agent) {
  // The agent box's point nearest the ego's centre: the centre clamped into the agent's box.
  const double ca = std::cos(agent.heading), sa = std::sin(agent.heading);
  const Vec2 d = ego.center - agent.center;
  const double along = std::clamp(d.x * ca + d.y * sa, -0.5 * agent.length, 0.5 * agent.length);
  const double across =
      std::clamp(-d.x * sa + d.y * ca, -0.5 * agent.width, 0.5 * agent.width);
  const Vec2 nearest{agent.center.x + along * ca - across * sa,
                     agent.center.y + along * sa + across * ca};
  // That point in the ego's frame, in units of its half extents.
  const double ce = std::cos(ego.heading), se = std::sin(ego.heading);
  const Vec2 e = nearest - ego.center;
  const double x = (e.x * ce + e.y * se) / (0.5 * ego.length);
  const double y = (-e.x * se + e.y * ce) / (0.5 * ego.width);
  if (std::abs(x) < std::abs(y)) return "side";
  return x >= 0.0 ? "front" : "rear";
}

void ValidateSimulationOptions(const SimulationOptions& options, const Scene& scene) {
  const double dt = SceneStep(scene);
  const double planner_step = options.cycle.planner.sampler.step_s;
  if (!(std::fabs(dt - planner_step) <= 1e-6))
    throw std::invalid_argument("scene '" + scene.scenario_id() + "' has a time step of " +
                                std::to_string(dt) + " s; the closed loop needs the planner's " +
                                std::to_string(planner_step) + " s");
  const double steps = options.replan_every_s / dt;
  if (!(options.replan_every_s > 0.0) || !std::isfinite(options.replan_every_s) ||
      std::fabs(steps - std::round(steps)) > 1e-6)
    throw std::invalid_argument("SimulationOptions.replan_every_s = " +
                                std::to_string(options.replan_every_s) +
                                ": must be a positive whole number of " + std::to_string(dt) +
                                " s steps");
  if (StepsOf(options.replan_every_s, dt) >
      StepsOf(options.cycle.planner.sampler.horizon_s, dt))
    throw std::invalid_argument("SimulationOptions.replan_every_s = " +
                                std::to_string(options.replan_every_s) +
                                ": must not exceed the planning horizon");
  if (options.deterministic && !(options.deterministic_deadline_ms > 0.0 &&
                                 std::isfinite(options.deterministic_deadline_ms)))
    throw std::invalid_argument("SimulationOptions.deterministic_deadline_ms must be > 0");
  if (!std::isfinite(options.duration_s))
    throw std::invalid_argument("SimulationOptions.duration_s must be finite");
  if (scene.current_index() + 1 >= scene.num_steps())
    throw std::invalid_argument("scene '" + scene.scenario_id() +
                                "' has no logged future after its current step");
  planners::ValidatePlannerOptions(options.cycle.planner);
  if (options.agents == AgentBehaviour::kReactive) ValidateReactiveAgentOptions(options.reactive);
}

Scene SceneAtStep(const Scene& scene, int step, const std::vector<AgentState>& ego_states,
                  const std::vector<Track>* agent_tracks) {
  if (step < 0 || step >= scene.num_steps())
    throw std::invalid_argument("SceneAtStep: step " + std::to_string(step) + " outside [0, " +
                                std::to_string(scene.num_steps() - 1) + "]");
  if (static_cast<int>(ego_states.size()) != step + 1)
    throw std::invalid_argument("SceneAtStep: " + std::to_string(ego_states.size()) +
                                " ego states for step " + std::to_string(step));
  SceneData data = scene.data();
  if (agent_tracks) ReplaceAgentTracks(*agent_tracks, "SceneAtStep", &data);
  Track& ego = data.tracks[data.sdc_index];
  for (int k = 0; k < scene.num_steps(); ++k)
    ego.states[k] = k <= step ? ego_states[k] : AgentState{};
  data.current_index = step;
  return Scene(std::move(data));
}

std::vector<AgentState> DrivenEgoStates(const Scene& scene, const EpisodeResult& episode) {
  const int start = scene.current_index();
  const AgentState& now = scene.ego().states[start];
  std::vector<AgentState> states(scene.ego().states.begin(), scene.ego().states.begin() + start);
  for (const EgoState& s : episode.trajectory.states)
    states.push_back(ToAgentState(s, now.length, now.width));
  return states;
}

EpisodeResult SimulateEpisode(const Scene& scene, const SimulationOptions& options) {
  ValidateSimulationOptions(options, scene);
  const double dt = SceneStep(scene);
  const int start_step = scene.current_index();
  const int last_logged = scene.num_steps() - 1;
  int end_step = last_logged;
  if (options.duration_s > 0.0)
    end_step = std::min(last_logged, start_step + StepsOf(options.duration_s, dt));
  const int replan_steps = StepsOf(options.replan_every_s, dt);
  // Time of `steps` steps [s]: k / 10 rather than k · 0.1, so that 6 steps read 0.6 s exactly.
  const double per_second = std::round(1.0 / dt);
  const auto time_of = [dt, per_second](int steps) {
    return std::fabs(per_second * dt - 1.0) < 1e-9 ? steps / per_second : steps * dt;
  };
  const planners::VehicleLimits& limits = options.cycle.planner.sampler.limits;
  planners::PlanningCycleOptions cycle_options = options.cycle;
  if (options.deterministic) {
    planners::PlannerOptions& planner = cycle_options.planner;
    planner.deadline_ms = options.deterministic_deadline_ms;
    planner.refinement.max_wall_time_s = 1e-3 * options.deterministic_deadline_ms;
  }

  const std::unique_ptr<HypothesisPredictor> predictor =
      MakeHypothesisPredictor(options.cycle.predictor, options.cycle.predictor_options);

  const AgentState& ego_now = scene.ego().states[start_step];
  const double ego_length = ego_now.length, ego_width = ego_now.width;
  std::vector<AgentState> ego_states(scene.ego().states.begin(),
                                     scene.ego().states.begin() + start_step + 1);
  EgoState state = planners::StartState(scene, limits);
  ego_states.back() = ToAgentState(state, ego_length, ego_width);

  EpisodeResult result;
  result.scenario_id = scene.scenario_id();
  result.predictor = options.cycle.predictor;
  result.trajectory.step_s = dt;
  result.trajectory.states.push_back(state);
  result.min_distance_m = kInfinity;
  result.agents = options.agents;
  std::optional<ReactiveAgents> agents;
  if (options.agents == AgentBehaviour::kReactive) agents.emplace(scene, options.reactive);
  const std::vector<Vec2> reference_path = planners::PlanningReferencePath(scene);
  const ArcLengthPath route(reference_path);
  std::vector<std::uint8_t> hidden(scene.tracks().size(), 0);  // At the last re-plan.

  // Checks the ego's box at `step` against every true agent valid then.
  auto check = [&](int step, const EgoState& s) {
    const OrientedBox ego_box = planners::EgoBox(s, ego_length, ego_width);
    for (int i = 0; i < static_cast<int>(scene.tracks().size()); ++i) {
      if (i == scene.sdc_index()) continue;
      const AgentState& a = agents ? agents->StateNow(i) : scene.track(i).states[step];
      if (!a.valid) continue;
      const double distance = BoxDistance(ego_box, a.box());
      if (distance < result.min_distance_m) {
        result.min_distance_m = distance;
        result.min_distance_agent_id = scene.track(i).id;
      }
      if (!result.collision && BoxesOverlap(ego_box, a.box())) {
        result.collision = true;
        result.collision_time_s = time_of(step - start_step);
        result.collision_agent_id = scene.track(i).id;
        result.collision_agent_type = AgentTypeName(scene.track(i).type);
        result.collision_agent_hidden = hidden[i] != 0;
        result.collision_ego_speed_mps = s.speed_mps;
        result.collision_agent_speed_mps = std::hypot(a.vx, a.vy);
        result.collision_ego_face = CollisionFace(ego_box, a.box());
      }
    }
  };
  check(start_step, state);
  if (scene.goal() && ReachedGoal(*scene.goal(), state.position())) result.time_to_goal_s = 0.0;

  int step = start_step;
  while (step < end_step) {
    if (options.stop_at_collision && result.collision) break;
    if (options.stop_at_goal && result.time_to_goal_s >= 0.0) break;
    // Re-plan from where the ego is.
    std::vector<Track> agent_tracks;
    if (agents) agent_tracks = agents->TracksNow();
    const Scene now = SceneAtStep(scene, step, ego_states, agents ? &agent_tracks : nullptr);
    planners::PlanningCycleResult cycle =
        planners::RunPlanningCycle(now, cycle_options, *predictor, &state);
    std::fill(hidden.begin(), hidden.end(), 1);
    hidden[scene.sdc_index()] = 0;
    for (int observed : cycle.observation.observed_agents) hidden[observed] = 0;

    EpisodeCycle record;
    record.t_s = time_of(step - start_step);
    record.step = step;
    record.status = cycle.plan.status;
    record.reason = cycle.plan.reason;
    record.refinement_status = cycle.plan.refinement_status;
    record.load = cycle.plan.load;
    record.planning_ms = cycle.plan.load.total_ms - cycle.plan.load.prediction_ms;
    record.progress_m = cycle.plan.progress_m;

    // Drive the plan's first controls until the next re-plan (or the end).
    const int drive = std::min(replan_steps, end_step - step);
    const std::vector<EgoControl> controls(cycle.plan.trajectory.controls.begin(),
                                           cycle.plan.trajectory.controls.begin() + drive);
    if (options.keep_cycles) record.detail = std::move(cycle);
    result.cycles.push_back(std::move(record));
    if (options.progress)
      options.progress(static_cast<int>(result.cycles.size()),
                       (end_step - start_step + replan_steps - 1) / replan_steps);
    const EgoTrajectory driven = planners::RolloutTrajectory(state, controls, dt, limits);
    for (int k = 1; k <= drive; ++k) {
      // The agents move on at the same time as the ego, reacting to where it was.
      if (agents)
        agents->Advance(planners::EgoBox(state, ego_length, ego_width),
                        {state.speed_mps * std::cos(state.heading_rad),
                         state.speed_mps * std::sin(state.heading_rad)});
      state = driven.states[k];
      state.t_s = time_of(step + k - start_step);
      result.trajectory.controls.push_back(driven.controls[k - 1]);
      result.trajectory.states.push_back(state);
      ego_states.push_back(ToAgentState(state, ego_length, ego_width));
      check(step + k, state);
      if (result.time_to_goal_s < 0.0 && scene.goal() &&
          ReachedGoal(*scene.goal(), state.position()))
        result.time_to_goal_s = state.t_s;
      if (options.stop_at_collision && result.collision) break;
    }
    step = static_cast<int>(ego_states.size()) - 1;
  }
  if (options.stop_at_collision && result.collision)
    result.end_reason = "collision";
  else if (options.stop_at_goal && result.time_to_goal_s >= 0.0)
    result.end_reason = "goal";
  else
    result.end_reason = end_step == last_logged ? "end of log" : "duration";

  if (agents) {
    result.max_agent_delay_s = agents->max_delay_s();
    result.driven_tracks = agents->TracksNow();
  }

  // Figures of the driven trajectory.
  const std::vector<EgoState>& states = result.trajectory.states;
  const std::vector<EgoControl>& applied = result.trajectory.controls;
  result.duration_s = states.back().t_s;
  // Followed state by state: the end's nearest point on the route can lie on a later leg.
  result.progress_m = planners::RouteProgressOfStates(route, states);
  double length = 0.0;
  for (std::size_t k = 1; k < states.size(); ++k)
    length += Distance(states[k - 1].position(), states[k].position());
  result.mean_speed_mps = result.duration_s > 0.0 ? length / result.duration_s : 0.0;
  for (std::size_t k = 0; k < applied.size(); ++k) {
    result.max_deceleration_mps2 =
        std::max(result.max_deceleration_mps2, -applied[k].acceleration_mps2);
    if (k > 0)
      result.max_jerk_mps3 = std::max(
          result.max_jerk_mps3,
          std::fabs(applied[k].acceleration_mps2 - applied[k - 1].acceleration_mps2) / dt);
  }
  std::vector<double> planning, prediction;
  int fallbacks = 0;
  for (const EpisodeCycle& c : result.cycles) {
    planning.push_back(c.planning_ms);
    prediction.push_back(c.load.prediction_ms);
    fallbacks += c.status == planners::PlanStatus::kFallback;
  }
  result.planning_ms_median = Quantile(planning, 0.5);
  result.planning_ms_p95 = Quantile(planning, 0.95);
  result.planning_ms_max = planning.empty() ? 0.0 : *std::max_element(planning.begin(), planning.end());
  result.prediction_ms_median = Quantile(prediction, 0.5);
  result.fallback_rate =
      result.cycles.empty() ? 0.0 : static_cast<double>(fallbacks) / result.cycles.size();
  return result;
}

Scene DrivenScene(const Scene& scene, const EpisodeResult& episode) {
  if (episode.driven_tracks.empty()) return scene;
  SceneData data = scene.data();
  ReplaceAgentTracks(episode.driven_tracks, "DrivenScene", &data);
  return Scene(std::move(data));
}

std::vector<std::string> CheckExpectations(const ExpectationsSpec& e, const EpisodeResult& r) {
  if (!e.predictors.empty() &&
      std::find(e.predictors.begin(), e.predictors.end(), r.predictor) == e.predictors.end())
    return {};
  auto number = [](double v) {
    char buffer[32];
    std::snprintf(buffer, sizeof(buffer), "%.3g", v);
    return std::string(buffer);
  };
  std::vector<std::string> broken;
  if (e.no_collision && r.collision)
    broken.push_back("collision with " + r.collision_agent_type + " " +
                     std::to_string(r.collision_agent_id) + " at " + number(r.collision_time_s) +
                     " s");
  if (r.progress_m < e.min_progress_m)
    broken.push_back("progress " + number(r.progress_m) + " m < " + number(e.min_progress_m) +
                     " m");
  if (e.max_time_to_goal_s &&
      (r.time_to_goal_s < 0.0 || r.time_to_goal_s > *e.max_time_to_goal_s))
    broken.push_back("goal not reached within " + number(*e.max_time_to_goal_s) + " s" +
                     (r.time_to_goal_s >= 0.0 ? " (at " + number(r.time_to_goal_s) + " s)" : ""));
  if (e.min_clearance_m && r.min_distance_m < *e.min_clearance_m)
    broken.push_back("min distance " + number(r.min_distance_m) + " m < " +
                     number(*e.min_clearance_m) + " m");
  return broken;
}

std::string EpisodeToJson(const EpisodeResult& r) {
  nlohmann::ordered_json j;
  auto finite_or_null = [](double v) -> nlohmann::ordered_json {
    return std::isfinite(v) ? nlohmann::ordered_json(v) : nlohmann::ordered_json(nullptr);
  };
  j["scenario_id"] = r.scenario_id;
  j["predictor"] = r.predictor;
  j["end_reason"] = r.end_reason;
  j["collision"] = r.collision;
  j["collision_time_s"] = r.collision ? nlohmann::ordered_json(r.collision_time_s) : nullptr;
  j["collision_agent_id"] = r.collision ? nlohmann::ordered_json(r.collision_agent_id) : nullptr;
  j["collision_agent_type"] =
      r.collision ? nlohmann::ordered_json(r.collision_agent_type) : nullptr;
  j["collision_agent_hidden"] =
      r.collision ? nlohmann::ordered_json(r.collision_agent_hidden) : nullptr;
  j["collision_ego_speed_mps"] =
      r.collision ? nlohmann::ordered_json(r.collision_ego_speed_mps) : nullptr;
  j["collision_agent_speed_mps"] =
      r.collision ? nlohmann::ordered_json(r.collision_agent_speed_mps) : nullptr;
  j["collision_ego_face"] = r.collision ? nlohmann::ordered_json(r.collision_ego_face) : nullptr;
  j["min_distance_m"] = finite_or_null(r.min_distance_m);
  j["min_distance_agent_id"] =
      r.min_distance_agent_id >= 0 ? nlohmann::ordered_json(r.min_distance_agent_id) : nullptr;
  j["progress_m"] = r.progress_m;
  j["time_to_goal_s"] = r.time_to_goal_s >= 0.0 ? nlohmann::ordered_json(r.time_to_goal_s) : nullptr;
  j["duration_s"] = r.duration_s;
  j["mean_speed_mps"] = r.mean_speed_mps;
  j["max_deceleration_mps2"] = r.max_deceleration_mps2;
  j["max_jerk_mps3"] = r.max_jerk_mps3;
  j["planning_ms"] = {{"median", r.planning_ms_median},
                      {"p95", r.planning_ms_p95},
                      {"max", r.planning_ms_max}};
  j["prediction_ms_median"] = r.prediction_ms_median;
  j["fallback_rate"] = r.fallback_rate;
  j["agents"] = AgentBehaviourName(r.agents);
  j["max_agent_delay_s"] = r.max_agent_delay_s;
  nlohmann::ordered_json rows = nlohmann::ordered_json::array();
  for (std::size_t k = 0; k < r.trajectory.states.size(); ++k) {
    const EgoState& s = r.trajectory.states[k];
    rows.push_back({{"t", s.t_s},
                    {"x", s.x_m},
                    {"y", s.y_m},
                    {"heading", s.heading_rad},
                    {"speed", s.speed_mps},
                    {"acceleration", k < r.trajectory.controls.size()
                                         ? r.trajectory.controls[k].acceleration_mps2
                                         : 0.0},
                    {"steering", s.steering_rad}});
  }
  j["trajectory"] = std::move(rows);
  nlohmann::ordered_json cycles = nlohmann::ordered_json::array();
  for (const EpisodeCycle& c : r.cycles) {
    const planners::PlanLoad& l = c.load;
    cycles.push_back(
        {{"t", c.t_s},
         {"step", c.step},
         {"status", planners::PlanStatusName(c.status)},
         {"reason", c.reason},
         {"refinement_status", c.refinement_status},
         {"planning_ms", c.planning_ms},
         {"progress_m", c.progress_m},
         {"load",
          {{"hypotheses", l.hypotheses},
           {"hidden_hypotheses", l.hidden_hypotheses},
           {"trajectories", l.trajectories},
           {"collision_objects", l.collision_objects},
           {"collision_checks", l.collision_checks},
           {"times_ms",
            {{"prediction", l.prediction_ms},
             {"world_build", l.world_build_ms},
             {"sampling", l.sampling_ms},
             {"refinement", l.refinement_ms},
             {"total", l.total_ms}}},
           {"refinement_iterations", l.refinement_iterations}}}});
  }
  j["cycles"] = std::move(cycles);
  return j.dump(2) + "\n";
}

}  // namespace occplan::sim
