// The procedural traffic generator. See include/occplan/scenario/generator.h and
// docs/generator.md (mechanisms and distributions).
//
// Outline: sample a layout and build its RoadMap; choose the ego's route and start; park
// vehicles on the parking spaces; add the pedestrians who cross the road (between parked
// vehicles, at crosswalks); add moving vehicles (some stopping at the junction, some with a
// queue behind them), cyclists and sidewalk pedestrians. Every moving agent is checked against
// a coarse constant-speed forecast of the others, and vehicles get a stop in front of every
// crossing pedestrian whose path they would reach while the pedestrian is on it, so that the
// compiled scene has no collisions the generator could foresee.
#include "occplan/scenario/generator.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <memory>
#include <random>
#include <sstream>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "occplan/scenario/layout.h"
#include "road_map_cache.h"

namespace occplan {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kSceneDurationS = (kWomdNumSteps - 1) * kWomdStepSeconds;  // 9.0 s
constexpr double kCurrentTimeS = kWomdCurrentIndex * kWomdStepSeconds;      // 1.0 s
// Forecast times for the conflict checks [s]: every 0.5 s over the scene.
constexpr int kForecastSamples = 19;
constexpr double kForecastStepS = 0.5;
// Least distance [m] an alley crosser keeps from every other mover's forecast (nobody yields to
// it, and the drivers' IDM can lag their forecast a little).
constexpr double kAlleyCrosserClearanceM = 1.0;
// Deceleration [m/s^2] up to which a driver is assumed able to stop for a pedestrian.
constexpr double kMaxPlannedDecelMps2 = 3.0;
// Margin [m] added on every side of two moving boxes in the conflict check.
constexpr double kMovingMarginM = 0.4;

// ---------------------------------------------------------------------------------------------
// Random numbers: std::mt19937_64 is specified bit-exactly by the standard; the distributions
// are not, so the mapping to doubles and integers is done here.
class Random {
 public:
  explicit Random(std::uint64_t seed) : engine_(seed) {}
  /// Uniform in [0, 1) with 53 random bits.
  double Uniform01() { return static_cast<double>(engine_() >> 11) * 0x1.0p-53; }
  /// Uniform in [lo, hi) (lo when lo == hi).
  double Uniform(double lo, double hi) { return lo + (hi - lo) * Uniform01(); }
  /// Uniform integer in [lo, hi]; lo <= hi. The modulo bias is below 2^-50 for our ranges.
  int Int(int lo, int hi) {
    const std::uint64_t span = static_cast<std::uint64_t>(hi - lo) + 1;
    return lo + static_cast<int>(engine_() % span);
  }
  /// Uniform index in [0, n); n > 0.
  std::size_t Index(std::size_t n) { return static_cast<std::size_t>(engine_() % n); }
  bool Bernoulli(double p) { return Uniform01() < p; }
  /// Uniform sign, +1 or -1.
  double Sign() { return Bernoulli(0.5) ? 1.0 : -1.0; }

 private:
  std::mt19937_64 engine_;
};

// ---------------------------------------------------------------------------------------------
// Option validation.
std::string FormatValue(double v) {
  std::ostringstream out;
  out.precision(17);
  out << v;
  return out.str();
}

void RequireFinite(const char* field, double v) {
  if (!std::isfinite(v)) {
    throw std::invalid_argument(std::string("GeneratorOptions.") + field + " must be finite, got " +
                                FormatValue(v));
  }
}

void RequireRange(const char* min_field, double min_v, const char* max_field, double max_v) {
  RequireFinite(min_field, min_v);
  RequireFinite(max_field, max_v);
  if (min_v > max_v) {
    throw std::invalid_argument(std::string("GeneratorOptions.") + min_field + " (" +
                                FormatValue(min_v) + ") is greater than GeneratorOptions." +
                                max_field + " (" + FormatValue(max_v) + ")");
  }
}

void RequireAtLeast(const char* field, double v, double lower, const char* what) {
  RequireFinite(field, v);
  if (v < lower) {
    throw std::invalid_argument(std::string("GeneratorOptions.") + field + " must be " + what +
                                ", got " + FormatValue(v));
  }
}

void RequireAtMost(const char* field, double v, double upper, const char* what) {
  if (v > upper) {
    throw std::invalid_argument(std::string("GeneratorOptions.") + field + " must be " + what +
                                ", got " + FormatValue(v));
  }
}

void RequireProbability(const char* field, double p) {
  RequireFinite(field, p);
  if (p < 0.0 || p > 1.0) {
    throw std::invalid_argument(std::string("GeneratorOptions.") + field +
                                " must be a probability in [0, 1], got " + FormatValue(p));
  }
}

// ---------------------------------------------------------------------------------------------
// Geometry helpers.
Vec2 Unit(double heading) {
  return {std::cos(heading), std::sin(heading)};
}
Vec2 LeftNormal(const Vec2& v) {
  return {-v.y, v.x};
}

struct Aabb {
  Vec2 lo{std::numeric_limits<double>::infinity(), std::numeric_limits<double>::infinity()};
  Vec2 hi{-std::numeric_limits<double>::infinity(), -std::numeric_limits<double>::infinity()};
  void Add(const Vec2& p) {
    lo.x = std::min(lo.x, p.x);
    lo.y = std::min(lo.y, p.y);
    hi.x = std::max(hi.x, p.x);
    hi.y = std::max(hi.y, p.y);
  }
  bool Overlaps(const Aabb& o, double margin) const {
    return lo.x - margin <= o.hi.x && o.lo.x - margin <= hi.x && lo.y - margin <= o.hi.y &&
           o.lo.y - margin <= hi.y;
  }
};

Aabb PolylineBounds(const std::vector<Vec2>& points) {
  Aabb box;
  for (const Vec2& p : points) box.Add(p);
  return box;
}

bool SegmentsIntersect(const Vec2& a, const Vec2& b, const Vec2& c, const Vec2& d) {
  const Vec2 ab = b - a;
  const Vec2 cd = d - c;
  const double d1 = ab.Cross(c - a);
  const double d2 = ab.Cross(d - a);
  const double d3 = cd.Cross(a - c);
  const double d4 = cd.Cross(b - c);
  return ((d1 > 0) != (d2 > 0)) && ((d3 > 0) != (d4 > 0));
}

bool SegmentHitsBox(const Vec2& a, const Vec2& b, const OrientedBox& box) {
  if (box.Contains(a) || box.Contains(b)) return true;
  const auto corners = box.Corners();
  for (int i = 0; i < 4; ++i) {
    if (SegmentsIntersect(a, b, corners[i], corners[(i + 1) % 4])) return true;
  }
  return false;
}

bool SegmentHitsPolygon(const Vec2& a, const Vec2& b, const std::vector<Vec2>& polygon) {
  const std::size_t n = polygon.size();
  for (std::size_t i = 0; i < n; ++i) {
    if (SegmentsIntersect(a, b, polygon[i], polygon[(i + 1) % n])) return true;
  }
  return false;
}

// The polyline without repeated points and with collinear runs merged into one segment: the
// layouts sample straight lines every metre, and projections cost one step per segment.
std::vector<Vec2> Simplify(const std::vector<Vec2>& points) {
  std::vector<Vec2> out;
  out.reserve(points.size());
  for (const Vec2& q : points) {
    if (!out.empty() && (q - out.back()).SquaredNorm() < 1e-18) continue;
    if (out.size() >= 2) {
      const Vec2 d0 = out.back() - out[out.size() - 2];
      const Vec2 d1 = q - out.back();
      const double cross = d0.Cross(d1);
      if (cross * cross <= 1e-18 * d0.SquaredNorm() * d1.SquaredNorm() && d0.Dot(d1) > 0.0) {
        out.back() = q;
        continue;
      }
    }
    out.push_back(q);
  }
  return out;
}

// Squared distance from p to the segment ab [m^2].
double SquaredSegmentDistance(const Vec2& p, const Vec2& a, const Vec2& b) {
  const Vec2 ab = b - a;
  const double len2 = ab.SquaredNorm();
  const double t = len2 > 0.0 ? std::clamp((p - a).Dot(ab) / len2, 0.0, 1.0) : 0.0;
  return (p - (a + ab * t)).SquaredNorm();
}

double SquaredPolylineDistance(const Vec2& p, const std::vector<Vec2>& line) {
  double best = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i + 1 < line.size(); ++i) {
    best = std::min(best, SquaredSegmentDistance(p, line[i], line[i + 1]));
  }
  return best;
}

// Squared distance from p to the axis-aligned box [lo, hi] (0 inside) [m^2].
double SquaredBoxDistance(const Vec2& p, const Aabb& box) {
  const double dx = std::max({box.lo.x - p.x, 0.0, p.x - box.hi.x});
  const double dy = std::max({box.lo.y - p.y, 0.0, p.y - box.hi.y});
  return dx * dx + dy * dy;
}

// Whether a segment whose vertices lie in a box at squared distance `box_d2` from a point can
// come nearer to it than squared distance `best`. The slack covers the rounding of the nearest
// point computed on the segment (far below 1e-9 m at map coordinates), so skipping a box when
// this is false never changes a minimum.
bool MayImprove(double box_d2, double best) {
  return box_d2 <= best * (1.0 + 1e-6) + 1e-12;
}

// Segments per bounding box in PathGeometry.
constexpr std::size_t kChunkSegments = 8;

