#include "occlusion_geometry.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace occplan::perception_internal {
namespace {

constexpr double kTwoPi = 2.0 * M_PI;
/// Angle added on both sides of a bearing interval before pruning [rad]: far below any angle
/// that matters, far above the rounding error of atan2.
constexpr double kBearingPad = 1e-9;
/// Distance taken off a shape's distance bound before pruning [m], for the same reason.
constexpr double kDistancePad = 1e-9;
/// Largest angle one far-boundary chord of a shadow spans [rad].
constexpr double kMaxFarChordAngle = M_PI / 8.0;

double Orientation(const Vec2& a, const Vec2& b, const Vec2& c) {
  return (b - a).Cross(c - a);
}

/// c lies within the bounding box of segment ab (used when c is collinear with ab).
bool WithinSegmentBounds(const Vec2& a, const Vec2& b, const Vec2& c) {
  return std::min(a.x, b.x) <= c.x && c.x <= std::max(a.x, b.x) && std::min(a.y, b.y) <= c.y &&
         c.y <= std::max(a.y, b.y);
}

/// Closed segments ab and cd share at least one point.
bool SegmentsTouch(const Vec2& a, const Vec2& b, const Vec2& c, const Vec2& d) {
  const double o1 = Orientation(c, d, a);
  const double o2 = Orientation(c, d, b);
  const double o3 = Orientation(a, b, c);
  const double o4 = Orientation(a, b, d);
  if (((o1 > 0 && o2 < 0) || (o1 < 0 && o2 > 0)) && ((o3 > 0 && o4 < 0) || (o3 < 0 && o4 > 0))) {
    return true;
  }
  if (o1 == 0 && WithinSegmentBounds(c, d, a)) return true;
  if (o2 == 0 && WithinSegmentBounds(c, d, b)) return true;
  if (o3 == 0 && WithinSegmentBounds(a, b, c)) return true;
  if (o4 == 0 && WithinSegmentBounds(a, b, d)) return true;
  return false;
}

/// Signed angle from u to v [rad], in (-pi, pi].
double AngleBetween(const Vec2& u, const Vec2& v) {
  return std::atan2(u.Cross(v), u.Dot(v));
}

/// Distance from p to the closed box [m] (0 inside).
double PointBoxDistance(const Vec2& p, const OrientedBox& box, double c, double s) {
  const Vec2 d = p - box.center;
  const double along = std::abs(d.x * c + d.y * s) - 0.5 * box.length;
  const double across = std::abs(-d.x * s + d.y * c) - 0.5 * box.width;
  return std::hypot(std::max(along, 0.0), std::max(across, 0.0));
}

/// Vertices of the occluder's shape.
std::vector<Vec2> ShapeVertices(const Occluder& o) {
  if (o.is_box) {
    const auto corners = o.box.Corners();
    return {corners.begin(), corners.end()};
  }
  return *o.polygon;
}

/// Unwrapped bearing of each vertex seen from the sensor [rad]: consecutive vertices differ by
/// the signed angle the edge between them subtends, so the values form the shape's true bearing
/// range even when it straddles ±pi.
std::vector<double> UnwrappedVertexBearings(const Vec2& sensor, const std::vector<Vec2>& vertices) {
  std::vector<double> bearings(vertices.size());
  Vec2 previous = vertices[0] - sensor;
  bearings[0] = std::atan2(previous.y, previous.x);
  for (std::size_t i = 1; i < vertices.size(); ++i) {
    const Vec2 current = vertices[i] - sensor;
    bearings[i] = bearings[i - 1] + AngleBetween(previous, current);
    previous = current;
  }
  return bearings;
}

/// Distance along the ray from `sensor` with direction `dir` to the line through p and q; +inf
/// when the ray is parallel to it.
double RayLineDistance(const Vec2& sensor, const Vec2& dir, const Vec2& p, const Vec2& q) {
  const Vec2 edge = q - p;
  const double denominator = dir.Cross(edge);
  if (denominator == 0.0) return std::numeric_limits<double>::infinity();
  return (p - sensor).Cross(edge) / denominator;
}

}  // namespace

bool SegmentTouchesBox(const Vec2& a, const Vec2& b, const OrientedBox& box) {
  return SegmentTouchesBox(a, b, box, std::cos(box.heading), std::sin(box.heading));
}

