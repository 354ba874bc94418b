// The four road layouts: map features, named lanes, parking spaces and walking lines.
//
// Geometry is built in local frames: an arm frame (a along the arm, away from the junction
// centre; b to the left of a) and a corner frame (p along one arm, q along its counter-clockwise
// neighbour). docs/layouts.md describes every layout with its dimensions.
#include <algorithm>
#include <cmath>
#include <sstream>
#include <string>
#include <vector>

#include "occplan/scenario/layout.h"

namespace occplan {
namespace {

// Spacing of the sampled points of lanes, curves and walking paths [m].
constexpr double kSampleStep = 1.0;
// Spacing of the points of straight painted lines and road edges [m] (fewer points to carry).
constexpr double kLineStep = 5.0;
// Kerb radius at junction corners [m]; sidewalk_width_m stays below it so corners stay simple.
constexpr double kKerbRadius = 6.0;
// Crosswalk width along the road [m] and its distance from the junction box [m].
constexpr double kCrosswalkWidth = 4.0;
constexpr double kCrosswalkOffset = 0.5;
// Pitch of kerb-side parking spaces [m] and the marked length of one space [m].
constexpr double kParkingPitch = 6.0;
constexpr double kParkingSpaceLength = 5.5;
// Building blocks along a road: lengths cycle through this pattern, separated by alleys [m].
constexpr double kBlockLengths[] = {18.0, 26.0, 14.0, 22.0};
constexpr double kAlleyWidth = 4.0;
// Parking lot: turning radius between an aisle end and the access road [m], and the road's
// extra length beyond the lot at each end [m].
constexpr double kLotTurnRadius = 6.0;
constexpr double kLotRoadOverhang = 25.0;
// Margin added to the map's bounding half size [m].
constexpr double kExtentMargin = 10.0;

std::string Num(double v) {
  std::ostringstream ss;
  ss.precision(10);
  ss << v;
  return ss.str();
}

void CheckRange(double value, double lo, double hi, const char* field) {
  if (!(std::isfinite(value) && value >= lo && value <= hi))
    throw InvalidScenarioError(std::string("layout.") + field + " is " + Num(value) +
                               " (must be in [" + Num(lo) + ", " + Num(hi) + "])");
}

void CheckIntRange(int value, int lo, int hi, const char* field) {
  if (value < lo || value > hi)
    throw InvalidScenarioError(std::string("layout.") + field + " is " + std::to_string(value) +
                               " (must be in [" + std::to_string(lo) + ", " + std::to_string(hi) +
                               "])");
}

void ValidateLayout(const LayoutSpec& s) {
  const int kind = static_cast<int>(s.kind);
  if (kind < 1 || kind > 4)
    throw InvalidScenarioError("layout.kind is " + std::to_string(kind) + " (unknown layout)");
  CheckIntRange(s.lanes_per_direction, 1, 4, "lanes_per_direction");
  CheckRange(s.lane_width_m, 2.0, 6.0, "lane_width_m");
  CheckRange(s.parking_lane_width_m, 1.5, 4.0, "parking_lane_width_m");
  CheckRange(s.sidewalk_width_m, 1.0, 5.0, "sidewalk_width_m");
  CheckRange(s.arm_length_m, 20.0, 1000.0, "arm_length_m");
  CheckRange(s.speed_limit_mps, 1.0, 50.0, "speed_limit_mps");
  CheckRange(s.building_setback_m, 0.0, 20.0, "building_setback_m");
  CheckRange(s.building_depth_m, 2.0, 100.0, "building_depth_m");
  CheckIntRange(s.parking_rows, 1, 20, "parking_rows");
  CheckIntRange(s.spaces_per_row, 1, 100, "spaces_per_row");
  CheckRange(s.space_width_m, 1.8, 5.0, "space_width_m");
  CheckRange(s.space_length_m, 3.5, 8.0, "space_length_m");
  CheckRange(s.aisle_width_m, 4.0, 15.0, "aisle_width_m");
}

// Points from a to b, about `step` apart, ending exactly at b.
std::vector<Vec2> SampleLine(const Vec2& a, const Vec2& b, double step = kSampleStep) {
  const int n = std::max(1, static_cast<int>(std::ceil(Distance(a, b) / step - 1e-9)));
  std::vector<Vec2> out;
  out.reserve(n + 1);
  for (int i = 0; i < n; ++i) out.push_back(a + (b - a) * (static_cast<double>(i) / n));
  out.push_back(b);
  return out;
}

// Points on the arc around `center` from angle a0 to a1 [rad] (sweep sign = direction).
std::vector<Vec2> SampleArc(const Vec2& center, double radius, double a0, double a1) {
  // About kSampleStep apart, and at most 0.25 rad apart on tight arcs.
  const double step = std::min(kSampleStep, 0.25 * radius);
  const int n = std::max(4, static_cast<int>(std::ceil(std::abs(a1 - a0) * radius / step - 1e-9)));
  std::vector<Vec2> out;
  out.reserve(n + 1);
  for (int i = 0; i <= n; ++i) {
    const double a = a0 + (a1 - a0) * (static_cast<double>(i) / n);
    out.push_back(center + Vec2{std::cos(a), std::sin(a)} * radius);
  }
  return out;
}

// Appends `more` to `line`, dropping its first point when it repeats the last one.
void Append(std::vector<Vec2>* line, const std::vector<Vec2>& more) {
  for (const Vec2& p : more)
    if (line->empty() || Distance(line->back(), p) > 1e-9) line->push_back(p);
}

// A right-handed local frame: a point (a, b) lies at origin + a * u + b * v.
struct Frame {
  Vec2 u{1.0, 0.0};
  Vec2 v{0.0, 1.0};
  Vec2 origin;
  Vec2 At(double a, double b) const { return origin + u * a + v * b; }
  double Angle() const { return std::atan2(u.y, u.x); }
};

Frame FrameAt(double angle_rad, Vec2 origin = {}) {
  Frame f;
  f.u = {std::cos(angle_rad), std::sin(angle_rad)};
  f.v = {-f.u.y, f.u.x};
  // Exact axis directions keep lane endpoints exactly shared between lanes.
  for (double* c : {&f.u.x, &f.u.y, &f.v.x, &f.v.y})
    if (std::abs(*c) < 1e-12) *c = 0.0;
  f.origin = origin;
  return f;
}

std::vector<Vec2> Rect(const Frame& f, double a0, double a1, double b0, double b1) {
  return {f.At(a0, b0), f.At(a1, b0), f.At(a1, b1), f.At(a0, b1)};
}

// Adds features and lanes with sequential ids (1, 2, ...), so ids follow the build order.
class MapBuilder {
 public:
  explicit MapBuilder(RoadMap* map) : map_(map) {}

