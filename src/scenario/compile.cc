// ScenarioSpec → Scene: resolves routes and simulates the behaviours (parked, IDM driving,
// walking, stops) at 10 Hz. docs/layouts.md ("behaviours") describes the rules.
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <memory>
#include <sstream>
#include <string>
#include <unordered_map>
#include <vector>

#include "occplan/scenario/layout.h"
#include "occplan/scene/allocator.h"
#include "road_map_cache.h"

#if defined(__GLIBC__)
#endif

namespace occplan {
namespace {

constexpr double kStep = kWomdStepSeconds;
// Extra lateral clearance of the leader band beyond the half widths of both agents [m].
constexpr double kLeaderBandMargin = 0.3;
// Time-based part of the leader look-ahead: distance covered at the desired speed [s].
constexpr double kLookAheadTime = 6.0;
// Fixed part of the leader look-ahead [m].
constexpr double kLookAheadBase = 20.0;
// How far beyond a stop's at_s the virtual leader's equilibrium lies [m]; the agent is clamped
// at at_s, so it arrives in finite time instead of creeping towards it.
constexpr double kStopOvershoot = 0.25;
// Tolerance when comparing times and arc lengths.
constexpr double kEps = 1e-9;
// Largest distance between the end of one route lane and the start of the next, or a branch
// point on it, that still counts as joined [m].
constexpr double kJoinTolerance = 0.5;
// Segments per bounding-box chunk of a simulated path.
constexpr int kChunkSegments = 8;

bool InBox(const Vec2& p, const Vec2& lo, const Vec2& hi, double margin) {
  return p.x >= lo.x - margin && p.x <= hi.x + margin && p.y >= lo.y - margin &&
         p.y <= hi.y + margin;
}
bool BoxesNear(const Vec2& lo_a, const Vec2& hi_a, const Vec2& lo_b, const Vec2& hi_b,
               double margin) {
  return lo_a.x - margin <= hi_b.x && lo_b.x <= hi_a.x + margin && lo_a.y - margin <= hi_b.y &&
         lo_b.y <= hi_a.y + margin;
}

std::string Num(double v) {
  std::ostringstream ss;
  ss.precision(10);
  ss << v;
  return ss.str();
}

[[noreturn]] void Fail(const std::string& message) {
  throw InvalidScenarioError(message);
}

void CheckFinite(double v, const std::string& owner, const std::string& field) {
  if (!std::isfinite(v)) Fail(owner + ": " + field + " is " + Num(v) + " (must be finite)");
}
void CheckPositive(double v, const std::string& owner, const std::string& field) {
  if (!(std::isfinite(v) && v > 0.0))
    Fail(owner + ": " + field + " is " + Num(v) + " (must be finite and > 0)");
}
void CheckNonNegative(double v, const std::string& owner, const std::string& field) {
  if (!(std::isfinite(v) && v >= 0.0))
    Fail(owner + ": " + field + " is " + Num(v) + " (must be finite and >= 0)");
}

// Nearest point of `line` to p: segment index and parameter t in [0, 1].
double NearestOnPolyline(const std::vector<Vec2>& line, const Vec2& p, std::size_t* segment,
                         double* t_out) {
  double best = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i + 1 < line.size(); ++i) {
    const Vec2 ab = line[i + 1] - line[i];
    const double len2 = ab.SquaredNorm();
    const double t = len2 > 0.0 ? std::clamp((p - line[i]).Dot(ab) / len2, 0.0, 1.0) : 0.0;
    const double d2 = (p - (line[i] + ab * t)).SquaredNorm();
    if (d2 < best) {
      best = d2;
      *segment = i;
      *t_out = t;
    }
  }
  return std::sqrt(best);
}

// A path prepared for simulation: collinear vertices merged, cumulative arc length and unit
// tangents per segment, so positions and projections need no square roots or searches.
struct PathTable {
  std::vector<Vec2> p;          // vertices [m]
  std::vector<double> s;        // arc length at each vertex [m]
  std::vector<Vec2> tangent;    // unit direction of segment i
  std::vector<double> heading;  // heading of segment i [rad], atan2 of its tangent
  std::vector<double> seg_len;
  double length = 0.0;
  // Runs of consecutive segments with their bounding boxes, for cheap rejection.
  struct Chunk {
    int first_seg, last_seg;
    double s_begin, s_end;  // arc length span [m]
    Vec2 lo, hi;            // bounding box of its vertices [m]
  };
  std::vector<Chunk> chunks;

