// Reactive agents: logged paths on clocks that may run slow, braked by the IDM.
#include "occplan/sim/reactive_agents.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "occplan/perception/observation.h"

namespace occplan::sim {
namespace {

constexpr double kInfinity = std::numeric_limits<double>::infinity();
/// Below this logged speed [m/s] an agent is standing in its log: its clock runs on (its
/// position does not change), so that a logged wait is not lengthened.
constexpr double kStandingSpeedMps = 0.05;
/// IDM's acceleration exponent (Treiber et al.).
constexpr double kIdmExponent = 4.0;

double Speed(const AgentState& s) {
  return std::hypot(s.vx, s.vy);
}

/// The logged state of `track` at fractional step `clock`: linear between the two logged
/// steps around it (heading along the shorter arc), the nearer one where only one is valid,
/// invalid past the log's end.
AgentState LoggedAt(const Track& track, double clock) {
  const int last = static_cast<int>(track.states.size()) - 1;
  if (clock > last + 1e-9 || clock < 0.0) return AgentState{};
  const int k = std::min(last, static_cast<int>(std::floor(clock + 1e-9)));
  const double f = clock - k;
  if (f < 1e-9 || k == last) return track.states[k];
  const AgentState& a = track.states[k];
  const AgentState& b = track.states[k + 1];
  if (!a.valid || !b.valid) return f < 0.5 ? a : b;
  AgentState s = a;
  s.x = a.x + f * (b.x - a.x);
  s.y = a.y + f * (b.y - a.y);
  s.heading = WrapAngle(a.heading + f * WrapAngle(b.heading - a.heading));
  s.vx = a.vx + f * (b.vx - a.vx);
  s.vy = a.vy + f * (b.vy - a.vy);
  s.length = a.length + f * (b.length - a.length);
  s.width = a.width + f * (b.width - a.width);
  return s;
}

/// Scales a state's velocity to `speed` [m/s] along its own direction (its heading when it has
/// none).
AgentState WithSpeed(AgentState s, double speed) {
  const double v = Speed(s);
  if (v > 1e-9) {
    s.vx *= speed / v;
    s.vy *= speed / v;
  } else {
    s.vx = speed * std::cos(s.heading);
    s.vy = speed * std::sin(s.heading);
  }
  return s;
}

const IdmParameters& ParametersOf(const ReactiveAgentOptions& options, AgentType type) {
  switch (type) {
    case AgentType::kPedestrian:
      return options.pedestrian;
    case AgentType::kCyclist:
      return options.cyclist;
    default:
      return options.vehicle;
  }
}

void ValidateIdm(const IdmParameters& p, const std::string& name) {
  const auto check = [&name](double value, const char* field) {
    if (!(value > 0.0) || !std::isfinite(value))
      throw std::invalid_argument("ReactiveAgentOptions." + name + "." + field + " = " +
                                  std::to_string(value) + ": must be > 0 and finite");
  };
  check(p.time_headway_s, "time_headway_s");
  check(p.min_gap_m, "min_gap_m");
  check(p.max_acceleration_mps2, "max_acceleration_mps2");
  check(p.comfortable_deceleration_mps2, "comfortable_deceleration_mps2");
  check(p.max_deceleration_mps2, "max_deceleration_mps2");
}

/// What blocks an agent's way: the centre travel left before its box would touch it [m], and
/// its speed along the agent's heading [m/s].
struct Blocker {
  double gap_m = kInfinity;
  double speed_mps = 0.0;
};

}  // namespace

std::string AgentBehaviourName(AgentBehaviour behaviour) {
  return behaviour == AgentBehaviour::kReactive ? "reactive" : "replay";
}

AgentBehaviour AgentBehaviourFromName(const std::string& name) {
  if (name == "replay") return AgentBehaviour::kReplay;
  if (name == "reactive") return AgentBehaviour::kReactive;
  throw std::invalid_argument("agent behaviour '" + name + "' is unknown (use replay or reactive)");
}

void ValidateReactiveAgentOptions(const ReactiveAgentOptions& options) {
  ValidateIdm(options.vehicle, "vehicle");
  ValidateIdm(options.cyclist, "cyclist");
  ValidateIdm(options.pedestrian, "pedestrian");
  if (!(options.lookahead_s > 0.0) || !std::isfinite(options.lookahead_s))
    throw std::invalid_argument("ReactiveAgentOptions.lookahead_s = " +
                                std::to_string(options.lookahead_s) + ": must be > 0 and finite");
  if (!(options.delayed_after_s > 0.0) || !std::isfinite(options.delayed_after_s))
    throw std::invalid_argument(
        "ReactiveAgentOptions.delayed_after_s = " + std::to_string(options.delayed_after_s) +
        ": must be > 0 and finite");
}

ReactiveAgents::ReactiveAgents(const Scene& scene, ReactiveAgentOptions options)
    : scene_(scene), options_(std::move(options)) {
  ValidateReactiveAgentOptions(options_);
  const std::vector<double>& t = scene.timestamps_s();
  if (t.size() < 2)
    throw std::invalid_argument("ReactiveAgents: scene '" + scene.scenario_id() +
                                "' has fewer than two steps");
  step_s_ = t[1] - t[0];
  step_ = scene.current_index();
  const std::size_t n = scene.tracks().size();
  clock_.assign(n, static_cast<double>(step_));
  speed_.resize(n);
  now_.resize(n);
  driven_.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    const Track& track = scene.tracks()[i];
    now_[i] = track.states[step_];
    speed_[i] = Speed(now_[i]);
    driven_[i].assign(track.states.begin(), track.states.begin() + step_ + 1);
  }
}

