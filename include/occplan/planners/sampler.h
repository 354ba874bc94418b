// The sampling stage of the planner: OMPL 1.5's kinodynamic RRT (ompl::control::RRT) grows a
// tree of kinematic-bicycle motions in space-time (x, y, θ, v, δ, t) against the CollisionWorld,
// and the best branch that reaches the horizon, by progress along the route minus risk and
// control effort, is returned as a rollout of its controls (docs/sampler.md).
//
// OMPL stays private to the implementation: this header includes none of it.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "occplan/collision/world.h"
#include "occplan/planners/trajectory.h"
#include "occplan/scene/geometry.h"

namespace occplan::planners {

/// Settings of SampleTrajectory. Times are relative to the start state's t_s.
struct SamplerOptions {
  /// Planning horizon [s], > 0 and a whole number of steps: branches end at start + horizon.
  double horizon_s = 4.0;
  /// Propagation and output step [s], > 0 (the prediction's 0.1 s step).
  double step_s = 0.1;
  /// Shortest control duration [steps], >= 1: a branch may end one step before an obstacle.
  int min_control_steps = 1;
  /// Longest control duration [steps], >= min_control_steps (5 steps = 0.5 s per control).
  int max_control_steps = 5;
  /// Wall-clock budget of the whole call [ms], > 0 (measured from entry, OMPL set-up included).
  double deadline_ms = 50.0;
  /// Budget of RRT iterations (one sample, nearest neighbour and control each), >= 1. When it
  /// ends before the deadline the result depends on the inputs and `seed` only.
  std::int64_t max_iterations = 20000;
  /// Stop early once the tree holds this many solution branches, >= 0 (0: sample until the
  /// deadline or the iteration budget ends, keeping the best branch).
  int max_solutions = 0;
  /// Stop once this many solution branches in a row have not raised the best objective by more
  /// than `stall_improvement_m`, >= 0 (0: never; sample until the deadline, the iteration
  /// budget or max_solutions). The tree keeps growing from the same root, so later solutions
  /// are refinements of the search rather than fresh draws; when 8 in a row add nothing the
  /// remaining budget is better spent on the refinement, or handed back to the caller.
  int stall_solutions = 8;
  /// Least gain of the best objective [m] that resets the stall count, >= 0.
  double stall_improvement_m = 0.5;
  /// Seed of every random generator the sampler creates (tree, state and control sampling).
  std::uint32_t seed = 1;
  /// Objects of weight >= this are forbidden (a state overlapping one is invalid); lighter ones
  /// are passable and their summed weight is risk. (0, +inf).
  double forbid_weight_threshold = 0.3;
  /// Objective price of risk [m of progress per weight·second], >= 0: a branch overlapping
  /// objects of summed weight w for T seconds loses risk_weight · w · T metres.
  double risk_weight = 20.0;
  /// Objective price of control effort [m per second of full-scale control], >= 0: effort is
  /// ∫ (a / a_scale)² + (ω / ω_max)² dt with a_scale = max(|a_min|, a_max).
  double effort_weight = 0.2;
  /// Speed the control sampler steers the accelerations toward [m/s], in [min, max] speed. The
  /// objective counts progress only up to reference_speed_mps · horizon_s.
  double reference_speed_mps = 8.0;
  /// Least progress along the route [m] for a horizon branch to count as a solution, >= 0.
  double goal_progress_m = 0.0;
  /// Probability of a progress-biased control (speed toward reference_speed_mps, steering
  /// toward the route by pure pursuit, plus noise) rather than a uniformly random one, [0, 1].
  double progress_bias = 0.5;
  /// Noise of the progress-biased controls, as a fraction of each control's range, >= 0.
  double progress_noise = 0.15;
  /// Half width of the band around the route that RRT targets are sampled in [m], > 0.
  double lateral_sample_m = 3.5;
  /// Ego box length [m], > 0 (the box is centred on the state, along the heading).
  double ego_length_m = 4.5;
  /// Ego box width [m], > 0.
  double ego_width_m = 2.0;
  /// Deceleration of the braking controls that pad a branch ending before the horizon [m/s²],
  /// > 0 (applied as −padding_deceleration_mps2, clipped to the limits).
  double padding_deceleration_mps2 = 4.0;
  /// Count a horizon branch as a solution only when it can stop: the corridor that braking at
  /// padding_deceleration_mps2 from its last state sweeps (straight ahead, widened for the
  /// current curvature) overlaps no forbidden object just after the horizon.
  bool require_stoppable = true;
  /// Motion model bounds.
  VehicleLimits limits;
  /// Limit OMPL's console output to warnings and errors (process-wide OMPL setting).
  bool quiet_ompl = true;
};

/// Throws std::invalid_argument naming the field ("SamplerOptions.step_s = -1: must be > 0").
void ValidateSamplerOptions(const SamplerOptions& options);

/// How SampleTrajectory ended.
enum class SamplerStatus : int {
  /// A branch reached the horizon (and can stop, with require_stoppable); the trajectory is the
  /// best such branch.
  kExactSolution = 0,
  /// No branch is a solution; the best horizon branch that cannot stop, or else the deepest
  /// branch padded with braking, is collision-free over the horizon and is returned.
  kApproximateSolution = 1,
  /// The deadline ended sampling before any branch reached the horizon, and the padded deepest
  /// branch is not collision-free (a braking fallback that the caller must treat as such).
  kTimeout = 2,
  /// The iteration budget ended (or the tree could not grow) before any branch reached the
  /// horizon, and the padded deepest branch is not collision-free.
  kNoSolution = 3,
  /// The start state overlaps a forbidden object; the trajectory brakes from the start.
  kInvalidStart = 4,
};

/// Lower-case name of a status ("exact_solution", "approximate_solution", "timeout",
/// "no_solution", "invalid_start").
const char* SamplerStatusName(SamplerStatus status);

/// What SampleTrajectory found.
struct SamplerResult {
  /// How sampling ended.
  SamplerStatus status = SamplerStatus::kNoSolution;
  /// OMPL's last ompl::base::PlannerStatus as text ("Exact solution" once any branch reached
  /// the horizon; "" when OMPL did not run, as for an invalid start).
  std::string ompl_status;
  /// Always a RolloutTrajectory of the chosen controls from the (clamped) start: step_s steps,
  /// exactly horizon_s / step_s controls, padded with braking when the branch ended early.
  EgoTrajectory trajectory;
  /// Arc-length gain along the route from the start to the trajectory's last state [m].
  double progress_m = 0.0;
  /// Summed weight of the passable objects the trajectory overlaps, integrated over time
  /// [weight·s] (Σ over steps of Query(...).risk · step_s).
  double risk = 0.0;
  /// Control effort of the trajectory (see SamplerOptions::effort_weight) [s].
  double effort = 0.0;
  /// True when the trajectory overlaps no forbidden object and braking from its last state at
  /// padding_deceleration_mps2 sweeps a corridor clear of them just after the horizon (see
  /// SamplerOptions::require_stoppable; computed whatever that option).
  bool stoppable = false;
  /// The objective of the chosen branch: progress − risk_weight · risk − effort_weight · effort
  /// [m].
  double objective = 0.0;
  /// RRT iterations run.
  int iterations = 0;
  /// Solution branches (at the horizon, with the least progress, and able to stop when
  /// require_stoppable) in the tree when sampling ended.
  int solutions = 0;
  /// States in the tree when sampling ended (the start included).
  int tree_states = 0;
  /// State validity checks (one per propagated state, and the start).
  std::int64_t validity_checks = 0;
  /// CollisionWorld queries the sampler made (the start's and each propagated state's within
  /// the horizon and the lateral-acceleration bound, plus the padding's).
  std::int64_t world_queries = 0;
  /// Wall-clock time of the call [ms].
  double sampling_ms = 0.0;
  /// Wall-clock time from entry to the first solution branch [ms]; −1 when none.
  double first_solution_ms = -1.0;
  /// True when sampling stopped because the best objective stalled (stall_solutions).
  bool converged = false;
};

/// Plans the ego's motion from `start` for options.horizon_s along `reference_path` (the
/// route's centreline, scene frame [m]) in `world`. Expected failures come back as a status,
/// always with a trajectory; throws std::invalid_argument only for malformed input (a
/// non-finite start, a reference path without two distinct finite points, invalid options),
/// naming the field.
SamplerResult SampleTrajectory(const EgoState& start, const std::vector<Vec2>& reference_path,
                               const collision::CollisionWorld& world,
                               const SamplerOptions& options = {});

}  // namespace occplan::planners
