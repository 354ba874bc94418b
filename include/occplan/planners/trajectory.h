// The ego's motion model and trajectories: the contract between the sampler, the refinement,
// the fallback and the closed loop.
//
// The ego is a kinematic bicycle with its reference point at the box centre (the scene's
// states are box centres):
//   ẋ = v cos θ,  ẏ = v sin θ,  θ̇ = v tan δ / L,  v̇ = a,  δ̇ = ω
// with state (x, y, θ, v, δ) and controls (a, ω) held constant over each step (zero-order
// hold). RolloutTrajectory integrates that ODE with RK4 sub-steps; it is the one reference
// integrator: every trajectory a planner returns is a rollout of its controls, so it satisfies
// the dynamics by construction, and tests check other discretisations against it.
#pragma once

#include <string>
#include <vector>

#include "occplan/scene/geometry.h"

namespace occplan::planners {

/// Kinematic-bicycle parameters and bounds of the ego (docs/planner.md gives the reasons).
struct VehicleLimits {
  double wheelbase_m = 2.8;             ///< L: axle distance [m] (a mid-size car).
  double min_speed_mps = 0.0;           ///< No reversing [m/s].
  double max_speed_mps = 15.0;          ///< Urban cap [m/s] (54 km/h).
  double max_acceleration_mps2 = 2.5;   ///< Comfortable full throttle [m/s²].
  double min_acceleration_mps2 = -6.0;  ///< Hard braking, below ABS limits on dry asphalt [m/s²].
  double max_steering_rad = 0.5;        ///< |δ| bound [rad] (≈ 5.6 m turning radius at L = 2.8).
  double max_steering_rate_radps = 0.6;        ///< |ω| bound [rad/s].
  double max_lateral_acceleration_mps2 = 4.0;  ///< |v² tan δ / L| bound [m/s²] (comfort/grip).
};

/// Throws std::invalid_argument naming the field for non-finite or inconsistent limits.
void ValidateVehicleLimits(const VehicleLimits& limits);

/// The ego's state at one instant.
struct EgoState {
  double t_s = 0.0;           ///< Time [s] after the planning start.
  double x_m = 0.0;           ///< Box centre x [m], scene frame.
  double y_m = 0.0;           ///< Box centre y [m], scene frame.
  double heading_rad = 0.0;   ///< θ [rad], CCW from +x, scene frame.
  double speed_mps = 0.0;     ///< v [m/s], along the heading, >= 0.
  double steering_rad = 0.0;  ///< δ [rad], positive to the left.

  Vec2 position() const { return {x_m, y_m}; }
};

/// Controls held over one step.
struct EgoControl {
  double acceleration_mps2 = 0.0;    ///< a [m/s²].
  double steering_rate_radps = 0.0;  ///< ω [rad/s].
};

/// A time-parameterised ego trajectory: states at t_0, t_0 + dt, ..., and the control applied
/// between consecutive states (controls.size() == states.size() − 1).
struct EgoTrajectory {
  double step_s = 0.1;               ///< dt between states [s].
  std::vector<EgoState> states;      ///< states[k].t_s = states[0].t_s + k · dt.
  std::vector<EgoControl> controls;  ///< controls[k] acts on [t_k, t_k+1].

  /// Duration [s] (0 for fewer than two states).
  double duration_s() const;
  /// The state at time t [s] (clamped to the trajectory's span), interpolated linearly between
  /// the two nearest states (heading along the shorter arc). Throws std::logic_error when empty.
  EgoState At(double t_s) const;
  /// Arc length travelled [m] (sum of the chord lengths between states).
  double PathLength() const;
};

/// Integrates the bicycle from `start` with each control for `step_s` (RK4, `substeps` per
/// step). Each control is first clipped to its bounds, then reduced so that v and δ end the
/// step inside theirs (a car braking to a stop stays stopped rather than reversing); the
/// returned `controls` are the ones actually applied, so the result always satisfies the
/// dynamics and the control, speed and steering bounds (not the lateral-acceleration bound,
/// which is the planner's to respect). Throws std::invalid_argument for a non-finite start, a
/// non-positive step, substeps < 1 or invalid limits.
EgoTrajectory RolloutTrajectory(const EgoState& start, const std::vector<EgoControl>& controls,
                                double step_s, const VehicleLimits& limits, int substeps = 8);

/// What a trajectory breaks, empty when nothing: each entry names the step, the quantity, its
/// value and the bound ("step 12: speed 15.3 m/s above max_speed_mps 15"). Checked: control
/// bounds (a, ω), state bounds (v, δ, lateral acceleration), each within `tolerance` (relative
/// to the bound's scale, absolute 1e-6 minimum), uniform time steps, and the dynamics: each
/// state against a RolloutTrajectory step from the previous one with its control, within
/// `position_tolerance_m` (and 1e-3 rad / 1e-3 m/s for heading, steering and speed).
std::vector<std::string> CheckTrajectory(const EgoTrajectory& trajectory,
                                         const VehicleLimits& limits,
                                         double position_tolerance_m = 1e-3,
                                         double tolerance = 1e-6);

/// Pure-pursuit steering angle [rad] toward `route`: the arc from the state through the route's
/// point max(4 m, 1.2 s × speed) beyond the state's projection, capped by max_steering_rad and
/// by the lateral-acceleration bound at the state's speed. 0 for an empty route.
double PurePursuitSteering(const EgoState& state, const ArcLengthPath& route,
                           const VehicleLimits& limits);
/// The same toward the point beyond `arc_m` [m], the state's arc length on the route as the
/// caller followed it (RouteArcAtStart, NextRouteArc), in place of its nearest projection.
double PurePursuitSteering(const EgoState& state, const ArcLengthPath& route, double arc_m,
                           const VehicleLimits& limits);

/// How far along a reference path the ego's start is looked for [m]: a planning reference path
/// begins at the ego's place on its route (PlanningReferencePath), so the start is projected
/// onto its first 20 m only, never onto a later leg that passes nearer (a U-turn's way back).
inline constexpr double kReferenceStartWindowM = 20.0;

/// Arc length [m] of a start position on a reference path (within kReferenceStartWindowM).
double RouteArcAtStart(const ArcLengthPath& route, const Vec2& start);
/// Arc length [m] after moving from `from` to `to`, when it was `arc_m` at `from`.
double NextRouteArc(const ArcLengthPath& route, double arc_m, const Vec2& from, const Vec2& to);
/// Arc lengths [m] of a trajectory's states on a reference path, followed state by state from
/// the start (RouteArcAtStart, then NextRouteArc). Empty for an empty route or trajectory.
std::vector<double> RouteArcsOfStates(const ArcLengthPath& route,
                                      const std::vector<EgoState>& states);
/// Progress [m] along a reference path from the first state to the last: the difference of
/// their RouteArcsOfStates, so that a later leg passing nearer the end does not count. 0 for an
/// empty route or trajectory.
double RouteProgressOfStates(const ArcLengthPath& route, const std::vector<EgoState>& states);

/// The ego's box [m] at a state, for an ego of the given length and width.
OrientedBox EgoBox(const EgoState& state, double length_m, double width_m);

}  // namespace occplan::planners
