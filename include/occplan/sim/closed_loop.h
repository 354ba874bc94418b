// The closed loop (docs/simulation.md): the ego executes its plan, re-observes from where it
// actually is and re-plans, while the true agents — hidden ones included — replay their logged
// tracks. An episode records collisions, clearance, progress, comfort and the planner's load.
#pragma once

#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "occplan/planners/planner.h"
#include "occplan/predict/hypothesis_predictor.h"
#include "occplan/scenario/spec.h"
#include "occplan/scene/scene.h"
#include "occplan/sim/reactive_agents.h"

namespace occplan::sim {

/// Settings of one closed-loop episode.
struct SimulationOptions {
  /// Observation, occlusion level, seed, predictor, its options and the planner (the cycle's
  /// options; the occluder draw is re-seeded every re-plan from `cycle.seed` and the cycle).
  planners::PlanningCycleOptions cycle;
  /// Time between re-plans [s], a positive whole number of the scene's steps (0.1 s): the ego
  /// drives the plan's first controls for this long, then plans again.
  double replan_every_s = 0.2;
  /// Episode length [s] from the scene's current step, > 0; capped by the logged future (the
  /// true agents have no states beyond it). <= 0: the whole logged future.
  double duration_s = 0.0;
  /// End the episode at the first collision (its figures are then final).
  bool stop_at_collision = true;
  /// End the episode when the ego reaches the goal (inside its region or its tolerance radius).
  bool stop_at_goal = true;
  /// Make every cycle's work independent of the clock, so that an episode is reproducible
  /// bit for bit on any machine and under any load: the cycle's deadline is lifted (to
  /// `deterministic_deadline_ms`) and the sampler's iteration budget, its stall rule and the
  /// refiner's iteration limits end the stages instead. The planning times are still measured
  /// (the time the fixed work took). False: the planner runs against its deadline, as on a
  /// vehicle, and episodes depend on the machine's speed.
  bool deterministic = true;
  /// The deadline [ms] of a deterministic cycle: far above any cycle's work.
  double deterministic_deadline_ms = 1e6;
  /// Keep every cycle's observation, hypotheses and plan in the result (for pictures; memory
  /// grows with the episode).
  bool keep_cycles = false;
  /// How the true agents move: replay their logs (the default, and what every published figure
  /// of docs/planner-results.md uses unless it says otherwise) or react (ReactiveAgents).
  AgentBehaviour agents = AgentBehaviour::kReplay;
  /// The reactive agents' settings (with agents = kReactive only).
  ReactiveAgentOptions reactive;
  /// Called after each re-plan with the cycles done and the most the episode can have.
  std::function<void(int done, int total)> progress;
};

/// Throws std::invalid_argument naming the field for out-of-range options.
void ValidateSimulationOptions(const SimulationOptions& options, const Scene& scene);

/// One re-plan of an episode.
struct EpisodeCycle {
  double t_s = 0.0;  ///< Time of the re-plan [s after the episode's start].
  int step = 0;      ///< Scene step of the re-plan.
  planners::PlanStatus status = planners::PlanStatus::kFallback;
  std::string reason;  ///< PlanResult::reason.
  /// PlanResult::refinement_status ("solved", "time_limit; rejected: step 12 ... overlaps ...").
  std::string refinement_status;
  planners::PlanLoad load;  ///< The cycle's planner load (prediction included).
  /// World build + sampling + refinement + verification [ms]: load.total_ms − prediction_ms.
  double planning_ms = 0.0;
  double progress_m = 0.0;  ///< The plan's own progress over its horizon [m].
  /// With keep_cycles: what the ego saw, what was predicted and the plan.
  std::optional<planners::PlanningCycleResult> detail;
};

/// The ego's driven trajectory and everything measured on it (metrics.md, "Closed loop").
struct EpisodeResult {
  std::string scenario_id;
  std::string predictor;
  /// The driven trajectory: 0.1 s steps from the episode's start, t = 0 at the scene's
  /// current step; controls[k] is what the ego applied from states[k] to states[k + 1].
  planners::EgoTrajectory trajectory;
  /// True when the ego's box overlapped a true agent's box (hidden agents included).
  bool collision = false;
  double collision_time_s = -1.0;     ///< First overlap [s after the start]; −1 without one.
  std::int64_t collision_agent_id = -1;  ///< Track id of the agent hit; −1 without one.
  std::string collision_agent_type;   ///< AgentTypeName of the agent hit; "" without one.
  bool collision_agent_hidden = false;  ///< The agent hit was occluded at the last re-plan.
  /// The ego's speed at the first overlap [m/s]; 0 without one.
  double collision_ego_speed_mps = 0.0;
  /// The agent's speed |(vx, vy)| at the first overlap (logged, or as it reacted) [m/s]; 0
  /// without one.
  double collision_agent_speed_mps = 0.0;
  /// The face of the ego's box the agent touched at the first overlap (CollisionFace):
  /// "front", "side" or "rear"; "" without one. An ego at rest or touched at its rear was run
  /// into: no plan of its own, short of not being there, avoids that in log replay.
  std::string collision_ego_face;
  /// Least distance between the ego's box and any true agent's box over the episode [m]
  /// (0 at a collision; +inf when no agent was ever valid).
  double min_distance_m = 0.0;
  std::int64_t min_distance_agent_id = -1;  ///< The agent of that distance.
  /// Arc-length progress along the reference path from the start to the last state [m].
  double progress_m = 0.0;
  /// First time the ego reached the goal [s]; −1 when it did not (or the scene has none).
  double time_to_goal_s = -1.0;
  double duration_s = 0.0;         ///< Simulated time [s].
  double mean_speed_mps = 0.0;     ///< Path length / duration.
  double max_deceleration_mps2 = 0.0;  ///< Largest −acceleration applied (>= 0).
  double max_jerk_mps3 = 0.0;      ///< Largest |Δacceleration| / step between applied controls.
  /// Planning time per cycle [ms] (EpisodeCycle::planning_ms): median, 95th percentile, max.
  double planning_ms_median = 0.0;
  double planning_ms_p95 = 0.0;
  double planning_ms_max = 0.0;
  double prediction_ms_median = 0.0;  ///< Prediction time per cycle [ms], median.
  double fallback_rate = 0.0;         ///< Share of cycles that fell back.
  /// Why the episode ended: "duration", "end of log", "collision" or "goal".
  std::string end_reason;
  /// How the true agents moved (SimulationOptions::agents).
  AgentBehaviour agents = AgentBehaviour::kReplay;
  /// The most any true agent fell behind its log [s] (ReactiveAgents::DelayS): how much the
  /// ego held up traffic. 0 in replay.
  double max_agent_delay_s = 0.0;
  /// With reactive agents: every track as the agents drove it (the ego's as logged), one state
  /// per scene step, the log continued from each agent's clock after the episode's end (for
  /// pictures: DrivenScene). Empty in replay.
  std::vector<Track> driven_tracks;
  std::vector<EpisodeCycle> cycles;  ///< Every re-plan, in order.
};

/// Runs one episode from the scene's current step. The ego starts at its logged state (speed
/// |(vx, vy)|, steering 0) and then exists only as simulated: at each re-plan the scene seen by
/// the cycle has the ego's logged states up to the start, the driven states since, and nothing
/// after now; the other agents keep their logged tracks (or react: SimulationOptions::agents,
/// and then each cycle sees the agents' driven past and their logs continued from now on, an
/// oracle's "future" included). Collisions and distances are checked
/// at every 0.1 s step against every valid true agent. Throws std::invalid_argument for bad
/// options (and std::runtime_error for a checkpoint that cannot be loaded); never for what
/// happens in the episode.
EpisodeResult SimulateEpisode(const Scene& scene, const SimulationOptions& options);

/// The scene as the cycle at `step` sees it: the ego's track replaced by `ego_states` (the
/// states from step 0 to `step`, each valid, with the ego's box size), invalid afterwards, and
/// the current index set to `step`. With `agent_tracks` (one per track of the scene, as
/// ReactiveAgents::TracksNow), the other agents' tracks are replaced by them (the ego's entry
/// is not used). Throws std::invalid_argument for a step outside the scene or a wrong number
/// of states or tracks.
Scene SceneAtStep(const Scene& scene, int step, const std::vector<AgentState>& ego_states,
                  const std::vector<Track>* agent_tracks = nullptr);

/// The ego's states from step 0 to the episode's last step: the logged ones up to the scene's
/// current step, then the driven ones (for SceneAtStep and pictures).
std::vector<AgentState> DrivenEgoStates(const Scene& scene, const EpisodeResult& episode);

/// The scene with the agents as they moved in the episode: `scene` itself in replay, its tracks
/// replaced by episode.driven_tracks with reactive agents (for pictures and frames).
Scene DrivenScene(const Scene& scene, const EpisodeResult& episode);

/// The expectations a scenario file declares (ExpectationsSpec), checked on an episode: one
/// line per broken one ("collision with pedestrian 10 at 3.5 s", "progress 18.7 m < 20 m",
/// "goal not reached within 9 s", "min distance 0.21 m < 0.5 m"). Empty when all are met or
/// when they do not apply to the episode's predictor (ExpectationsSpec::predictors).
std::vector<std::string> CheckExpectations(const ExpectationsSpec& expectations,
                                           const EpisodeResult& episode);

/// The q-quantile (q in [0, 1]) of `values`, interpolating linearly between order statistics;
/// 0 for no values. The per-cycle medians and 95th percentiles of episodes and comparisons.
double Quantile(std::vector<double> values, double q);

/// The face of `ego` nearest `agent`: "front", "side" or "rear". The agent box's point nearest
/// the ego's centre (the centre itself when inside it), in the ego's frame (x along its
/// heading), scaled by the ego's half length and half width; the front face when its x is the
/// larger of |x| and |y| and positive, the rear when that and negative, else a side. So a car
/// crossing just in front of the bumper is "front", a car closing from behind "rear", one
/// entering a door "side"; a corner goes to the face it reaches furthest into.
std::string CollisionFace(const OrientedBox& ego, const OrientedBox& agent);

/// Least distance between two boxes [m]: 0 when they overlap.
double BoxDistance(const OrientedBox& a, const OrientedBox& b);

/// The episode as one JSON object (docs/simulation.md): every figure of EpisodeResult, the
/// driven trajectory rows {t, x, y, heading, speed, acceleration, steering}, and `cycles`, one
/// row per re-plan {t, step, status, reason, planning_ms, progress_m, load{...}}.
std::string EpisodeToJson(const EpisodeResult& result);

}  // namespace occplan::sim
