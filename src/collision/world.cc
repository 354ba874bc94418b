#include "occplan/collision/world.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdint>
#include <deque>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <string>
#include <utility>

#include <fcl/broadphase/broadphase_dynamic_AABB_tree.h>
#include <fcl/geometry/shape/box.h>
#include <fcl/geometry/shape/convex.h>
#include <fcl/narrowphase/collision.h>
#include <fcl/narrowphase/collision_object.h>

namespace occplan::collision {
namespace {

constexpr double kInfinity = std::numeric_limits<double>::infinity();

std::string Format(double value) {
  std::ostringstream out;
  out << value;
  return out.str();
}

[[noreturn]] void ThrowObjectError(std::size_t index, const WorldObject& object,
                                   const std::string& what) {
  throw std::invalid_argument("CollisionWorld: object " + std::to_string(index) + " (" +
                              ObjectKindName(object.kind) + "): " + what);
}

void RequirePositiveOption(double value, const char* field) {
  if (!std::isfinite(value) || value <= 0.0) {
    throw std::invalid_argument(std::string("CollisionWorldOptions.") + field +
                                " must be finite and > 0, got " + Format(value));
  }
}

void ValidateOptions(const CollisionWorldOptions& options) {
  RequirePositiveOption(options.time_scale_m_per_s, "time_scale_m_per_s");
  RequirePositiveOption(options.query_thickness_s, "query_thickness_s");
  if (options.query_thickness_s >= 0.5) {
    throw std::invalid_argument("CollisionWorldOptions.query_thickness_s must be < 0.5, got " +
                                Format(options.query_thickness_s));
  }
  RequirePositiveOption(options.slice_duration_s, "slice_duration_s");
  RequirePositiveOption(options.road_edge_thickness_m, "road_edge_thickness_m");
  RequirePositiveOption(options.infinite_time_margin_s, "infinite_time_margin_s");
  if (!(options.map_object_weight >= 0.0 && options.map_object_weight <= 1.0)) {
    throw std::invalid_argument("CollisionWorldOptions.map_object_weight must be in [0, 1], got " +
                                Format(options.map_object_weight));
  }
  // The margin must hold a query box clear of every finite object: see ClampQueryTime.
  if (options.query_thickness_s >= options.infinite_time_margin_s) {
    throw std::invalid_argument(
        "CollisionWorldOptions.query_thickness_s must be < infinite_time_margin_s, got " +
        Format(options.query_thickness_s) + " >= " + Format(options.infinite_time_margin_s));
  }
}

bool IsFinite(const Vec2& p) {
  return std::isfinite(p.x) && std::isfinite(p.y);
}

bool ValidKind(ObjectKind kind) {
  return kind == ObjectKind::kStaticObstacle || kind == ObjectKind::kRoadEdge ||
         kind == ObjectKind::kAgent;
}

/// Orientation of the triangle abc, scaled: > 0 counter-clockwise.
double Orientation(const Vec2& a, const Vec2& b, const Vec2& c) {
  return (b - a).Cross(c - b);
}

/// True when the closed segments ab and cd share a point.
bool SegmentsIntersect(const Vec2& a, const Vec2& b, const Vec2& c, const Vec2& d) {
  const double o1 = Orientation(a, b, c), o2 = Orientation(a, b, d);
  const double o3 = Orientation(c, d, a), o4 = Orientation(c, d, b);
  if (((o1 > 0 && o2 < 0) || (o1 < 0 && o2 > 0)) && ((o3 > 0 && o4 < 0) || (o3 < 0 && o4 > 0))) {
    return true;
  }
  const auto on_segment = [](const Vec2& p, const Vec2& q, const Vec2& r) {
    // r collinear with pq: inside its bounding box?
    return std::min(p.x, q.x) <= r.x && r.x <= std::max(p.x, q.x) && std::min(p.y, q.y) <= r.y &&
           r.y <= std::max(p.y, q.y);
  };
  return (o1 == 0 && on_segment(a, b, c)) || (o2 == 0 && on_segment(a, b, d)) ||
         (o3 == 0 && on_segment(c, d, a)) || (o4 == 0 && on_segment(c, d, b));
}

/// The polygon without repeated and collinear vertices, counter-clockwise. Throws (through
/// `fail`) when fewer than 3 vertices remain, the area is zero or the polygon is not simple.
template <typename Fail>
std::vector<Vec2> NormalisePolygon(const std::vector<Vec2>& input, const Fail& fail) {
  std::vector<Vec2> ring;
  for (std::size_t i = 0; i < input.size(); ++i) {
    if (!IsFinite(input[i])) fail("polygon[" + std::to_string(i) + "] must be finite");
    if (ring.empty() || ring.back() != input[i]) ring.push_back(input[i]);
  }
  while (ring.size() > 1 && ring.front() == ring.back()) ring.pop_back();
  // Drop vertices on the line through their neighbours, until none is left.
  double scale = 0.0;
  for (const Vec2& p : ring) scale = std::max({scale, std::abs(p.x), std::abs(p.y)});
  const double collinear_tolerance = 1e-12 * std::max(scale * scale, 1.0);
  bool changed = true;
  while (changed && ring.size() >= 3) {
    changed = false;
    for (std::size_t i = 0; i < ring.size() && ring.size() >= 3; ++i) {
      const Vec2& prev = ring[(i + ring.size() - 1) % ring.size()];
      const Vec2& next = ring[(i + 1) % ring.size()];
      if (std::abs(Orientation(prev, ring[i], next)) <= collinear_tolerance &&
          (ring[i] - prev).Dot(next - ring[i]) >= 0.0) {
        ring.erase(ring.begin() + static_cast<std::ptrdiff_t>(i));
        changed = true;
      }
    }
  }
  if (ring.size() < 3) fail("polygon must have at least 3 distinct, non-collinear vertices");
  const double area = SignedArea(ring);
  if (!(std::abs(area) > 0.0)) fail("polygon must have a non-zero area");
  if (area < 0.0) std::reverse(ring.begin(), ring.end());
  const std::size_t n = ring.size();
  for (std::size_t i = 0; i < n; ++i) {
    for (std::size_t j = i + 1; j < n; ++j) {
      const bool adjacent = j == i + 1 || (i == 0 && j == n - 1);
      if (adjacent) continue;
      if (SegmentsIntersect(ring[i], ring[(i + 1) % n], ring[j], ring[(j + 1) % n])) {
        fail("polygon must be simple, but edges " + std::to_string(i) + " and " +
             std::to_string(j) + " intersect");
      }
    }
  }
  // A spike (an edge folding back onto the previous one) is non-simple too.
  for (std::size_t i = 0; i < n; ++i) {
    const Vec2& prev = ring[(i + n - 1) % n];
    const Vec2& next = ring[(i + 1) % n];
    if (Orientation(prev, ring[i], next) == 0.0) fail("polygon must be simple (it folds back)");
  }
  return ring;
}

bool IsConvex(const std::vector<Vec2>& ccw_ring) {
  const std::size_t n = ccw_ring.size();
  for (std::size_t i = 0; i < n; ++i) {
    if (Orientation(ccw_ring[i], ccw_ring[(i + 1) % n], ccw_ring[(i + 2) % n]) <= 0.0) {
      return false;
    }
  }
  return true;
}

/// True when p lies inside or on the counter-clockwise triangle abc.
bool InTriangle(const Vec2& p, const Vec2& a, const Vec2& b, const Vec2& c) {
  return Orientation(a, b, p) >= 0.0 && Orientation(b, c, p) >= 0.0 && Orientation(c, a, p) >= 0.0;
}

/// Ear clipping of a simple counter-clockwise polygon into n - 2 counter-clockwise triangles.
template <typename Fail>
std::vector<std::vector<Vec2>> Triangulate(const std::vector<Vec2>& ccw_ring, const Fail& fail) {
  std::vector<Vec2> rest = ccw_ring;
  std::vector<std::vector<Vec2>> triangles;
  while (rest.size() > 3) {
    const std::size_t n = rest.size();
    bool clipped = false;
    for (std::size_t i = 0; i < n && !clipped; ++i) {
      const Vec2& a = rest[(i + n - 1) % n];
      const Vec2& b = rest[i];
      const Vec2& c = rest[(i + 1) % n];
      if (Orientation(a, b, c) <= 0.0) continue;  // reflex or flat: not an ear
      bool empty = true;
      for (std::size_t j = 0; j < n && empty; ++j) {
        if (j == i || j == (i + n - 1) % n || j == (i + 1) % n) continue;
        if (rest[j] != a && rest[j] != b && rest[j] != c && InTriangle(rest[j], a, b, c)) {
          empty = false;
        }
      }
      if (!empty) continue;
      triangles.push_back({a, b, c});
      rest.erase(rest.begin() + static_cast<std::ptrdiff_t>(i));
      clipped = true;
    }
    if (!clipped) fail("polygon could not be triangulated (is it simple?)");
  }
  triangles.push_back(rest);
  return triangles;
}

/// Distance [m] from p to the box (0 inside).
double PointBoxDistance(const Vec2& p, const OrientedBox& box) {
  const double c = std::cos(box.heading), s = std::sin(box.heading);
  const Vec2 d = p - box.center;
  const double along = std::abs(d.x * c + d.y * s) - 0.5 * box.length;
  const double across = std::abs(-d.x * s + d.y * c) - 0.5 * box.width;
  return std::hypot(std::max(along, 0.0), std::max(across, 0.0));
}

void ValidateEgo(const OrientedBox& ego, double t_s, double weight_threshold, const char* query) {
  const auto fail = [&](const std::string& what) {
    throw std::invalid_argument(std::string("CollisionWorld::") + query + ": " + what);
  };
  if (!IsFinite(ego.center) || !std::isfinite(ego.heading)) {
    fail("ego centre and heading must be finite");
  }
  if (!std::isfinite(ego.length) || ego.length <= 0.0) {
    fail("ego length must be finite and > 0, got " + Format(ego.length));
  }
  if (!std::isfinite(ego.width) || ego.width <= 0.0) {
    fail("ego width must be finite and > 0, got " + Format(ego.width));
  }
  if (!std::isfinite(t_s)) fail("t_s must be finite, got " + Format(t_s));
  if (std::isnan(weight_threshold)) fail("weight_threshold must not be NaN");
}

fcl::Transform3d PlanarTransform(double x, double y, double z, double heading) {
  fcl::Transform3d transform = fcl::Transform3d::Identity();
  transform.translation() = fcl::Vector3d(x, y, z);
  transform.linear() = fcl::AngleAxisd(heading, fcl::Vector3d::UnitZ()).toRotationMatrix();
  return transform;
}

/// An extruded convex polygon (counter-clockwise ring) between z0 and z1, with vertices
/// relative to `origin` (the object's translation).
std::shared_ptr<fcl::Convexd> ConvexPrism(const std::vector<Vec2>& ring, const Vec2& origin,
                                          double half_height) {
  const int n = static_cast<int>(ring.size());
  auto vertices = std::make_shared<std::vector<fcl::Vector3d>>();
  vertices->reserve(2 * ring.size());
  for (const Vec2& p : ring) vertices->emplace_back(p.x - origin.x, p.y - origin.y, -half_height);
  for (const Vec2& p : ring) vertices->emplace_back(p.x - origin.x, p.y - origin.y, half_height);
  // Faces: [count, indices...], counter-clockwise seen from outside.
  auto faces = std::make_shared<std::vector<int>>();
  faces->push_back(n);  // bottom, seen from below
  for (int i = n - 1; i >= 0; --i) faces->push_back(i);
  faces->push_back(n);  // top
  for (int i = 0; i < n; ++i) faces->push_back(n + i);
  for (int i = 0; i < n; ++i) {  // sides
    const int j = (i + 1) % n;
    faces->insert(faces->end(), {4, i, j, n + j, n + i});
  }
  return std::make_shared<fcl::Convexd>(vertices, n + 2, faces);
}

void* IndexToUserData(int index) {
  return reinterpret_cast<void*>(static_cast<std::intptr_t>(index));
}
int UserDataToIndex(void* data) {
  return static_cast<int>(reinterpret_cast<std::intptr_t>(data));
}

}  // namespace

const char* ObjectKindName(ObjectKind kind) {
  switch (kind) {
    case ObjectKind::kStaticObstacle:
      return "static_obstacle";
    case ObjectKind::kRoadEdge:
      return "road_edge";
    case ObjectKind::kAgent:
      return "agent";
  }
  return "unknown";
}

struct CollisionWorld::Impl {
  CollisionWorldOptions options;
  std::vector<WorldObject> objects;
  /// FCL pieces per object (1 except for non-convex polygons).
  std::vector<int> piece_count;
  /// FCL objects (a deque: stable addresses for the manager, one allocation per block).
  std::deque<fcl::CollisionObjectd> fcl_objects;
  fcl::DynamicAABBTreeCollisionManagerd manager;
  /// Finite time span of the world [s]: min and max of the finite time bounds (0, 0 if none).
  double span_begin_s = 0.0;
  double span_end_s = 0.0;
  mutable std::atomic<std::int64_t> collision_checks{0};
  mutable std::atomic<std::int64_t> narrowphase_checks{0};

