// The Scene: occplan's immutable description of one traffic situation.
//
// Every scene source (the procedural generator, scenario YAML files, WOMD, CommonRoad) produces
// this one type, and everything downstream (occlusion, anchors, prediction, planning, pictures)
// reads only it. Frames and units, unless a field says otherwise:
//   - positions in metres in the scene frame (x east/forward, y north/left, right-handed);
//   - headings in radians, counter-clockwise from +x, in (-pi, pi];
//   - velocities in metres per second in the scene frame;
//   - time in seconds; states are sampled at 10 Hz like WOMD (91 steps, current index 10).
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "occplan/scene/geometry.h"

namespace occplan {

/// Traffic participant classes. The integer values are stable (they are written to files).
enum class AgentType : int { kVehicle = 1, kPedestrian = 2, kCyclist = 3, kOther = 4 };

/// Lower-case name of an agent type ("vehicle", "pedestrian", "cyclist", "other").
const char* AgentTypeName(AgentType type);
/// Parses a name written by AgentTypeName; throws std::invalid_argument naming the bad value.
AgentType ParseAgentType(const std::string& name);

/// One sample of a track. When `valid` is false the other fields carry no information.
struct AgentState {
  double x = 0.0;        ///< Box centre x [m], scene frame.
  double y = 0.0;        ///< Box centre y [m], scene frame.
  double heading = 0.0;  ///< Box heading [rad], CCW from +x.
  double vx = 0.0;       ///< Velocity x [m/s], scene frame.
  double vy = 0.0;       ///< Velocity y [m/s], scene frame.
  double length = 0.0;   ///< Box extent along the heading [m], > 0 when valid.
  double width = 0.0;    ///< Box extent across the heading [m], > 0 when valid.
  bool valid = false;    ///< Whether the agent was tracked at this step.

  Vec2 position() const { return {x, y}; }
  OrientedBox box() const { return {{x, y}, heading, length, width}; }
  bool operator==(const AgentState& o) const;
};

/// One agent's states over the scene's time steps (one state per step, invalid where absent).
struct Track {
  std::int64_t id = 0;                   ///< Unique within the scene.
  AgentType type = AgentType::kVehicle;  ///< The agent's class.
  std::vector<AgentState> states;        ///< One per time step, index-aligned with timestamps.

  bool operator==(const Track& o) const;
};

/// Map element kinds. Integer values are stable.
enum class MapFeatureType : int {
  kLaneCenter = 1,      ///< Lane centreline, polyline in driving direction; has a speed limit.
  kRoadEdge = 2,        ///< Boundary of the drivable surface, polyline.
  kRoadLine = 3,        ///< Painted line (lane divider, centre line), polyline.
  kCrosswalk = 4,       ///< Pedestrian crossing, closed polygon.
  kStaticObstacle = 5,  ///< Building, wall or other fixed occluder, closed polygon.
  kStopSign = 6,        ///< Stop sign, a single point.
  kSpeedBump = 7,       ///< Speed bump, closed polygon.
  kDriveway = 8,        ///< Driveway, closed polygon.
  kSidewalk = 9,        ///< Walkable surface next to the road, closed polygon.
  kParkingSpace = 10,   ///< One marked parking space, closed polygon.
};

const char* MapFeatureTypeName(MapFeatureType type);
MapFeatureType ParseMapFeatureType(const std::string& name);
/// True for types whose points form a closed polygon (the last point joins the first).
bool IsPolygonType(MapFeatureType type);

/// One map element: a polyline, a polygon, or a point, by type.
struct MapFeature {
  std::int64_t id = 0;                      ///< Unique among the scene's map features.
  MapFeatureType type = MapFeatureType::kLaneCenter;
  /// Vertices [m], scene frame: at least 3 for polygon types, at least 1 otherwise (real maps
  /// hold one-point lanes and lines, so consumers must not assume a polyline has a segment).
  std::vector<Vec2> points;
  double speed_limit_mps = 0.0;             ///< Lanes only: speed limit [m/s]; 0 = unknown.

  bool operator==(const MapFeature& o) const;
};

/// Where the ego should go.
struct PlanningGoal {
  Vec2 position;                    ///< Goal point [m], scene frame.
  double tolerance_m = 2.0;         ///< Reached when the ego centre is within this distance [m].
  double desired_speed_mps = 8.0;   ///< Cruise speed the ego aims for [m/s].
  std::vector<Vec2> route;          ///< Reference path from start to goal [m]; may be empty.

  // Optional refinements (CommonRoad goal regions). The defaults leave a point goal unchanged.