// A path prepared for the generator's many queries: the ArcLengthPath plus per-segment
// lengths, cumulative arc lengths, headings and bounding boxes of runs of segments. Every query
// returns bit for bit what the plain computation on the ArcLengthPath returns (same operations
// in the same order); the tables only remove repeated square roots, arctangents and segments
// that cannot hold the answer.
class PathGeometry {
 public:
  explicit PathGeometry(std::vector<Vec2> points) : path_(std::move(points)) {
    const std::vector<Vec2>& pts = path_.points();
    const std::size_t n = pts.size();
    vertex_s_.reserve(n);
    double s = 0.0;
    for (std::size_t i = 0; i < n; ++i) {
      if (i > 0) s += Distance(pts[i - 1], pts[i]);  // As ArcLengthPath accumulates.
      vertex_s_.push_back(s);
    }
    const std::size_t segments = n >= 2 ? n - 1 : 0;
    seg_len_.reserve(segments);
    seg_s_.reserve(segments);
    heading_.reserve(segments);
    double s_before = 0.0;
    for (std::size_t i = 0; i < segments; ++i) {
      const Vec2 ab = pts[i + 1] - pts[i];
      const double len = std::sqrt(ab.SquaredNorm());
      seg_s_.push_back(s_before);
      seg_len_.push_back(len);
      heading_.push_back(std::atan2(ab.y, ab.x));
      s_before += len;
    }
    for (std::size_t first = 0; first < segments; first += kChunkSegments) {
      Chunk chunk;
      chunk.first = first;
      chunk.last = std::min(first + kChunkSegments, segments) - 1;
      for (std::size_t i = first; i <= chunk.last + 1; ++i) chunk.box.Add(pts[i]);
      chunks_.push_back(chunk);
    }
    bounds_ = PolylineBounds(pts);
  }

  const ArcLengthPath& path() const { return path_; }
  const std::vector<Vec2>& points() const { return path_.points(); }
  double length() const { return path_.length(); }
  bool empty() const { return path_.empty(); }
  /// Bounding box of all vertices.
  const Aabb& bounds() const { return bounds_; }

  /// ArcLengthPath::PointAt.
  Vec2 PointAt(double s) const {
    const std::vector<Vec2>& pts = path_.points();
    if (pts.empty()) return {};
    if (pts.size() == 1) return pts[0];
    const std::size_t i = SegmentAt(s);
    const double t = (s - vertex_s_[i]) / (vertex_s_[i + 1] - vertex_s_[i]);
    return pts[i] + (pts[i + 1] - pts[i]) * t;
  }
  /// ArcLengthPath::HeadingAt.
  double HeadingAt(double s) const { return heading_.empty() ? 0.0 : heading_[SegmentAt(s)]; }

  /// The arc length of the nearest point of the path to p and the signed lateral offset (left
  /// positive); the first nearest segment wins ties.
  void Project(const Vec2& p, double* s_out, double* lateral_out) const {
    const std::vector<Vec2>& pts = path_.points();
    double best = std::numeric_limits<double>::infinity();
    *s_out = 0.0;
    *lateral_out = 0.0;
    for (const Chunk& chunk : chunks_) {
      if (!MayImprove(SquaredBoxDistance(p, chunk.box), best)) continue;
      for (std::size_t i = chunk.first; i <= chunk.last; ++i) {
        const Vec2 ab = pts[i + 1] - pts[i];
        const double len2 = ab.SquaredNorm();
        const double t = len2 > 0.0 ? std::clamp((p - pts[i]).Dot(ab) / len2, 0.0, 1.0) : 0.0;
        const Vec2 off = p - (pts[i] + ab * t);
        const double d2 = off.SquaredNorm();
        if (d2 < best) {
          best = d2;
          *s_out = seg_s_[i] + t * seg_len_[i];
          const double side = ab.Cross(off);
          *lateral_out = side >= 0.0 ? std::sqrt(d2) : -std::sqrt(d2);
        }
      }
    }
  }

  /// False when every point of the path is farther than `margin` from p.
  bool Near(const Vec2& p, double margin) const {
    const double reach = margin + 1e-9;
    for (const Chunk& chunk : chunks_) {
      if (SquaredBoxDistance(p, chunk.box) <= reach * reach) return true;
    }
    return false;
  }

 private:
  struct Chunk {
    std::size_t first = 0, last = 0;  // Segment index range [first, last].
    Aabb box;                         // Bounding box of the vertices first .. last + 1.
  };

  // ArcLengthPath::SegmentAt: the segment [i, i + 1] holding s, clamped to the path.
  std::size_t SegmentAt(double s) const {
    const auto it = std::upper_bound(vertex_s_.begin(), vertex_s_.end(), s);
    const std::size_t i =
        it == vertex_s_.begin() ? 0 : static_cast<std::size_t>(it - vertex_s_.begin()) - 1;
    return std::min(i, path_.points().size() - 2);
  }

  ArcLengthPath path_;
  std::vector<double> vertex_s_;  // Arc length at each vertex, as ArcLengthPath has it [m].
  std::vector<double> seg_len_;   // Length of segment i from its squared length [m].
  std::vector<double> seg_s_;     // Sum of seg_len_ before segment i [m].
  std::vector<double> heading_;   // Heading of segment i [rad].
  std::vector<Chunk> chunks_;
  Aabb bounds_;
};

using PathPtr = std::shared_ptr<const PathGeometry>;

void Project(const PathGeometry& path, const Vec2& p, double* s_out, double* lateral_out) {
  path.Project(p, s_out, lateral_out);
}

// Bounding circle radius of a box of this size.
double HalfDiagonal(double length, double width) {
  return 0.5 * std::hypot(length, width);
}

// ---------------------------------------------------------------------------------------------
// Coarse forecast of an agent's motion, for conflict checks: constant speed along the path,
// standing still before start_time and during each stop. Queue followers are additionally held
// behind their leader on the same path.
struct MotionPlan {
  PathPtr path;
  double start_s = 0.0;
  double speed_mps = 0.0;
  double start_time_s = 0.0;
  std::vector<StopSpec> stops;

  double ArcLengthAt(double t) const {
    double s = start_s;
    double clock = start_time_s;  // Time at which the agent is at `s` and moving.
    for (const StopSpec& stop : stops) {
      if (stop.at_s < s) continue;
      const double reach = speed_mps > 0 ? clock + (stop.at_s - s) / speed_mps : 1e9;
      if (t <= reach) break;
      s = stop.at_s;
      clock = reach + stop.duration_s;
      if (t <= clock) return std::min(s, path->length());
    }
    if (t > clock) s += speed_mps * (t - clock);
    return std::min(s, path->length());
  }
  /// Time at which the agent reaches arc length `target` (infinite when never within 9 s).
  double TimeAt(double target) const {
    if (target <= start_s) return 0.0;
    double s = start_s;
    double clock = start_time_s;
    for (const StopSpec& stop : stops) {
      if (stop.at_s < s) continue;
      if (stop.at_s >= target) break;
      clock += (stop.at_s - s) / speed_mps + stop.duration_s;
      s = stop.at_s;
    }
    if (speed_mps <= 0) return std::numeric_limits<double>::infinity();
    return clock + (target - s) / speed_mps;
  }
};

// One agent placed so far, with its forecast boxes.
struct Placed {
  enum class Kind { kStatic, kVehicle, kPedestrian };
  Kind kind = Kind::kStatic;
  std::string first_lane;     // Vehicles and cyclists: drivers on one lane follow each other.
  double start_s = 0.0;       // Drivers: arc length at step 0 (from the first lane's start) [m].
  double start_speed = 0.0;   // Drivers: speed at step 0 [m/s].
  double length = 0.0;        // Box length [m].
  double width = 0.0;         // Box width [m].
  double time_headway = 1.5;  // Drivers: IDM time gap [s].
  double radius = 0.0;        // Bounding circle radius of the box.
  PathPtr path;               // Drivers: the route.
  std::array<OrientedBox, kForecastSamples> boxes;  // Forecast (static: all equal).
};

void ForecastBoxes(const MotionPlan& plan, double length, double width,
                   std::array<OrientedBox, kForecastSamples>* boxes) {
  for (int k = 0; k < kForecastSamples; ++k) {
    const double s = plan.ArcLengthAt(k * kForecastStepS);
    (*boxes)[k] = OrientedBox{plan.path->PointAt(s), plan.path->HeadingAt(s), length, width};
  }
}

OrientedBox Inflate(const OrientedBox& box, double margin) {
  return {box.center, box.heading, box.length + 2 * margin, box.width + 2 * margin};
}

bool Conflicts(const Placed& a, const Placed& b, double margin) {
  const double reach = a.radius + b.radius + 2 * margin;
  for (int k = 0; k < kForecastSamples; ++k) {
    const OrientedBox& x = a.boxes[k];
    const OrientedBox& y = b.boxes[k];
    if ((x.center - y.center).SquaredNorm() > reach * reach) continue;
    if (BoxesOverlap(Inflate(x, margin), Inflate(y, margin))) return true;
    if (a.kind == Placed::Kind::kStatic && b.kind == Placed::Kind::kStatic) break;
  }
  return false;
}

// A pedestrian whose path crosses the road; vehicles yield to it.
struct Crosser {
  MotionPlan plan;
  double width_m = 0.7;
  Aabb bounds;
  /// Time [s] and forecast position [m] every 0.2 s over the scene, for the yield checks.
  std::vector<std::pair<double, Vec2>> samples;
};

// ---------------------------------------------------------------------------------------------
class Generator {
 public:
  Generator(const GeneratorOptions& options, std::uint64_t seed)
      : options_(options), seed_(seed), rng_(seed) {}

  ScenarioSpec Run() {
    SampleLayout();
    map_ = SharedRoadMap(spec_.layout);
    IndexLanes();
    PlaceEgo();
    PlaceParked();
    if (rng_.Bernoulli(options_.crossing_between_parked_probability)) AddCrossingBetweenParked();
    if (spec_.layout.crosswalks && !map_->crossing_paths.empty() &&
        rng_.Bernoulli(options_.crossing_at_crosswalk_probability)) {
      AddCrosswalkCrossing();
    }
    YieldEgo();
    AddMovingVehicles();
    AddCyclists();
    AddSidewalkPedestrians();
    // Last, so that it changes no other agent of a seed's scene.
    if (!map_->alley_paths.empty() && rng_.Bernoulli(options_.alley_crossing_probability))
      AddCrossingFromAlley();

    spec_.name =
        std::string("gen-") + LayoutKindName(spec_.layout.kind) + "-" + std::to_string(seed_);
    spec_.description = "Procedurally generated " + std::string(LayoutKindName(spec_.layout.kind)) +
                        " scene (seed " + std::to_string(seed_) +
                        "): " + std::to_string(num_parked_) + " parked, " +
                        std::to_string(num_moving_) + " moving vehicles, " +
                        std::to_string(num_pedestrians_) + " pedestrians, " +
                        std::to_string(num_cyclists_) + " cyclists.";
    return std::move(spec_);
  }

