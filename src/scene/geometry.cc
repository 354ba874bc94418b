#include "occplan/scene/geometry.h"

#include <algorithm>
#include <limits>

namespace occplan {

double WrapAngle(double a) {
  if (!std::isfinite(a)) return a;
  a = std::remainder(a, 2.0 * M_PI);  // [-pi, pi]
  if (a <= -M_PI) a += 2.0 * M_PI;
  return a;
}

std::array<Vec2, 4> OrientedBox::Corners() const {
  const double c = std::cos(heading), s = std::sin(heading);
  const Vec2 f{c * length * 0.5, s * length * 0.5};   // half length along heading
  const Vec2 l{-s * width * 0.5, c * width * 0.5};    // half width to the left
  return {center + f - l, center + f + l, center - f + l, center - f - l};
}

bool OrientedBox::Contains(const Vec2& p) const {
  const double c = std::cos(heading), s = std::sin(heading);
  const Vec2 d = p - center;
  const double along = d.x * c + d.y * s;
  const double across = -d.x * s + d.y * c;
  return std::abs(along) <= length * 0.5 && std::abs(across) <= width * 0.5;
}

bool BoxesOverlap(const OrientedBox& a, const OrientedBox& b) {
  const auto ca = a.Corners(), cb = b.Corners();
  const double angles[4] = {a.heading, a.heading + M_PI_2, b.heading, b.heading + M_PI_2};
  for (double angle : angles) {
    const Vec2 axis{std::cos(angle), std::sin(angle)};
    double amin = std::numeric_limits<double>::infinity(), amax = -amin;
    double bmin = amin, bmax = -amin;
    for (const Vec2& p : ca) {
      const double v = p.Dot(axis);
      amin = std::min(amin, v);
      amax = std::max(amax, v);
    }
    for (const Vec2& p : cb) {
      const double v = p.Dot(axis);
      bmin = std::min(bmin, v);
      bmax = std::max(bmax, v);
    }
    if (amax < bmin || bmax < amin) return false;
  }
  return true;
}

bool PointInPolygon(const Vec2& p, const std::vector<Vec2>& poly) {
  bool inside = false;
  const std::size_t n = poly.size();
  for (std::size_t i = 0, j = n - 1; i < n; j = i++) {
    const Vec2& a = poly[i];
    const Vec2& b = poly[j];
    if ((a.y > p.y) != (b.y > p.y)) {
      const double x = (b.x - a.x) * (p.y - a.y) / (b.y - a.y) + a.x;
      if (p.x < x) inside = !inside;
    }
  }
  return inside;
}

double SignedArea(const std::vector<Vec2>& poly) {
  double area = 0.0;
  const std::size_t n = poly.size();
  for (std::size_t i = 0, j = n - 1; i < n; j = i++) area += poly[j].Cross(poly[i]);
  return 0.5 * area;
}

double PointSegmentDistance(const Vec2& p, const Vec2& a, const Vec2& b) {
  const Vec2 ab = b - a;
  const double len2 = ab.SquaredNorm();
  double t = len2 > 0.0 ? (p - a).Dot(ab) / len2 : 0.0;
  t = std::clamp(t, 0.0, 1.0);
  return Distance(p, a + ab * t);
}

double PointPolylineDistance(const Vec2& p, const std::vector<Vec2>& line) {
  if (line.empty()) return std::numeric_limits<double>::infinity();
  if (line.size() == 1) return Distance(p, line[0]);
  double best = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i + 1 < line.size(); ++i)
    best = std::min(best, PointSegmentDistance(p, line[i], line[i + 1]));
  return best;
}

double PointPolygonDistance(const Vec2& p, const std::vector<Vec2>& polygon) {
  if (polygon.empty()) return std::numeric_limits<double>::infinity();
  if (PointInPolygon(p, polygon)) return 0.0;
  double best = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < polygon.size(); ++i)
    best = std::min(best, PointSegmentDistance(p, polygon[i], polygon[(i + 1) % polygon.size()]));
  return best;
}

double PolylineLength(const std::vector<Vec2>& line) {
  double len = 0.0;
  for (std::size_t i = 0; i + 1 < line.size(); ++i) len += Distance(line[i], line[i + 1]);
  return len;
}