  explicit PathTable(const std::vector<Vec2>& points) {
    p.reserve(points.size());
    for (const Vec2& q : points) {
      if (!p.empty() && (p.back() - q).SquaredNorm() < 1e-18) continue;
      if (p.size() >= 2) {
        const Vec2 d0 = p.back() - p[p.size() - 2], d1 = q - p.back();
        if (std::abs(d0.Cross(d1)) <= 1e-12 * std::sqrt(d0.SquaredNorm() * d1.SquaredNorm()) &&
            d0.Dot(d1) > 0.0) {
          p.back() = q;  // collinear: extend the last segment
          continue;
        }
      }
      p.push_back(q);
    }
    s.assign(p.size(), 0.0);
    const std::size_t segments = p.empty() ? 0 : p.size() - 1;
    seg_len.reserve(segments);
    tangent.reserve(segments);
    heading.reserve(segments);
    chunks.reserve((segments + kChunkSegments - 1) / kChunkSegments);
    for (std::size_t i = 0; i + 1 < p.size(); ++i) {
      const Vec2 d = p[i + 1] - p[i];
      const double len = std::sqrt(d.SquaredNorm());
      seg_len.push_back(len);
      tangent.push_back(d * (1.0 / len));
      heading.push_back(std::atan2(tangent.back().y, tangent.back().x));
      s[i + 1] = s[i] + len;
    }
    length = s.empty() ? 0.0 : s.back();
    for (int first = 0; first < num_segments(); first += kChunkSegments) {
      Chunk c;
      c.first_seg = first;
      c.last_seg = std::min(first + kChunkSegments, num_segments()) - 1;
      c.s_begin = s[c.first_seg];
      c.s_end = s[c.last_seg + 1];
      c.lo = c.hi = p[first];
      for (int i = first + 1; i <= c.last_seg + 1; ++i) {
        c.lo = {std::min(c.lo.x, p[i].x), std::min(c.lo.y, p[i].y)};
        c.hi = {std::max(c.hi.x, p[i].x), std::max(c.hi.y, p[i].y)};
      }
      chunks.push_back(c);
    }
  }

  // Chunk holding segment `seg`.
  int ChunkOf(int seg) const { return seg / kChunkSegments; }

  int num_segments() const { return static_cast<int>(tangent.size()); }

  // Segment holding arc length `at`, searching forward/backward from `hint`.
  int SegmentAt(double at, int hint) const {
    int i = std::clamp(hint, 0, num_segments() - 1);
    while (i + 1 < num_segments() && at >= s[i + 1]) ++i;
    while (i > 0 && at < s[i]) --i;
    return i;
  }
  Vec2 PointAt(double at, int seg) const { return p[seg] + tangent[seg] * (at - s[seg]); }

  // Heading of a vehicle's box at arc length `at` on segment `seg` [rad]. A vehicle cannot
  // turn on the spot: around each vertex the heading turns linearly from one segment's to the
  // next's, over a window of ± half the shorter of the two segments (so neighbouring windows
  // never overlap), and is the segment's own heading elsewhere. The segment heading alone made
  // a box rotate by a whole vertex's turn within one 0.1 s step (a hand-written route's 0.28 rad
  // corner swung a car's rear 0.6 m sideways; docs/layouts.md, "Recorded state").
  double SmoothHeadingAt(double at, int seg) const {
    const double into = at - s[seg];
    if (seg > 0) {
      const double window = 0.5 * std::min(seg_len[seg - 1], seg_len[seg]);
      if (into < window) return BlendAcross(seg, into, window);
    }
    if (seg + 1 < num_segments()) {
      const double window = 0.5 * std::min(seg_len[seg], seg_len[seg + 1]);
      const double before = seg_len[seg] - into;
      if (before < window) return BlendAcross(seg + 1, -before, window);
    }
    return heading[seg];
  }

