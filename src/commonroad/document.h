// The parts of a CommonRoad 2020a document that occplan reads, as plain values (still in
// CommonRoad's terms: time steps, obstacle-local shapes, lanelet references). Internal to the
// commonroad module: document.cc fills it from XML, convert.cc turns it into a Scene.
#pragma once

#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "occplan/scene/geometry.h"

namespace occplan::commonroad {

/// One shape: a rectangle, a circle or a polygon, in the frame it is given in (obstacle-local
/// for obstacle shapes, the scene frame for positions and goals).
struct Shape {
  enum class Kind { kRectangle, kCircle, kPolygon };
  Kind kind = Kind::kRectangle;
  double length = 0.0;       ///< Rectangle: full extent along `orientation` [m].
  double width = 0.0;        ///< Rectangle: full extent across it [m].
  double orientation = 0.0;  ///< Rectangle: heading of its length axis [rad].
  double radius = 0.0;       ///< Circle: radius [m].
  Vec2 center;               ///< Rectangle and circle: centre [m].
  std::vector<Vec2> points;  ///< Polygon: vertices [m].
};

/// A value given exactly or as an interval; `value` is the exact value or the interval centre.
struct Value {
  double value = 0.0;
  double start = 0.0;  ///< Interval start (= value when exact).
  double end = 0.0;    ///< Interval end (= value when exact).
};

/// One obstacle or initial state.
struct State {
  std::int64_t time_step = 0;         ///< CommonRoad time step (integer, >= 0).
  Vec2 position;                      ///< [m] (the centre of a position interval).
  std::optional<double> orientation;  ///< [rad] (interval centre); absent when not given.
  std::optional<double> velocity;     ///< Speed along the orientation [m/s]; absent when not given.
  std::string where;                  ///< "dynamicObstacle 3: state 5", for messages.
  int line = 0;                       ///< Line of the state element, for messages.
};

struct Obstacle {
  std::int64_t id = 0;
  bool is_static = false;     ///< From <staticObstacle>.
  std::string type;           ///< CommonRoad obstacle type, e.g. "car".
  std::vector<Shape> shapes;  ///< Obstacle-local; more than one for a shape group.
  std::vector<State> states;  ///< Initial state first, then the trajectory, sorted by time.
  std::string where;          ///< "dynamicObstacle 3", for messages.
  int line = 0;
};

struct Lanelet {
  std::int64_t id = 0;
  std::vector<Vec2> left;   ///< Left bound [m], in driving direction.
  std::vector<Vec2> right;  ///< Right bound [m], in driving direction.
  std::optional<std::int64_t> adjacent_left;
  std::optional<std::int64_t> adjacent_right;
  std::vector<std::string> types;           ///< laneletType values.
  std::vector<std::int64_t> traffic_signs;  ///< trafficSignRef ids.
  std::string where;
  int line = 0;
};

struct GoalState {
  std::optional<Value> time;           ///< Time steps.
  std::optional<Value> orientation;    ///< [rad]
  std::optional<Value> velocity;       ///< [m/s]
  bool has_position = false;           ///< A <position> element was given.
  std::optional<Vec2> point;           ///< <position><point>.
  std::vector<Shape> shapes;           ///< Scene-frame goal shapes.
  std::vector<std::int64_t> lanelets;  ///< <position><lanelet ref>.
  std::string where;
  int line = 0;
};

struct PlanningProblem {
  std::int64_t id = 0;
  State initial;
  std::vector<GoalState> goals;
  std::string where;
  int line = 0;
};

struct Document {
  std::string benchmark_id;         ///< benchmarkID attribute; may be empty.
  double time_step_s = 0.1;         ///< timeStepSize attribute [s].
  std::vector<Lanelet> lanelets;    ///< File order.
  std::vector<Obstacle> obstacles;  ///< File order, static and dynamic interleaved as given.
  std::vector<PlanningProblem> problems;
  std::map<std::int64_t, double> speed_limit_signs;  ///< trafficSign id -> max speed [m/s].
};

/// Builds "source:line: " prefixes and throws CommonRoadError.
class Reporter {
 public:
  Reporter(const std::string& source, const std::string& text);
  /// Line (1-based) of a byte offset into the text; 0 when unknown.
  int LineOf(std::ptrdiff_t offset) const;
  [[noreturn]] void Fail(int line, const std::string& where, const std::string& message) const;

 private:
  std::string source_;
  std::vector<std::size_t> line_starts_;
};

/// The shape as a scene-frame polygon: a rectangle's four corners, a circle's inscribed 16-gon
/// (vertices on the circle), a polygon's vertices as given.
std::vector<Vec2> ShapePolygon(const Shape& shape);

/// Area-weighted centroid of polygons (the mean of all vertices when their total area is 0).
Vec2 PolygonsCentroid(const std::vector<std::vector<Vec2>>& polygons);

/// Parses the XML text; throws CommonRoadError naming source, line, element and problem.
/// Maximum-speed traffic signs are read only when `read_speed_limits` is true.
Document ReadDocument(const std::string& text, const Reporter& reporter, bool read_speed_limits);

}  // namespace occplan::commonroad