ArcLengthPath::ArcLengthPath(std::vector<Vec2> points) {
  for (const Vec2& p : points) {
    if (!points_.empty() && Distance(points_.back(), p) < 1e-9) continue;
    points_.push_back(p);
  }
  s_.reserve(points_.size());
  double s = 0.0;
  for (std::size_t i = 0; i < points_.size(); ++i) {
    if (i > 0) s += Distance(points_[i - 1], points_[i]);
    s_.push_back(s);
  }
}

std::size_t ArcLengthPath::SegmentAt(double s) const {
  // Index i of the segment [i, i+1] holding s (first / last segment outside the range).
  const auto it = std::upper_bound(s_.begin(), s_.end(), s);
  std::size_t i = it == s_.begin() ? 0 : static_cast<std::size_t>(it - s_.begin()) - 1;
  return std::min(i, points_.size() - 2);
}

Vec2 ArcLengthPath::PointAt(double s) const {
  if (points_.empty()) return {};
  if (points_.size() == 1) return points_[0];
  const std::size_t i = SegmentAt(s);
  const double seg = s_[i + 1] - s_[i];
  const double t = (s - s_[i]) / seg;
  return points_[i] + (points_[i + 1] - points_[i]) * t;
}

double ArcLengthPath::HeadingAt(double s) const {
  if (points_.size() < 2) return 0.0;
  const std::size_t i = SegmentAt(s);
  const Vec2 d = points_[i + 1] - points_[i];
  return std::atan2(d.y, d.x);
}

void ArcLengthPath::Project(const Vec2& p, double* s_out, double* lateral_out) const {
  const double inf = std::numeric_limits<double>::infinity();
  ProjectWithin(p, -inf, inf, s_out, lateral_out);
}

void ArcLengthPath::ProjectWithin(const Vec2& p, double s_min, double s_max, double* s_out,
                                  double* lateral_out) const {
  double best = std::numeric_limits<double>::infinity(), best_s = 0.0, best_lat = 0.0;
  if (points_.size() >= 2) {
    // A window outside the path shrinks to its nearer end.
    const double lo = std::min(std::max(s_min, 0.0), length());
    const double hi = std::max(std::min(s_max, length()), lo);
    // The window's segments only: from the first that reaches lo (s_ increases) to the last
    // that starts by hi. The sampler asks this at every propagation step.
    const std::size_t first = static_cast<std::size_t>(
        std::lower_bound(s_.begin(), s_.end(), lo) - s_.begin());
    for (std::size_t i = first == 0 ? 0 : first - 1; i + 1 < points_.size() && s_[i] <= hi; ++i) {
      const Vec2 a = points_[i], ab = points_[i + 1] - a;
      const double len2 = ab.SquaredNorm();
      const double len = std::sqrt(len2);
      // Whole segments inside the window keep t in exactly [0, 1].
      const double t_lo = lo <= s_[i] ? 0.0 : (lo - s_[i]) / len;
      const double t_hi = hi >= s_[i + 1] ? 1.0 : (hi - s_[i]) / len;
      const double t = std::clamp((p - a).Dot(ab) / len2, t_lo, std::max(t_lo, t_hi));
      const Vec2 q = a + ab * t;
      const double d = Distance(p, q);
      if (d < best) {
        best = d;
        best_s = s_[i] + t * len;
        best_lat = ab.Cross(p - a) >= 0.0 ? d : -d;
      }
    }
  }
  if (points_.size() == 1) {
    best_s = 0.0;
    best_lat = Distance(p, points_[0]);
  }
  if (s_out) *s_out = best_s;
  if (lateral_out) *lateral_out = best_lat;
}

double ArcLengthPath::FollowStep(double arc_m, const Vec2& p, double moved_m,
                                 double slack_m) const {
  double s = 0.0;
  ProjectWithin(p, arc_m - slack_m, arc_m + moved_m + slack_m, &s, nullptr);
  return s;
}

double ArcLengthPath::FollowArc(const std::vector<Vec2>& positions, double first_min_s,
                                double first_max_s, double slack_m) const {
  if (positions.empty()) return 0.0;
  double s = 0.0;
  ProjectWithin(positions.front(), first_min_s, first_max_s, &s, nullptr);
  for (std::size_t i = 1; i < positions.size(); ++i)
    s = FollowStep(s, positions[i], Distance(positions[i - 1], positions[i]), slack_m);
  return s;
}

}  // namespace occplan