 private:
  // The blended heading at signed distance `d` in [-window, window] from vertex `v` (between
  // segments v - 1 and v), along the shorter turn. `window` > 0: the constructor drops
  // zero-length segments.
  double BlendAcross(int v, double d, double window) const {
    const double turn = WrapAngle(heading[v] - heading[v - 1]);
    const double f = std::clamp(0.5 + 0.5 * d / window, 0.0, 1.0);
    return WrapAngle(heading[v - 1] + f * turn);
  }
};

// The nearest point of the path to q among segments [first, last]: arc length and distance.
double ProjectLocal(const PathTable& path, const Vec2& q, int first, int last, double* s_out,
                    int* seg_out) {
  double best = std::numeric_limits<double>::infinity();
  for (int i = first; i <= last; ++i) {
    const Vec2 d = q - path.p[i];
    const double along = std::clamp(d.Dot(path.tangent[i]), 0.0, path.seg_len[i]);
    const Vec2 off = d - path.tangent[i] * along;
    const double dist2 = off.SquaredNorm();
    if (dist2 < best) {
      best = dist2;
      *s_out = path.s[i] + along;
      *seg_out = i;
    }
  }
  return std::sqrt(best);
}

enum class Motion { kParked, kDrive, kWalk };

// One agent during simulation. Index 0 is the ego.
struct Actor {
  std::int64_t id = 0;
  AgentType type = AgentType::kVehicle;
  Motion motion = Motion::kParked;
  double length = 0.0, width = 0.0;
  OrientedBox pose;  // parked pose
  const PathTable* path = nullptr;
  double desired_speed = 0.0;
  double start_time = 0.0;
  std::vector<StopSpec> stops;
  IdmParams idm;
  // State.
  double s = 0.0, v = 0.0;
  int seg = 0;
  std::size_t next_stop = 0;
  double stood = 0.0;  // time stood at the current stop [s]
  // Snapshot of the current step, read by the others.
  Vec2 pos;
  Vec2 vel;
  double heading = 0.0;
};

// A parked agent projected once onto a driver's path.
struct StaticObstacleOnPath {
  double s;            // arc length of its centre on the path [m]
  double half_length;  // half of its length [m]
};

// A moving agent whose path comes within the leader band of a driver's path.
struct Candidate {
  std::size_t actor;
  double band;  // lateral band [m]
};

struct DriverContext {
  std::vector<StaticObstacleOnPath> statics;  // sorted by s
  std::vector<Candidate> candidates;          // moving agents that may become leaders
  std::size_t first_ahead = 0;                // first static with s > the driver's s
  double look_ahead = 0.0;                    // [m]
};

void UpdateSnapshot(Actor* a) {
  if (a->motion == Motion::kParked) {
    a->pos = a->pose.center;
    a->vel = {};
    a->heading = WrapAngle(a->pose.heading);
    return;
  }
  const PathTable& path = *a->path;
  a->seg = path.SegmentAt(a->s, a->seg);
  a->pos = path.PointAt(a->s, a->seg);
  a->heading =
      a->motion == Motion::kDrive ? path.SmoothHeadingAt(a->s, a->seg) : path.heading[a->seg];
  a->vel = path.tangent[a->seg] * a->v;
}

// Whether the actor waits at step time t: before its start time or standing at a stop. Advances
// past a stop whose duration has elapsed (counting this step).
bool Waits(Actor* a, double t) {
  if (t + kEps < a->start_time) return true;
  if (a->next_stop < a->stops.size() && a->s >= a->stops[a->next_stop].at_s - kEps) {
    a->stood += kStep;
    if (a->stood + kEps < a->stops[a->next_stop].duration_s) return true;
    ++a->next_stop;
    a->stood = 0.0;
  }
  return false;
}

// The arc length the actor may not pass this step: the next stop or the path end.
double HardLimit(const Actor& a) {
  double limit = a.path->length;
  if (a.next_stop < a.stops.size()) limit = std::min(limit, a.stops[a.next_stop].at_s);
  return limit;
}

void StepWalker(Actor* a, double t) {
  if (Waits(a, t)) {
    a->v = 0.0;
    return;
  }
  const double limit = HardLimit(*a);
  double s_next = a->s + a->desired_speed * kStep;
  a->v = a->desired_speed;
  if (s_next >= limit - kEps) {
    s_next = limit;
    a->v = 0.0;
  }
  a->s = s_next;
}

// IDM acceleration term (s*/gap)^2 for a leader at bumper gap `gap` moving at `v_lead`.
double InteractionTerm(const IdmParams& idm, double v, double v_lead, double gap) {
  const double dv = v - v_lead;
  const double s_star =
      idm.min_gap_m +
      std::max(0.0, v * idm.time_headway_s +
                        v * dv / (2.0 * std::sqrt(idm.max_accel_mps2 * idm.comfort_decel_mps2)));
  const double g = std::max(gap, 1e-3);
  return (s_star / g) * (s_star / g);
}

// One IDM step of a driver against the previous step's snapshot of all actors.
void StepDriver(std::size_t self, std::vector<Actor>* actors, DriverContext* ctx, double t,
                double* s_out, double* v_out) {
  Actor& a = (*actors)[self];
  const PathTable& path = *a.path;
  *s_out = a.s;
  *v_out = 0.0;
  if (Waits(&a, t)) return;
  const IdmParams& idm = a.idm;
  const double v = a.v;
  double interaction = 0.0;
  double max_advance = HardLimit(a) - a.s;  // never pass a leader, a stop or the path end

  if (a.next_stop < a.stops.size()) {
    const double to_stop = a.stops[a.next_stop].at_s - a.s;
    interaction = std::max(interaction,
                           InteractionTerm(idm, v, 0.0, to_stop + idm.min_gap_m + kStopOvershoot));
  }
  // Parked agents on the path, precomputed.
  while (ctx->first_ahead < ctx->statics.size() && ctx->statics[ctx->first_ahead].s <= a.s)
    ++ctx->first_ahead;
  for (std::size_t k = ctx->first_ahead; k < ctx->statics.size(); ++k) {
    const double ds = ctx->statics[k].s - a.s;
    if (ds > ctx->look_ahead) break;
    const double gap = ds - a.length / 2 - ctx->statics[k].half_length;
    interaction = std::max(interaction, InteractionTerm(idm, v, 0.0, gap));
    max_advance = std::min(max_advance, std::max(0.0, gap));
  }
  // Moving agents whose paths come near mine: a cheap distance test, then a projection onto
  // the chunks of my path within the look-ahead whose boxes hold the agent.
  const double look = ctx->look_ahead;
  const int first_chunk = path.ChunkOf(a.seg);
  int last_chunk = first_chunk;
  while (last_chunk + 1 < static_cast<int>(path.chunks.size()) &&
         path.chunks[last_chunk + 1].s_begin < a.s + look)
    ++last_chunk;
  for (const Candidate& c : ctx->candidates) {
    const Actor& o = (*actors)[c.actor];
    const Vec2 d = o.pos - a.pos;
    const double reach = look + o.length;
    if (std::abs(d.x) > reach || std::abs(d.y) > reach) continue;
    double best_lateral = std::numeric_limits<double>::infinity(), s_o = 0.0;
    int seg_o = a.seg;
    for (int k = first_chunk; k <= last_chunk; ++k) {
      const PathTable::Chunk& chunk = path.chunks[k];
      if (!InBox(o.pos, chunk.lo, chunk.hi, c.band)) continue;
      double s_k = 0.0;
      int seg_k = 0;
      const double lateral =
          ProjectLocal(path, o.pos, std::max(chunk.first_seg, a.seg), chunk.last_seg, &s_k, &seg_k);
      if (lateral < best_lateral) {
        best_lateral = lateral;
        s_o = s_k;
        seg_o = seg_k;
      }
    }
    if (best_lateral > c.band) continue;
    const double ds = s_o - a.s;
    if (ds <= 0.0 || ds > look) continue;
    const double gap = ds - (a.length + o.length) / 2;
    const double v_lead = o.vel.Dot(path.tangent[seg_o]);
    interaction = std::max(interaction, InteractionTerm(idm, v, v_lead, gap));
    max_advance = std::min(max_advance, std::max(0.0, gap));
  }

  const double ratio = v / a.desired_speed;
  const double free_term =
      idm.exponent == 4.0 ? (ratio * ratio) * (ratio * ratio) : std::pow(ratio, idm.exponent);
  const double accel = idm.max_accel_mps2 * (1.0 - free_term - interaction);
  double v_next = std::max(0.0, v + accel * kStep);
  // The path's end: the speed after the step stays within the envelope of a stop there at the
  // comfortable deceleration b, v'^2 <= 2 b (d - v' dt). Clamped there without braking, a
  // cyclist at 6 m/s stopped within one 0.1 s step (docs/layouts.md, "Path end"). Not an IDM
  // leader: IDM's interaction reaches any distance, and would slow every driver on a long lane.
  // A driver already closer to the end than its braking distance v^2/2b brakes at the
  // deceleration that stops it there, v^2/2d, instead of dropping onto b's envelope in one step.
  // A driver braking along the envelope has v^2 = 2 b d up to rounding, hence the tolerance.
  const double to_end = std::max(0.0, path.length - a.s);
  double b = idm.comfort_decel_mps2;
  if (v * v > 2.0 * b * to_end * (1.0 + 1e-9)) b = to_end > 0.0 ? v * v / (2.0 * to_end) : 0.0;
  v_next = std::min(v_next, -b * kStep + std::sqrt(b * kStep * b * kStep + 2.0 * b * to_end));
  double advance = v_next * kStep;
  if (advance >= max_advance - kEps) {
    advance = std::max(0.0, max_advance);
    v_next = 0.0;
  }
  *s_out = a.s + advance;
  *v_out = v_next;
}

AgentState StateOf(const Actor& a) {
  AgentState st;
  st.x = a.pos.x;
  st.y = a.pos.y;
  st.heading = a.heading;
  st.vx = a.vel.x;
  st.vy = a.vel.y;
  st.length = a.length;
  st.width = a.width;
  st.valid = true;
  return st;
}

void CheckStops(const std::vector<StopSpec>& stops, const std::string& owner) {
  for (std::size_t i = 0; i < stops.size(); ++i) {
    const std::string field = "stops[" + std::to_string(i) + "]";
    CheckFinite(stops[i].at_s, owner, field + ".at_s");
    if (std::isnan(stops[i].duration_s) || stops[i].duration_s < 0.0)
      Fail(owner + ": " + field + ".duration_s is " + Num(stops[i].duration_s) +
           " (must be >= 0; infinite = stays)");
    if (i > 0 && !(stops[i].at_s > stops[i - 1].at_s))
      Fail(owner + ": " + field + ".at_s is " + Num(stops[i].at_s) +
           " (stops must be in increasing at_s; stops[" + std::to_string(i - 1) + "].at_s is " +
           Num(stops[i - 1].at_s) + ")");
  }
}

void CheckIdm(const IdmParams& idm, const std::string& owner) {
  CheckNonNegative(idm.time_headway_s, owner, "idm.time_headway_s");
  CheckNonNegative(idm.min_gap_m, owner, "idm.min_gap_m");
  CheckPositive(idm.max_accel_mps2, owner, "idm.max_accel_mps2");
  CheckPositive(idm.comfort_decel_mps2, owner, "idm.comfort_decel_mps2");
  CheckPositive(idm.exponent, owner, "idm.exponent");
}

}  // namespace