  /// z [m] of a time bound [s], with infinite bounds moved to the margin's far side.
  double BoundZ(double t_s) const {
    if (t_s == -kInfinity) t_s = span_begin_s - options.infinite_time_margin_s;
    if (t_s == kInfinity) t_s = span_end_s + options.infinite_time_margin_s;
    return t_s * options.time_scale_m_per_s;
  }

  /// z [m] where a query at t_s [s] is placed: t_s itself inside the span; outside it, the middle
  /// of the margin, which holds the objects with an infinite bound on that side (every object
  /// alive at t_s) and no finite object (the query box is thinner than half the margin).
  double QueryZ(double t_s) const {
    const double half_margin = 0.5 * options.infinite_time_margin_s;
    return std::clamp(t_s, span_begin_s - half_margin, span_end_s + half_margin) *
           options.time_scale_m_per_s;
  }

  /// Exact time test: object alive at some time of the closed interval [t_begin_s, t_end_s].
  bool AliveIn(const WorldObject& object, double t_begin_s, double t_end_s) const {
    return object.t_begin_s <= t_end_s && object.t_end_s > t_begin_s;
  }

  void Build();

  /// Per-query state of InCollision and Query, handed through FCL's callback.
  struct OverlapSearch {
    const Impl* world = nullptr;
    double t_s = 0.0;
    double weight_threshold = 0.0;
    /// InCollision: stop at the first forbidden hit.
    bool stop_at_forbidden = false;
    /// Indices of the overlapping objects found so far (each once, also for multi-piece ones).
    std::vector<int> hits;
    bool found_forbidden = false;
    std::int64_t narrowphase_checks = 0;
  };
  /// FCL broad-phase callback: exact time test, weight filter, then the narrow phase.
  static bool OverlapCallback(fcl::CollisionObjectd* world_object, fcl::CollisionObjectd* query,
                              void* data);
  /// Runs one ego-box query at t_s through the broad phase and adds its narrow-phase count.
  OverlapSearch Overlaps(const OrientedBox& ego, double t_s, double weight_threshold,
                         bool stop_at_forbidden) {
    const double thickness = options.query_thickness_s * options.time_scale_m_per_s;
    fcl::CollisionObjectd query(
        std::make_shared<fcl::Boxd>(ego.length, ego.width, thickness),
        PlanarTransform(ego.center.x, ego.center.y, QueryZ(t_s), ego.heading));
    OverlapSearch search;
    search.world = this;
    search.t_s = t_s;
    search.weight_threshold = weight_threshold;
    search.stop_at_forbidden = stop_at_forbidden;
    manager.collide(&query, &search, &OverlapCallback);
    narrowphase_checks.fetch_add(search.narrowphase_checks, std::memory_order_relaxed);
    return search;
  }