 private:
  // --- Layout -------------------------------------------------------------------------------
  void SampleLayout() {
    LayoutSpec& layout = spec_.layout;
    static constexpr std::array<LayoutKind, 4> kKinds = {
        LayoutKind::kStraight, LayoutKind::kTJunction, LayoutKind::kIntersection,
        LayoutKind::kParkingLot};
    const LayoutKind drawn = kKinds[rng_.Index(kKinds.size())];
    layout.kind = options_.layout ? *options_.layout : drawn;
    layout.lanes_per_direction =
        rng_.Int(options_.min_lanes_per_direction, options_.max_lanes_per_direction);
    layout.lane_width_m = rng_.Uniform(options_.min_lane_width_m, options_.max_lane_width_m);
    layout.arm_length_m = rng_.Uniform(options_.min_arm_length_m, options_.max_arm_length_m);
    layout.parking_lanes = rng_.Bernoulli(options_.parking_lane_probability);
    layout.buildings = rng_.Bernoulli(options_.buildings_probability);
    layout.crosswalks = rng_.Bernoulli(options_.crosswalks_probability);
    layout.parking_lane_width_m = rng_.Uniform(2.2, 2.6);
    layout.sidewalk_width_m = rng_.Uniform(2.0, 3.5);
    layout.building_setback_m = rng_.Uniform(0.3, 2.0);
    layout.building_depth_m = rng_.Uniform(8.0, 16.0);
    static constexpr std::array<double, 3> kSpeedLimits = {8.33, 11.11, 13.89};  // 30/40/50 km/h
    layout.speed_limit_mps = kSpeedLimits[rng_.Index(kSpeedLimits.size())];
    layout.parking_rows = 2 * rng_.Int(1, 3);
    layout.spaces_per_row = rng_.Int(8, 14);
    layout.space_width_m = rng_.Uniform(2.5, 2.8);
    layout.space_length_m = rng_.Uniform(5.0, 5.5);
    layout.aisle_width_m = rng_.Uniform(6.5, 7.5);
  }

  void IndexLanes() {
    const std::size_t n = map_->lanes.size();
    // Lane indices by name, in name order (the first of equal names first, as FindLane).
    std::vector<std::size_t> by_name(n);
    for (std::size_t i = 0; i < n; ++i) by_name[i] = i;
    std::stable_sort(by_name.begin(), by_name.end(), [&](std::size_t a, std::size_t b) {
      return map_->lanes[a].name < map_->lanes[b].name;
    });
    auto lanes_named = [&](const std::string& name) {
      const auto lo = std::lower_bound(
          by_name.begin(), by_name.end(), name,
          [&](std::size_t lane, const std::string& v) { return map_->lanes[lane].name < v; });
      const auto hi = std::upper_bound(
          lo, by_name.end(), name,
          [&](const std::string& v, std::size_t lane) { return v < map_->lanes[lane].name; });
      return std::make_pair(lo, hi);
    };
    has_predecessor_.assign(n, false);
    successors_.assign(n, {});
    lane_length_.assign(n, 0.0);
    for (std::size_t i = 0; i < n; ++i) {
      const NamedLane& lane = map_->lanes[i];
      lane_length_[i] = PolylineLength(lane.points);
      for (const std::string& next : lane.successors) {
        const auto [lo, hi] = lanes_named(next);
        for (auto it = lo; it != hi; ++it) has_predecessor_[*it] = true;
        successors_[i].push_back(lo == hi ? kNoLane : *lo);
      }
    }
    for (const NamedLane& lane : map_->lanes) {
      simple_lanes_.push_back(Simplify(lane.points));
      simple_lane_bounds_.push_back(PolylineBounds(simple_lanes_.back()));
    }
    for (const auto& walk : map_->sidewalk_paths) {
      simple_walks_.push_back(Simplify(walk));
      simple_walk_bounds_.push_back(PolylineBounds(simple_walks_.back()));
    }
    for (std::size_t i = 0; i < map_->lanes.size(); ++i) {
      if (map_->lanes[i].points.size() < 2) continue;
      drivable_lanes_.push_back(i);
      if (!has_predecessor_[i]) entry_lanes_.push_back(i);
    }
    if (entry_lanes_.empty()) entry_lanes_ = drivable_lanes_;  // Only loops: start anywhere.
  }

  static bool IsKerbLane(const std::string& name) {
    return name.size() >= 2 && name.compare(name.size() - 2, 2, "_1") == 0;
  }

  // A route from lane `first` following random successors until it is `min_length_m` long.
  // kerb_only: only successors whose name ends in "_1" (when there are any).
  std::vector<std::string> RandomRoute(std::size_t first, double min_length_m, bool kerb_only) {
    std::vector<std::string> route = {map_->lanes[first].name};
    std::size_t lane = first;
    double length = lane_length_[lane];
    std::vector<std::size_t> next;
    while (length < min_length_m && route.size() < 8 && !successors_[lane].empty()) {
      next.clear();
      const NamedLane& current = map_->lanes[lane];
      for (std::size_t k = 0; k < current.successors.size(); ++k) {
        const std::size_t candidate = successors_[lane][k];
        if (candidate == kNoLane || map_->lanes[candidate].points.size() < 2) continue;
        if (kerb_only && !IsKerbLane(current.successors[k])) continue;
        next.push_back(candidate);
      }
      if (next.empty() && kerb_only) {
        for (const std::size_t candidate : successors_[lane]) {
          if (candidate != kNoLane && map_->lanes[candidate].points.size() >= 2) {
            next.push_back(candidate);
          }
        }
      }
      if (next.empty()) break;
      lane = next[rng_.Index(next.size())];
      route.push_back(map_->lanes[lane].name);
      length += lane_length_[lane];
    }
    return route;
  }

  // The resolved, simplified route of `lanes`; built once per scene for each lane sequence
  // (the generator tries the same routes many times).
  PathPtr RoutePath(const std::vector<std::string>& lanes, const std::string& owner) {
    for (const auto& [key, path] : route_cache_) {
      if (key == lanes) return path;
    }
    RouteSpec route;
    route.lanes = lanes;
    PathPtr path =
        std::make_shared<const PathGeometry>(Simplify(ResolveRoute(*map_, route, owner)));
    route_cache_.emplace_back(lanes, path);
    return path;
  }

  // Arc length along `path` (the resolved `lanes`) where the route leaves its first lane: the
  // junction entry, or a branch off the middle of a lane (parking lot). -1 for one lane.
  double BranchS(const PathGeometry& path, const std::vector<std::string>& lanes) const {
    if (lanes.size() < 2) return -1.0;
    const NamedLane* next = map_->FindLane(lanes[1]);
    if (next == nullptr || next->points.empty()) return -1.0;
    double s = 0, lateral = 0;
    Project(path, next->points.front(), &s, &lateral);
    return s;
  }

  // Where a driver on `path` stops before its branch at `branch_s`: its front 1 m before the
  // crosswalk that crosses the path within 12 m before the branch, else 1 m before the branch.
  double StopLineS(const PathGeometry& path, double branch_s) const {
    double line = branch_s - 1.0;
    for (const auto& crossing : map_->crossing_paths) {
      if (crossing.size() < 2) continue;
      // The walking line runs along the crosswalk's middle; the crosswalk is 4 m wide.
      for (std::size_t i = 0; i + 1 < crossing.size(); ++i) {
        double s = 0, lateral = 0;
        Project(path, crossing[i], &s, &lateral);
        if (std::abs(lateral) < 0.5 && s > branch_s - 12.0 && s < branch_s + 0.5) {
          line = std::min(line, s - 2.0 - 1.0);
        }
      }
    }
    return line;
  }

  // --- Ego -----------------------------------------------------------------------------------
  void PlaceEgo() {
    EgoSpec& ego = spec_.ego;
    ego.id = 1;
    ego.length_m = rng_.Uniform(4.6, 5.0);
    ego.width_m = rng_.Uniform(1.85, 2.05);
    ego.speed_mps = rng_.Uniform(options_.min_ego_speed_mps, options_.max_ego_speed_mps);
    const double start_distance =
        rng_.Uniform(options_.min_ego_start_distance_m, options_.max_ego_start_distance_m);

    std::vector<std::size_t> candidates;
    const bool prefer_kerb = rng_.Bernoulli(0.7);
    for (std::size_t i : entry_lanes_) {
      if (!prefer_kerb || IsKerbLane(map_->lanes[i].name)) candidates.push_back(i);
    }
    if (candidates.empty()) candidates = entry_lanes_;
    const std::size_t first = candidates[rng_.Index(candidates.size())];
    ego.route.lanes = RandomRoute(first, 1e9, false);
    ego_path_ = RoutePath(ego.route.lanes, "ego");

    // The point of interest: the junction entry (end of the first lane), else the first
    // crosswalk on the route, else the middle of the route.
    double poi_s = -1.0;
    if (ego.route.lanes.size() >= 2) {
      poi_s = BranchS(*ego_path_, ego.route.lanes);
    } else {
      double best = std::numeric_limits<double>::infinity();
      for (const auto& crossing : map_->crossing_paths) {
        for (const Vec2& p : crossing) {
          double s = 0, lateral = 0;
          Project(*ego_path_, p, &s, &lateral);
          if (std::abs(lateral) < 0.5 * spec_.layout.lane_width_m + 0.5 && s < best &&
              s > start_distance) {
            best = s;
          }
        }
      }
      if (std::isfinite(best)) poi_s = best;
    }
    if (poi_s < 0) poi_s = 0.5 * ego_path_->length();
    ego.start_s = std::clamp(poi_s - start_distance, 0.0, std::max(0.0, ego_path_->length() - 1));
    ego.goal_s = -1.0;
    ego.goal_tolerance_m = 2.0;

    ego_plan_.path = ego_path_;
    ego_plan_.start_s = ego.start_s;
    ego_plan_.speed_mps = ego.speed_mps;
    ego_now_ = ego_path_->PointAt(ego.start_s + ego.speed_mps * kCurrentTimeS);

    Placed placed;
    placed.kind = Placed::Kind::kVehicle;
    placed.first_lane = ego.route.lanes.front();
    placed.start_s = ego.start_s;
    placed.start_speed = ego.speed_mps;
    placed.length = ego.length_m;
    placed.width = ego.width_m;
    placed.time_headway = IdmParams{}.time_headway_s;  // The compiler drives the ego with these.
    placed.path = ego_path_;
    placed.radius = HalfDiagonal(ego.length_m, ego.width_m);
    ForecastBoxes(ego_plan_, ego.length_m, ego.width_m, &placed.boxes);
    ego_index_ = moving_.size();
    moving_.push_back(placed);
  }