  std::int64_t Add(MapFeatureType type, std::vector<Vec2> points, double speed_limit = 0.0) {
    MapFeature f;
    f.id = next_id_++;
    f.type = type;
    f.points = std::move(points);
    f.speed_limit_mps = speed_limit;
    map_->features.push_back(std::move(f));
    return map_->features.back().id;
  }

  void AddLane(const std::string& name, std::vector<Vec2> points,
               std::vector<std::string> successors = {}) {
    NamedLane lane;
    lane.name = name;
    lane.speed_limit_mps = map_->spec.speed_limit_mps;
    lane.feature_id = Add(MapFeatureType::kLaneCenter, points, lane.speed_limit_mps);
    lane.points = std::move(points);
    lane.successors = std::move(successors);
    map_->lanes.push_back(std::move(lane));
  }

  void AddAlley(std::vector<Vec2> line) { map_->alley_paths.push_back(std::move(line)); }

  void AddParkingSpace(const OrientedBox& box, bool as_feature) {
    map_->parking_spaces.push_back(box);
    if (as_feature) {
      const auto c = box.Corners();
      Add(MapFeatureType::kParkingSpace, {c.begin(), c.end()});
    }
  }

  // Grows the half extent so that every point fits.
  void Cover(const std::vector<Vec2>& points) {
    for (const Vec2& p : points) extent_ = std::max({extent_, std::abs(p.x), std::abs(p.y)});
  }
  void Finish() {
    for (const MapFeature& f : map_->features) Cover(f.points);
    for (const auto& path : map_->sidewalk_paths) Cover(path);
    map_->half_extent_m = extent_ + kExtentMargin;
  }

