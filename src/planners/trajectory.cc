#include "occplan/planners/trajectory.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>

namespace occplan::planners {
namespace {

struct Derivative {
  double x, y, heading, speed, steering;
};

Derivative Rates(double heading, double speed, double steering, const EgoControl& u,
                 double wheelbase_m) {
  return {speed * std::cos(heading), speed * std::sin(heading),
          speed * std::tan(steering) / wheelbase_m, u.acceleration_mps2, u.steering_rate_radps};
}

double WrapAngle(double a) {
  a = std::remainder(a, 2.0 * M_PI);
  return a <= -M_PI ? a + 2.0 * M_PI : a;
}

/// One zero-order-hold step of length `dt` with RK4 sub-steps.
EgoState Step(const EgoState& s, const EgoControl& u, double dt, double wheelbase_m, int substeps) {
  EgoState out = s;
  const double h = dt / substeps;
  for (int i = 0; i < substeps; ++i) {
    const double th = out.heading_rad, v = out.speed_mps, d = out.steering_rad;
    const Derivative k1 = Rates(th, v, d, u, wheelbase_m);
    const Derivative k2 = Rates(th + 0.5 * h * k1.heading, v + 0.5 * h * k1.speed,
                                d + 0.5 * h * k1.steering, u, wheelbase_m);
    const Derivative k3 = Rates(th + 0.5 * h * k2.heading, v + 0.5 * h * k2.speed,
                                d + 0.5 * h * k2.steering, u, wheelbase_m);
    const Derivative k4 =
        Rates(th + h * k3.heading, v + h * k3.speed, d + h * k3.steering, u, wheelbase_m);
    auto combine = [h](double a, double b, double c, double e) {
      return h / 6.0 * (a + 2.0 * b + 2.0 * c + e);
    };
    out.x_m += combine(k1.x, k2.x, k3.x, k4.x);
    out.y_m += combine(k1.y, k2.y, k3.y, k4.y);
    out.heading_rad += combine(k1.heading, k2.heading, k3.heading, k4.heading);
    out.speed_mps = v + h * u.acceleration_mps2;  // Exact for a constant a.
    out.steering_rad = d + h * u.steering_rate_radps;
  }
  out.t_s = s.t_s + dt;
  out.heading_rad = WrapAngle(out.heading_rad);
  return out;
}

/// The control actually applied from `s`: clipped to the bounds, then so v and δ stay inside.
EgoControl Admissible(const EgoState& s, EgoControl u, double dt, const VehicleLimits& l) {
  u.acceleration_mps2 =
      std::clamp(u.acceleration_mps2, l.min_acceleration_mps2, l.max_acceleration_mps2);
  u.steering_rate_radps =
      std::clamp(u.steering_rate_radps, -l.max_steering_rate_radps, l.max_steering_rate_radps);
  const double v_end = s.speed_mps + dt * u.acceleration_mps2;
  if (v_end < l.min_speed_mps) u.acceleration_mps2 = (l.min_speed_mps - s.speed_mps) / dt;
  if (v_end > l.max_speed_mps) u.acceleration_mps2 = (l.max_speed_mps - s.speed_mps) / dt;
  const double d_end = s.steering_rad + dt * u.steering_rate_radps;
  if (d_end > l.max_steering_rad)
    u.steering_rate_radps = (l.max_steering_rad - s.steering_rad) / dt;
  if (d_end < -l.max_steering_rad)
    u.steering_rate_radps = (-l.max_steering_rad - s.steering_rad) / dt;
  return u;
}

std::string Format(const char* format, double a, double b) {
  char buffer[256];
  std::snprintf(buffer, sizeof(buffer), format, a, b);
  return buffer;
}

}  // namespace

void ValidateVehicleLimits(const VehicleLimits& l) {
  auto need = [](bool ok, const char* field, double value, const char* rule) {
    if (!ok || !std::isfinite(value))
      throw std::invalid_argument(std::string("VehicleLimits.") + field + " = " +
                                  std::to_string(value) + ": " + rule);
  };
  need(l.wheelbase_m > 0.0, "wheelbase_m", l.wheelbase_m, "must be > 0");
  need(l.min_speed_mps >= 0.0, "min_speed_mps", l.min_speed_mps, "must be >= 0 (no reversing)");
  need(l.max_speed_mps > l.min_speed_mps, "max_speed_mps", l.max_speed_mps,
       "must be above min_speed_mps");
  need(l.max_acceleration_mps2 > 0.0, "max_acceleration_mps2", l.max_acceleration_mps2,
       "must be > 0");
  need(l.min_acceleration_mps2 < 0.0, "min_acceleration_mps2", l.min_acceleration_mps2,
       "must be < 0");
  need(l.max_steering_rad > 0.0 && l.max_steering_rad < 1.5, "max_steering_rad", l.max_steering_rad,
       "must be in (0, 1.5)");
  need(l.max_steering_rate_radps > 0.0, "max_steering_rate_radps", l.max_steering_rate_radps,
       "must be > 0");
  need(l.max_lateral_acceleration_mps2 > 0.0, "max_lateral_acceleration_mps2",
       l.max_lateral_acceleration_mps2, "must be > 0");
}

double EgoTrajectory::duration_s() const {
  return states.size() < 2 ? 0.0 : states.back().t_s - states.front().t_s;
}

EgoState EgoTrajectory::At(double t_s) const {
  if (states.empty()) throw std::logic_error("EgoTrajectory::At on an empty trajectory");
  if (states.size() == 1 || t_s <= states.front().t_s) return states.front();
  if (t_s >= states.back().t_s) return states.back();
  const double f = (t_s - states.front().t_s) / step_s;
  const std::size_t k = std::min(static_cast<std::size_t>(f), states.size() - 2);
  const double w = std::clamp(f - static_cast<double>(k), 0.0, 1.0);
  const EgoState& a = states[k];
  const EgoState& b = states[k + 1];
  EgoState s;
  s.t_s = t_s;
  s.x_m = a.x_m + w * (b.x_m - a.x_m);
  s.y_m = a.y_m + w * (b.y_m - a.y_m);
  s.heading_rad = WrapAngle(a.heading_rad + w * WrapAngle(b.heading_rad - a.heading_rad));
  s.speed_mps = a.speed_mps + w * (b.speed_mps - a.speed_mps);
  s.steering_rad = a.steering_rad + w * (b.steering_rad - a.steering_rad);
  return s;
}

double EgoTrajectory::PathLength() const {
  double length = 0.0;
  for (std::size_t k = 1; k < states.size(); ++k)
    length += std::hypot(states[k].x_m - states[k - 1].x_m, states[k].y_m - states[k - 1].y_m);
  return length;
}

double PurePursuitSteering(const EgoState& state, const ArcLengthPath& route,
                           const VehicleLimits& limits) {
  if (route.empty()) return 0.0;
  double s = 0.0, lateral = 0.0;
  route.Project(state.position(), &s, &lateral);
  return PurePursuitSteering(state, route, s, limits);
}

double RouteArcAtStart(const ArcLengthPath& route, const Vec2& start) {
  double s = 0.0, lateral = 0.0;
  route.ProjectWithin(start, 0.0, kReferenceStartWindowM, &s, &lateral);
  return s;
}

double NextRouteArc(const ArcLengthPath& route, double arc_m, const Vec2& from, const Vec2& to) {
  return route.FollowStep(arc_m, to, Distance(from, to), kRouteFollowSlackM);
}

std::vector<double> RouteArcsOfStates(const ArcLengthPath& route,
                                      const std::vector<EgoState>& states) {
  std::vector<double> arcs;
  if (route.empty() || states.empty()) return arcs;
  arcs.reserve(states.size());
  arcs.push_back(RouteArcAtStart(route, states.front().position()));
  for (std::size_t k = 1; k < states.size(); ++k)
    arcs.push_back(
        NextRouteArc(route, arcs.back(), states[k - 1].position(), states[k].position()));
  return arcs;
}

double RouteProgressOfStates(const ArcLengthPath& route, const std::vector<EgoState>& states) {
  const std::vector<double> arcs = RouteArcsOfStates(route, states);
  return arcs.empty() ? 0.0 : arcs.back() - arcs.front();
}

double PurePursuitSteering(const EgoState& state, const ArcLengthPath& route, double arc_m,
                           const VehicleLimits& limits) {
  if (route.empty()) return 0.0;
  const Vec2 position{state.x_m, state.y_m};
  const double speed = state.speed_mps;
  const Vec2 target = route.PointAt(arc_m + std::max(4.0, 1.2 * speed));
  const double lookahead = std::max(1e-3, Distance(target, position));
  const double alpha =
      WrapAngle(std::atan2(target.y - position.y, target.x - position.x) - state.heading_rad);
  const double steering = std::atan(2.0 * std::sin(alpha) / lookahead * limits.wheelbase_m);
  const double lateral_cap =
      speed > 1e-3
          ? std::atan(limits.max_lateral_acceleration_mps2 * limits.wheelbase_m / (speed * speed))
          : limits.max_steering_rad;
  const double cap = std::min(limits.max_steering_rad, lateral_cap);
  return std::clamp(steering, -cap, cap);
}

EgoTrajectory RolloutTrajectory(const EgoState& start, const std::vector<EgoControl>& controls,
                                double step_s, const VehicleLimits& limits, int substeps) {
  ValidateVehicleLimits(limits);
  if (!(step_s > 0.0) || !std::isfinite(step_s))
    throw std::invalid_argument("RolloutTrajectory: step_s = " + std::to_string(step_s) +
                                " must be a positive number of seconds");
  if (substeps < 1)
    throw std::invalid_argument("RolloutTrajectory: substeps = " + std::to_string(substeps) +
                                " must be >= 1");
  for (double v :
       {start.t_s, start.x_m, start.y_m, start.heading_rad, start.speed_mps, start.steering_rad})
    if (!std::isfinite(v))
      throw std::invalid_argument("RolloutTrajectory: the start state is not finite");
  EgoTrajectory trajectory;
  trajectory.step_s = step_s;
  trajectory.states.reserve(controls.size() + 1);
  trajectory.controls.reserve(controls.size());
  EgoState s = start;
  s.heading_rad = WrapAngle(s.heading_rad);
  s.speed_mps = std::clamp(s.speed_mps, limits.min_speed_mps, limits.max_speed_mps);
  s.steering_rad = std::clamp(s.steering_rad, -limits.max_steering_rad, limits.max_steering_rad);
  trajectory.states.push_back(s);
  for (const EgoControl& wanted : controls) {
    EgoControl u = wanted;
    if (!std::isfinite(u.acceleration_mps2) || !std::isfinite(u.steering_rate_radps)) u = {};
    u = Admissible(s, u, step_s, limits);
    s = Step(s, u, step_s, limits.wheelbase_m, substeps);
    // Exact bounds despite rounding.
    s.speed_mps = std::clamp(s.speed_mps, limits.min_speed_mps, limits.max_speed_mps);
    s.steering_rad = std::clamp(s.steering_rad, -limits.max_steering_rad, limits.max_steering_rad);
    trajectory.controls.push_back(u);
    trajectory.states.push_back(s);
  }
  return trajectory;
}

std::vector<std::string> CheckTrajectory(const EgoTrajectory& trajectory,
                                         const VehicleLimits& limits, double position_tolerance_m,
                                         double tolerance) {
  const auto& states = trajectory.states;
  if (states.empty()) return {"the trajectory has no state"};
  if (trajectory.controls.size() + 1 != states.size())
    return {"the trajectory has " + std::to_string(states.size()) + " states but " +
            std::to_string(trajectory.controls.size()) + " controls"};
  std::vector<std::string> problems;
  auto slack = [tolerance](double bound) { return std::max(1e-6, tolerance * std::fabs(bound)); };
  auto at = [](std::size_t k) { return "step " + std::to_string(k) + ": "; };
  for (std::size_t k = 0; k < states.size(); ++k) {
    const EgoState& s = states[k];
    bool finite = true;
    for (double v : {s.t_s, s.x_m, s.y_m, s.heading_rad, s.speed_mps, s.steering_rad})
      finite = finite && std::isfinite(v);
    if (!finite) {
      problems.push_back(at(k) + "a state value is not finite");
      continue;
    }
    if (s.speed_mps > limits.max_speed_mps + slack(limits.max_speed_mps))
      problems.push_back(at(k) + Format("speed %.6g m/s above max_speed_mps %.6g", s.speed_mps,
                                        limits.max_speed_mps));
    if (s.speed_mps < limits.min_speed_mps - slack(limits.max_speed_mps))
      problems.push_back(at(k) + Format("speed %.6g m/s below min_speed_mps %.6g", s.speed_mps,
                                        limits.min_speed_mps));
    if (std::fabs(s.steering_rad) > limits.max_steering_rad + slack(limits.max_steering_rad))
      problems.push_back(at(k) + Format("steering %.6g rad beyond max_steering_rad %.6g",
                                        s.steering_rad, limits.max_steering_rad));
    const double lateral =
        s.speed_mps * s.speed_mps * std::tan(s.steering_rad) / limits.wheelbase_m;
    if (std::fabs(lateral) >
        limits.max_lateral_acceleration_mps2 + slack(limits.max_lateral_acceleration_mps2))
      problems.push_back(at(k) + Format("lateral acceleration %.6g m/s² beyond %.6g", lateral,
                                        limits.max_lateral_acceleration_mps2));
    if (k > 0 && std::fabs(s.t_s - states[k - 1].t_s - trajectory.step_s) > 1e-9)
      problems.push_back(at(k) + Format("time step %.6g s instead of %.6g s",
                                        s.t_s - states[k - 1].t_s, trajectory.step_s));
  }
  for (std::size_t k = 0; k < trajectory.controls.size(); ++k) {
    const EgoControl& u = trajectory.controls[k];
    if (!std::isfinite(u.acceleration_mps2) || !std::isfinite(u.steering_rate_radps)) {
      problems.push_back(at(k) + "a control value is not finite");
      continue;
    }
    if (u.acceleration_mps2 > limits.max_acceleration_mps2 + slack(limits.max_acceleration_mps2))
      problems.push_back(at(k) + Format("acceleration %.6g m/s² above max_acceleration_mps2 %.6g",
                                        u.acceleration_mps2, limits.max_acceleration_mps2));
    if (u.acceleration_mps2 < limits.min_acceleration_mps2 - slack(limits.min_acceleration_mps2))
      problems.push_back(at(k) + Format("acceleration %.6g m/s² below min_acceleration_mps2 %.6g",
                                        u.acceleration_mps2, limits.min_acceleration_mps2));
    if (std::fabs(u.steering_rate_radps) >
        limits.max_steering_rate_radps + slack(limits.max_steering_rate_radps))
      problems.push_back(at(k) + Format("steering rate %.6g rad/s beyond %.6g",
                                        u.steering_rate_radps, limits.max_steering_rate_radps));
    const EgoState expected = Step(states[k], u, trajectory.step_s, limits.wheelbase_m, 8);
    const EgoState& got = states[k + 1];
    const double position_error = std::hypot(expected.x_m - got.x_m, expected.y_m - got.y_m);
    const double heading_error = WrapAngle(expected.heading_rad - got.heading_rad);
    if (position_error > position_tolerance_m || std::fabs(heading_error) > 1e-3 ||
        std::fabs(expected.speed_mps - got.speed_mps) > 1e-3 ||
        std::fabs(expected.steering_rad - got.steering_rad) > 1e-3)
      problems.push_back(at(k + 1) + Format("off the bicycle dynamics by %.3g m, %.3g rad",
                                            position_error, heading_error));
  }
  return problems;
}

OrientedBox EgoBox(const EgoState& state, double length_m, double width_m) {
  return {{state.x_m, state.y_m}, state.heading_rad, length_m, width_m};
}

}  // namespace occplan::planners
