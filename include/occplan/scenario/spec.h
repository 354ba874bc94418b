// ScenarioSpec: a traffic situation described by its road layout and agent behaviours, rather
// than by sampled states. Hand-written scenario files (scenarios/*.yaml) and the procedural
// generator both produce a ScenarioSpec; CompileScenario() simulates the behaviours (IDM car
// following, stops, walks, crossings) into a Scene of 91 steps at 10 Hz. Compilation is
// deterministic: the same spec always gives a byte-identical Scene.
//
// Frame: the scene frame (metres, radians CCW from +x). Each layout documents where its origin
// lies (docs/scenario-format.md): the centre of the road / junction / lot.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "occplan/scene/geometry.h"
#include "occplan/scene/scene.h"

namespace occplan {

/// Road layouts the compiler knows how to build.
enum class LayoutKind : int { kStraight = 1, kTJunction = 2, kIntersection = 3, kParkingLot = 4 };
const char* LayoutKindName(LayoutKind kind);  ///< "straight", "t-junction", "intersection", "parking-lot"
LayoutKind ParseLayoutKind(const std::string& name);  ///< Throws std::invalid_argument.

/// Geometry of the road layout. Every length in metres.
struct LayoutSpec {
  LayoutKind kind = LayoutKind::kStraight;   ///< Which layout.
  int lanes_per_direction = 1;               ///< Driving lanes each way (1..4).
  double lane_width_m = 3.5;                 ///< Width of one driving lane.
  bool parking_lanes = true;                 ///< A parking lane along each outer kerb.
  double parking_lane_width_m = 2.4;         ///< Width of a parking lane.
  double sidewalk_width_m = 2.5;             ///< Sidewalk between kerb and buildings.
  double arm_length_m = 70.0;                ///< Straight: half the road length; junctions: length of each arm from the centre.
  double speed_limit_mps = 13.9;             ///< Lane speed limit (50 km/h).
  bool buildings = true;                     ///< Buildings along the roads / at the corners.
  double building_setback_m = 0.5;           ///< Gap between sidewalk and building.
  double building_depth_m = 12.0;            ///< Building extent away from the road.
  bool crosswalks = true;                    ///< Crosswalks at junction arms (straight: one at x = 0).
  // Parking lot only.
  int parking_rows = 4;                      ///< Rows of spaces (pairs face each other across an aisle).
  int spaces_per_row = 10;                   ///< Spaces along each row.
  double space_width_m = 2.6;                ///< Space extent along the row.
  double space_length_m = 5.2;               ///< Space extent across the row.
  double aisle_width_m = 7.0;                ///< Driving aisle between two rows.

