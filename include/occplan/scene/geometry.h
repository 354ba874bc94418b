// Small 2-D geometry used throughout occplan. Metres and radians; no frame of its own (each
// caller's frame is the one the values are in).
#pragma once

#include <array>
#include <cmath>
#include <vector>

namespace occplan {

/// A 2-D point or vector [m].
struct Vec2 {
  double x = 0.0;
  double y = 0.0;

  Vec2 operator+(const Vec2& o) const { return {x + o.x, y + o.y}; }
  Vec2 operator-(const Vec2& o) const { return {x - o.x, y - o.y}; }
  Vec2 operator*(double s) const { return {x * s, y * s}; }
  bool operator==(const Vec2& o) const { return x == o.x && y == o.y; }
  bool operator!=(const Vec2& o) const { return !(*this == o); }
  double Dot(const Vec2& o) const { return x * o.x + y * o.y; }
  /// z component of the 3-D cross product.
  double Cross(const Vec2& o) const { return x * o.y - y * o.x; }
  double Norm() const { return std::hypot(x, y); }
  double SquaredNorm() const { return x * x + y * y; }
};

inline double Distance(const Vec2& a, const Vec2& b) { return (a - b).Norm(); }

/// Wraps an angle into (-pi, pi].
double WrapAngle(double angle_rad);

/// A rectangle with centre, heading (of its length axis, CCW from +x) and full extents.
struct OrientedBox {
  Vec2 center;           ///< [m]
  double heading = 0.0;  ///< [rad]
  double length = 0.0;   ///< Full extent along the heading [m].
  double width = 0.0;    ///< Full extent across the heading [m].

  /// Corners in counter-clockwise order: front-right, front-left, rear-left, rear-right.
  std::array<Vec2, 4> Corners() const;
  bool Contains(const Vec2& p) const;
};

/// True when two oriented boxes overlap (separating-axis test; touching counts as overlap).
bool BoxesOverlap(const OrientedBox& a, const OrientedBox& b);

/// Point in a simple polygon (even-odd rule); points on the boundary may go either way.
bool PointInPolygon(const Vec2& p, const std::vector<Vec2>& polygon);

/// Signed area of a polygon [m^2]; positive when counter-clockwise.
double SignedArea(const std::vector<Vec2>& polygon);

/// Distance from p to the segment ab [m].
double PointSegmentDistance(const Vec2& p, const Vec2& a, const Vec2& b);

/// Distance from p to a polyline [m] (infinite for an empty polyline).
double PointPolylineDistance(const Vec2& p, const std::vector<Vec2>& polyline);

/// Distance from p to a closed polygon [m]: 0 inside, else to its nearest edge (the last vertex
/// joins the first); infinite for an empty polygon.
double PointPolygonDistance(const Vec2& p, const std::vector<Vec2>& polygon);

/// Total length of a polyline [m].
double PolylineLength(const std::vector<Vec2>& polyline);

/// Slack [m] of the window in which an arc length followed along a path moves from one position
/// to the next (ArcLengthPath::FollowArc): behind by at most this, ahead by the distance moved
/// plus this. Larger than a step's overshoot on a tight curve, smaller than the arc between the
/// legs of a U-turn.
inline constexpr double kRouteFollowSlackM = 2.0;

/// A polyline with cumulative arc length, for interpolation by distance travelled.
class ArcLengthPath {
 public:
  ArcLengthPath() = default;
  /// Consecutive duplicate points are dropped. Needs at least two distinct points to be usable.
  explicit ArcLengthPath(std::vector<Vec2> points);

  double length() const { return s_.empty() ? 0.0 : s_.back(); }
  bool empty() const { return points_.size() < 2; }
  const std::vector<Vec2>& points() const { return points_; }
  /// Position at arc length s [m] (clamped to [0, length] and extrapolated linearly beyond).
  Vec2 PointAt(double s) const;
  /// Tangent heading at arc length s [rad].
  double HeadingAt(double s) const;
  /// Arc length of the point on the path nearest to p, and the signed lateral offset (left +).
  void Project(const Vec2& p, double* s, double* lateral) const;
  /// As Project, but only over the part of the path with arc length in [s_min, s_max] (clipped
  /// to [0, length]; a window wholly outside it gives its nearer end). A path that passes near
  /// itself, such as the two legs of a U-turn 3.6 m apart, has points far along it that are
  /// nearer than the ego's own place on it: a window around a known arc length keeps to that place.
  void ProjectWithin(const Vec2& p, double s_min, double s_max, double* s, double* lateral) const;
  /// One step of following: the arc length of p projected within slack_m behind arc_m and
  /// moved_m + slack_m ahead of it, where moved_m is how far the position moved since arc_m.
  double FollowStep(double arc_m, const Vec2& p, double moved_m, double slack_m) const;
  /// Arc length reached by following `positions` in order: the first projected within
  /// [first_min_s, first_max_s], each next one by FollowStep from the previous. 0 for no
  /// positions.
  double FollowArc(const std::vector<Vec2>& positions, double first_min_s, double first_max_s,
                   double slack_m) const;

 private:
  std::size_t SegmentAt(double s) const;
  std::vector<Vec2> points_;
  std::vector<double> s_;
};

}  // namespace occplan