std::shared_ptr<const RoadMap> SharedRoadMap(const LayoutSpec& layout) {
  thread_local std::shared_ptr<const RoadMap> cached;
  if (!cached || !(cached->spec == layout)) {
    cached = std::make_shared<const RoadMap>(BuildRoadMap(layout));
  }
  return cached;
}

std::vector<Vec2> ResolveRoute(const RoadMap& map, const RouteSpec& route,
                               const std::string& owner) {
  if (route.lanes.empty()) {
    if (route.points.size() < 2)
      Fail(owner + ": route.points has " + std::to_string(route.points.size()) +
           " points (needs at least 2, or route.lanes)");
    for (std::size_t i = 0; i < route.points.size(); ++i) {
      CheckFinite(route.points[i].x, owner, "route.points[" + std::to_string(i) + "].x");
      CheckFinite(route.points[i].y, owner, "route.points[" + std::to_string(i) + "].y");
    }
    if (!(PolylineLength(route.points) > 1e-6))
      Fail(owner + ": route.points has zero length (needs two distinct points)");
    return route.points;
  }
  std::vector<Vec2> out;
  const NamedLane* previous = nullptr;
  for (std::size_t i = 0; i < route.lanes.size(); ++i) {
    const std::string& name = route.lanes[i];
    const NamedLane* lane = map.FindLane(name);
    const auto field = [i] { return "route.lanes[" + std::to_string(i) + "]"; };
    if (lane == nullptr) {
      std::string known;
      for (const NamedLane& l : map.lanes) known += (known.empty() ? "" : ", ") + l.name;
      Fail(owner + ": " + field() + " '" + name + "' is not a lane of the " +
           LayoutKindName(map.spec.kind) + " layout (lanes: " + known + ")");
    }
    if (previous == nullptr) {
      out = lane->points;
      previous = lane;
      continue;
    }
    if (std::find(previous->successors.begin(), previous->successors.end(), name) ==
        previous->successors.end()) {
      std::string next;
      for (const std::string& s : previous->successors) next += (next.empty() ? "" : ", ") + s;
      Fail(owner + ": " + field() + " '" + name + "' does not follow '" + previous->name +
           "' (its successors: " + (next.empty() ? "none" : next) + ")");
    }
    const std::vector<Vec2>& pts = lane->points;
    std::size_t seg = 0;
    double t = 0.0;
    if ((out.back() - pts.front()).SquaredNorm() <= 1e-12) {
      out.insert(out.end(), pts.begin() + 1, pts.end());
    } else if (NearestOnPolyline(out, pts.front(), &seg, &t) <= kJoinTolerance) {
      // Branching off mid-lane: cut the route at the branch point.
      out.resize(seg + 1);
      if (Distance(out.back(), pts.front()) <= 1e-9) out.pop_back();
      out.insert(out.end(), pts.begin(), pts.end());
    } else if (NearestOnPolyline(pts, out.back(), &seg, &t) <= kJoinTolerance) {
      // Merging mid-lane: continue from the merge point.
      const Vec2 merge = pts[seg] + (pts[seg + 1] - pts[seg]) * t;
      if (Distance(out.back(), merge) > 1e-9) out.push_back(merge);
      for (std::size_t k = seg + 1; k < pts.size(); ++k)
        if (Distance(out.back(), pts[k]) > 1e-9) out.push_back(pts[k]);
    } else {
      Fail(owner + ": " + field() + " '" + name + "' does not meet '" + previous->name + "'");
    }
    previous = lane;
  }
  return out;
}