  /// Goal regions [m], scene frame: simple polygons (the last vertex joins the first), at least
  /// three vertices each. When non-empty the goal is reached with the ego centre inside any of
  /// them; `position` is then their centroid and `tolerance_m` the radius of the disc about it
  /// that encloses every vertex. Empty: the goal is the disc (position, tolerance_m).
  std::vector<std::vector<Vec2>> regions;
  /// False for a goal that constrains no position (a CommonRoad goal with a time window only):
  /// every place reaches it, and `position`/`tolerance_m` are informative only (the ego's start
  /// and the default tolerance), not a target.
  bool has_position_goal = true;
  /// Closed window [start, end] of scene time [s] (the clock of SceneData::timestamps_s) in
  /// which the goal must be reached; start <= end. Absent: any time.
  std::optional<std::pair<double, double>> time_window_s;
  /// Closed range [start, end] of ego headings [rad], CCW from +x, start <= end; the bounds are
  /// as given by the source (not wrapped, so a range may extend beyond pi). Absent: any heading.
  std::optional<std::pair<double, double>> orientation_range_rad;
  /// Closed range [start, end] of ego speeds [m/s], start <= end. Absent: any speed.
  std::optional<std::pair<double, double>> speed_range_mps;

  bool operator==(const PlanningGoal& o) const;
};

/// Thrown for a scene that breaks a documented rule; the message names track, step and value.
class InvalidSceneError : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

/// The data a Scene is built from. Fill it, then construct a Scene (which validates it).
struct SceneData {
  std::string scenario_id;               ///< Free-form identifier, e.g. "gen-straight-42".
  std::vector<double> timestamps_s;      ///< Time of each step [s], strictly increasing.
  int current_index = 10;                ///< Index of "now" in timestamps_s.
  int sdc_index = 0;                     ///< Index into tracks of the ego (self-driving car).
  std::vector<Track> tracks;             ///< All agents, the ego included.
  std::vector<MapFeature> map_features;  ///< Static map.
  std::optional<PlanningGoal> goal;      ///< The ego's planning goal, when known.
  std::vector<int> tracks_to_predict;    ///< Indices into tracks (WOMD's tracks_to_predict).
  std::vector<std::int64_t> objects_of_interest;  ///< Track ids (WOMD's objects_of_interest).

  bool operator==(const SceneData& o) const;
};

/// Immutable, validated scene. Cheap to copy (shares its data).
class Scene {
 public:
  /// Validates `data` and takes it over; throws InvalidSceneError on the first broken rule.
  explicit Scene(SceneData data);

  /// Checks every rule of the scene model; throws InvalidSceneError naming what is wrong:
  /// non-empty id-unique tracks with one state per timestamp, finite values, positive box
  /// sizes on valid states, strictly increasing time, indices in range, the ego valid at the
  /// current step, map features with finite points and enough of them for their type, goal
  /// regions of three or more finite points and goal ranges finite with start <= end.
  static void Validate(const SceneData& data);

  const SceneData& data() const { return *data_; }
  const std::string& scenario_id() const { return data_->scenario_id; }
  const std::vector<double>& timestamps_s() const { return data_->timestamps_s; }
  int num_steps() const { return static_cast<int>(data_->timestamps_s.size()); }
  int current_index() const { return data_->current_index; }
  int sdc_index() const { return data_->sdc_index; }
  const std::vector<Track>& tracks() const { return data_->tracks; }
  const Track& track(int index) const { return data_->tracks.at(index); }
  const Track& ego() const { return data_->tracks[data_->sdc_index]; }
  const std::vector<MapFeature>& map_features() const { return data_->map_features; }
  const std::optional<PlanningGoal>& goal() const { return data_->goal; }

  bool operator==(const Scene& o) const { return *data_ == *o.data_; }

 private:
  std::shared_ptr<const SceneData> data_;
};

/// Arc length [m] of the ego's current place on `route`, followed along its valid states from
/// the first step to the current one (ArcLengthPath::FollowArc, kRouteFollowSlackM): a route
/// whose later leg passes nearer than the ego's own lane (a parking aisle's way back, 3.6 m
/// away) is not taken for its place. 0 for an empty route.
double EgoArcOnRoute(const Scene& scene, const ArcLengthPath& route);

/// WOMD's layout: 91 steps at 0.1 s, current index 10 (1.1 s of history, 8 s of future).
inline constexpr int kWomdNumSteps = 91;
inline constexpr int kWomdCurrentIndex = 10;
inline constexpr double kWomdStepSeconds = 0.1;
/// Timestamps 0, 0.1, ..., (n-1)*0.1 s.
std::vector<double> UniformTimestamps(int num_steps, double step_s = kWomdStepSeconds);

}  // namespace occplan