  // --- Parked vehicles -----------------------------------------------------------------------
  void PlaceParked() {
    const std::size_t n = map_->parking_spaces.size();
    occupied_.assign(n, false);
    parked_box_.assign(n, OrientedBox{});
    if (n == 0) return;
    const double occupancy =
        rng_.Uniform(options_.min_parking_occupancy, options_.max_parking_occupancy);
    for (std::size_t i = 0; i < n; ++i) {
      const OrientedBox& space = map_->parking_spaces[i];
      // A truck over this space and the next one along the row, when both are free.
      const bool try_truck = rng_.Bernoulli(options_.parked_truck_probability);
      const bool fill = rng_.Bernoulli(occupancy);
      if (occupied_[i]) continue;
      if (try_truck && fill && i + 1 < n && !occupied_[i + 1] &&
          AlongNeighbours(space, map_->parking_spaces[i + 1])) {
        const OrientedBox& next = map_->parking_spaces[i + 1];
        const double span = (next.center - space.center).Norm() + space.length;
        OrientedBox truck;
        truck.center = (space.center + next.center) * 0.5;
        truck.heading = space.heading;
        truck.length = std::min(span - 0.6, rng_.Uniform(7.5, 10.0));
        truck.width = std::min(space.width - 0.1, rng_.Uniform(2.3, 2.55));
        if (truck.length > space.length && AddParked(truck, i)) {
          occupied_[i + 1] = true;
          parked_box_[i + 1] = truck;
          continue;
        }
      }
      if (!fill) continue;
      const bool van = rng_.Bernoulli(options_.parked_van_probability);
      double length = van ? rng_.Uniform(5.0, 5.6) : rng_.Uniform(4.2, 4.9);
      double width = van ? rng_.Uniform(1.95, 2.1) : rng_.Uniform(1.75, 1.95);
      // The box's length runs along the space's heading; keep 0.3 m (0.15 m) clear.
      length = std::min(length, space.length - 0.3);
      width = std::min(width, space.width - 0.3);
      if (length < 3.0 || width < 1.4) continue;  // A space too small for a vehicle.
      const Vec2 along = Unit(space.heading);
      const Vec2 across = LeftNormal(along);
      const double slack_along = 0.5 * (space.length - length) - 0.05;
      const double slack_across = 0.5 * (space.width - width) - 0.05;
      OrientedBox car;
      car.center = space.center + along * rng_.Uniform(-slack_along, slack_along) +
                   across * rng_.Uniform(-0.5 * slack_across, 0.5 * slack_across);
      // Nose first or reversed in; the footprint is symmetric, the heading is not.
      car.heading =
          WrapAngle(space.heading + (rng_.Bernoulli(0.5) ? 0.0 : kPi) + rng_.Uniform(-0.02, 0.02));
      car.length = length;
      car.width = width;
      AddParked(car, i);
    }
  }

  static bool AlongNeighbours(const OrientedBox& a, const OrientedBox& b) {
    if (std::abs(WrapAngle(a.heading - b.heading)) > 0.05) return false;
    const Vec2 d = b.center - a.center;
    const Vec2 along = Unit(a.heading);
    const double ds = d.Dot(along);
    const double dn = d.Dot(LeftNormal(along));
    return std::abs(dn) < 0.3 && std::abs(ds) > 0.8 * a.length && std::abs(ds) < 1.3 * a.length;
  }

  bool AddParked(const OrientedBox& box, std::size_t space_index) {
    if (!map_->Contains(box.center)) return false;
    const double radius = HalfDiagonal(box.length, box.width);
    for (const Placed& other : static_) {
      const double reach = radius + other.radius;
      if ((box.center - other.boxes[0].center).SquaredNorm() > reach * reach) continue;
      if (BoxesOverlap(box, other.boxes[0])) return false;
    }
    AgentSpec agent;
    agent.id = next_id_++;
    agent.type = AgentType::kVehicle;
    agent.length_m = box.length;
    agent.width_m = box.width;
    agent.behavior = BehaviorKind::kParked;
    agent.pose = box;
    spec_.agents.push_back(agent);
    Placed placed;
    placed.kind = Placed::Kind::kStatic;
    placed.radius = HalfDiagonal(box.length, box.width);
    placed.boxes.fill(box);
    static_.push_back(placed);
    occupied_[space_index] = true;
    parked_box_[space_index] = box;
    ++num_parked_;
    return true;
  }

  // --- Pedestrians crossing the road ---------------------------------------------------------
  double PedestrianSize() { return rng_.Uniform(0.5, 0.9); }

  // Distance from p to the nearest lane centreline [m].
  double DistanceToLanes(const Vec2& p) const {
    double best = std::numeric_limits<double>::infinity();
    for (std::size_t i = 0; i < simple_lanes_.size(); ++i) {
      if (!MayImprove(SquaredBoxDistance(p, simple_lane_bounds_[i]), best)) continue;
      best = std::min(best, SquaredPolylineDistance(p, simple_lanes_[i]));
    }
    return std::sqrt(best);
  }

  // Whether the straight sight line from the ego's current position to p is free of parked
  // vehicles and buildings (a cheap stand-in for the perception module's ray casting).
  bool VisibleFromEgo(const Vec2& p) const {
    for (const Placed& parked : static_) {
      if (SquaredSegmentDistance(parked.boxes[0].center, ego_now_, p) >
          parked.radius * parked.radius) {
        continue;
      }
      if (SegmentHitsBox(ego_now_, p, parked.boxes[0])) return false;
    }
    for (const MapFeature& feature : map_->features) {
      if (feature.type == MapFeatureType::kStaticObstacle &&
          SegmentHitsPolygon(ego_now_, p, feature.points)) {
        return false;
      }
    }
    return true;
  }

  // Half the extent of a box along the unit direction u [m].
  static double ExtentAlong(const OrientedBox& box, const Vec2& u) {
    const Vec2 axis = Unit(box.heading);
    return 0.5 * box.length * std::abs(axis.Dot(u)) + 0.5 * box.width * std::abs(axis.Cross(u));
  }

  // Whether the segment ab passes within `margin` of a parked vehicle.
  bool SegmentHitsParked(const Vec2& a, const Vec2& b, double margin) const {
    for (const Placed& parked : static_) {
      const double reach = parked.radius + margin;
      if (SquaredSegmentDistance(parked.boxes[0].center, a, b) > reach * reach) continue;
      if (SegmentHitsBox(a, b, Inflate(parked.boxes[0], margin))) return true;
    }
    return false;
  }

  // A walk that does not run into a parked vehicle or another pedestrian.
  // check_vehicles: also keep clear of the vehicles' forecasts (pedestrians who cross the road
  // are yielded to instead).
  bool WalkIsFree(const MotionPlan& plan, double size, bool check_vehicles, Placed* placed) const {
    placed->kind = Placed::Kind::kPedestrian;
    placed->radius = HalfDiagonal(size, size);
    ForecastBoxes(plan, size, size, &placed->boxes);
    // Crossing the road, the path itself (not only the forecast samples) must keep clear of
    // parked vehicles; sidewalks do not reach parking spaces, the forecast suffices there.
    const std::vector<Vec2>& points = plan.path->points();
    for (const Placed& parked : static_) {
      if (check_vehicles) {
        if (Conflicts(*placed, parked, 0.1)) return false;
        continue;
      }
      const OrientedBox grown = Inflate(parked.boxes[0], 0.5 * size);
      const double reach = parked.radius + 0.5 * size;
      for (std::size_t i = 0; i + 1 < points.size(); ++i) {
        if (SquaredSegmentDistance(parked.boxes[0].center, points[i], points[i + 1]) >
            reach * reach) {
          continue;
        }
        if (SegmentHitsBox(points[i], points[i + 1], grown)) return false;
      }
    }
    for (const Placed& other : pedestrians_) {
      if (Conflicts(*placed, other, 0.2)) return false;
    }
    if (check_vehicles) {
      for (const Placed& vehicle : moving_) {
        if (Conflicts(*placed, vehicle, 0.3)) return false;
      }
    }
    for (const Vec2& p : points) {
      if (!map_->Contains(p)) return false;
    }
    return true;
  }

  void AddWalker(const MotionPlan& plan, double size, const Placed& placed, bool crosses) {
    AgentSpec agent;
    agent.id = next_id_++;
    agent.type = AgentType::kPedestrian;
    agent.length_m = size;
    agent.width_m = size;
    AddWalkerAgent(std::move(agent), plan, placed, crosses);
  }

  void AddWalkerAgent(AgentSpec agent, const MotionPlan& plan, const Placed& placed, bool crosses) {
    const double size = agent.width_m;
    agent.behavior = BehaviorKind::kWalkPath;
    agent.route.points = plan.path->points();
    agent.start_s = plan.start_s;
    agent.speed_mps = plan.speed_mps;
    agent.start_time_s = plan.start_time_s;
    agent.stops = plan.stops;
    const bool cyclist = agent.type == AgentType::kCyclist;
    spec_.agents.push_back(std::move(agent));
    pedestrians_.push_back(placed);
    ++(cyclist ? num_cyclists_ : num_pedestrians_);
    if (crosses) {
      Crosser crosser;
      crosser.plan = plan;
      crosser.width_m = size;
      crosser.bounds = PolylineBounds(plan.path->points());
      for (double t = 0.0; t <= kSceneDurationS + 1e-9; t += 0.2) {
        crosser.samples.emplace_back(t, plan.path->PointAt(plan.ArcLengthAt(t)));
      }
      crossers_.push_back(std::move(crosser));
    }
  }