Scene CompileScenario(const ScenarioSpec& spec) {
  const std::shared_ptr<const RoadMap> shared_map = SharedRoadMap(spec.layout);
  const RoadMap& map = *shared_map;

  // Validate and set up the actors; ego first.
  std::vector<Actor> actors;
  actors.reserve(spec.agents.size() + 1);
  std::vector<std::unique_ptr<PathTable>> paths;
  std::vector<std::vector<Vec2>> ego_route_points;
  std::unordered_map<std::int64_t, std::string> ids;

  auto setup_path = [&](Actor* a, const RouteSpec& route, double start_s,
                        const std::string& owner) {
    std::vector<Vec2> points = ResolveRoute(map, route, owner);
    paths.push_back(std::make_unique<PathTable>(points));
    a->path = paths.back().get();
    CheckFinite(start_s, owner, "start_s");
    if (start_s < 0.0 || start_s > a->path->length)
      Fail(owner + ": start_s is " + Num(start_s) + " (must be in [0, " + Num(a->path->length) +
           "] m, the route length)");
    a->s = start_s;
    return points;
  };
  auto check_on_map = [&](const Actor& a, const std::string& owner) {
    if (!map.Contains(a.pos))
      Fail(owner + ": start position (" + Num(a.pos.x) + ", " + Num(a.pos.y) +
           ") lies off the map (half extent " + Num(map.half_extent_m) + " m)");
  };
  auto init_motion = [](Actor* a) {
    while (a->next_stop < a->stops.size() && a->stops[a->next_stop].at_s < a->s - kEps)
      ++a->next_stop;  // stops behind the start are never reached
    const bool at_stop =
        a->next_stop < a->stops.size() && a->stops[a->next_stop].at_s <= a->s + kEps;
    a->v =
        (a->start_time > 0.0 || at_stop || a->s >= a->path->length - kEps) ? 0.0 : a->desired_speed;
  };

  {
    const EgoSpec& e = spec.ego;
    const std::string owner = "ego " + std::to_string(e.id);
    ids[e.id] = owner;
    Actor ego;
    ego.id = e.id;
    ego.type = AgentType::kVehicle;
    ego.motion = Motion::kDrive;
    CheckPositive(e.length_m, owner, "length_m");
    CheckPositive(e.width_m, owner, "width_m");
    CheckPositive(e.speed_mps, owner, "speed_mps");
    CheckPositive(e.goal_tolerance_m, owner, "goal_tolerance_m");
    CheckFinite(e.goal_s, owner, "goal_s");
    CheckStops(e.stops, owner);
    ego.length = e.length_m;
    ego.width = e.width_m;
    ego.desired_speed = e.speed_mps;
    ego.stops = e.stops;
    ego_route_points.push_back(setup_path(&ego, e.route, e.start_s, owner));
    if (e.goal_s > ego.path->length)
      Fail(owner + ": goal_s is " + Num(e.goal_s) + " (beyond the route length " +
           Num(ego.path->length) + " m)");
    init_motion(&ego);
    UpdateSnapshot(&ego);
    check_on_map(ego, owner);
    actors.push_back(std::move(ego));
  }
  for (std::size_t i = 0; i < spec.agents.size(); ++i) {
    const AgentSpec& g = spec.agents[i];
    const std::string owner = "agent " + std::to_string(g.id);
    const auto [it, inserted] = ids.emplace(g.id, owner + " (agents[" + std::to_string(i) + "])");
    if (!inserted)
      Fail(owner + " (agents[" + std::to_string(i) + "]): id " + std::to_string(g.id) +
           " is already used by " + it->second);
    const int type = static_cast<int>(g.type);
    if (type < 1 || type > 4) Fail(owner + ": type " + std::to_string(type) + " is unknown");
    CheckPositive(g.length_m, owner, "length_m");
    CheckPositive(g.width_m, owner, "width_m");
    CheckFinite(g.start_s, owner, "start_s");
    CheckFinite(g.speed_mps, owner, "speed_mps");
    CheckNonNegative(g.start_time_s, owner, "start_time_s");
    CheckStops(g.stops, owner);
    Actor a;
    a.id = g.id;
    a.type = g.type;
    a.length = g.length_m;
    a.width = g.width_m;
    switch (g.behavior) {
      case BehaviorKind::kParked:
        CheckFinite(g.pose.center.x, owner, "pose.center.x");
        CheckFinite(g.pose.center.y, owner, "pose.center.y");
        CheckFinite(g.pose.heading, owner, "pose.heading");
        a.motion = Motion::kParked;
        a.pose = g.pose;
        break;
      case BehaviorKind::kDriveRoute:
      case BehaviorKind::kWalkPath:
        a.motion = g.behavior == BehaviorKind::kDriveRoute ? Motion::kDrive : Motion::kWalk;
        CheckPositive(g.speed_mps, owner, "speed_mps");
        if (a.motion == Motion::kDrive) CheckIdm(g.idm, owner);
        a.desired_speed = g.speed_mps;
        a.start_time = g.start_time_s;
        a.stops = g.stops;
        a.idm = g.idm;
        setup_path(&a, g.route, g.start_s, owner);
        init_motion(&a);
        break;
      default:
        Fail(owner + ": behavior " + std::to_string(static_cast<int>(g.behavior)) + " is unknown");
    }
    UpdateSnapshot(&a);
    check_on_map(a, owner);
    actors.push_back(std::move(a));
  }

  // Drivers see parked agents through a table computed once.
  std::vector<std::size_t> movers, drivers;
  for (std::size_t i = 0; i < actors.size(); ++i) {
    if (actors[i].motion != Motion::kParked) movers.push_back(i);
    if (actors[i].motion == Motion::kDrive) drivers.push_back(i);
  }
  std::vector<DriverContext> contexts(actors.size());
  for (std::size_t i : drivers) {
    Actor& a = actors[i];
    DriverContext& ctx = contexts[i];
    ctx.look_ahead = kLookAheadBase + kLookAheadTime * a.desired_speed;
    for (const Actor& o : actors) {
      if (o.motion != Motion::kParked) continue;
      const double band = (a.width + o.width) / 2 + kLeaderBandMargin;
      double best = std::numeric_limits<double>::infinity(), s_o = 0.0;
      for (const PathTable::Chunk& chunk : a.path->chunks) {
        if (!InBox(o.pos, chunk.lo, chunk.hi, band)) continue;
        double s_k = 0.0;
        int seg = 0;
        const double lateral =
            ProjectLocal(*a.path, o.pos, chunk.first_seg, chunk.last_seg, &s_k, &seg);
        if (lateral < best) {
          best = lateral;
          s_o = s_k;
        }
      }
      if (best <= band) ctx.statics.push_back({s_o, o.length / 2});
    }
    // Moving agents whose remaining path (from its start) comes within the band of mine.
    for (std::size_t j : movers) {
      if (j == i) continue;
      const Actor& o = actors[j];
      const double band = (a.width + o.width) / 2 + kLeaderBandMargin;
      bool near = false;
      for (const PathTable::Chunk& ca : a.path->chunks) {
        if (ca.s_end < a.s) continue;
        for (const PathTable::Chunk& co : o.path->chunks) {
          if (co.s_end < o.s) continue;
          if (BoxesNear(ca.lo, ca.hi, co.lo, co.hi, band)) {
            near = true;
            break;
          }
        }
        if (near) break;
      }
      if (near) ctx.candidates.push_back({j, band});
    }
    std::sort(
        ctx.statics.begin(), ctx.statics.end(),
        [](const StaticObstacleOnPath& x, const StaticObstacleOnPath& y) { return x.s < y.s; });
  }

  // Simulate.
  SceneData data;
  data.scenario_id = spec.name;
  data.timestamps_s = UniformTimestamps(kWomdNumSteps);
  data.current_index = kWomdCurrentIndex;
  data.sdc_index = 0;
  data.tracks.resize(actors.size());
  for (std::size_t i = 0; i < actors.size(); ++i) {
    data.tracks[i].id = actors[i].id;
    data.tracks[i].type = actors[i].type;
    data.tracks[i].states.reserve(kWomdNumSteps);
  }
  std::vector<double> next_s(actors.size()), next_v(actors.size());
  for (int step = 0; step < kWomdNumSteps; ++step) {
    for (std::size_t i = 0; i < actors.size(); ++i)
      data.tracks[i].states.push_back(StateOf(actors[i]));
    if (step + 1 == kWomdNumSteps) break;
    const double t = data.timestamps_s[step];
    for (std::size_t i : movers) {
      Actor& a = actors[i];
      if (a.motion == Motion::kDrive) {
        StepDriver(i, &actors, &contexts[i], t, &next_s[i], &next_v[i]);
      } else {
        const double s = a.s, v = a.v;
        StepWalker(&a, t);
        next_s[i] = a.s;
        next_v[i] = a.v;
        a.s = s;  // others read the previous step's snapshot only through pos/vel
        a.v = v;
      }
    }
    for (std::size_t i : movers) {
      actors[i].s = next_s[i];
      actors[i].v = next_v[i];
      UpdateSnapshot(&actors[i]);
    }
  }

  // Map: the layout's features plus the obstacles.
  data.map_features = map.features;
  std::int64_t next_id = 1;
  for (const MapFeature& f : data.map_features) next_id = std::max(next_id, f.id + 1);
  for (std::size_t i = 0; i < spec.obstacles.size(); ++i) {
    const ObstacleSpec& ob = spec.obstacles[i];
    const std::string owner = "obstacle '" + ob.name + "' (obstacles[" + std::to_string(i) + "])";
    CheckFinite(ob.box.center.x, owner, "box.center.x");
    CheckFinite(ob.box.center.y, owner, "box.center.y");
    CheckFinite(ob.box.heading, owner, "box.heading");
    CheckPositive(ob.box.length, owner, "box.length");
    CheckPositive(ob.box.width, owner, "box.width");
    const auto c = ob.box.Corners();
    MapFeature f;
    f.id = next_id++;
    f.type = MapFeatureType::kStaticObstacle;
    f.points.assign(c.begin(), c.end());
    data.map_features.push_back(std::move(f));
  }

  const PathTable& ego_path = *actors[0].path;
  const double goal_s = spec.ego.goal_s < 0.0 ? ego_path.length : spec.ego.goal_s;
  PlanningGoal goal;
  goal.position = ego_path.PointAt(goal_s, ego_path.SegmentAt(goal_s, 0));
  goal.tolerance_m = spec.ego.goal_tolerance_m;
  goal.desired_speed_mps = spec.ego.speed_mps;
  goal.route = std::move(ego_route_points.front());
  data.goal = std::move(goal);
  return Scene(std::move(data));
}

bool TuneAllocatorForSceneGeneration() {
  // A compiled scene holds about 0.3-0.6 MB in small blocks (one state vector per track, one
  // point vector per map feature). With glibc's default trim threshold (128 KiB) freeing a scene
  // hands that memory back to the kernel, and the next scene page-faults it in again: on the
  // 2-core VM of docs/benchmarks.md that was about 40 faults and half the time of a generated
  // scene. Asking glibc to keep up to 32 MiB of freed heap removes those faults. It changes a
  // process-wide setting, so the library never does it on its own: callers that generate many
  // scenes (benchmarks, data pipelines) opt in. The user's own glibc settings always win.
  return RetainFreedHeap(std::size_t{32} << 20);
}

}  // namespace occplan