 private:
  RoadMap* map_;
  std::int64_t next_id_ = 1;
  double extent_ = 0.0;
};

// A row of building blocks in frame f along a in [a_from, a_to], across b in [b0, b1].
// The row's side nearer to b = 0 faces the road; each alley between two blocks is recorded as
// a line along its middle from the row's back to that side (RoadMap::alley_paths).
void AddBuildingRow(MapBuilder* mb, const Frame& f, double a_from, double a_to, double b0,
                    double b1) {
  const double front = std::abs(b0) < std::abs(b1) ? b0 : b1;
  const double back = front == b0 ? b1 : b0;
  double a = a_from;
  bool previous_block = false;
  for (int i = 0; a < a_to; ++i) {
    const double len = kBlockLengths[i % 4];
    const double end = std::min(a + len, a_to);
    const bool block = end - a >= 4.0;
    if (block) mb->Add(MapFeatureType::kStaticObstacle, Rect(f, a, end, b0, b1));
    if (block && previous_block) {
      const double middle = a - 0.5 * kAlleyWidth;
      mb->AddAlley({f.At(middle, back), f.At(middle, front)});
    }
    previous_block = block;
    a += len + kAlleyWidth;
  }
}

// Kerb-side parking spaces in frame f: centres at lateral b, along a in [a_from, a_to],
// skipping spaces that would overlap the interval (gap_lo, gap_hi) of a (none when empty).
void AddKerbParking(MapBuilder* mb, const Frame& f, double a_from, double a_to, double b,
                    double width, double heading, double gap_lo, double gap_hi) {
  for (double a = a_from + kParkingPitch / 2; a + kParkingPitch / 2 <= a_to + 1e-9;
       a += kParkingPitch) {
    const double lo = a - kParkingSpaceLength / 2, hi = a + kParkingSpaceLength / 2;
    if (gap_hi > gap_lo && hi > gap_lo && lo < gap_hi) continue;
    mb->AddParkingSpace({f.At(a, b), WrapAngle(heading), kParkingSpaceLength, width}, false);
  }
}

// Cross-section of a road: driving lanes, optional parking lanes, sidewalk, buildings.
struct Section {
  int n = 1;          // lanes per direction
  double w = 3.5;     // lane width
  double h = 3.5;     // half width of the driving lanes
  double p = 0.0;     // parking lane width (0 without parking lanes)
  double kerb = 3.5;  // half width kerb to kerb
  double sw = 2.5;    // sidewalk width
  double c = 6.5;     // lateral start of buildings
  double depth = 12;  // building depth