  /// Per-query state of ObjectsNear.
  struct NearSearch {
    const Impl* world = nullptr;
    Vec2 center;
    double radius_m = 0.0;
    double t_begin_s = 0.0;
    double t_end_s = 0.0;
    double min_weight = 0.0;
    std::vector<int> indices;
  };
  /// FCL broad-phase callback: weight filter, exact time test, exact 2-D distance.
  static bool NearCallback(fcl::CollisionObjectd* world_object, fcl::CollisionObjectd* query,
                           void* data);
};

void CollisionWorld::Impl::Build() {
  // Time span of the finite bounds.
  bool any_finite = false;
  double lo = kInfinity, hi = -kInfinity;
  for (const WorldObject& object : objects) {
    for (double t : {object.t_begin_s, object.t_end_s}) {
      if (std::isfinite(t)) {
        any_finite = true;
        lo = std::min(lo, t);
        hi = std::max(hi, t);
      }
    }
  }
  span_begin_s = any_finite ? lo : 0.0;
  span_end_s = any_finite ? hi : 0.0;

  // Consecutive boxes of one size (the slices of one agent) share one geometry.
  piece_count.assign(objects.size(), 0);
  std::shared_ptr<fcl::Boxd> last_box;
  for (std::size_t i = 0; i < objects.size(); ++i) {
    const WorldObject& object = objects[i];
    const double z0 = BoundZ(object.t_begin_s), z1 = BoundZ(object.t_end_s);
    const double z_mid = 0.5 * (z0 + z1), half_height = 0.5 * (z1 - z0);
    const auto fail = [&](const std::string& what) { ThrowObjectError(i, object, what); };
    if (object.polygon.empty()) {
      const OrientedBox& box = object.footprint;
      const fcl::Vector3d side(box.length, box.width, z1 - z0);
      if (!last_box || last_box->side != side) last_box = std::make_shared<fcl::Boxd>(side);
      fcl_objects.emplace_back(last_box,
                               PlanarTransform(box.center.x, box.center.y, z_mid, box.heading));
      fcl_objects.back().setUserData(IndexToUserData(static_cast<int>(i)));
      piece_count[i] = 1;
      continue;
    }
    const std::vector<Vec2> ring = NormalisePolygon(object.polygon, fail);
    std::vector<std::vector<Vec2>> pieces;
    if (IsConvex(ring)) {
      pieces.push_back(ring);
    } else {
      pieces = Triangulate(ring, fail);
    }
    for (const std::vector<Vec2>& piece : pieces) {
      Vec2 origin;
      for (const Vec2& p : piece) origin = origin + p * (1.0 / static_cast<double>(piece.size()));
      fcl_objects.emplace_back(ConvexPrism(piece, origin, half_height),
                               PlanarTransform(origin.x, origin.y, z_mid, 0.0));
      fcl_objects.back().setUserData(IndexToUserData(static_cast<int>(i)));
    }
    piece_count[i] = static_cast<int>(pieces.size());
  }

  // Bulk registration builds the tree once (top-down); registering one by one would insert
  // leaf after leaf into an unbalanced tree and then rebalance it.
  std::vector<fcl::CollisionObjectd*> pointers;
  pointers.reserve(fcl_objects.size());
  for (fcl::CollisionObjectd& object : fcl_objects) pointers.push_back(&object);
  manager.registerObjects(pointers);
  manager.setup();
}

bool CollisionWorld::Impl::OverlapCallback(fcl::CollisionObjectd* world_object,
                                           fcl::CollisionObjectd* query, void* data) {
  auto& search = *static_cast<OverlapSearch*>(data);
  const int index = UserDataToIndex(world_object->getUserData());
  const auto& impl = *search.world;
  const WorldObject& object = impl.objects[static_cast<std::size_t>(index)];
  if (!(object.t_begin_s <= search.t_s && search.t_s < object.t_end_s)) return false;
  const bool forbidden = object.weight >= search.weight_threshold;
  if (search.stop_at_forbidden && !forbidden) return false;
  if (impl.piece_count[static_cast<std::size_t>(index)] > 1 &&
      std::find(search.hits.begin(), search.hits.end(), index) != search.hits.end()) {
    return false;  // another piece of this object already overlaps
  }
  fcl::CollisionRequestd request;
  fcl::CollisionResultd result;
  ++search.narrowphase_checks;
  if (fcl::collide(world_object, query, request, result) == 0) return false;
  search.hits.push_back(index);
  if (forbidden) {
    search.found_forbidden = true;
    return search.stop_at_forbidden;
  }
  return false;
}

CollisionWorld::CollisionWorld() : impl_(std::make_unique<Impl>()) {
  impl_->manager.setup();
}

CollisionWorld::CollisionWorld(std::vector<WorldObject> objects, CollisionWorldOptions options)
    : impl_(std::make_unique<Impl>()) {
  ValidateOptions(options);
  for (std::size_t i = 0; i < objects.size(); ++i) {
    const WorldObject& object = objects[i];
    const auto fail = [&](const std::string& what) { ThrowObjectError(i, object, what); };
    if (!ValidKind(object.kind)) {
      fail("kind must be one of static_obstacle, road_edge, agent, got " +
           std::to_string(static_cast<int>(object.kind)));
    }
    if (object.polygon.empty()) {
      const OrientedBox& box = object.footprint;
      if (!IsFinite(box.center)) fail("footprint.center must be finite");
      if (!std::isfinite(box.heading)) fail("footprint.heading must be finite");
      if (!std::isfinite(box.length) || box.length <= 0.0) {
        fail("footprint.length must be finite and > 0, got " + Format(box.length));
      }
      if (!std::isfinite(box.width) || box.width <= 0.0) {
        fail("footprint.width must be finite and > 0, got " + Format(box.width));
      }
    }
    if (std::isnan(object.t_begin_s) || object.t_begin_s == kInfinity) {
      fail("t_begin_s must be a number < +infinity, got " + Format(object.t_begin_s));
    }
    if (std::isnan(object.t_end_s) || object.t_end_s == -kInfinity) {
      fail("t_end_s must be a number > -infinity, got " + Format(object.t_end_s));
    }
    if (!(object.t_begin_s < object.t_end_s)) {
      fail("t_end_s must be > t_begin_s, got t_begin_s = " + Format(object.t_begin_s) +
           ", t_end_s = " + Format(object.t_end_s));
    }
    if (!(object.weight >= 0.0 && object.weight <= 1.0)) {
      fail("weight must be in [0, 1], got " + Format(object.weight));
    }
  }
  impl_->options = options;
  impl_->objects = std::move(objects);
  impl_->Build();  // also validates polygons (the first invalid one throws)
}

CollisionWorld::~CollisionWorld() = default;
CollisionWorld::CollisionWorld(CollisionWorld&&) noexcept = default;
CollisionWorld& CollisionWorld::operator=(CollisionWorld&&) noexcept = default;

bool CollisionWorld::InCollision(const OrientedBox& ego, double t_s,
                                 double weight_threshold) const {
  ValidateEgo(ego, t_s, weight_threshold, "InCollision");
  impl_->collision_checks.fetch_add(1, std::memory_order_relaxed);
  if (impl_->objects.empty()) return false;
  return impl_->Overlaps(ego, t_s, weight_threshold, /*stop_at_forbidden=*/true).found_forbidden;
}

CollisionQueryResult CollisionWorld::Query(const OrientedBox& ego, double t_s,
                                           double weight_threshold) const {
  ValidateEgo(ego, t_s, weight_threshold, "Query");
  impl_->collision_checks.fetch_add(1, std::memory_order_relaxed);
  CollisionQueryResult answer;
  if (impl_->objects.empty()) return answer;
  Impl::OverlapSearch search =
      impl_->Overlaps(ego, t_s, weight_threshold, /*stop_at_forbidden=*/false);
  for (int index : search.hits) {
    const WorldObject& object = impl_->objects[static_cast<std::size_t>(index)];
    if (object.weight >= weight_threshold) {
      ++answer.forbidden_count;
      if (answer.hit_index < 0 || index < answer.hit_index) answer.hit_index = index;
    } else {
      ++answer.risk_count;
    }
  }
  // Sum the risk in index order so that the answer does not depend on the tree's visit order.
  std::sort(search.hits.begin(), search.hits.end());
  for (int index : search.hits) {
    const WorldObject& object = impl_->objects[static_cast<std::size_t>(index)];
    if (object.weight < weight_threshold) answer.risk += object.weight;
  }
  answer.in_collision = answer.hit_index >= 0;
  if (answer.in_collision) {
    answer.hit_kind = impl_->objects[static_cast<std::size_t>(answer.hit_index)].kind;
  }
  return answer;
}

bool CollisionWorld::Impl::NearCallback(fcl::CollisionObjectd* world_object,
                                        fcl::CollisionObjectd* /*query*/, void* data) {
  auto& search = *static_cast<NearSearch*>(data);
  const int index = UserDataToIndex(world_object->getUserData());
  const WorldObject& object = search.world->objects[static_cast<std::size_t>(index)];
  if (object.weight < search.min_weight) return false;
  if (!search.world->AliveIn(object, search.t_begin_s, search.t_end_s)) return false;
  const double distance = object.polygon.empty()
                              ? PointBoxDistance(search.center, object.footprint)
                              : PointPolygonDistance(search.center, object.polygon);
  if (distance <= search.radius_m) search.indices.push_back(index);
  return false;
}

std::vector<int> CollisionWorld::ObjectsNear(const Vec2& center, double radius_m, double t_begin_s,
                                             double t_end_s, double min_weight) const {
  const auto fail = [](const std::string& what) {
    throw std::invalid_argument("CollisionWorld::ObjectsNear: " + what);
  };
  if (!IsFinite(center)) fail("center must be finite");
  if (!std::isfinite(radius_m) || radius_m < 0.0) {
    fail("radius_m must be finite and >= 0, got " + Format(radius_m));
  }
  if (std::isnan(t_begin_s) || std::isnan(t_end_s) || t_begin_s > t_end_s) {
    fail("need t_begin_s <= t_end_s, got " + Format(t_begin_s) + ", " + Format(t_end_s));
  }
  if (std::isnan(min_weight)) fail("min_weight must not be NaN");
  impl_->collision_checks.fetch_add(1, std::memory_order_relaxed);
  Impl::NearSearch search;
  if (impl_->objects.empty()) return search.indices;
  // Broad phase: an axis-aligned box around the disc over the (placed) time interval.
  const double z0 = impl_->QueryZ(t_begin_s), z1 = impl_->QueryZ(t_end_s);
  const double thickness = impl_->options.query_thickness_s * impl_->options.time_scale_m_per_s;
  const double side = 2.0 * radius_m * (1.0 + 1e-9) + 1e-6;
  fcl::CollisionObjectd query(std::make_shared<fcl::Boxd>(side, side, (z1 - z0) + thickness),
                              PlanarTransform(center.x, center.y, 0.5 * (z0 + z1), 0.0));
  search.world = impl_.get();
  search.center = center;
  search.radius_m = radius_m;
  search.t_begin_s = t_begin_s;
  search.t_end_s = t_end_s;
  search.min_weight = min_weight;
  impl_->manager.collide(&query, &search, &Impl::NearCallback);
  std::sort(search.indices.begin(), search.indices.end());
  search.indices.erase(std::unique(search.indices.begin(), search.indices.end()),
                       search.indices.end());
  return search.indices;
}

const std::vector<WorldObject>& CollisionWorld::objects() const {
  return impl_->objects;
}
std::size_t CollisionWorld::size() const {
  return impl_->objects.size();
}
std::size_t CollisionWorld::fcl_object_count() const {
  return impl_->fcl_objects.size();
}
const CollisionWorldOptions& CollisionWorld::options() const {
  return impl_->options;
}

std::int64_t CollisionWorld::collision_checks() const {
  return impl_->collision_checks.load(std::memory_order_relaxed);
}
std::int64_t CollisionWorld::narrowphase_checks() const {
  return impl_->narrowphase_checks.load(std::memory_order_relaxed);
}
void CollisionWorld::ResetCounters() {
  impl_->collision_checks.store(0, std::memory_order_relaxed);
  impl_->narrowphase_checks.store(0, std::memory_order_relaxed);
}

std::vector<WorldObject> MapObstacleObjects(const std::vector<MapFeature>& features,
                                            const CollisionWorldOptions& options) {
  ValidateOptions(options);
  std::vector<WorldObject> objects;
  for (const MapFeature& feature : features) {
    WorldObject object;
    object.t_begin_s = -kInfinity;
    object.t_end_s = kInfinity;
    object.weight = options.map_object_weight;
    object.map_feature_id = feature.id;
    if (feature.type == MapFeatureType::kRoadEdge) {
      object.kind = ObjectKind::kRoadEdge;
      for (std::size_t i = 0; i + 1 < feature.points.size(); ++i) {
        const Vec2 a = feature.points[i], b = feature.points[i + 1];
        const double length = Distance(a, b);
        if (!(length > 0.0)) continue;
        // Extended by half the thickness at both ends so that the boxes of consecutive
        // segments close the joint between them.
        object.footprint = {(a + b) * 0.5, std::atan2(b.y - a.y, b.x - a.x),
                            length + options.road_edge_thickness_m, options.road_edge_thickness_m};
        objects.push_back(object);
      }
    } else if (feature.type == MapFeatureType::kStaticObstacle) {
      if (feature.points.empty()) continue;
      object.kind = ObjectKind::kStaticObstacle;
      object.polygon = feature.points;
      double min_x = kInfinity, min_y = kInfinity, max_x = -kInfinity, max_y = -kInfinity;
      for (const Vec2& p : feature.points) {
        min_x = std::min(min_x, p.x);
        min_y = std::min(min_y, p.y);
        max_x = std::max(max_x, p.x);
        max_y = std::max(max_y, p.y);
      }
      object.footprint = {
          {0.5 * (min_x + max_x), 0.5 * (min_y + max_y)}, 0.0, max_x - min_x, max_y - min_y};
      objects.push_back(std::move(object));
    }
  }
  return objects;
}

WorldObject BoxObject(const OrientedBox& footprint, double t_begin_s, double t_end_s, double weight,
                      ObjectKind kind) {
  WorldObject object;
  object.footprint = footprint;
  object.t_begin_s = t_begin_s;
  object.t_end_s = t_end_s;
  object.weight = weight;
  object.kind = kind;
  return object;
}

std::vector<WorldObject> TrajectorySliceObjects(const std::vector<OrientedBox>& boxes,
                                                double first_time_s, double weight,
                                                int hypothesis_index, int mode_index,
                                                const CollisionWorldOptions& options) {
  ValidateOptions(options);
  if (!std::isfinite(first_time_s)) {
    throw std::invalid_argument("TrajectorySliceObjects: first_time_s must be finite, got " +
                                Format(first_time_s));
  }
  std::vector<WorldObject> objects;
  objects.reserve(boxes.size());
  for (std::size_t k = 0; k < boxes.size(); ++k) {
    // Both bounds from the same expression, so that slice k ends exactly where k + 1 begins.
    const double step = static_cast<double>(k);
    WorldObject object = BoxObject(boxes[k], first_time_s + (step - 0.5) * options.slice_duration_s,
                                   first_time_s + (step + 0.5) * options.slice_duration_s, weight,
                                   ObjectKind::kAgent);
    object.hypothesis_index = hypothesis_index;
    object.mode_index = mode_index;
    object.slice_index = static_cast<int>(k);
    objects.push_back(object);
  }
  return objects;
}

}  // namespace occplan::collision