  // The rest of a walk that leaves `from` towards the road along the unit vector to_road and
  // crosses the contiguous run of lanes in front of it: the points from the far kerb on, which
  // end on the far sidewalk's walking line or 1.5 m beyond the last lane; on the far side it
  // turns along `along` (either way) to the nearest opening between parked vehicles. Empty
  // when the line meets no lane.
  std::vector<Vec2> RoadCrossing(const Vec2& from, const Vec2& to_road, const Vec2& along,
                                 double size) const {
    // Walk across the road: march over the contiguous run of lanes in front of `from`.
    double last_on_lane = 0.0;
    bool entered = false;
    for (double t = 0.0; t < 40.0; t += 0.5) {
      const Vec2 p = from + to_road * t;
      if (!map_->Contains(p)) break;
      if (DistanceToLanes(p) < 0.5 * spec_.layout.lane_width_m) {
        last_on_lane = t;
        entered = true;
      } else if (entered && t - last_on_lane > 3.0) {
        break;
      }
    }
    if (!entered) return {};
    // last_on_lane lies within 0.5 m of the far edge of the last lane. Go on to the far
    // sidewalk's walking line when there is one within 8 m, else stop 1.5 m beyond the edge.
    double cross_to = last_on_lane + 1.5;
    for (double t = last_on_lane; t < last_on_lane + 8.0; t += 0.25) {
      const Vec2 p = from + to_road * t;
      bool on_walk = false;
      for (std::size_t k = 0; k < simple_walks_.size() && !on_walk; ++k) {
        on_walk = MayImprove(SquaredBoxDistance(p, simple_walk_bounds_[k]), 0.3 * 0.3) &&
                  SquaredPolylineDistance(p, simple_walks_[k]) < 0.3 * 0.3;
      }
      if (on_walk) {
        cross_to = t;
        break;
      }
    }
    // On the far side, walk along the lane edge to the nearest opening between the parked
    // vehicles there (0..6 m along the road).
    const double edge_t = last_on_lane - 0.5;
    const Vec2 edge = from + to_road * edge_t;
    std::vector<Vec2> far_side = {from + to_road * cross_to};
    if (cross_to > edge_t + 0.5) {
      for (double shift : {0.0, 1.0, -1.0, 2.0, -2.0, 3.0, -3.0, 4.0, -4.0, 5.0, -5.0, 6.0}) {
        const Vec2 turn = edge + along * shift;
        const Vec2 far = turn + to_road * (cross_to - edge_t);
        if (!SegmentHitsParked(turn, far, 0.5 * size + 0.1)) {
          far_side = shift == 0.0 ? std::vector<Vec2>{far} : std::vector<Vec2>{edge, turn, far};
          break;
        }
      }
    }
    return far_side;
  }

  // A pedestrian who walks along the sidewalk behind the parked vehicles (in view during the
  // history where possible) and then steps out between two of them, across the road.
  void AddCrossingBetweenParked() {
    // Gaps between two occupied neighbouring spaces, 10..80 m ahead of the ego's start and
    // beyond its braking distance.
    struct Gap {
      Vec2 point;
      Vec2 along;    // Unit vector along the row.
      Vec2 to_road;  // Unit vector from the gap towards the road.
      double depth;  // Extent of the spaces across the row [m].
      double width;  // Free width between the two vehicles [m].
    };
    std::vector<Gap> gaps;
    const double ego_stop_reach =
        spec_.ego.speed_mps * spec_.ego.speed_mps / (2 * kMaxPlannedDecelMps2) + spec_.ego.length_m;
    const std::size_t n = map_->parking_spaces.size();
    for (std::size_t i = 0; i + 1 < n; ++i) {
      for (std::size_t j = i + 1; j < std::min(n, i + 3); ++j) {
        if (!occupied_[i] || !occupied_[j]) continue;
        const OrientedBox& a = map_->parking_spaces[i];
        const OrientedBox& b = map_->parking_spaces[j];
        if (BoxesOverlap(parked_box_[i], parked_box_[j])) continue;  // One truck on both.
        Gap gap;
        gap.point = (a.center + b.center) * 0.5;
        const Vec2 d = b.center - a.center;
        const double dn = d.Norm();
        if (dn < 1e-6 || dn > 1.3 * std::max(a.length, a.width)) continue;
        gap.along = d * (1.0 / dn);
        gap.to_road = LeftNormal(gap.along);
        // Centre the walk between the two vehicles' facing ends (not between the spaces).
        const double end_i =
            parked_box_[i].center.Dot(gap.along) + ExtentAlong(parked_box_[i], gap.along);
        const double start_j =
            parked_box_[j].center.Dot(gap.along) - ExtentAlong(parked_box_[j], gap.along);
        gap.width = start_j - end_i;
        gap.point = gap.point + gap.along * (0.5 * (end_i + start_j) - gap.point.Dot(gap.along));
        const bool along_heading = std::abs(gap.along.Dot(Unit(a.heading))) > 0.7;
        gap.depth = along_heading ? a.width : a.length;
        const Vec2 probe = gap.point + gap.to_road * (0.5 * gap.depth + 1.0);
        const Vec2 probe_back = gap.point - gap.to_road * (0.5 * gap.depth + 1.0);
        if (DistanceToLanes(probe_back) < DistanceToLanes(probe)) gap.to_road = gap.to_road * -1.0;
        double s = 0, lateral = 0;
        Project(*ego_path_, gap.point, &s, &lateral);
        const double ahead = s - spec_.ego.start_s;
        if (ahead < std::max(10.0, ego_stop_reach + 2.0) || ahead > 80.0) continue;
        if (std::abs(lateral) > 15.0) continue;
        gaps.push_back(gap);
      }
    }
    for (int attempt = 0; attempt < 6 && !gaps.empty(); ++attempt) {
      const Gap& gap = gaps[rng_.Index(gaps.size())];
      const double size = PedestrianSize();
      if (gap.width < size + 0.3) continue;
      const double behind = 0.5 * gap.depth + rng_.Uniform(1.0, 2.0);
      const Vec2 corner = gap.point - gap.to_road * behind;
      const std::vector<Vec2> far_side = RoadCrossing(gap.point, gap.to_road, gap.along, size);
      if (far_side.empty()) continue;
      const double side = rng_.Sign();
      MotionPlan plan;
      plan.speed_mps = rng_.Uniform(options_.min_walking_speed_mps, options_.max_walking_speed_mps);
      plan.start_s = 0.0;
      if (attempt < 4) {
        // Walk along the sidewalk from step 0 and reach the gap 2..5.5 s into the scene;
        // prefer a start the ego can see.
        plan.start_time_s = 0.0;
        Vec2 start = corner + gap.along * (side * 4.0);
        for (int k = 0; k < 5; ++k) {
          const double along = std::max(2.0, plan.speed_mps * rng_.Uniform(2.0, 5.5) - behind);
          start = corner + gap.along * (side * along);
          if (VisibleFromEgo(start)) break;
        }
        std::vector<Vec2> points = {start, corner, gap.point};
        points.insert(points.end(), far_side.begin(), far_side.end());
        plan.path = std::make_shared<const PathGeometry>(Simplify(points));
      } else {
        // No room behind the row (a parking lot's back-to-back rows): wait in the gap itself
        // and step out 1..4 s into the scene.
        plan.start_time_s = rng_.Uniform(1.0, 4.0);
        const Vec2 start = gap.point - gap.to_road * (0.5 * gap.depth - 0.5);
        std::vector<Vec2> points = {start, gap.point};
        points.insert(points.end(), far_side.begin(), far_side.end());
        plan.path = std::make_shared<const PathGeometry>(Simplify(points));
      }
      Placed placed;
      if (!WalkIsFree(plan, size, false, &placed)) continue;
      AddWalker(plan, size, placed, true);
      return;
    }
  }