  bool operator==(const LayoutSpec& o) const;
};

/// A fixed rectangular obstacle (wall, hedge, container, construction site) that always occludes.
struct ObstacleSpec {
  std::string name;            ///< For error messages and pictures.
  OrientedBox box;             ///< Footprint [m, rad].
  bool operator==(const ObstacleSpec& o) const;
};

/// What an agent does over the scene's 9.1 s.
enum class BehaviorKind : int {
  kParked = 1,      ///< Stands still at `pose` for the whole scene.
  kDriveRoute = 2,  ///< Drives along `route` from `start_s` at `speed_mps`, IDM car following.
  kWalkPath = 3,    ///< Walks `path` at `speed_mps`, starting at `start_time_s`.
};
const char* BehaviorKindName(BehaviorKind kind);  ///< "parked", "drive", "walk"
BehaviorKind ParseBehaviorKind(const std::string& name);

/// Intelligent Driver Model parameters (Treiber et al. 2000).
struct IdmParams {
  double time_headway_s = 1.5;         ///< Desired time gap T [s].
  double min_gap_m = 2.0;              ///< Jam distance s0 [m].
  double max_accel_mps2 = 1.5;         ///< Maximum acceleration a [m/s^2].
  double comfort_decel_mps2 = 2.0;     ///< Comfortable deceleration b [m/s^2].
  double exponent = 4.0;               ///< Acceleration exponent delta.
  bool operator==(const IdmParams& o) const;
};

/// A path given either as named lanes of the layout or as explicit points.
struct RouteSpec {
  std::vector<std::string> lanes;  ///< Lane names in driving order (e.g. "east_1", "turn_east_north").
  std::vector<Vec2> points;        ///< Explicit polyline [m]; used when `lanes` is empty.
  bool operator==(const RouteSpec& o) const;
};

/// A pause in a drive or walk.
struct StopSpec {
  double at_s = 0.0;         ///< Arc length along the route/path where the agent stops [m].
  double duration_s = 0.0;   ///< How long it stands before going on [s]; infinite = stays.
  bool operator==(const StopSpec& o) const;
};

/// One non-ego agent.
struct AgentSpec {
  std::int64_t id = 0;                   ///< Unique in the scenario (the ego's id included).
  AgentType type = AgentType::kVehicle;  ///< Class.
  double length_m = 4.5;                 ///< Box length [m].
  double width_m = 1.9;                  ///< Box width [m].
  BehaviorKind behavior = BehaviorKind::kParked;
  OrientedBox pose;                      ///< Parked: the fixed pose (length/width ignored; see above).
  RouteSpec route;                       ///< Drive: lanes or points; walk: points.
  double start_s = 0.0;                  ///< Drive/walk: arc length at step 0 [m].
  double speed_mps = 0.0;                ///< Drive: desired speed; walk: walking speed [m/s].
  double start_time_s = 0.0;             ///< Walk/drive: stands still at start_s until this time [s].
  std::vector<StopSpec> stops;           ///< Drive/walk: pauses, in increasing at_s.
  IdmParams idm;                         ///< Drive only.
  bool operator==(const AgentSpec& o) const;
};

/// The ego vehicle's start and mission.
struct EgoSpec {
  std::int64_t id = 0;        ///< Track id of the ego.
  double length_m = 4.8;      ///< Box length [m].
  double width_m = 2.0;       ///< Box width [m].
  RouteSpec route;            ///< The ego's route; its logged motion follows it with IDM.
  double start_s = 0.0;       ///< Arc length of the ego at step 0 [m].
  double speed_mps = 8.0;     ///< Desired (and initial) speed [m/s].
  double goal_s = -1.0;       ///< Arc length of the goal along the route [m]; < 0: route end.
  double goal_tolerance_m = 2.0;  ///< Goal radius [m].
  std::vector<StopSpec> stops;    ///< Pauses of the logged ego (e.g. at a stop line).
  bool operator==(const EgoSpec& o) const;
};

/// What a closed-loop scenario test must show. Evaluated by the simulation module.
struct ExpectationsSpec {
  bool no_collision = true;                 ///< The ego must not touch any agent.
  double min_progress_m = 0.0;              ///< Minimum distance travelled along the route [m].
  std::optional<double> max_time_to_goal_s; ///< Reach the goal within this time, if set.
  std::optional<double> min_clearance_m;    ///< Minimum distance to every agent, if set.
  std::vector<std::string> predictors;      ///< Predictors the expectations apply to (empty: all).
  bool operator==(const ExpectationsSpec& o) const;
};

/// A whole hand-written or generated situation.
struct ScenarioSpec {
  std::string name;                         ///< Becomes the Scene's scenario_id.
  std::string description;                  ///< One or two sentences for people.
  LayoutSpec layout;
  std::vector<ObstacleSpec> obstacles;
  EgoSpec ego;
  std::vector<AgentSpec> agents;
  std::optional<ExpectationsSpec> expectations;
  bool operator==(const ScenarioSpec& o) const;
};

/// Thrown when a spec cannot be compiled; the message names the agent/lane/field.
class InvalidScenarioError : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

}  // namespace occplan
