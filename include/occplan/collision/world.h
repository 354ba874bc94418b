// The planner's space-time collision world: every obstacle the ego must avoid (static obstacles,
// road edges, and the predicted agents, one object per hypothesis, mode and time slice) as an
// extruded 2-D shape in (x, y, time), held in one FCL broad-phase manager.
//
// Representation (docs/collision.md has the details and the measured costs):
//   - x, y are the scene frame [m]; the third axis is time, z = t · time_scale_m_per_s, so that
//     the broad phase's longest-axis splits treat a second like a typical distance travelled.
//   - An object occupies the half-open time interval [t_begin_s, t_end_s): a query at time t hits
//     it when t_begin_s <= t < t_end_s and the ego footprint overlaps its footprint (touching
//     counts). The time test is exact; FCL decides the spatial part.
//   - A box footprint is an fcl::Box; a polygon footprint (buildings) is split into convex
//     pieces (the polygon itself when convex, otherwise ear-clipped triangles), each an extruded
//     fcl::Convex prism.
//   - Infinite time bounds (static obstacles, road edges) are handled explicitly: the prism is
//     clamped to the finite time span of the world plus a margin, and queries outside that span
//     are moved into the margin, where only objects with infinite bounds live.
//
// FCL stays private to the implementation: this header includes none of it.
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

#include "occplan/scene/geometry.h"
#include "occplan/scene/scene.h"

namespace occplan::collision {

/// What an object of the world stands for.
enum class ObjectKind : int {
  kStaticObstacle = 0,  ///< Building, wall or other fixed obstacle (a map polygon or a box).
  kRoadEdge = 1,        ///< One segment of a road edge polyline, as a thin box.
  kAgent = 2,           ///< One time slice of one mode of one predicted or observed agent.
};

/// Lower-case name of an object kind ("static_obstacle", "road_edge", "agent").
const char* ObjectKindName(ObjectKind kind);

/// One obstacle of the world: a 2-D shape occupying a time interval.
struct WorldObject {
  /// Footprint [m, rad], scene frame: centre, heading CCW from +x, full length and width (both
  /// > 0). The shape of the object unless `polygon` is non-empty; for a polygon object it is
  /// informative only (MapObstacleObjects puts the polygon's axis-aligned bounding box here).
  OrientedBox footprint;
  /// Polygon footprint [m], scene frame: a simple polygon (either orientation; the last vertex
  /// joins the first; a repeated closing vertex is ignored), at least 3 distinct vertices and a
  /// non-zero area. Empty: the object is the box `footprint`.
  std::vector<Vec2> polygon;
  /// Start of the occupied time interval [s after the planning start], inclusive. May be
  /// -infinity (occupied since ever).
  double t_begin_s = 0.0;
  /// End of the occupied time interval [s after the planning start], exclusive; > t_begin_s.
  /// May be +infinity (occupied for ever).
  double t_end_s = 0.0;
  /// Probability that the object is there [0, 1]: existence × mode probability for predicted
  /// agents; 1 for static obstacles, road edges and observed agents taken as certain. Queries
  /// treat objects with weight >= their threshold as forbidden and sum the others as risk.
  double weight = 1.0;
  /// What the object stands for.
  ObjectKind kind = ObjectKind::kAgent;
  /// Index of the hypothesis (predicted agent) the object belongs to; -1 when not applicable.
  int hypothesis_index = -1;
  /// Index of the trajectory mode within the hypothesis; -1 when not applicable.
  int mode_index = -1;
  /// Index of the time slice within the mode (0 = first future step); -1 when not applicable.
  int slice_index = -1;
  /// Id of the map feature the object comes from (MapFeature::id); -1 when not applicable.
  std::int64_t map_feature_id = -1;
};

/// How the world turns objects into FCL geometry and how queries are shaped.
struct CollisionWorldOptions {
  /// Metres of the time axis per second of time [m/s], > 0. Only the broad phase's efficiency
  /// depends on it (its tree splits the longest axis); answers do not. 10 m/s is a typical urban
  /// speed, so that a 0.1 s slice is about as long along z as an agent moves in it.
  double time_scale_m_per_s = 10.0;
  /// Thickness of an ego query box along time [s], > 0 and < 0.5 s. A numerical device only: the
  /// time test itself is exact (t_begin_s <= t < t_end_s), whatever this thickness.
  double query_thickness_s = 1e-3;
  /// Duration of one trajectory time slice [s], > 0: TrajectorySliceObjects centres slice k on
  /// step k's time and gives it this length (0.1 s, the prediction's step).
  double slice_duration_s = 0.1;
  /// Full width of the thin box that stands for one road-edge segment [m], > 0.
  double road_edge_thickness_m = 0.2;
  /// Weight given to map obstacles (static obstacles and road edges) [0, 1]; 1 = forbidden at
  /// every threshold up to 1.
  double map_object_weight = 1.0;
  /// Time margin beyond the world's finite time span [s], > 0: objects with infinite time bounds
  /// are extended this far past it, and queries outside the span are placed inside the margin.
  double infinite_time_margin_s = 1.0;
};

/// What one Query found at one time.
struct CollisionQueryResult {
  /// True when at least one object with weight >= the threshold overlaps the ego.
  bool in_collision = false;
  /// Lowest index (into CollisionWorld::objects()) of the overlapping forbidden objects; -1 when
  /// there is none.
  int hit_index = -1;
  /// Kind of the object at hit_index; meaningful only when in_collision.
  ObjectKind hit_kind = ObjectKind::kAgent;
  /// Number of overlapping objects with weight >= the threshold.
  int forbidden_count = 0;
  /// Sum of the weights of the overlapping objects with weight < the threshold (unitless, may
  /// exceed 1 when several overlap).
  double risk = 0.0;
  /// Number of overlapping objects with weight < the threshold.
  int risk_count = 0;
};

/// An immutable space-time collision world with counted queries.
///
/// Thread safety: the world is not modified after construction, and every query builds its own
/// FCL query object and callback data, so const queries may run concurrently from several
/// threads; the counters are atomic (relaxed), so they count every query also then.
/// ResetCounters must not race with queries.
class CollisionWorld {
 public:
  /// An empty world (every query answers "free").
  CollisionWorld();
  /// Validates `objects` and builds the broad phase (bulk registration, one tree build). Throws
  /// std::invalid_argument naming the object index and field of the first invalid object
  /// ("CollisionWorld: object 3: footprint.length must be finite and > 0, got -1"), or the
  /// option field of invalid options.
  explicit CollisionWorld(std::vector<WorldObject> objects, CollisionWorldOptions options = {});
  ~CollisionWorld();
  CollisionWorld(CollisionWorld&&) noexcept;
  CollisionWorld& operator=(CollisionWorld&&) noexcept;
  CollisionWorld(const CollisionWorld&) = delete;
  CollisionWorld& operator=(const CollisionWorld&) = delete;