  // A cyclist or pedestrian who comes out of an alley between two buildings ahead of the ego
  // and crosses the road: hidden by the buildings until the alley mouth, and often by a
  // parked vehicle beyond it. It is added after every other agent, so nobody yields to it: it
  // keeps clear of every agent's forecast instead (ClearOfMovers), crossing in a gap in traffic.
  void AddCrossingFromAlley() {
    struct Mouth {
      Vec2 back;     // The alley's far end, behind the buildings.
      Vec2 mouth;    // The middle of the alley where the block fronts face the road.
      Vec2 to_road;  // Unit vector out of the alley.
      double depth;  // Alley length [m].
    };
    std::vector<Mouth> mouths;
    const double ego_stop_reach =
        spec_.ego.speed_mps * spec_.ego.speed_mps / (2 * kMaxPlannedDecelMps2) + spec_.ego.length_m;
    for (const std::vector<Vec2>& alley : map_->alley_paths) {
      Mouth m;
      m.back = alley.front();
      m.mouth = alley.back();
      const Vec2 d = m.mouth - m.back;
      m.depth = d.Norm();
      if (m.depth < 2.0) continue;
      m.to_road = d * (1.0 / m.depth);
      if (!map_->Contains(m.back) || !map_->Contains(m.mouth)) continue;
      double s = 0, lateral = 0;
      Project(*ego_path_, m.mouth, &s, &lateral);
      const double ahead = s - spec_.ego.start_s;
      if (ahead < std::max(10.0, ego_stop_reach + 2.0) || ahead > 80.0) continue;
      if (std::abs(lateral) > 20.0) continue;
      mouths.push_back(m);
    }
    if (mouths.empty()) return;
    const bool cyclist = rng_.Bernoulli(options_.alley_cyclist_share);
    AgentSpec agent;
    agent.type = cyclist ? AgentType::kCyclist : AgentType::kPedestrian;
    agent.length_m = cyclist ? rng_.Uniform(1.6, 1.9) : PedestrianSize();
    agent.width_m = cyclist ? rng_.Uniform(0.6, 0.8) : agent.length_m;
    const double speed =
        cyclist ? rng_.Uniform(3.0, 6.0)
                : rng_.Uniform(options_.min_walking_speed_mps, options_.max_walking_speed_mps);
    const double half = 0.5 * agent.length_m;
    const double to_walk = spec_.layout.building_setback_m + 0.5 * spec_.layout.sidewalk_width_m;
    for (int attempt = 0; attempt < 8; ++attempt) {
      const Mouth& m = mouths[rng_.Index(mouths.size())];
      const Vec2 along = LeftNormal(m.to_road);
      // Out of the alley onto the sidewalk's walking line, then between the parked vehicles
      // (straight on, or a few metres along the sidewalk to an opening) and across.
      const Vec2 on_walk = m.mouth + m.to_road * to_walk;
      std::vector<Vec2> far_side;
      double kerb_shift = 0.0;
      for (double shift : {0.0, 2.0, -2.0, 4.0, -4.0, 6.0, -6.0}) {
        const Vec2 from = on_walk + along * shift;
        std::vector<Vec2> rest = RoadCrossing(from, m.to_road, along, agent.width_m);
        if (rest.empty() || SegmentHitsParked(from, rest.front(), 0.5 * agent.width_m + 0.1))
          continue;
        far_side = std::move(rest);
        kerb_shift = shift;
        break;
      }
      const Vec2 kerb_start = on_walk + along * kerb_shift;
      if (far_side.empty()) continue;
      MotionPlan plan;
      plan.speed_mps = speed;
      plan.start_s = 0.0;
      // Set off from step 0, or wait inside the alley and set off 0..3 s into the scene; start
      // as far back in the alley as reaching the first lane 2.5..7 s into the scene asks (at
      // least 0.5 m behind the mouth, at most its depth).
      plan.start_time_s = rng_.Bernoulli(0.5) ? 0.0 : rng_.Uniform(0.0, 3.0);
      const double arrive_s = rng_.Uniform(2.5, 7.0);
      double to_lane = 0.0;
      while (to_lane < 20.0 &&
             DistanceToLanes(kerb_start + m.to_road * to_lane) >= 0.5 * spec_.layout.lane_width_m)
        to_lane += 0.25;
      const double entry_m = to_walk + Distance(on_walk, kerb_start) + to_lane;
      const double behind = std::clamp(speed * (arrive_s - plan.start_time_s) - entry_m, 0.5,
                                       std::max(0.5, m.depth - half));
      std::vector<Vec2> points = {m.mouth - m.to_road * behind, m.mouth, on_walk};
      if (kerb_shift != 0.0) points.push_back(kerb_start);
      points.insert(points.end(), far_side.begin(), far_side.end());
      plan.path = std::make_shared<const PathGeometry>(Simplify(points));
      // On a lane at least a second before the scene ends (a slow walker from deep in a long
      // alley may not be).
      if (plan.TimeAt(behind + entry_m + 0.5) > kSceneDurationS - 1.0) continue;
      bool hits = false;
      for (std::size_t i = 0; i + 1 < points.size() && !hits; ++i)
        hits = SegmentHitsParked(points[i], points[i + 1], 0.5 * agent.width_m + 0.1);
      if (hits) continue;
      Placed placed;
      if (!WalkIsFree(plan, agent.length_m, true, &placed)) continue;
      if (!ClearOfMovers(plan, agent.length_m, agent.width_m, kAlleyCrosserClearanceM)) continue;
      agent.id = next_id_++;
      agent.behavior = BehaviorKind::kWalkPath;
      AddWalkerAgent(std::move(agent), plan, placed, true);
      return;
    }
  }

  // Whether a box of this size on `plan` keeps `clearance` from every moving vehicle's and
  // pedestrian's forecast, checked every 0.1 s with the forecasts interpolated between their
  // samples (they are 0.5 s apart, too coarse for a cyclist passing a car).
  bool ClearOfMovers(const MotionPlan& plan, double length, double width, double clearance) const {
    const double own_radius = HalfDiagonal(length, width);
    for (int step = 0; step * 0.1 <= (kForecastSamples - 1) * kForecastStepS + 1e-9; ++step) {
      const double t = step * 0.1;
      const double s = plan.ArcLengthAt(t);
      const OrientedBox own = Inflate(
          OrientedBox{plan.path->PointAt(s), plan.path->HeadingAt(s), length, width}, clearance);
      const int k = std::min(kForecastSamples - 2, static_cast<int>(t / kForecastStepS));
      const double f = std::clamp(t / kForecastStepS - k, 0.0, 1.0);
      for (const std::vector<Placed>* group : {&moving_, &pedestrians_}) {
        for (const Placed& other : *group) {
          const OrientedBox& a = other.boxes[k];
          const OrientedBox& b = other.boxes[k + 1];
          const Vec2 center = a.center * (1.0 - f) + b.center * f;
          const double reach = own_radius + other.radius + 2.0 * clearance;
          if ((center - own.center).SquaredNorm() > reach * reach) continue;
          if (BoxesOverlap(
                  own, OrientedBox{center, f < 0.5 ? a.heading : b.heading, a.length, a.width})) {
            return false;
          }
        }
      }
    }
    return true;
  }