double ReactiveAgents::DelayS(int index) const {
  return (step_ - clock_[index]) * step_s_;
}

void ReactiveAgents::Advance(const OrientedBox& ego_box, const Vec2& ego_velocity) {
  if (step_ + 1 >= scene_.num_steps())
    throw std::out_of_range("ReactiveAgents::Advance: scene '" + scene_.scenario_id() +
                            "' has no step after " + std::to_string(step_));
  const std::vector<Track>& tracks = scene_.tracks();
  const int n = static_cast<int>(tracks.size());
  const int sdc = scene_.sdc_index();
  const int lookahead_steps =
      std::max(1, static_cast<int>(std::lround(options_.lookahead_s / step_s_)));
  const std::array<Vec2, 4> corners = ego_box.Corners();
  const std::array<Vec2, 5> ego_points = {ego_box.center, corners[0], corners[1], corners[2],
                                          corners[3]};
  std::vector<const std::vector<Vec2>*> obstacles;
  for (const MapFeature& f : scene_.map_features())
    if (f.type == MapFeatureType::kStaticObstacle && f.points.size() >= 3)
      obstacles.push_back(&f.points);
  // The agents that are off their log now: obstacles to the others.
  std::vector<int> delayed;
  for (int m = 0; m < n; ++m)
    if (m != sdc && now_[m].valid && DelayS(m) > options_.delayed_after_s) delayed.push_back(m);

  // Whether agent i can see the ego: its centre to the ego's centre or a corner, past the
  // static obstacles and the other vehicles.
  const auto sees_ego = [&](int i) {
    if (!options_.yield_only_when_seen) return true;
    std::vector<OrientedBox> boxes;
    for (int m = 0; m < n; ++m)
      if (m != sdc && m != i && now_[m].valid && tracks[m].type == AgentType::kVehicle)
        boxes.push_back(now_[m].box());
    for (const Vec2& point : ego_points)
      if (SightLineClear(now_[i].position(), point, boxes, obstacles)) return true;
    return false;
  };

  std::vector<double> clock(n);
  std::vector<double> speed(n);
  std::vector<AgentState> next(n);
  for (int i = 0; i < n; ++i) {
    const Track& track = tracks[i];
    const AgentState& here = now_[i];
    const double tau = clock_[i];
    const bool on_log = std::fabs(tau - step_) < 1e-9;
    if (i == sdc || !here.valid) {
      // Not on the road now: its clock runs on, and it appears when its log has it.
      clock[i] = tau + 1.0;
      next[i] = LoggedAt(track, clock[i]);
      speed[i] = Speed(next[i]);
      continue;
    }
    // The way ahead: the logged boxes from the clock on, with the centre travel to each.
    Blocker blocker;
    const Vec2 heading{std::cos(here.heading), std::sin(here.heading)};
    const auto consider = [&](const OrientedBox& box, double blocker_speed, bool is_ego) {
      if (BoxesOverlap(here.box(), box) && !is_ego) return;  // Logged overlap: not a blocker.
      double travelled = 0.0;
      Vec2 previous = here.position();
      const int first = static_cast<int>(std::floor(tau + 1e-9)) + 1;
      const int last =
          std::min(first - 1 + lookahead_steps, static_cast<int>(track.states.size()) - 1);
      for (int j = first; j <= last; ++j) {
        const AgentState& s = track.states[j];
        if (!s.valid) break;
        if (travelled >= blocker.gap_m) return;
        if (BoxesOverlap(s.box(), box)) {
          if (is_ego && !sees_ego(i)) return;
          blocker.gap_m = travelled;
          blocker.speed_mps = blocker_speed;
          return;
        }
        travelled += Distance(previous, s.position());
        previous = s.position();
      }
    };
    consider(ego_box, std::max(0.0, ego_velocity.Dot(heading)), true);
    for (int m : delayed) {
      if (m == i) continue;
      const Vec2 v{now_[m].vx, now_[m].vy};
      consider(now_[m].box(), std::max(0.0, v.Dot(heading)), false);
    }

    const double logged_speed = Speed(LoggedAt(track, tau));
    if (!std::isfinite(blocker.gap_m) && on_log) {
      // Nothing in its way and on its log: the log, exactly.
      clock[i] = tau + 1.0;
      next[i] = track.states[step_ + 1];
      speed[i] = Speed(next[i]);
      continue;
    }
    const IdmParameters& p = ParametersOf(options_, track.type);
    const double v = speed_[i];
    double acceleration = p.max_acceleration_mps2;  // Catching up with its logged speed.
    if (std::isfinite(blocker.gap_m)) {
      const double desired = std::max(logged_speed, 0.1);
      const double wanted_gap =
          p.min_gap_m + std::max(0.0, v * p.time_headway_s +
                                          v * (v - blocker.speed_mps) /
                                              (2.0 * std::sqrt(p.max_acceleration_mps2 *
                                                               p.comfortable_deceleration_mps2)));
      const double gap = std::max(blocker.gap_m, 1e-2);
      acceleration = p.max_acceleration_mps2 * (1.0 - std::pow(v / desired, kIdmExponent) -
                                                (wanted_gap / gap) * (wanted_gap / gap));
      acceleration = std::max(acceleration, -p.max_deceleration_mps2);
    }
    const double new_speed = std::clamp(v + acceleration * step_s_, 0.0, logged_speed);
    const double rate =
        logged_speed > kStandingSpeedMps ? std::min(1.0, new_speed / logged_speed) : 1.0;
    clock[i] = tau + rate;
    const AgentState at = LoggedAt(track, clock[i]);
    speed[i] = logged_speed > kStandingSpeedMps ? new_speed : Speed(at);
    next[i] = at.valid ? WithSpeed(at, speed[i]) : at;
  }
  clock_ = std::move(clock);
  speed_ = std::move(speed);
  now_ = std::move(next);
  ++step_;
  for (int i = 0; i < n; ++i) {
    if (i == sdc) continue;
    driven_[i].push_back(now_[i]);
    max_delay_s_ = std::max(max_delay_s_, DelayS(i));
  }
}

std::vector<Track> ReactiveAgents::TracksNow() const {
  std::vector<Track> tracks = scene_.tracks();
  const int steps = scene_.num_steps();
  for (int i = 0; i < static_cast<int>(tracks.size()); ++i) {
    if (i == scene_.sdc_index()) continue;
    std::vector<AgentState>& states = tracks[i].states;
    for (int k = 0; k < steps; ++k)
      states[k] =
          k <= step_ ? driven_[i][k] : LoggedAt(scene_.tracks()[i], clock_[i] + (k - step_));
  }
  return tracks;
}

Scene ReactiveAgents::SceneNow() const {
  SceneData data = scene_.data();
  data.tracks = TracksNow();
  data.current_index = step_;
  return Scene(std::move(data));
}

}  // namespace occplan::sim