  explicit Section(const LayoutSpec& s)
      : n(s.lanes_per_direction),
        w(s.lane_width_m),
        h(s.lanes_per_direction * s.lane_width_m),
        p(s.parking_lanes ? s.parking_lane_width_m : 0.0),
        kerb(h + p),
        sw(s.sidewalk_width_m),
        c(h + p + s.sidewalk_width_m + s.building_setback_m),
        depth(s.building_depth_m) {}
  // Lateral offset of lane K (1 = kerb side) from the centre line.
  double LaneOffset(int k) const { return (n - k + 0.5) * w; }
};

// Painted lines of a road in frame f along a in [a0, a1]: centre line, lane dividers and the
// parking lane line on both sides.
void AddRoadLines(MapBuilder* mb, const Frame& f, const Section& x, double a0, double a1) {
  mb->Add(MapFeatureType::kRoadLine, SampleLine(f.At(a0, 0.0), f.At(a1, 0.0), kLineStep));
  for (int side : {-1, 1}) {
    for (int k = 1; k < x.n; ++k)
      mb->Add(MapFeatureType::kRoadLine,
              SampleLine(f.At(a0, side * k * x.w), f.At(a1, side * k * x.w), kLineStep));
    if (x.p > 0.0)
      mb->Add(MapFeatureType::kRoadLine,
              SampleLine(f.At(a0, side * x.h), f.At(a1, side * x.h), kLineStep));
  }
}

// A crosswalk across the road of frame f at a in [a0, a0 + width], with its walking line.
void AddCrosswalk(MapBuilder* mb, RoadMap* map, const Frame& f, const Section& x, double a0) {
  mb->Add(MapFeatureType::kCrosswalk, Rect(f, a0, a0 + kCrosswalkWidth, -x.kerb, x.kerb));
  const double a = a0 + kCrosswalkWidth / 2;
  map->crossing_paths.push_back(
      SampleLine(f.At(a, -(x.kerb + x.sw / 2)), f.At(a, x.kerb + x.sw / 2)));
}

void BuildStraight(const LayoutSpec& s, RoadMap* map, MapBuilder* mb) {
  const Section x(s);
  const double L = s.arm_length_m;
  const Frame f = FrameAt(0.0);
  for (int k = 1; k <= x.n; ++k)
    mb->AddLane("east_" + std::to_string(k),
                SampleLine({-L, -x.LaneOffset(k)}, {L, -x.LaneOffset(k)}));
  for (int k = 1; k <= x.n; ++k)
    mb->AddLane("west_" + std::to_string(k),
                SampleLine({L, x.LaneOffset(k)}, {-L, x.LaneOffset(k)}));
  AddRoadLines(mb, f, x, -L, L);
  for (int side : {-1, 1})
    mb->Add(MapFeatureType::kRoadEdge,
            SampleLine({-L, side * x.kerb}, {L, side * x.kerb}, kLineStep));
  const double gap = s.crosswalks ? kCrosswalkWidth / 2 + 0.5 : 0.0;
  if (s.crosswalks) AddCrosswalk(mb, map, f, x, -kCrosswalkWidth / 2);
  if (s.parking_lanes) {
    AddKerbParking(mb, f, -L, L, -(x.h + x.p / 2), x.p, 0.0, -gap, gap);
    AddKerbParking(mb, f, -L, L, x.h + x.p / 2, x.p, M_PI, -gap, gap);
  }
  for (int side : {-1, 1}) {
    const double b0 = side * x.kerb, b1 = side * (x.kerb + x.sw);
    mb->Add(MapFeatureType::kSidewalk, Rect(f, -L, L, std::min(b0, b1), std::max(b0, b1)));
    const double mid = side * (x.kerb + x.sw / 2);
    map->sidewalk_paths.push_back(SampleLine({-L, mid}, {L, mid}));
  }
  if (s.buildings) {
    AddBuildingRow(mb, f, -L, L, -(x.c + x.depth), -x.c);
    AddBuildingRow(mb, f, -L, L, x.c, x.c + x.depth);
  }
}

// Arms of a junction, counter-clockwise from east.
struct Arm {
  const char* name;
  double angle;
};
constexpr Arm kArms[] = {{"east", 0.0}, {"north", M_PI_2}, {"west", M_PI}, {"south", -M_PI_2}};

void BuildJunction(const LayoutSpec& s, RoadMap* map, MapBuilder* mb, bool four_way) {
  const Section x(s);
  const double L = s.arm_length_m;
  const double B = x.kerb + kKerbRadius;  // half size of the junction box
  if (L < B + 20.0)
    throw InvalidScenarioError("layout.arm_length_m is " + Num(L) +
                               " (must be >= " + Num(B + 20.0) +
                               " for this junction: box half size " + Num(B) + " m plus 20 m)");
  std::vector<int> arms = four_way ? std::vector<int>{0, 1, 2, 3} : std::vector<int>{0, 2, 3};
  auto has_arm = [&](int i) {
    return std::find(arms.begin(), arms.end(), (i + 4) % 4) != arms.end();
  };
  auto name_of = [](int i) { return std::string(kArms[(i + 4) % 4].name); };
  auto frame_of = [](int i) { return FrameAt(kArms[(i + 4) % 4].angle); };

  // Lanes: per arm the in lanes (with their connectors as successors) and out lanes.
  struct Movement {
    int from, to, k;
  };
  std::vector<Movement> movements;
  for (int from : arms)
    for (int to : arms)
      if (to != from)
        for (int k = 1; k <= x.n; ++k) movements.push_back({from, to, k});
  auto connector_name = [&](const Movement& m) {
    return name_of(m.from) + "_to_" + name_of(m.to) + "_" + std::to_string(m.k);
  };
  for (int arm : arms) {
    const Frame f = frame_of(arm);
    for (int k = 1; k <= x.n; ++k) {
      std::vector<std::string> successors;
      for (const Movement& m : movements)
        if (m.from == arm && m.k == k) successors.push_back(connector_name(m));
      mb->AddLane(name_of(arm) + "_in_" + std::to_string(k),
                  SampleLine(f.At(L, x.LaneOffset(k)), f.At(B, x.LaneOffset(k))), successors);
    }
    for (int k = 1; k <= x.n; ++k)
      mb->AddLane(name_of(arm) + "_out_" + std::to_string(k),
                  SampleLine(f.At(B, -x.LaneOffset(k)), f.At(L, -x.LaneOffset(k))));
  }
  for (const Movement& m : movements) {
    const Frame fa = frame_of(m.from), fc = frame_of(m.to);
    const Vec2 start = fa.At(B, x.LaneOffset(m.k));
    const Vec2 end = fc.At(B, -x.LaneOffset(m.k));
    const int turn = ((m.to - m.from) % 4 + 4) % 4;  // 2: through, 3: left turn, 1: right turn
    std::vector<Vec2> points;
    if (turn == 2) {
      points = SampleLine(start, end);
    } else {
      // A quarter circle around the corner between the two arms.
      const Vec2 center = fa.u * B + fc.u * B;
      const double radius = Distance(start, center);
      const double a0 = std::atan2(start.y - center.y, start.x - center.x);
      points = SampleArc(center, radius, a0, a0 + (turn == 3 ? M_PI_2 : -M_PI_2));
      points.front() = start;
      points.back() = end;
    }
    mb->AddLane(connector_name(m), std::move(points),
                {name_of(m.to) + "_out_" + std::to_string(m.k)});
  }

  // Painted lines and crosswalks per arm.
  for (int arm : arms) {
    const Frame f = frame_of(arm);
    AddRoadLines(mb, f, x, B, L);
    if (s.crosswalks) AddCrosswalk(mb, map, f, x, B + kCrosswalkOffset);
  }

  // Corners between neighbouring arms: rounded kerb, sidewalk, walking line, corner building.
  // In the corner frame p runs along arm i and q along arm i + 1 (counter-clockwise).
  const double zone_end = B + kCrosswalkOffset + kCrosswalkWidth + 1.5;  // no parking before
  for (int i = 0; i < 4; ++i) {
    if (!has_arm(i) || !has_arm(i + 1)) continue;
    const Frame fa = frame_of(i), fc = frame_of(i + 1);
    auto at = [&](double p, double q) { return fa.u * p + fc.u * q; };
    auto arc = [&](double radius) {  // from (B, B - r) to (B - r, B), around (B, B)
      std::vector<Vec2> out;
      const double a0 = -M_PI_2, a1 = -M_PI;
      const int n = std::max(4, static_cast<int>(std::ceil(M_PI_2 * radius / kSampleStep)));
      for (int j = 0; j <= n; ++j) {
        const double a = a0 + (a1 - a0) * j / n;
        out.push_back(at(B + radius * std::cos(a), B + radius * std::sin(a)));
      }
      return out;
    };
    std::vector<Vec2> kerb = SampleLine(at(L, x.kerb), at(B, x.kerb), kLineStep);
    Append(&kerb, arc(kKerbRadius));
    Append(&kerb, SampleLine(at(x.kerb, B), at(x.kerb, L), kLineStep));
    mb->Add(MapFeatureType::kRoadEdge, kerb);

    std::vector<Vec2> walk = SampleLine(at(L, x.kerb + x.sw / 2), at(B, x.kerb + x.sw / 2));
    Append(&walk, arc(kKerbRadius - x.sw / 2));
    Append(&walk, SampleLine(at(x.kerb + x.sw / 2, B), at(x.kerb + x.sw / 2, L)));
    map->sidewalk_paths.push_back(walk);

    std::vector<Vec2> corner = arc(kKerbRadius);
    std::vector<Vec2> outer = arc(kKerbRadius - x.sw);
    corner.insert(corner.end(), outer.rbegin(), outer.rend());
    mb->Add(MapFeatureType::kSidewalk, corner);
    // Sidewalk bands along both arms beyond the corner.
    mb->Add(MapFeatureType::kSidewalk,
            {at(B, x.kerb), at(L, x.kerb), at(L, x.kerb + x.sw), at(B, x.kerb + x.sw)});
    mb->Add(MapFeatureType::kSidewalk,
            {at(x.kerb, B), at(x.kerb + x.sw, B), at(x.kerb + x.sw, L), at(x.kerb, L)});

    if (s.buildings) {
      const double far = std::max(x.c + x.depth, B + 1.0);
      const double r = B - x.c;  // rounded building corner when the lot corner is rounded
      std::vector<Vec2> building;
      if (r > 0.0) {
        building = {at(x.c, far)};
        std::vector<Vec2> round = arc(r);
        building.insert(building.end(), round.rbegin(), round.rend());
        building.push_back(at(far, x.c));
        building.push_back(at(far, far));
      } else {
        building = {at(x.c, far), at(x.c, x.c), at(far, x.c), at(far, far)};
      }
      mb->Add(MapFeatureType::kStaticObstacle, building);
      // Rows of blocks further out along both arms.
      const Frame row_a = FrameAt(fa.Angle()), row_c = FrameAt(fc.Angle());
      AddBuildingRow(mb, row_a, far + kAlleyWidth, L, x.c, x.c + x.depth);
      AddBuildingRow(mb, row_c, far + kAlleyWidth, L, -(x.c + x.depth), -x.c);
    }
    if (s.parking_lanes) {
      // Arm i's left side carries its in lanes; arm i + 1's right side its out lanes.
      AddKerbParking(mb, fa, zone_end, L, x.h + x.p / 2, x.p, fa.Angle() + M_PI, 0, 0);
      AddKerbParking(mb, fc, zone_end, L, -(x.h + x.p / 2), x.p, fc.Angle(), 0, 0);
    }
  }

  if (!four_way) {
    // The t-junction's north side: one straight kerb along the main road.
    const Frame f = FrameAt(0.0);
    mb->Add(MapFeatureType::kRoadEdge, SampleLine({-L, x.kerb}, {L, x.kerb}, kLineStep));
    mb->Add(MapFeatureType::kRoadLine, SampleLine({-B, 0.0}, {B, 0.0}, kLineStep));
    mb->Add(MapFeatureType::kSidewalk, Rect(f, -L, L, x.kerb, x.kerb + x.sw));
    map->sidewalk_paths.push_back(SampleLine({-L, x.kerb + x.sw / 2}, {L, x.kerb + x.sw / 2}));
    if (s.buildings) AddBuildingRow(mb, f, -L, L, x.c, x.c + x.depth);
    if (s.parking_lanes) {
      AddKerbParking(mb, FrameAt(M_PI), zone_end, L, -(x.h + x.p / 2), x.p, M_PI, 0, 0);
      AddKerbParking(mb, f, zone_end, L, x.h + x.p / 2, x.p, M_PI, 0, 0);
    }
  }
}

void BuildParkingLot(const LayoutSpec& s, RoadMap* map, MapBuilder* mb) {
  const int rows = s.parking_rows;
  const int aisles = (rows + 1) / 2;
  const double sw = s.space_width_m, sl = s.space_length_m, aw = s.aisle_width_m;
  const double lw = s.lane_width_m;
  const double half_x = s.spaces_per_row * sw / 2;
  const double total_h = rows * sl + aisles * aw;
  const double x_west = -half_x - aw / 2, x_east = half_x + aw / 2;  // aisle ends
  const double x_south_lane = x_east + kLotTurnRadius, x_north_lane = x_south_lane + lw;
  const double road_half = total_h / 2 + kLotRoadOverhang;
  const double y_bottom = -total_h / 2 - 1.0, y_top = total_h / 2 + 1.0;

  // Rows and aisles from south to north: row, aisle, row, then the next pair back to back.
  std::vector<double> aisle_y;
  double y = -total_h / 2;
  auto add_row = [&](double y0, double heading) {
    for (int i = 0; i < s.spaces_per_row; ++i)
      mb->AddParkingSpace({{-half_x + (i + 0.5) * sw, y0 + sl / 2}, heading, sl, sw}, true);
  };
  for (int j = 0, row = 0; j < aisles; ++j) {
    add_row(y, -M_PI_2);  // south of the aisle: nose points south, into the space
    ++row;
    y += sl;
    aisle_y.push_back(y + aw / 2);
    y += aw;
    if (row < rows) {
      add_row(y, M_PI_2);
      ++row;
      y += sl;
    }
  }

  // Access road along the east side.
  std::vector<std::string> entries;
  for (int j = 0; j < aisles; ++j) entries.push_back("aisle_" + std::to_string(j + 1) + "_entry");
  mb->AddLane("road_north", SampleLine({x_north_lane, -road_half}, {x_north_lane, road_half}));
  mb->AddLane("road_south", SampleLine({x_south_lane, road_half}, {x_south_lane, -road_half}),
              entries);
  for (int j = 0; j < aisles; ++j) {
    const std::string name = "aisle_" + std::to_string(j + 1);
    const double ye = aisle_y[j] - aw / 4, yw = aisle_y[j] + aw / 4;
    mb->AddLane(name + "_east", SampleLine({x_west, ye}, {x_east, ye}), {name + "_exit"});
    mb->AddLane(name + "_west", SampleLine({x_east, yw}, {x_west, yw}), {name + "_turn"});
    // Left turn out onto road_north (merging mid-lane).
    const double r_exit = x_north_lane - x_east;
    std::vector<Vec2> exit = SampleArc({x_east, ye + r_exit}, r_exit, -M_PI_2, 0.0);
    exit.front() = {x_east, ye};
    exit.back() = {x_north_lane, ye + r_exit};
    mb->AddLane(name + "_exit", exit, {"road_north"});
    // Right turn in from road_south (branching off mid-lane).
    std::vector<Vec2> entry =
        SampleArc({x_east, yw + kLotTurnRadius}, kLotTurnRadius, 0.0, -M_PI_2);
    entry.front() = {x_south_lane, yw + kLotTurnRadius};
    entry.back() = {x_east, yw};
    mb->AddLane(name + "_entry", entry, {name + "_west"});
    // Half circle at the west end back into the eastbound half.
    std::vector<Vec2> turn = SampleArc({x_west, aisle_y[j]}, aw / 4, M_PI_2, 1.5 * M_PI);
    turn.front() = {x_west, yw};
    turn.back() = {x_west, ye};
    mb->AddLane(name + "_turn", turn, {name + "_east"});
  }
  const double road_mid = x_south_lane + lw / 2;
  mb->Add(MapFeatureType::kRoadLine,
          SampleLine({road_mid, -road_half}, {road_mid, road_half}, kLineStep));
  const double kerb_west = x_south_lane - lw / 2, kerb_east = x_north_lane + lw / 2;
  mb->Add(MapFeatureType::kRoadEdge,
          SampleLine({kerb_east, -road_half}, {kerb_east, road_half}, kLineStep));
  mb->Add(MapFeatureType::kRoadEdge,
          SampleLine({kerb_west, -road_half}, {kerb_west, y_bottom}, kLineStep));
  mb->Add(MapFeatureType::kRoadEdge,
          SampleLine({kerb_west, y_top}, {kerb_west, road_half}, kLineStep));
  std::vector<Vec2> boundary =
      SampleLine({kerb_west, y_bottom}, {x_west - 1.0, y_bottom}, kLineStep);
  Append(&boundary, SampleLine({x_west - 1.0, y_bottom}, {x_west - 1.0, y_top}, kLineStep));
  Append(&boundary, SampleLine({x_west - 1.0, y_top}, {kerb_west, y_top}, kLineStep));
  mb->Add(MapFeatureType::kRoadEdge, boundary);

  // Sidewalk and buildings east of the road.
  const Frame f = FrameAt(M_PI_2);  // a along +y, b towards -x
  mb->Add(MapFeatureType::kSidewalk,
          Rect(f, -road_half, road_half, -(kerb_east + s.sidewalk_width_m), -kerb_east));
  const double walk_x = kerb_east + s.sidewalk_width_m / 2;
  map->sidewalk_paths.push_back(SampleLine({walk_x, -road_half}, {walk_x, road_half}));
  if (s.buildings) {
    const double b0 = kerb_east + s.sidewalk_width_m + s.building_setback_m;
    AddBuildingRow(mb, f, -road_half, road_half, -(b0 + s.building_depth_m), -b0);
  }
}

}  // namespace

const NamedLane* RoadMap::FindLane(const std::string& name) const {
  for (const NamedLane& lane : lanes)
    if (lane.name == name) return &lane;
  return nullptr;
}

bool RoadMap::Contains(const Vec2& p) const {
  return std::abs(p.x) <= half_extent_m && std::abs(p.y) <= half_extent_m;
}

RoadMap BuildRoadMap(const LayoutSpec& spec) {
  ValidateLayout(spec);
  RoadMap map;
  map.spec = spec;
  MapBuilder mb(&map);
  switch (spec.kind) {
    case LayoutKind::kStraight:
      BuildStraight(spec, &map, &mb);
      break;
    case LayoutKind::kTJunction:
      BuildJunction(spec, &map, &mb, false);
      break;
    case LayoutKind::kIntersection:
      BuildJunction(spec, &map, &mb, true);
      break;
    case LayoutKind::kParkingLot:
      BuildParkingLot(spec, &map, &mb);
      break;
  }
  mb.Finish();
  return map;
}

}  // namespace occplan
