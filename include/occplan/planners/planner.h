// The planning cycle: HypothesisSet → CollisionWorld → OMPL sampler → Ipopt / NLopt refinement →
// verified EgoTrajectory, with a braking fallback (docs/planner.md).
//
// Two levels of API:
//   - PlanTrajectory plans from a Scene and a HypothesisSet (the fine-grained pieces,
//     BuildCollisionWorld and BrakingTrajectory, are exposed beside it);
//   - RunPlanningCycle is the one-call entry point: observe → predict → plan.
// A planning cycle always answers: expected failures (no trajectory found in time, refinement
// not converged, a start in collision, any exception of a stage) come back as a status with a
// braking trajectory and the reason. Only malformed options throw.
#pragma once

#include <cstdint>
#include <string>

#include "occplan/collision/world.h"
#include "occplan/perception/observation.h"
#include "occplan/planners/refinement.h"
#include "occplan/planners/sampler.h"
#include "occplan/planners/trajectory.h"
#include "occplan/predict/hypotheses.h"
#include "occplan/predict/hypothesis_predictor.h"
#include "occplan/scene/scene.h"

namespace occplan::planners {

/// Settings of one planning cycle (PlanTrajectory). The sampler's own `deadline_ms`,
/// `reference_speed_mps`, `ego_length_m` and `ego_width_m` are overwritten by the cycle (from
/// `deadline_ms`, the scene's goal and the scene's ego box); every other sampler field is used
/// as given.
struct PlannerOptions {
  /// The OMPL sampler (horizon 4 s of 0.1 s steps, the prediction's horizon).
  SamplerOptions sampler;
  /// Weights and limits of the refinement; its max_wall_time_s is capped by what is left of
  /// the deadline.
  RefinementOptions refinement;
  /// Refinement backend: "ipopt", "nlopt" or "none" (RefinerNames()).
  std::string refiner = "ipopt";
  /// Wall-clock budget of the whole cycle [ms], > 0: world build + sampling + refinement. The
  /// sampler gets what is left after the world build minus `refinement_reserve_ms` (all of it
  /// with refiner "none"); the refinement gets what is left after sampling (at most
  /// refinement.max_wall_time_s). Verification runs after the budget and is not bounded by it.
  /// The world build stops taking hypotheses when it would leave the sampler less than
  /// min_sampling_ms, and the cycle then falls back (a set far too large for one cycle).
  double deadline_ms = 50.0;
  /// Part of the deadline kept for the refinement [ms], >= 0; at most 40 % of deadline_ms is
  /// kept, so a shorter deadline shrinks it rather than starving the sampler. 20 of 50 ms:
  /// a warm-started exact-Hessian Ipopt solve of the 40-step problem takes 10–60 ms, and the
  /// sampler's first solution typically comes within 10 ms.
  double refinement_reserve_ms = 20.0;
  /// Part of the deadline kept for verifying the refined trajectory [ms], >= 0; at most 10 %
  /// of deadline_ms: the refinement must end this long before the deadline. 2 ms: the
  /// verification of a 40-step trajectory against a world of 5,000–20,000 objects takes
  /// 0.5–1.5 ms on the reference machine (docs/planner.md).
  double verification_reserve_ms = 2.0;
  /// Part of the deadline kept for freeing the collision world [µs per object], >= 0: the
  /// cycle frees its world before it returns, and that takes about 0.26 µs per object on the
  /// reference machine (5 ms for SceneInformer's 19,090; docs/planner.md).
  double teardown_reserve_us_per_object = 0.3;
  /// Least sampling time [ms], > 0: when less than this is left after the world build the
  /// cycle falls back to braking without sampling.
  double min_sampling_ms = 1.0;
  /// Objects of weight >= this are forbidden (sampler and verification) and become hard
  /// clearance constraints in the refinement; lighter ones are risk / soft cost. (0, +inf).
  /// Overrides sampler.forbid_weight_threshold.
  double forbid_weight_threshold = 0.3;
  /// How far [m] the discs covering an agent box in the refinement may reach beyond its long
  /// sides, > 0 and finite (CoverDiscCount, as static_cover_excess_m). 0.15: a 4.5 × 1.9 m car
  /// gets 5 discs (reaching 0.10 m beyond its sides), a cyclist 3, a pedestrian 1. Two discs per
  /// car (the earlier fixed count) reached 0.58 m beyond its sides and, with the ego's own
  /// cover (0.27 m) and the 0.2 m margin, closed a parking space's 0.65 m gaps to the
  /// refinement (parking-lot-exit-blocked-view, docs/simulation.md). More agent discs cost
  /// evaluation time, not rows; more ego discs would cost rows.
  double agent_cover_excess_m = 0.15;
  /// Most discs covering one agent box, >= 1 (a bus or truck gets fewer, larger discs).
  int max_agent_discs = 8;
  /// Static obstacles whose footprint box (a polygon's bounding box) is wider than this [m] on
  /// its short side are not refinement obstacles, >= 0: a disc cover of a building would reach
  /// metres beyond its ends. 3 m: parked vehicles, barriers and walls are in, buildings out
  /// (the sampler and the verification still hold the ego clear of them).
  double max_static_obstacle_width_m = 3.0;
  /// How far [m] a static obstacle's covering discs may reach beyond its long sides, > 0: the
  /// box is cut along its long side into pieces of at most 2·√((w/2 + e)² − (w/2)²) (a
  /// 4.5 × 1.9 m parked car at 0.25 m: 4 discs).
  double static_cover_excess_m = 0.25;
  /// Most discs covering one static obstacle, >= 1 (a long wall gets fewer, larger discs:
  /// more room kept than needed, never less).
  int max_static_obstacle_discs = 8;
  /// An agent time slice or a static obstacle becomes refinement obstacles when its shape
  /// comes within this distance [m] of the warm start's state (box centre) at the same step,
  /// >= 0. 5 m: the ego
  /// box's half length (2.25 m) plus about 3 m of room for the refinement to move the ego;
  /// each obstacle is a constraint row or cost term, and rows cost solve time.
  double obstacle_selection_radius_m = 5.0;
  /// A road-edge segment becomes refinement rows at step k (RefinementEdge) when the warm
  /// start's state k lies alongside it (its centre projects inside the segment) and the ego
  /// box's nearest corner is within this distance [m] of the edge's face, >= 0. 1 m: the edges
  /// of the ego's own lane and of a lane it swings into, not those across the road.
  double road_edge_selection_gap_m = 1.0;
  /// Refinement solves per cycle, >= 1. When a refined trajectory fails verification because it
  /// moved into an object its obstacle selection (made around the warm start) did not hold,
  /// the next pass adds the obstacles near the rejected trajectory and solves again from the
  /// same warm start, while the deadline allows. 2: one repair.
  int refinement_passes = 2;
  /// Deceleration of the braking fallback [m/s²], > 0: a firm comfortable stop (applied as
  /// −fallback_deceleration_mps2, clipped to the limits).
  double fallback_deceleration_mps2 = 4.0;
  /// Deceleration of the emergency fallback [m/s²], >= fallback_deceleration_mps2: when the
  /// comfortable stop touches a forbidden object of the cycle's world, the fallback brakes at
  /// this instead (clipped to the limits: 6 m/s² is VehicleLimits' hard braking). The planner
  /// has no better answer then, and every metre of stopping distance saved counts.
  double emergency_deceleration_mps2 = 6.0;
  /// When none of the stops is clear (each touches a forbidden object), also roll out holding
  /// the current speed in the lane (acceleration 0, steering as the lane-keeping stop) and
  /// drive that instead of the emergency stop when it touches a forbidden object later than
  /// the stop does, or never. Braking can stop the ego where an agent behind it or beside it
  /// arrives (docs/planner.md, "Fallback"). On the full comparison it took
  /// MatchInformer from 7 collisions to 6 at the same progress (docs/planner-results.md).
  bool hold_speed_when_no_stop_is_clear = true;
  /// Lateral shift [m] of the steering-away fallback candidates, >= 0 and finite; 0 turns them
  /// off. When none of the stops is clear, after holding the speed the cycle also rolls out
  /// emergency braking while following the reference path shifted this far to the left, then
  /// to the right (pure-pursuit steering, within the limits; the road edges are in the world).
  /// Among holding and the two, the first that touches no forbidden object is driven, else the
  /// one that touches one latest if later than the emergency stop does: a car coming from the
  /// side meets the lane's stop, and moving over by part of a lane can let it pass
  /// (docs/planner.md, "Fallback"). On the full comparison 1.5 m took MatchInformer from 6
  /// collisions to 4 at the same progress (docs/planner-results.md).
  double swerve_when_no_stop_is_clear_m = 1.5;
  /// Reference speed [m/s] while a parking space (a parking_space map feature) lies within
  /// parking_area_radius_m of the ego's centre, >= 0 and finite; 0 turns the rule off. The
  /// cycle aims for the lower of this and the goal's desired speed. 4.17 m/s = 15 km/h, the
  /// usual car-park limit: people and cars come out between the parked cars unseen, and at
  /// 8 m/s the ego cannot stop for one that appears 5 m ahead (docs/planner.md).
  double parking_area_speed_mps = 4.17;
  /// How close [m] a parking space must be to the ego's centre for parking_area_speed_mps to
  /// apply, >= 0 and finite. 15 m: braking from 8 m/s to 4.17 m/s at 2 m/s² takes 11.6 m, so the
  /// ego is slow by the time it reaches the first space it sees coming.
  double parking_area_radius_m = 15.0;
  /// How hypotheses and the map become collision objects.
  collision::CollisionWorldOptions world;
};

/// Throws std::invalid_argument naming the field ("PlannerOptions.deadline_ms = 0: must be > 0")
/// for an option out of range, an unknown refiner, or invalid sampler / refinement / world
/// options.
void ValidatePlannerOptions(const PlannerOptions& options);

/// The probability, given that the agent exists, that it is where `mode` puts it at `step`: the
/// summed probability of its modes whose centres at that step lie within the agent's width of
/// this one's (this mode included; at most 1). Modes are exclusive, so where they run together
/// their probabilities add up: an observed pedestrian predicted with six modes of 1/6 each is
/// certainly at its first few positions, and must not be passable there because its future is
/// split six ways.
double CoLocatedModeProbability(const Hypothesis& hypothesis, int mode, int step);

/// The collision world of one cycle: the map's static obstacles and road edges
/// (collision::MapObstacleObjects), and for every hypothesis × mode × step an oriented box of
/// the hypothesis's size at the mode's position and heading (collision::TrajectorySliceObjects,
/// first slice at set.step_duration_s), weighted by existence × CoLocatedModeProbability.
/// Hypotheses standing for the ego (track_index == scene.sdc_index()) are skipped. Throws
/// std::invalid_argument for an invalid set or options.
collision::CollisionWorld BuildCollisionWorld(const Scene& scene, const HypothesisSet& set,
                                              const collision::CollisionWorldOptions& options);

/// Discs, in [1, max_discs], that cover `box` along its long side so that they reach at most
/// `excess_m` beyond its long sides.
int CoverDiscCount(const OrientedBox& box, double excess_m, int max_discs);

/// The refinement's obstacles for a warm start: at each step k >= 1, the discs covering every
/// agent slice of that step (CoverDiscCount discs per box, agent_cover_excess_m) and every
/// static obstacle no wider than options.max_static_obstacle_width_m (see
/// static_cover_excess_m) whose shape comes
/// within options.obstacle_selection_radius_m of the warm start's state k. Hard when the
/// object's weight is >= options.forbid_weight_threshold. Labels "hypothesis H mode M" and
/// "static obstacle ID" (the map feature id). Road edges are not among them (see
/// SelectRefinementEdges).
std::vector<RefinementObstacle> SelectRefinementObstacles(const collision::CollisionWorld& world,
                                                          const EgoTrajectory& warm_start,
                                                          const PlannerOptions& options);

/// The refinement's road edges for a warm start: at each step k >= 1, every road-edge segment
/// of the world whose centre line the warm start's state k projects inside, and whose face the
/// ego box (ego_length_m × ego_width_m) comes within options.road_edge_selection_gap_m of, as
/// a line with its normal toward the state's side. Labels "road edge ID" (the map feature id).
std::vector<RefinementEdge> SelectRefinementEdges(const collision::CollisionWorld& world,
                                                  const EgoTrajectory& warm_start,
                                                  double ego_length_m, double ego_width_m,
                                                  const PlannerOptions& options);

/// A straight-ahead stop from `start`: `steps` controls of `step_s` [s], acceleration
/// −deceleration_mps2 and a steering rate driving δ to 0, rolled out with RolloutTrajectory (so
/// it satisfies the dynamics and bounds; once stopped it stays stopped).
EgoTrajectory BrakingTrajectory(const EgoState& start, const VehicleLimits& limits,
                                double deceleration_mps2 = 4.0, int steps = 40,
                                double step_s = 0.1);

/// A stop that keeps to `route`: `steps` controls of `step_s` [s], acceleration
/// −deceleration_mps2 and the steering rate (within its bound) toward PurePursuitSteering at
/// each step (the arc length followed from the start, NextRouteArc), rolled out with
/// RolloutTrajectory. A stop begun at an angle to the lane ends in
/// the lane instead of running on along the heading. BrakingTrajectory for an empty route.
EgoTrajectory LaneKeepingBrakingTrajectory(const EgoState& start, const std::vector<Vec2>& route,
                                           const VehicleLimits& limits, double deceleration_mps2,
                                           int steps, double step_s);

/// How a cycle ended.
enum class PlanStatus : int {
  kOk = 0,        ///< A verified sampled (and possibly refined) trajectory.
  kFallback = 1,  ///< The braking fallback; PlanResult::reason says why.
};

/// "ok" or "fallback".
const char* PlanStatusName(PlanStatus status);

/// The planner-load figures of one cycle (metrics.md, "Planner load").
struct PlanLoad {
  int hypotheses = 0;         ///< Hypotheses handed to the planner (the ego's own excluded).
  int hidden_hypotheses = 0;  ///< Of those, the hidden ones.
  int trajectories = 0;       ///< Σ of their modes.
  std::int64_t collision_objects = 0;  ///< Objects in the space-time collision world.
  /// World queries of the cycle: the sampler's validity checks, the refinement's obstacle
  /// selection and the verification.
  std::int64_t collision_checks = 0;
  double prediction_ms = 0.0;   ///< Predictor wall time [ms] (RunPlanningCycle only, else 0).
  double world_build_ms = 0.0;  ///< Collision world construction [ms].
  double sampling_ms = 0.0;     ///< SampleTrajectory [ms].
  double refinement_ms = 0.0;   ///< Obstacle selection and the refiner [ms].
  /// Whole cycle [ms]: prediction (when run) + world build + sampling + refinement +
  /// verification.
  double total_ms = 0.0;
  int refinement_iterations = 0;  ///< Ipopt iterations or NLopt evaluations.
};

/// What a planning cycle returns.
struct PlanResult {
  PlanStatus status = PlanStatus::kFallback;
  /// Why the cycle fell back ("sampler: timeout", "exception: ..."); for kOk, notes such as
  /// "refined trajectory failed verification (...); returned the sampler's"; "" otherwise.
  std::string reason;
  /// SamplerStatusName of the sampler's result ("" when the sampler did not run).
  std::string sampler_status;
  /// OMPL's status text ("" when OMPL did not run).
  std::string ompl_status;
  /// RefinementStatusName of the refinement ("skipped" for "none"; "" when it did not run),
  /// followed by "; rejected: ..." when its trajectory failed verification.
  std::string refinement_status;
  /// The trajectory to drive: t = 0 at the scene's current step, 0.1 s steps over the horizon.
  /// Always satisfies CheckTrajectory for the options' limits.
  EgoTrajectory trajectory;
  /// The returned trajectory's cost: the refinement's NLP cost when the refined trajectory is
  /// returned; −(sampler objective) [m] when the sampler's is; 0 for the fallback. See
  /// `cost_source`.
  double cost = 0.0;
  /// "refinement", "sampler" or "fallback": which stage `cost` comes from.
  std::string cost_source = "fallback";
  /// Arc-length progress along the reference path of the returned trajectory [m], its states
  /// followed one by one (RouteArcsOfStates).
  double progress_m = 0.0;
  /// The load figures.
  PlanLoad load;
};

/// Plans the ego's trajectory for the scene's current step against `set`. Start state: the
/// ego's current state (speed |(vx, vy)|, steering 0, clamped to the limits); reference path:
/// the goal's route from the ego's place on it onward (followed along the ego's valid past, so
/// that a later leg passing nearer is not taken for it) when the goal has a route, else a
/// 200 m ray along the ego's heading; reference speed: the goal's desired_speed_mps (8 m/s
/// without a goal), at most parking_area_speed_mps near a parking space, clamped to the
/// limits. Throws std::invalid_argument only for invalid options; every other failure,
/// exceptions of any stage included, is a kFallback result.
PlanResult PlanTrajectory(const Scene& scene, const HypothesisSet& set,
                          const PlannerOptions& options = {});

/// PlanTrajectory from a given start state instead of the scene's (its position, heading,
/// speed and steering; t is taken as 0; speed and steering clamped to the limits): for a
/// closed loop, where the ego's steering and exact state are known beyond what the scene holds.
/// The start should be where the scene's ego stands now (the map and hypotheses are read in
/// the scene's frame around it). Throws std::invalid_argument for invalid options or a
/// non-finite start.
PlanResult PlanTrajectory(const Scene& scene, const HypothesisSet& set,
                          const PlannerOptions& options, const EgoState& start);

/// The ego's start state PlanTrajectory uses by default: its box centre and heading at the
/// scene's current step, speed |(vx, vy)| clamped to the limits, steering 0, t = 0.
EgoState StartState(const Scene& scene, const VehicleLimits& limits);

/// The reference path PlanTrajectory follows [m], scene frame (see PlanTrajectory).
std::vector<Vec2> PlanningReferencePath(const Scene& scene);

/// Everything RunPlanningCycle needs.
struct PlanningCycleOptions {
  /// Ray-casting model; its occlusion_level is overwritten by `occlusion_level`.
  ObservationOptions observation;
  /// Probability in [0, 1] that a non-focal agent occludes.
  double occlusion_level = 1.0;
  /// Seed of the observation's occluder draw.
  std::uint64_t seed = 0;
  /// Predictor name (HypothesisPredictorNames()): the classic conservative one by default.
  std::string predictor = "worst-case";
  /// The predictor's options (a checkpoint for the learned ones).
  HypothesisPredictorOptions predictor_options;
  /// The planning cycle.
  PlannerOptions planner;
};

/// What RunPlanningCycle returns.
struct PlanningCycleResult {
  Observation observation;   ///< What the ego saw.
  HypothesisSet hypotheses;  ///< What the predictor said (empty when prediction failed).
  PlanResult plan;  ///< The plan; load.prediction_ms and load.total_ms include the prediction.
};

/// Observe → predict → plan in one call. Throws std::invalid_argument (or std::runtime_error
/// for a checkpoint that cannot be loaded) only for bad options; a prediction that fails is a
/// kFallback plan with the reason.
PlanningCycleResult RunPlanningCycle(const Scene& scene, const PlanningCycleOptions& options);

/// RunPlanningCycle with a predictor the caller made once (options.predictor and
/// options.predictor_options are not used; a closed loop does not reload a checkpoint every
/// cycle), from `start` when given (see the PlanTrajectory overload), else the scene's state.
PlanningCycleResult RunPlanningCycle(const Scene& scene, const PlanningCycleOptions& options,
                                     const HypothesisPredictor& predictor,
                                     const EgoState* start = nullptr);

/// Context written beside the plan in its JSON.
struct PlanJsonInfo {
  std::string scenario_id;   ///< Scene::scenario_id().
  std::string predictor;     ///< Predictor name.
  std::string refiner;       ///< Refiner name.
  double deadline_ms = 0.0;  ///< The cycle's deadline [ms].
};

/// The result as one JSON object (docs/planner.md): status, reason, sampler_status,
/// ompl_status, refinement_status, cost, cost_source, progress_m, the info fields, `trajectory`
/// (rows {t, x, y, heading, speed, acceleration, steering}; the last state's acceleration is 0)
/// and `load` {hypotheses, hidden_hypotheses, trajectories, collision_objects,
/// collision_checks, times_ms {prediction, world_build, sampling, refinement, total},
/// refinement_iterations}.
std::string PlanResultToJson(const PlanResult& result, const PlanJsonInfo& info = {});

}  // namespace occplan::planners