  /// True when any object with weight >= weight_threshold overlaps `ego` at time t_s [s].
  /// Stops at the first such object. Throws std::invalid_argument for an ego box with
  /// non-finite values or non-positive sizes, a non-finite t_s or a NaN threshold.
  bool InCollision(const OrientedBox& ego, double t_s, double weight_threshold) const;

  /// Every object overlapping `ego` at time t_s [s]: the forbidden ones (weight >=
  /// weight_threshold; the lowest index is reported) and the summed weight of the others. Same
  /// errors as InCollision.
  CollisionQueryResult Query(const OrientedBox& ego, double t_s, double weight_threshold) const;

  /// Indices (ascending) of the objects with weight >= min_weight whose shape comes within
  /// radius_m [m] of `center` (distance 0 inside) at some time in the closed interval
  /// [t_begin_s, t_end_s] [s] (infinite bounds allowed). For the refinement's clearance
  /// constraints. Throws std::invalid_argument for a non-finite centre, a negative or
  /// non-finite radius, NaN or reversed times, or a NaN min_weight.
  std::vector<int> ObjectsNear(const Vec2& center, double radius_m, double t_begin_s,
                               double t_end_s, double min_weight) const;

  /// The objects, in the order given to the constructor (indices in results refer to it).
  const std::vector<WorldObject>& objects() const;
  /// Number of objects (the planner-load figure "collision objects").
  std::size_t size() const;
  /// Number of FCL objects in the broad phase (>= size(): a non-convex polygon is several).
  std::size_t fcl_object_count() const;
  const CollisionWorldOptions& options() const;

  /// Number of query calls (InCollision, Query and ObjectsNear) since construction or the last
  /// ResetCounters: the planner-load figure "collision checks".
  std::int64_t collision_checks() const;
  /// Number of FCL narrow-phase pair tests the queries ran (pairs the broad phase and the exact
  /// time test let through).
  std::int64_t narrowphase_checks() const;
  /// Sets both counters to 0.
  void ResetCounters();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// The map's obstacles as world objects occupying all time: each road edge segment (a polyline
/// of k distinct points gives k - 1 segments; zero-length segments are skipped) as a thin box of
/// options.road_edge_thickness_m centred on the segment (kind kRoadEdge), and each static
/// obstacle polygon as a polygon object (kind kStaticObstacle). Weight
/// options.map_object_weight, map_feature_id set, other indices -1. Other feature types are
/// ignored (lanes, lines, crosswalks... are drivable).
std::vector<WorldObject> MapObstacleObjects(const std::vector<MapFeature>& features,
                                            const CollisionWorldOptions& options = {});

/// A box object: `footprint` [m, scene frame] occupying [t_begin_s, t_end_s) [s] with `weight`
/// (the other fields keep their defaults: no polygon, no hypothesis, mode or slice index).
WorldObject BoxObject(const OrientedBox& footprint, double t_begin_s, double t_end_s, double weight,
                      ObjectKind kind);

/// One mode of one agent's predicted trajectory as time-slice objects: boxes[k] is the agent's
/// footprint at time first_time_s + k · options.slice_duration_s [s], and slice k occupies the
/// interval of options.slice_duration_s centred on that time (nearest-step semantics). Kind
/// kAgent with the given weight and indices, slice_index = k.
std::vector<WorldObject> TrajectorySliceObjects(const std::vector<OrientedBox>& boxes,
                                                double first_time_s, double weight,
                                                int hypothesis_index, int mode_index,
                                                const CollisionWorldOptions& options = {});

}  // namespace occplan::collision