bool SegmentTouchesBox(const Vec2& a, const Vec2& b, const OrientedBox& box, double c, double s) {
  const Vec2 da = a - box.center, db = b - box.center;
  const double start[2] = {da.x * c + da.y * s, -da.x * s + da.y * c};
  const double end[2] = {db.x * c + db.y * s, -db.x * s + db.y * c};
  const double half[2] = {0.5 * box.length, 0.5 * box.width};
  double t_enter = 0.0, t_exit = 1.0;
  for (int axis = 0; axis < 2; ++axis) {
    const double delta = end[axis] - start[axis];
    if (delta == 0.0) {
      if (std::abs(start[axis]) > half[axis]) return false;
      continue;
    }
    double t0 = (-half[axis] - start[axis]) / delta;
    double t1 = (half[axis] - start[axis]) / delta;
    if (t0 > t1) std::swap(t0, t1);
    t_enter = std::max(t_enter, t0);
    t_exit = std::min(t_exit, t1);
    if (t_enter > t_exit) return false;
  }
  return true;
}

bool SegmentTouchesPolygon(const Vec2& a, const Vec2& b, const std::vector<Vec2>& polygon) {
  const std::size_t n = polygon.size();
  for (std::size_t i = 0, j = n - 1; i < n; j = i++) {
    if (SegmentsTouch(a, b, polygon[j], polygon[i])) return true;
  }
  return PointInPolygon(b, polygon);
}

bool PrepareOccluder(const Vec2& sensor, Occluder* o) {
  if (o->is_box) {
    o->box_cos = std::cos(o->box.heading);
    o->box_sin = std::sin(o->box.heading);
    const double distance = PointBoxDistance(sensor, o->box, o->box_cos, o->box_sin);
    if (distance <= 0.0) return false;
    const Vec2 to_center = o->box.center - sensor;
    const double center_bearing = std::atan2(to_center.y, to_center.x);
    double low = std::numeric_limits<double>::infinity(), high = -low;
    for (const Vec2& corner : o->box.Corners()) {
      const double relative = AngleBetween(to_center, corner - sensor);
      low = std::min(low, relative);
      high = std::max(high, relative);
    }
    o->bearing_low = center_bearing + low;
    o->bearing_span = high - low;
    o->min_distance = distance - kDistancePad;
    return true;
  }
  const std::vector<Vec2>& polygon = *o->polygon;
  if (polygon.size() < 3 || PointInPolygon(sensor, polygon)) return false;
  double distance = PointPolylineDistance(sensor, polygon);
  distance = std::min(distance, PointSegmentDistance(sensor, polygon.back(), polygon.front()));
  if (distance <= 0.0) return false;
  const std::vector<double> bearings = UnwrappedVertexBearings(sensor, polygon);
  const auto [low, high] = std::minmax_element(bearings.begin(), bearings.end());
  o->bearing_low = *low;
  o->bearing_span = std::min(*high - *low, kTwoPi);
  o->min_distance = distance - kDistancePad;
  return true;
}

bool SegmentTouchesOccluder(const Vec2& sensor, const Vec2& p, const Occluder& o) {
  return o.is_box ? SegmentTouchesBox(sensor, p, o.box, o.box_cos, o.box_sin)
                  : SegmentTouchesPolygon(sensor, p, *o.polygon);
}

BearingIndex::BearingIndex(const Vec2& sensor, const std::vector<Occluder>& occluders)
    : sensor_(sensor), occluders_(&occluders) {
  const int n = static_cast<int>(occluders.size());
  num_buckets_ = std::clamp(4 * n, 16, 1024);
  const double bucket_width = kTwoPi / num_buckets_;
  // Buckets covered by occluder i, as a circular run [first, first + count).
  std::vector<int> first(n), count(n);
  for (int i = 0; i < n; ++i) {
    const Occluder& o = occluders[i];
    const double span = o.bearing_span + 2.0 * kBearingPad;
    if (span >= kTwoPi - 2.0 * bucket_width) {
      first[i] = 0;
      count[i] = num_buckets_;
      continue;
    }
    const int b0 = BucketOf(WrapAngle(o.bearing_low - kBearingPad));
    const int b1 = BucketOf(WrapAngle(o.bearing_low + o.bearing_span + kBearingPad));
    first[i] = b0;
    count[i] = (b1 - b0 + num_buckets_) % num_buckets_ + 1;
  }
  bucket_start_.assign(num_buckets_ + 1, 0);
  for (int i = 0; i < n; ++i) {
    for (int k = 0; k < count[i]; ++k) ++bucket_start_[(first[i] + k) % num_buckets_ + 1];
  }
  for (int b = 0; b < num_buckets_; ++b) bucket_start_[b + 1] += bucket_start_[b];
  bucket_items_.resize(bucket_start_[num_buckets_]);
  std::vector<int> fill(bucket_start_.begin(), bucket_start_.end() - 1);
  for (int i = 0; i < n; ++i) {
    for (int k = 0; k < count[i]; ++k) bucket_items_[fill[(first[i] + k) % num_buckets_]++] = i;
  }
}