  // A pedestrian who walks a few metres along the sidewalk to a crosswalk and crosses it.
  void AddCrosswalkCrossing() {
    // Prefer the crosswalk nearest to the ego's route ahead.
    std::vector<std::size_t> order(map_->crossing_paths.size());
    for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
    const Vec2 ahead = ego_path_->PointAt(spec_.ego.start_s + 25.0);
    std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
      return PointPolylineDistance(ahead, map_->crossing_paths[a]) <
             PointPolylineDistance(ahead, map_->crossing_paths[b]);
    });
    for (int attempt = 0; attempt < 3; ++attempt) {
      const bool nearest = rng_.Bernoulli(0.6);
      const std::size_t pick = nearest ? order[0] : order[rng_.Index(order.size())];
      std::vector<Vec2> crossing = Simplify(map_->crossing_paths[pick]);
      if (crossing.size() < 2) continue;
      if (rng_.Bernoulli(0.5)) std::reverse(crossing.begin(), crossing.end());
      // Approach: 3..10 m along the kerb, perpendicular to the crossing direction.
      const Vec2 dir = crossing[1] - crossing[0];
      const double dn = dir.Norm();
      if (dn < 1e-6) continue;
      const Vec2 along_kerb = LeftNormal(dir * (1.0 / dn)) * rng_.Sign();
      const Vec2 start = crossing.front() + along_kerb * rng_.Uniform(3.0, 10.0);
      std::vector<Vec2> points = {start};
      points.insert(points.end(), crossing.begin(), crossing.end());
      MotionPlan plan;
      plan.path = std::make_shared<const PathGeometry>(Simplify(points));
      plan.speed_mps = rng_.Uniform(options_.min_walking_speed_mps, options_.max_walking_speed_mps);
      plan.start_s = 0.0;
      plan.start_time_s = rng_.Uniform(0.0, 2.5);
      const double size = PedestrianSize();
      Placed placed;
      if (!WalkIsFree(plan, size, false, &placed)) continue;
      AddWalker(plan, size, placed, true);
      return;
    }
  }

  // Stops that make a driver on `plan` wait for every crossing pedestrian it would otherwise
  // meet. Returns false when a pedestrian cannot be yielded to (the vehicle starts too close).
  bool AddYieldStops(MotionPlan* plan, double length, double width) const {
    if (crossers_.empty()) return true;
    const Aabb& path_bounds = plan->path->bounds();
    const double reach = 0.5 * width + 1.2;
    for (const Crosser& crosser : crossers_) {
      if (!path_bounds.Overlaps(crosser.bounds, reach)) continue;
      double t_in = std::numeric_limits<double>::infinity(), t_out = -t_in;
      double s_lo = std::numeric_limits<double>::infinity(), s_hi = -s_lo;
      for (const auto& [t, p] : crosser.samples) {
        const double margin = reach + 0.5 * crosser.width_m;
        if (p.x < path_bounds.lo.x - margin || p.x > path_bounds.hi.x + margin ||
            p.y < path_bounds.lo.y - margin || p.y > path_bounds.hi.y + margin) {
          continue;
        }
        // Farther than the margin from every segment: the lateral test below fails anyway.
        if (!plan->path->Near(p, margin)) continue;
        double s = 0, lateral = 0;
        Project(*plan->path, p, &s, &lateral);
        if (s <= 0.0 || s >= plan->path->length()) continue;
        if (std::abs(lateral) > reach + 0.5 * crosser.width_m) continue;
        t_in = std::min(t_in, t);
        t_out = std::max(t_out, t);
        s_lo = std::min(s_lo, s);
        s_hi = std::max(s_hi, s);
      }
      if (!std::isfinite(t_in)) continue;
      const double front = 0.5 * length;
      const double stop_s = s_lo - front - 2.0;
      // When the vehicle clears the crossing before the pedestrian arrives: nothing to do.
      const double t_clear = plan->TimeAt(s_hi + front + 1.0);
      if (t_clear < t_in - 1.0) continue;
      // When it reaches the stop point after the pedestrian has left: nothing to do.
      const double t_reach = plan->TimeAt(stop_s);
      if (t_reach > t_out + 1.0) continue;
      // It must be able to stop in front of the crossing.
      const double room = stop_s - plan->ArcLengthAt(0.0);
      const double v = plan->speed_mps;
      if (room < v * v / (2 * kMaxPlannedDecelMps2)) return false;
      StopSpec stop;
      stop.at_s = stop_s;
      stop.duration_s = std::max(0.5, t_out + 1.0 - t_reach);
      InsertStop(stop, &plan->stops);
    }
    return true;
  }

  // Inserts a stop keeping at_s strictly increasing; a stop within 0.5 m of an existing one
  // merges into it (the longer wait wins).
  static void InsertStop(const StopSpec& stop, std::vector<StopSpec>* stops) {
    for (StopSpec& other : *stops) {
      if (std::abs(other.at_s - stop.at_s) < 0.5) {
        other.duration_s = std::max(other.duration_s, stop.duration_s);
        return;
      }
    }
    auto it = std::lower_bound(stops->begin(), stops->end(), stop.at_s,
                               [](const StopSpec& a, double s) { return a.at_s < s; });
    stops->insert(it, stop);
  }

  void YieldEgo() {
    if (!AddYieldStops(&ego_plan_, spec_.ego.length_m, spec_.ego.width_m)) {
      // The crossing pedestrians were chosen ahead of the ego's stopping distance; should a
      // forecast still disagree, the ego keeps its plan (the scene stays valid).
    }
    spec_.ego.stops = ego_plan_.stops;
    ForecastBoxes(ego_plan_, spec_.ego.length_m, spec_.ego.width_m, &moving_[ego_index_].boxes);
  }

  // --- Moving vehicles -----------------------------------------------------------------------
  // False when `leader` stands in `follower`'s lane ahead of it (as the compiler's leader
  // detection sees it) closer than IDM's equilibrium gap plus the braking distance for the
  // speed difference at 3 m/s^2.
  static bool SafeStartGap(const Placed& follower, const Placed& leader) {
    const double v = follower.start_speed;
    const double look = 20.0 + 6.0 * v + leader.length;
    if ((leader.boxes[0].center - follower.boxes[0].center).SquaredNorm() > look * look) {
      return true;
    }
    double s = 0, lateral = 0;
    Project(*follower.path, leader.boxes[0].center, &s, &lateral);
    if (std::abs(lateral) > 0.5 * (follower.width + leader.width) + 0.5) return true;
    const double ahead = s - follower.start_s;
    if (ahead <= 0.0 || ahead > look) return true;
    const double gap = ahead - 0.5 * (leader.length + follower.length);
    const double closing = std::max(0.0, v * v - leader.start_speed * leader.start_speed);
    // IDM's equilibrium gap s0 + v T (s0 <= 3 m) plus the braking for the speed difference.
    return gap >= 3.0 + v * follower.time_headway + closing / (2 * kMaxPlannedDecelMps2);
  }

  // Tries to add one driver on `lanes` at `start_s`. Returns true when it was added.
  bool TryAddDriver(AgentType type, const std::vector<std::string>& lanes, double start_s,
                    double speed, double length, double width, std::vector<StopSpec> stops,
                    double start_time_s) {
    MotionPlan plan;
    plan.path = RoutePath(lanes, "generated vehicle");
    if (plan.path->empty() || start_s < 0 || start_s > plan.path->length() - 1.0) return false;
    plan.start_s = start_s;
    plan.speed_mps = speed;
    plan.start_time_s = start_time_s;
    plan.stops = std::move(stops);
    if (!map_->Contains(plan.path->PointAt(start_s))) return false;
    if (!AddYieldStops(&plan, length, width)) return false;
    Placed placed;
    placed.kind = Placed::Kind::kVehicle;
    placed.first_lane = lanes.front();
    placed.start_s = start_s;
    // The compiler starts a driver at its desired speed unless it waits.
    placed.start_speed =
        start_time_s > 0.0 || (!plan.stops.empty() && plan.stops.front().at_s <= start_s + 1e-9)
            ? 0.0
            : speed;
    IdmParams idm;
    idm.time_headway_s = rng_.Uniform(1.0, 2.0);
    idm.min_gap_m = rng_.Uniform(1.5, 3.0);
    idm.max_accel_mps2 = rng_.Uniform(1.0, 2.0);
    idm.comfort_decel_mps2 = rng_.Uniform(1.5, 2.5);
    placed.time_headway = idm.time_headway_s;
    placed.length = length;
    placed.width = width;
    placed.radius = HalfDiagonal(length, width);
    placed.path = plan.path;
    ForecastBoxes(plan, length, width, &placed.boxes);
    for (const Placed& other : moving_) {
      // IDM keeps a safe gap to a leader once it has one; require one at the start, so that
      // nobody starts with an emergency stop.
      if (!SafeStartGap(placed, other) || !SafeStartGap(other, placed)) return false;
      if (other.first_lane == placed.first_lane) continue;  // IDM handles one lane.
      if (Conflicts(placed, other, kMovingMarginM)) return false;
    }
    for (const Placed& other : pedestrians_) {
      if (Conflicts(placed, other, 0.3)) return false;
    }
    AgentSpec agent;
    agent.id = next_id_++;
    agent.type = type;
    agent.length_m = length;
    agent.width_m = width;
    agent.behavior = BehaviorKind::kDriveRoute;
    agent.route.lanes = lanes;
    agent.start_s = start_s;
    agent.speed_mps = speed;
    agent.start_time_s = start_time_s;
    agent.stops = plan.stops;
    agent.idm = idm;
    spec_.agents.push_back(std::move(agent));
    moving_.push_back(std::move(placed));
    return true;
  }

  void AddMovingVehicles() {
    const int target = rng_.Int(options_.min_moving_vehicles, options_.max_moving_vehicles);
    int added = 0;
    for (int attempt = 0; attempt < 4 * target + 4 && added < target; ++attempt) {
      // Mostly from where traffic enters the map, sometimes from any lane (leaving a junction,
      // inside a parking lot).
      const bool from_entry = rng_.Bernoulli(0.7);
      const std::size_t first = from_entry ? entry_lanes_[rng_.Index(entry_lanes_.size())]
                                           : drivable_lanes_[rng_.Index(drivable_lanes_.size())];
      std::vector<std::string> lanes = RandomRoute(first, 1e9, false);
      const PathPtr route_path = RoutePath(lanes, "generated vehicle");
      const double branch_s = BranchS(*route_path, lanes);
      const double first_length = branch_s > 0 ? branch_s : route_path->length();
      const bool truck = rng_.Bernoulli(options_.moving_truck_probability);
      const double length = truck ? rng_.Uniform(7.5, 11.0) : rng_.Uniform(4.2, 5.0);
      const double width = truck ? rng_.Uniform(2.3, 2.55) : rng_.Uniform(1.75, 1.95);
      double speed = map_->lanes[first].speed_limit_mps > 0
                         ? map_->lanes[first].speed_limit_mps * rng_.Uniform(0.6, 1.0)
                         : rng_.Uniform(5.0, 10.0);
      // Start near the ego so that the scene is dense where it matters: on the first lane,
      // 5..50 m before its end (junction) or anywhere on a single-lane route.
      double start_s;
      if (branch_s > 0) {
        start_s = first_length -
                  rng_.Uniform(5.0, std::max(5.0, std::min(50.0, first_length - 0.5 * length)));
      } else {
        start_s = rng_.Uniform(0.5 * length, std::max(0.5 * length, first_length - 10.0));
      }
      std::vector<StopSpec> stops;
      double start_time_s = 0.0;
      const bool stop_at_line =
          branch_s > 0 && rng_.Bernoulli(options_.stop_at_junction_probability);
      const double wait_s = rng_.Uniform(1.5, 4.5);
      if (stop_at_line) {
        StopSpec stop;
        stop.at_s = StopLineS(*route_path, branch_s) - 0.5 * length;
        stop.duration_s = wait_s;
        // Approach slowly (4..7 m/s) and arrive at the line within the scene: start 2..15 m
        // beyond the braking distance before it, or (one in four) already waiting at it.
        speed = std::min(speed, rng_.Uniform(4.0, 7.0));
        const double braking = speed * speed / (2 * kMaxPlannedDecelMps2);
        start_s = rng_.Bernoulli(0.25) ? stop.at_s : stop.at_s - braking - rng_.Uniform(2.0, 15.0);
        if (stop.at_s - start_s < braking) {
          // Too close to brake for the line: already waiting at it.
          start_s = stop.at_s;
          start_time_s = wait_s;
        } else {
          stops.push_back(stop);
        }
      }
      if (start_s < 0.5 * length || !TryAddDriver(AgentType::kVehicle, lanes, start_s, speed,
                                                  length, width, stops, start_time_s)) {
        continue;
      }
      ++added;
      ++num_moving_;
      if (stop_at_line && added < target && rng_.Bernoulli(options_.queue_probability)) {
        // A queue: followers on the same route, each a gap behind the one in front.
        const int followers = rng_.Int(1, 3);
        double front_s = start_s - 0.5 * length;
        for (int k = 0; k < followers && added < target; ++k) {
          const double follower_length = rng_.Uniform(4.2, 5.0);
          const double gap = rng_.Uniform(2.5, 6.0) + 0.6 * speed;
          const double s = front_s - gap - 0.5 * follower_length;
          if (s < 0.5 * follower_length) break;
          // Behind a waiting leader the queue waits too and starts up one by one.
          const double follower_start = start_time_s > 0 ? start_time_s + 0.8 * (k + 1) : 0.0;
          if (!TryAddDriver(AgentType::kVehicle, lanes, s, speed, follower_length,
                            rng_.Uniform(1.75, 1.95), stops, follower_start)) {
            break;
          }
          ++added;
          ++num_moving_;
          front_s = s - 0.5 * follower_length;
        }
      }
    }
  }

  // --- Cyclists --------------------------------------------------------------------------------
  void AddCyclists() {
    const int target = rng_.Int(options_.min_cyclists, options_.max_cyclists);
    std::vector<std::size_t> kerb;
    for (std::size_t i : entry_lanes_) {
      if (IsKerbLane(map_->lanes[i].name)) kerb.push_back(i);
    }
    if (kerb.empty()) kerb = entry_lanes_;
    int added = 0;
    for (int attempt = 0; attempt < 4 * target && added < target; ++attempt) {
      const std::size_t first = kerb[rng_.Index(kerb.size())];
      const std::vector<std::string> lanes = RandomRoute(first, 1e9, true);
      const double first_length = lane_length_[first];
      const double length = rng_.Uniform(1.6, 1.9);
      const double width = rng_.Uniform(0.6, 0.8);
      const double speed = rng_.Uniform(3.5, 6.5);
      const double start_s = first_length - rng_.Uniform(5.0, std::max(5.0, first_length - 2.0));
      if (TryAddDriver(AgentType::kCyclist, lanes, std::max(1.0, start_s), speed, length, width, {},
                       0.0)) {
        ++added;
        ++num_cyclists_;
      }
    }
  }

  // --- Sidewalk pedestrians --------------------------------------------------------------------
  void AddSidewalkPedestrians() {
    if (map_->sidewalk_paths.empty()) return;
    const int target = rng_.Int(options_.min_pedestrians, options_.max_pedestrians);
    // Sidewalk stretches within 45 m of the ego now.
    std::vector<std::pair<std::size_t, double>> spots;  // (path, arc length)
    std::vector<PathPtr> paths;
    std::vector<PathPtr> reversed_paths(map_->sidewalk_paths.size());  // Built when first used.
    for (std::size_t i = 0; i < map_->sidewalk_paths.size(); ++i) {
      paths.push_back(std::make_shared<const PathGeometry>(Simplify(map_->sidewalk_paths[i])));
      const PathGeometry& path = *paths.back();
      if (path.empty()) continue;
      for (double s = 0.0; s <= path.length(); s += 4.0) {
        if (Distance(path.PointAt(s), ego_now_) < 45.0) spots.emplace_back(i, s);
      }
    }
    if (spots.empty()) return;
    int added = 0;
    for (int attempt = 0; attempt < 3 * target && added < target; ++attempt) {
      const auto& spot = spots[rng_.Index(spots.size())];
      const PathGeometry& path = *paths[spot.first];
      const double size = PedestrianSize();
      MotionPlan plan;
      const bool forward = rng_.Bernoulli(0.5);
      if (forward) {
        plan.path = paths[spot.first];
      } else {
        PathPtr& reversed_path = reversed_paths[spot.first];
        if (!reversed_path) {
          std::vector<Vec2> reversed = path.points();
          std::reverse(reversed.begin(), reversed.end());
          reversed_path = std::make_shared<const PathGeometry>(std::move(reversed));
        }
        plan.path = reversed_path;
      }
      const double s0 = std::clamp(spot.second + rng_.Uniform(-2.0, 2.0), 0.5,
                                   std::max(0.5, path.length() - 0.5));
      plan.start_s = forward ? s0 : path.length() - s0;
      const bool standing = rng_.Bernoulli(options_.standing_pedestrian_probability);
      plan.speed_mps = rng_.Uniform(options_.min_walking_speed_mps, options_.max_walking_speed_mps);
      plan.start_time_s = standing ? kSceneDurationS + 1.0 : 0.0;
      Placed placed;
      if (!WalkIsFree(plan, size, true, &placed)) continue;
      AddWalker(plan, size, placed, false);
      ++added;
    }
  }

  const GeneratorOptions& options_;
  const std::uint64_t seed_;
  Random rng_;
  ScenarioSpec spec_;
  std::shared_ptr<const RoadMap> map_;  // Shared with CompileScenario via SharedRoadMap.
  std::vector<bool> has_predecessor_;
  std::vector<std::size_t> entry_lanes_;     // Lanes no other lane leads into.
  std::vector<std::size_t> drivable_lanes_;  // Lanes with at least two points.
  static constexpr std::size_t kNoLane = static_cast<std::size_t>(-1);
  std::vector<std::vector<std::size_t>> successors_;  // Per lane: index of each successor name
                                                      // (kNoLane for an unknown name).
  std::vector<double> lane_length_;                   // Per lane: centreline length [m].
  std::vector<std::vector<Vec2>> simple_lanes_;       // Lane centrelines, Simplify()'d.
  std::vector<Aabb> simple_lane_bounds_;              // Bounding box of each simple lane.
  std::vector<std::vector<Vec2>> simple_walks_;       // Sidewalk walking lines, Simplify()'d.
  std::vector<Aabb> simple_walk_bounds_;              // Bounding box of each simple walk.
  PathPtr ego_path_;
  // Routes built so far, by lane sequence.
  std::vector<std::pair<std::vector<std::string>, PathPtr>> route_cache_;
  MotionPlan ego_plan_;
  Vec2 ego_now_;
  std::size_t ego_index_ = 0;
  std::vector<bool> occupied_;
  std::vector<OrientedBox> parked_box_;
  std::vector<Placed> static_;
  std::vector<Placed> moving_;
  std::vector<Placed> pedestrians_;
  std::vector<Crosser> crossers_;
  std::int64_t next_id_ = 2;
  int num_parked_ = 0;
  int num_moving_ = 0;
  int num_pedestrians_ = 0;
  int num_cyclists_ = 0;
};

}  // namespace

