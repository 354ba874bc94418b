// Names and equality of the ScenarioSpec types.
#include "occplan/scenario/spec.h"

#include <cmath>
#include <string>

namespace occplan {
namespace {

struct KindName {
  int value;
  const char* name;
};

constexpr KindName kLayoutKindNames[] = {
    {1, "straight"}, {2, "t-junction"}, {3, "intersection"}, {4, "parking-lot"}};
constexpr KindName kBehaviorKindNames[] = {{1, "parked"}, {2, "drive"}, {3, "walk"}};

template <std::size_t N>
const char* NameOf(const KindName (&table)[N], int value) {
  for (const auto& entry : table)
    if (entry.value == value) return entry.name;
  return "invalid";
}

template <std::size_t N>
int ValueOf(const KindName (&table)[N], const std::string& name, const char* what) {
  for (const auto& entry : table)
    if (name == entry.name) return entry.value;
  std::string known;
  for (const auto& entry : table) known += std::string(known.empty() ? "" : ", ") + entry.name;
  throw std::invalid_argument("unknown " + std::string(what) + " '" + name + "' (known: " + known +
                              ")");
}

// Equality that treats two NaNs as equal, so a spec always equals its copy.
bool Same(double a, double b) {
  return a == b || (std::isnan(a) && std::isnan(b));
}
bool Same(const Vec2& a, const Vec2& b) {
  return Same(a.x, b.x) && Same(a.y, b.y);
}
bool Same(const OrientedBox& a, const OrientedBox& b) {
  return Same(a.center, b.center) && Same(a.heading, b.heading) && Same(a.length, b.length) &&
         Same(a.width, b.width);
}
bool Same(const std::vector<Vec2>& a, const std::vector<Vec2>& b) {
  if (a.size() != b.size()) return false;
  for (std::size_t i = 0; i < a.size(); ++i)
    if (!Same(a[i], b[i])) return false;
  return true;
}
bool Same(const std::optional<double>& a, const std::optional<double>& b) {
  if (a.has_value() != b.has_value()) return false;
  return !a.has_value() || Same(*a, *b);
}

}  // namespace

const char* LayoutKindName(LayoutKind kind) {
  return NameOf(kLayoutKindNames, static_cast<int>(kind));
}
LayoutKind ParseLayoutKind(const std::string& name) {
  return static_cast<LayoutKind>(ValueOf(kLayoutKindNames, name, "layout kind"));
}
const char* BehaviorKindName(BehaviorKind kind) {
  return NameOf(kBehaviorKindNames, static_cast<int>(kind));
}
BehaviorKind ParseBehaviorKind(const std::string& name) {
  return static_cast<BehaviorKind>(ValueOf(kBehaviorKindNames, name, "behavior kind"));
}

bool LayoutSpec::operator==(const LayoutSpec& o) const {
  return kind == o.kind && lanes_per_direction == o.lanes_per_direction &&
         Same(lane_width_m, o.lane_width_m) && parking_lanes == o.parking_lanes &&
         Same(parking_lane_width_m, o.parking_lane_width_m) &&
         Same(sidewalk_width_m, o.sidewalk_width_m) && Same(arm_length_m, o.arm_length_m) &&
         Same(speed_limit_mps, o.speed_limit_mps) && buildings == o.buildings &&
         Same(building_setback_m, o.building_setback_m) &&
         Same(building_depth_m, o.building_depth_m) && crosswalks == o.crosswalks &&
         parking_rows == o.parking_rows && spaces_per_row == o.spaces_per_row &&
         Same(space_width_m, o.space_width_m) && Same(space_length_m, o.space_length_m) &&
         Same(aisle_width_m, o.aisle_width_m);
}

bool ObstacleSpec::operator==(const ObstacleSpec& o) const {
  return name == o.name && Same(box, o.box);
}

bool IdmParams::operator==(const IdmParams& o) const {
  return Same(time_headway_s, o.time_headway_s) && Same(min_gap_m, o.min_gap_m) &&
         Same(max_accel_mps2, o.max_accel_mps2) && Same(comfort_decel_mps2, o.comfort_decel_mps2) &&
         Same(exponent, o.exponent);
}

bool RouteSpec::operator==(const RouteSpec& o) const {
  return lanes == o.lanes && Same(points, o.points);
}

bool StopSpec::operator==(const StopSpec& o) const {
  return Same(at_s, o.at_s) && Same(duration_s, o.duration_s);
}

bool AgentSpec::operator==(const AgentSpec& o) const {
  return id == o.id && type == o.type && Same(length_m, o.length_m) && Same(width_m, o.width_m) &&
         behavior == o.behavior && Same(pose, o.pose) && route == o.route &&
         Same(start_s, o.start_s) && Same(speed_mps, o.speed_mps) &&
         Same(start_time_s, o.start_time_s) && stops == o.stops && idm == o.idm;
}

bool EgoSpec::operator==(const EgoSpec& o) const {
  return id == o.id && Same(length_m, o.length_m) && Same(width_m, o.width_m) && route == o.route &&
         Same(start_s, o.start_s) && Same(speed_mps, o.speed_mps) && Same(goal_s, o.goal_s) &&
         Same(goal_tolerance_m, o.goal_tolerance_m) && stops == o.stops;
}

bool ExpectationsSpec::operator==(const ExpectationsSpec& o) const {
  return no_collision == o.no_collision && Same(min_progress_m, o.min_progress_m) &&
         Same(max_time_to_goal_s, o.max_time_to_goal_s) &&
         Same(min_clearance_m, o.min_clearance_m) && predictors == o.predictors;
}

bool ScenarioSpec::operator==(const ScenarioSpec& o) const {
  return name == o.name && description == o.description && layout == o.layout &&
         obstacles == o.obstacles && ego == o.ego && agents == o.agents &&
         expectations == o.expectations;
}

}  // namespace occplan