int BearingIndex::BucketOf(double bearing) const {
  const int bucket = static_cast<int>(std::floor((bearing + M_PI) / kTwoPi * num_buckets_));
  return std::clamp(bucket, 0, num_buckets_ - 1);
}

bool BearingIndex::InInterval(const Occluder& o, double bearing) const {
  double offset = bearing - (o.bearing_low - kBearingPad);
  offset -= kTwoPi * std::floor(offset / kTwoPi);
  return offset <= o.bearing_span + 2.0 * kBearingPad;
}

std::vector<Vec2> ShadowPolygon(const Vec2& sensor, const Occluder& o, double far_radius_m) {
  const std::vector<Vec2> vertices = ShapeVertices(o);
  std::vector<double> bearings = UnwrappedVertexBearings(sensor, vertices);
  std::sort(bearings.begin(), bearings.end());
  bearings.erase(std::unique(bearings.begin(), bearings.end(),
                             [](double a, double b) { return b - a <= 1e-12; }),
                 bearings.end());
  if (bearings.size() < 2) return {};
  const double low = bearings.front(), high = bearings.back();
  const std::size_t n = vertices.size();

  // Near boundary in increasing bearing: in each open sub-interval between vertex bearings the
  // nearest edge does not change (edges of a simple polygon do not cross), so it is found at the
  // sub-interval's middle and evaluated at both ends.
  std::vector<Vec2> near;
  for (std::size_t k = 0; k + 1 < bearings.size(); ++k) {
    const double middle = 0.5 * (bearings[k] + bearings[k + 1]);
    const Vec2 dir{std::cos(middle), std::sin(middle)};
    double best = std::numeric_limits<double>::infinity();
    std::size_t best_edge = n;
    for (std::size_t i = 0, j = n - 1; i < n; j = i++) {
      const Vec2 edge = vertices[i] - vertices[j];
      const double denominator = dir.Cross(edge);
      if (denominator == 0.0) continue;
      const Vec2 offset = vertices[j] - sensor;
      const double t = offset.Cross(edge) / denominator;  // along the ray
      const double u = offset.Cross(dir) / denominator;   // along the edge
      if (t > 0.0 && u >= 0.0 && u <= 1.0 && t < best) {
        best = t;
        best_edge = j;
      }
    }
    if (best_edge == n) continue;  // an edge-on sliver between two vertices; nothing to add
    const Vec2& p = vertices[best_edge];
    const Vec2& q = vertices[(best_edge + 1) % n];
    for (double bearing : {bearings[k], bearings[k + 1]}) {
      const Vec2 ray{std::cos(bearing), std::sin(bearing)};
      double t = RayLineDistance(sensor, ray, p, q);
      if (!std::isfinite(t) || t <= 0.0) t = best;
      const Vec2 point = sensor + ray * t;
      if (near.empty() || Distance(near.back(), point) > 1e-9) near.push_back(point);
    }
  }
  if (near.empty()) return {};

  // Far boundary in increasing bearing, then the near boundary back: counter-clockwise. The far
  // vertices sit at far_radius / cos(step / 2) so that every chord stays beyond far_radius.
  const double span = high - low;
  const int steps = std::max(1, static_cast<int>(std::ceil(span / kMaxFarChordAngle)));
  const double step = span / steps;
  const double radius = far_radius_m / std::cos(0.5 * step);
  std::vector<Vec2> polygon;
  polygon.reserve(steps + 1 + near.size());
  for (int k = 0; k <= steps; ++k) {
    const double bearing = low + k * step;
    polygon.push_back(sensor + Vec2{std::cos(bearing), std::sin(bearing)} * radius);
  }
  for (auto it = near.rbegin(); it != near.rend(); ++it) polygon.push_back(*it);
  if (SignedArea(polygon) < 0.0) std::reverse(polygon.begin(), polygon.end());
  return polygon;
}

}  // namespace occplan::perception_internal