void ValidateGeneratorOptions(const GeneratorOptions& o) {
  if (o.layout) {
    const int kind = static_cast<int>(*o.layout);
    if (kind < 1 || kind > 4) {
      throw std::invalid_argument("GeneratorOptions.layout is not a known LayoutKind, got " +
                                  std::to_string(kind));
    }
  }
  RequireAtLeast("min_lanes_per_direction", o.min_lanes_per_direction, 1, "at least 1");
  RequireAtMost("max_lanes_per_direction", o.max_lanes_per_direction, 4, "at most 4");
  RequireRange("min_lanes_per_direction", o.min_lanes_per_direction, "max_lanes_per_direction",
               o.max_lanes_per_direction);
  RequireAtLeast("min_lane_width_m", o.min_lane_width_m, 2.5, "at least 2.5 m");
  RequireAtMost("max_lane_width_m", o.max_lane_width_m, 5.0, "at most 5 m");
  RequireRange("min_lane_width_m", o.min_lane_width_m, "max_lane_width_m", o.max_lane_width_m);
  RequireAtLeast("min_arm_length_m", o.min_arm_length_m, 40.0, "at least 40 m");
  RequireAtMost("max_arm_length_m", o.max_arm_length_m, 200.0, "at most 200 m");
  RequireRange("min_arm_length_m", o.min_arm_length_m, "max_arm_length_m", o.max_arm_length_m);
  {
    // A junction arm must exceed the junction box (half size: lanes, a parking lane of up to
    // 2.6 m and a 6 m kerb radius) by 20 m.
    const double needed = o.max_lanes_per_direction * o.max_lane_width_m + 2.6 + 6.0 + 20.0;
    if (o.min_arm_length_m < needed) {
      throw std::invalid_argument(
          "GeneratorOptions.min_arm_length_m (" + FormatValue(o.min_arm_length_m) +
          ") must be at least " + FormatValue(needed) + " m with max_lanes_per_direction " +
          std::to_string(o.max_lanes_per_direction) + " and max_lane_width_m " +
          FormatValue(o.max_lane_width_m) + " (junction box plus 20 m)");
    }
  }
  RequireProbability("parking_lane_probability", o.parking_lane_probability);
  RequireProbability("buildings_probability", o.buildings_probability);
  RequireProbability("crosswalks_probability", o.crosswalks_probability);
  RequireProbability("min_parking_occupancy", o.min_parking_occupancy);
  RequireProbability("max_parking_occupancy", o.max_parking_occupancy);
  RequireRange("min_parking_occupancy", o.min_parking_occupancy, "max_parking_occupancy",
               o.max_parking_occupancy);
  RequireProbability("parked_van_probability", o.parked_van_probability);
  RequireProbability("parked_truck_probability", o.parked_truck_probability);
  RequireAtLeast("min_moving_vehicles", o.min_moving_vehicles, 0, "non-negative");
  RequireAtMost("max_moving_vehicles", o.max_moving_vehicles, 200, "at most 200");
  RequireRange("min_moving_vehicles", o.min_moving_vehicles, "max_moving_vehicles",
               o.max_moving_vehicles);
  RequireProbability("moving_truck_probability", o.moving_truck_probability);
  RequireProbability("stop_at_junction_probability", o.stop_at_junction_probability);
  RequireProbability("queue_probability", o.queue_probability);
  RequireAtLeast("min_pedestrians", o.min_pedestrians, 0, "non-negative");
  RequireAtMost("max_pedestrians", o.max_pedestrians, 200, "at most 200");
  RequireRange("min_pedestrians", o.min_pedestrians, "max_pedestrians", o.max_pedestrians);
  RequireProbability("standing_pedestrian_probability", o.standing_pedestrian_probability);
  RequireProbability("crossing_between_parked_probability", o.crossing_between_parked_probability);
  RequireProbability("crossing_at_crosswalk_probability", o.crossing_at_crosswalk_probability);
  RequireProbability("alley_crossing_probability", o.alley_crossing_probability);
  RequireProbability("alley_cyclist_share", o.alley_cyclist_share);
  RequireAtLeast("min_walking_speed_mps", o.min_walking_speed_mps, 0.1, "at least 0.1 m/s");
  RequireAtMost("max_walking_speed_mps", o.max_walking_speed_mps, 4.0, "at most 4 m/s");
  RequireRange("min_walking_speed_mps", o.min_walking_speed_mps, "max_walking_speed_mps",
               o.max_walking_speed_mps);
  RequireAtLeast("min_cyclists", o.min_cyclists, 0, "non-negative");
  RequireAtMost("max_cyclists", o.max_cyclists, 200, "at most 200");
  RequireRange("min_cyclists", o.min_cyclists, "max_cyclists", o.max_cyclists);
  RequireAtLeast("min_ego_speed_mps", o.min_ego_speed_mps, 0.5, "at least 0.5 m/s");
  RequireAtMost("max_ego_speed_mps", o.max_ego_speed_mps, 25.0, "at most 25 m/s");
  RequireRange("min_ego_speed_mps", o.min_ego_speed_mps, "max_ego_speed_mps", o.max_ego_speed_mps);
  RequireAtLeast("min_ego_start_distance_m", o.min_ego_start_distance_m, 0.0, "non-negative");
  RequireRange("min_ego_start_distance_m", o.min_ego_start_distance_m, "max_ego_start_distance_m",
               o.max_ego_start_distance_m);
}

ScenarioSpec GenerateScenarioSpec(const GeneratorOptions& options, std::uint64_t seed) {
  ValidateGeneratorOptions(options);
  return Generator(options, seed).Run();
}

Scene GenerateScene(const GeneratorOptions& options, std::uint64_t seed) {
  return CompileScenario(GenerateScenarioSpec(options, seed));
}

}  // namespace occplan
