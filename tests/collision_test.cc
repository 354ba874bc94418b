// Tests of the space-time collision world: time slices and their boundaries, weights and the
// risk sum, rotated boxes that only overlap by their bounding boxes, static obstacles at every
// time, road edges, an L-shaped building, ObjectsNear, the query counters, input errors, the
// empty world, and agreement with the exact 2-D separating-axis test on random worlds.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <limits>
#include <random>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "occplan/collision/world.h"
#include "occplan/scene/geometry.h"
#include "occplan/scene/scene.h"

namespace occplan::collision {
namespace {

using ::testing::HasSubstr;

constexpr double kInf = std::numeric_limits<double>::infinity();

WorldObject Box(Vec2 center, double heading, double length, double width, double t_begin_s,
                double t_end_s, double weight = 1.0, ObjectKind kind = ObjectKind::kAgent) {
  return BoxObject({center, heading, length, width}, t_begin_s, t_end_s, weight, kind);
}

WorldObject Static(Vec2 center, double length, double width) {
  return Box(center, 0.0, length, width, -kInf, kInf, 1.0, ObjectKind::kStaticObstacle);
}

OrientedBox Ego(Vec2 center, double length = 1.0, double width = 1.0, double heading = 0.0) {
  return {center, heading, length, width};
}

/// Message of the std::invalid_argument that building `objects` throws ("" when none).
std::string BuildError(const std::vector<WorldObject>& objects,
                       const CollisionWorldOptions& options = {}) {
  try {
    CollisionWorld world(objects, options);
  } catch (const std::invalid_argument& error) {
    return error.what();
  }
  return "";
}

TEST(CollisionWorldTest, BoxAtOneSecondHitsTheEgoAtOneSecondOnly) {
  const CollisionWorld world({Box({0, 0}, 0.0, 4.0, 2.0, 0.95, 1.05)});
  EXPECT_TRUE(world.InCollision(Ego({0, 0}), 1.0, 1.0));
  EXPECT_FALSE(world.InCollision(Ego({0, 0}), 2.0, 1.0));
  EXPECT_FALSE(world.InCollision(Ego({0, 0}), 0.0, 1.0));
  // Same time, but apart in space: the footprints are 1 m apart along x.
  EXPECT_FALSE(world.InCollision(Ego({3.5, 0}), 1.0, 1.0));
  EXPECT_TRUE(world.InCollision(Ego({2.4, 0}), 1.0, 1.0));
}

TEST(CollisionWorldTest, SliceIntervalsAreHalfOpen) {
  // Two consecutive slices of one agent, at different places.
  const std::vector<WorldObject> slices =
      TrajectorySliceObjects({Ego({0, 0}), Ego({10, 0})}, 1.0, 1.0, 0, 0);
  ASSERT_EQ(slices.size(), 2u);
  EXPECT_DOUBLE_EQ(slices[0].t_begin_s, 0.95);
  EXPECT_EQ(slices[0].t_end_s, slices[1].t_begin_s);  // no gap, no overlap
  const double boundary = slices[0].t_end_s;
  const CollisionWorld world(slices);
  EXPECT_TRUE(world.InCollision(Ego({0, 0}), slices[0].t_begin_s, 1.0));  // begin inclusive
  EXPECT_TRUE(world.InCollision(Ego({0, 0}), std::nextafter(boundary, 0.0), 1.0));
  EXPECT_FALSE(world.InCollision(Ego({0, 0}), boundary, 1.0));  // end exclusive
  EXPECT_TRUE(world.InCollision(Ego({10, 0}), boundary, 1.0));
  EXPECT_FALSE(world.InCollision(Ego({0, 0}), std::nextafter(slices[0].t_begin_s, 0.0), 1.0));
  EXPECT_FALSE(world.InCollision(Ego({10, 0}), slices[1].t_end_s, 1.0));
  const CollisionQueryResult at_boundary = world.Query(Ego({0, 0}, 30.0, 30.0), boundary, 1.0);
  EXPECT_TRUE(at_boundary.in_collision);
  EXPECT_EQ(at_boundary.hit_index, 1);
  EXPECT_EQ(at_boundary.forbidden_count, 1);
}

TEST(CollisionWorldTest, TrajectorySliceObjectsFillsEveryField) {
  CollisionWorldOptions options;
  options.slice_duration_s = 0.2;
  const std::vector<WorldObject> slices =
      TrajectorySliceObjects({Ego({1, 2}), Ego({3, 4}), Ego({5, 6})}, 0.2, 0.4, 7, 3, options);
  ASSERT_EQ(slices.size(), 3u);
  for (int k = 0; k < 3; ++k) {
    EXPECT_EQ(slices[k].slice_index, k);
    EXPECT_EQ(slices[k].hypothesis_index, 7);
    EXPECT_EQ(slices[k].mode_index, 3);
    EXPECT_EQ(slices[k].kind, ObjectKind::kAgent);
    EXPECT_DOUBLE_EQ(slices[k].weight, 0.4);
    EXPECT_NEAR(slices[k].t_begin_s, 0.1 + 0.2 * k, 1e-12);
    EXPECT_NEAR(slices[k].t_end_s, 0.3 + 0.2 * k, 1e-12);
    EXPECT_EQ(slices[k].footprint.center, (Vec2{1.0 + 2 * k, 2.0 + 2 * k}));
  }
}

TEST(CollisionWorldTest, WeightThresholdSeparatesForbiddenFromRisk) {
  const CollisionWorld world({Box({0, 0}, 0.0, 2.0, 2.0, 0.0, 4.0, 0.3)});
  EXPECT_FALSE(world.InCollision(Ego({0, 0}), 1.0, 0.5));
  EXPECT_TRUE(world.InCollision(Ego({0, 0}), 1.0, 0.3));  // weight >= threshold
  EXPECT_TRUE(world.InCollision(Ego({0, 0}), 1.0, 0.0));
  const CollisionQueryResult below = world.Query(Ego({0, 0}), 1.0, 0.5);
  EXPECT_FALSE(below.in_collision);
  EXPECT_EQ(below.hit_index, -1);
  EXPECT_DOUBLE_EQ(below.risk, 0.3);
  EXPECT_EQ(below.risk_count, 1);
  const CollisionQueryResult above = world.Query(Ego({0, 0}), 1.0, 0.3);
  EXPECT_TRUE(above.in_collision);
  EXPECT_EQ(above.hit_index, 0);
  EXPECT_EQ(above.hit_kind, ObjectKind::kAgent);
  EXPECT_DOUBLE_EQ(above.risk, 0.0);
}

TEST(CollisionWorldTest, RiskSumsTheOverlappingLowerWeightObjects) {
  const CollisionWorld world({
      Box({0, 0}, 0.0, 2.0, 2.0, 0.0, 4.0, 0.2),     // 0: overlaps, risk
      Box({20, 0}, 0.0, 2.0, 2.0, 0.0, 4.0, 0.4),    // 1: elsewhere
      Box({0.5, 0}, 0.0, 2.0, 2.0, 0.0, 4.0, 0.9),   // 2: overlaps, forbidden
      Box({0, 0.5}, 0.3, 2.0, 2.0, 0.0, 4.0, 0.3),   // 3: overlaps, risk
      Box({0, 0}, 0.0, 2.0, 2.0, 5.0, 6.0, 0.1),     // 4: other time
      Box({-0.5, 0}, 0.0, 2.0, 2.0, 0.0, 4.0, 1.0),  // 5: overlaps, forbidden
  });
  const CollisionQueryResult result = world.Query(Ego({0, 0}), 2.0, 0.5);
  EXPECT_TRUE(result.in_collision);
  EXPECT_EQ(result.hit_index, 2);  // the lowest forbidden index
  EXPECT_EQ(result.forbidden_count, 2);
  EXPECT_EQ(result.risk_count, 2);
  EXPECT_NEAR(result.risk, 0.5, 1e-12);
  // With every object forbidden-free (threshold above 1), everything overlapping is risk.
  const CollisionQueryResult all_risk = world.Query(Ego({0, 0}), 2.0, kInf);
  EXPECT_FALSE(all_risk.in_collision);
  EXPECT_EQ(all_risk.risk_count, 4);
  EXPECT_NEAR(all_risk.risk, 0.2 + 0.9 + 0.3 + 1.0, 1e-12);
}

TEST(CollisionWorldTest, RotatedBoxesThatOnlyOverlapByBoundingBoxDoNotCollide) {
  // A 10 m × 0.5 m box at 45°: its axis-aligned bounding box covers [-3.7, 3.7]², but the box
  // itself stays within 0.25 m of the line y = x.
  const CollisionWorld world({Box({0, 0}, M_PI / 4, 10.0, 0.5, 0.0, 4.0)});
  const OrientedBox corner = Ego({3.0, -3.0});  // 4.24 m from the line
  ASSERT_FALSE(BoxesOverlap(corner, world.objects()[0].footprint));
  EXPECT_FALSE(world.InCollision(corner, 1.0, 1.0));
  // The broad phase let the pair through; the narrow phase rejected it.
  EXPECT_GE(world.narrowphase_checks(), 1);
  EXPECT_TRUE(world.InCollision(Ego({2.0, 2.0}), 1.0, 1.0));
  // A rotated ego: a 45° box just beside the line misses, the same box on it hits.
  EXPECT_FALSE(world.InCollision(Ego({1.0, -0.5}, 4.0, 0.4, M_PI / 4), 1.0, 1.0));
  EXPECT_TRUE(world.InCollision(Ego({1.0, 0.5}, 4.0, 0.4, M_PI / 4), 1.0, 1.0));
}

TEST(CollisionWorldTest, StaticObstacleCollidesAtEveryTime) {
  const CollisionWorld world({
      Static({0, 0}, 2.0, 2.0),
      Box({50, 0}, 0.0, 2.0, 2.0, 0.0, 4.0),  // finite objects give the world a time span
      Box({0, 30}, 0.0, 2.0, 2.0, 1.0, kInf),
      Box({0, -30}, 0.0, 2.0, 2.0, -kInf, 1.0),
  });
  for (double t : {-1e6, -100.0, -1.0, 0.0, 2.0, 3.999, 4.0, 4.6, 5.0, 100.0, 1e9}) {
    EXPECT_TRUE(world.InCollision(Ego({0, 0}), t, 1.0)) << "t = " << t;
    EXPECT_EQ(world.InCollision(Ego({0, 30}), t, 1.0), t >= 1.0) << "t = " << t;
    EXPECT_EQ(world.InCollision(Ego({0, -30}), t, 1.0), t < 1.0) << "t = " << t;
    EXPECT_EQ(world.InCollision(Ego({50, 0}), t, 1.0), t >= 0.0 && t < 4.0) << "t = " << t;
  }
  EXPECT_EQ(world.Query(Ego({0, 0}), 1e3, 1.0).hit_kind, ObjectKind::kStaticObstacle);
}

TEST(CollisionWorldTest, RoadEdgeSegmentsAreThinBoxes) {
  MapFeature edge;
  edge.id = 42;
  edge.type = MapFeatureType::kRoadEdge;
  edge.points = {{0, 0}, {10, 0}, {10, 0}, {10, 10}};  // a repeated point is skipped
  MapFeature lane;
  lane.type = MapFeatureType::kLaneCenter;
  lane.points = {{0, 5}, {10, 5}};
  CollisionWorldOptions options;
  options.road_edge_thickness_m = 0.2;
  const std::vector<WorldObject> objects = MapObstacleObjects({edge, lane}, options);
  ASSERT_EQ(objects.size(), 2u);
  for (const WorldObject& object : objects) {
    EXPECT_EQ(object.kind, ObjectKind::kRoadEdge);
    EXPECT_EQ(object.map_feature_id, 42);
    EXPECT_EQ(object.t_begin_s, -kInf);
    EXPECT_EQ(object.t_end_s, kInf);
    EXPECT_DOUBLE_EQ(object.footprint.width, 0.2);
  }
  const CollisionWorld world(objects, options);
  EXPECT_TRUE(world.InCollision(Ego({5, 0}), 2.0, 1.0));
  EXPECT_TRUE(world.InCollision(Ego({5, 0.55}), 2.0, 1.0));   // 0.05 m over the edge
  EXPECT_FALSE(world.InCollision(Ego({5, 0.65}), 2.0, 1.0));  // 0.05 m clear of it
  EXPECT_FALSE(world.InCollision(Ego({5, 5}), 2.0, 1.0));     // on the lane
  EXPECT_TRUE(world.InCollision(Ego({10, 5}), 2.0, 1.0));     // the second segment
  EXPECT_EQ(world.Query(Ego({10, 5}), 2.0, 1.0).hit_index, 1);
  EXPECT_EQ(world.Query(Ego({10, 5}), 2.0, 1.0).hit_kind, ObjectKind::kRoadEdge);
}

/// An L-shaped building: the 10 m square without its top-right 6 m square.
std::vector<Vec2> LShape() {
  return {{0, 0}, {10, 0}, {10, 4}, {4, 4}, {4, 10}, {0, 10}};
}

TEST(CollisionWorldTest, LShapedBuildingLeavesItsNotchFree) {
  MapFeature building;
  building.id = 7;
  building.type = MapFeatureType::kStaticObstacle;
  building.points = LShape();
  const std::vector<Vec2> counter_clockwise = LShape();
  std::vector<Vec2> clockwise(counter_clockwise.rbegin(), counter_clockwise.rend());
  clockwise.push_back(clockwise.front());  // a repeated closing vertex
  MapFeature reversed = building;
  reversed.points = clockwise;
  for (const MapFeature& feature : {building, reversed}) {
    const std::vector<WorldObject> objects = MapObstacleObjects({feature});
    ASSERT_EQ(objects.size(), 1u);
    EXPECT_EQ(objects[0].kind, ObjectKind::kStaticObstacle);
    EXPECT_EQ(objects[0].footprint.center, (Vec2{5, 5}));  // its bounding box
    const CollisionWorld world(objects);
    EXPECT_GT(world.fcl_object_count(), 1u);                           // split into convex pieces
    EXPECT_FALSE(world.InCollision(Ego({7, 7}, 2.0, 2.0), 0.0, 1.0));  // in the notch
    EXPECT_FALSE(world.InCollision(Ego({5.2, 5.2}, 2.0, 2.0), 0.0, 1.0));  // 0.2 m clear
    EXPECT_TRUE(world.InCollision(Ego({4.8, 4.8}, 2.0, 2.0), 0.0, 1.0));   // 0.2 m into it
    EXPECT_TRUE(world.InCollision(Ego({7, 2}), 0.0, 1.0));
    EXPECT_TRUE(world.InCollision(Ego({2, 7}), 0.0, 1.0));
    EXPECT_TRUE(world.InCollision(Ego({1, 1}, 0.2, 0.2), 0.0, 1.0));  // wholly inside
    EXPECT_FALSE(world.InCollision(Ego({-1, 5}, 1.0, 1.0), 0.0, 1.0));
    // Pieces of one object count once.
    const CollisionQueryResult result = world.Query(Ego({2, 2}, 6.0, 6.0), 0.0, 1.0);
    EXPECT_EQ(result.forbidden_count, 1);
    EXPECT_EQ(world.ObjectsNear({7, 7}, 2.9, -kInf, kInf, 0.0), std::vector<int>{});
    EXPECT_EQ(world.ObjectsNear({7, 7}, 3.1, -kInf, kInf, 0.0), std::vector<int>{0});
  }
}

TEST(CollisionWorldTest, ConvexPolygonIsOnePiece) {
  WorldObject diamond;
  diamond.kind = ObjectKind::kStaticObstacle;
  diamond.polygon = {{0, -2}, {2, 0}, {0, 2}, {-2, 0}};
  diamond.t_begin_s = -kInf;
  diamond.t_end_s = kInf;
  const CollisionWorld world({diamond});
  EXPECT_EQ(world.fcl_object_count(), 1u);
  EXPECT_TRUE(world.InCollision(Ego({0, 0}), 0.0, 1.0));
  // The diamond's bounding square holds (1.6, 1.6), the diamond does not reach the ego there.
  EXPECT_FALSE(world.InCollision(Ego({1.6, 1.6}, 0.4, 0.4), 0.0, 1.0));
}

TEST(CollisionWorldTest, ObjectsNearFiltersByDistanceTimeAndWeight) {
  const CollisionWorld world({
      Box({10, 0}, 0.0, 2.0, 2.0, 0.0, 4.0),       // 0: 9 m away
      Box({0, 5}, M_PI / 2, 2.0, 2.0, 2.0, 3.0),   // 1: 4 m away, t in [2, 3)
      Box({-3, 0}, 0.0, 2.0, 2.0, 0.0, 4.0, 0.1),  // 2: 2 m away, light
      Static({0, 0}, 1.0, 1.0),                    // 3: under the centre
      Box({100, 100}, 0.0, 2.0, 2.0, 0.0, 4.0),    // 4: far
  });
  EXPECT_EQ(world.ObjectsNear({0, 0}, 8.9, 0.0, 4.0, 0.0), (std::vector<int>{1, 2, 3}));
  EXPECT_EQ(world.ObjectsNear({0, 0}, 9.1, 0.0, 4.0, 0.0), (std::vector<int>{0, 1, 2, 3}));
  EXPECT_EQ(world.ObjectsNear({0, 0}, 9.1, 0.0, 4.0, 0.5), (std::vector<int>{0, 1, 3}));
  EXPECT_EQ(world.ObjectsNear({0, 0}, 9.1, 0.0, 1.9, 0.5), (std::vector<int>{0, 3}));
  EXPECT_EQ(world.ObjectsNear({0, 0}, 9.1, 0.0, 2.0, 0.5), (std::vector<int>{0, 1, 3}));
  EXPECT_EQ(world.ObjectsNear({0, 0}, 9.1, 3.0, 3.5, 0.5), (std::vector<int>{0, 3}));
  EXPECT_EQ(world.ObjectsNear({0, 0}, 0.0, 10.0, 10.0, 0.0), (std::vector<int>{3}));
  EXPECT_EQ(world.ObjectsNear({0, 0}, 3.9, -kInf, kInf, 0.0), (std::vector<int>{2, 3}));
  EXPECT_EQ(world.ObjectsNear({0, 0}, 200.0, -kInf, kInf, 0.0), (std::vector<int>{0, 1, 2, 3, 4}));
}

TEST(CollisionWorldTest, CountersCountEveryQuery) {
  CollisionWorld world({Box({0, 0}, 0.0, 2.0, 2.0, 0.0, 4.0), Static({10, 0}, 1.0, 1.0)});
  EXPECT_EQ(world.collision_checks(), 0);
  EXPECT_EQ(world.narrowphase_checks(), 0);
  for (int i = 0; i < 5; ++i) world.InCollision(Ego({0.0 + i, 0}), 1.0, 1.0);
  for (int i = 0; i < 3; ++i) world.Query(Ego({50, 50}), 1.0, 1.0);  // misses count too
  world.ObjectsNear({0, 0}, 1.0, 0.0, 1.0, 0.0);
  EXPECT_EQ(world.collision_checks(), 9);
  // Only the ego at x = 0 and x = 1 comes near object 0 (|x| <= 1); the others are pruned.
  EXPECT_EQ(world.narrowphase_checks(), 2);
  const std::int64_t pairs = world.narrowphase_checks();
  world.Query(Ego({50, 50}), 1.0, 1.0);  // nothing near: no pair test
  EXPECT_EQ(world.narrowphase_checks(), pairs);
  world.ResetCounters();
  EXPECT_EQ(world.collision_checks(), 0);
  EXPECT_EQ(world.narrowphase_checks(), 0);
  EXPECT_THROW(world.InCollision(Ego({0, 0}, 0.0, 1.0), 1.0, 1.0), std::invalid_argument);
}

TEST(CollisionWorldTest, InvalidObjectsAreRejectedNamingIndexAndField) {
  const WorldObject good = Box({0, 0}, 0.0, 2.0, 1.0, 0.0, 1.0);
  const auto with = [&](const std::function<void(WorldObject&)>& change) {
    WorldObject bad = good;
    change(bad);
    return std::vector<WorldObject>{good, bad};
  };
  const auto expect = [&](const std::vector<WorldObject>& objects, const std::string& field) {
    const std::string message = BuildError(objects);
    EXPECT_THAT(message, HasSubstr("object 1 ")) << field;
    EXPECT_THAT(message, HasSubstr(field));
  };
  expect(with([](WorldObject& o) { o.footprint.length = 0.0; }), "footprint.length");
  expect(with([](WorldObject& o) { o.footprint.width = -1.0; }), "footprint.width");
  expect(with([](WorldObject& o) { o.footprint.width = kInf; }), "footprint.width");
  expect(with([](WorldObject& o) { o.footprint.center.x = std::nan(""); }), "footprint.center");
  expect(with([](WorldObject& o) { o.footprint.heading = kInf; }), "footprint.heading");
  expect(with([](WorldObject& o) { o.t_end_s = o.t_begin_s; }), "t_end_s must be > t_begin_s");
  expect(with([](WorldObject& o) { o.t_begin_s = std::nan(""); }), "t_begin_s");
  expect(with([](WorldObject& o) { o.t_begin_s = kInf; }), "t_begin_s");
  expect(with([](WorldObject& o) { o.t_end_s = -kInf; }), "t_end_s");
  expect(with([](WorldObject& o) { o.weight = 1.5; }), "weight");
  expect(with([](WorldObject& o) { o.weight = -0.1; }), "weight");
  expect(with([](WorldObject& o) { o.weight = std::nan(""); }), "weight");
  expect(with([](WorldObject& o) { o.kind = static_cast<ObjectKind>(9); }), "kind");
  expect(with([](WorldObject& o) { o.polygon = {{0, 0}, {1, 0}}; }), "polygon");
  expect(with([](WorldObject& o) { o.polygon = {{0, 0}, {1, 0}, {2, 0}}; }), "polygon");
  expect(with([](WorldObject& o) {
           o.polygon = {{0, 0}, {2, 2}, {2, 0}, {0, 1}};
         }),
         "polygon must be simple");
  expect(with([](WorldObject& o) { o.polygon = {{0, 0}, {1, 0}, {kInf, 1}}; }), "polygon[2]");
  EXPECT_THAT(BuildError(with([](WorldObject& o) { o.weight = 2.0; })), HasSubstr("got 2"));

  CollisionWorldOptions options;
  options.time_scale_m_per_s = 0.0;
  EXPECT_THAT(BuildError({good}, options), HasSubstr("time_scale_m_per_s"));
  options = {};
  options.query_thickness_s = -1.0;
  EXPECT_THAT(BuildError({good}, options), HasSubstr("query_thickness_s"));
  options = {};
  options.map_object_weight = 2.0;
  EXPECT_THAT(BuildError({good}, options), HasSubstr("map_object_weight"));
}

TEST(CollisionWorldTest, InvalidQueriesThrow) {
  const CollisionWorld world({Box({0, 0}, 0.0, 2.0, 1.0, 0.0, 1.0)});
  EXPECT_THROW(world.InCollision(Ego({0, 0}, 1.0, -1.0), 0.5, 1.0), std::invalid_argument);
  EXPECT_THROW(world.Query(Ego({std::nan(""), 0}), 0.5, 1.0), std::invalid_argument);
  EXPECT_THROW(world.Query(Ego({0, 0}), kInf, 1.0), std::invalid_argument);
  EXPECT_THROW(world.InCollision(Ego({0, 0}), 0.5, std::nan("")), std::invalid_argument);
  EXPECT_THROW(world.ObjectsNear({0, 0}, -1.0, 0.0, 1.0, 0.0), std::invalid_argument);
  EXPECT_THROW(world.ObjectsNear({0, 0}, 1.0, 2.0, 1.0, 0.0), std::invalid_argument);
  EXPECT_EQ(world.collision_checks(), 0);  // rejected calls are not queries
}

TEST(CollisionWorldTest, EmptyWorldIsFree) {
  for (const CollisionWorld& world :
       {CollisionWorld(), CollisionWorld(std::vector<WorldObject>{})}) {
    EXPECT_EQ(world.size(), 0u);
    EXPECT_EQ(world.fcl_object_count(), 0u);
    EXPECT_FALSE(world.InCollision(Ego({0, 0}), 0.0, 0.0));
    const CollisionQueryResult result = world.Query(Ego({0, 0}), 0.0, 0.0);
    EXPECT_FALSE(result.in_collision);
    EXPECT_EQ(result.hit_index, -1);
    EXPECT_EQ(result.risk, 0.0);
    EXPECT_TRUE(world.ObjectsNear({0, 0}, 100.0, -kInf, kInf, 0.0).empty());
    EXPECT_EQ(world.collision_checks(), 3);
  }
}

TEST(CollisionWorldTest, MovedWorldKeepsAnswering) {
  CollisionWorld first({Box({0, 0}, 0.0, 2.0, 2.0, 0.0, 1.0)});
  CollisionWorld second(std::move(first));
  EXPECT_TRUE(second.InCollision(Ego({0, 0}), 0.5, 1.0));
  CollisionWorld third;
  third = std::move(second);
  EXPECT_TRUE(third.InCollision(Ego({0, 0}), 0.5, 1.0));
  EXPECT_EQ(third.size(), 1u);
}

/// Random agent slices in a 40 m square (seeded), as TrajectorySliceObjects makes them.
std::vector<WorldObject> RandomWorld(std::mt19937_64& rng, int count) {
  std::uniform_real_distribution<double> position(-20.0, 20.0), heading(-M_PI, M_PI),
      size(0.5, 5.0), weight(0.0, 1.0);
  std::uniform_int_distribution<int> slice(0, 39);
  std::vector<WorldObject> objects;
  for (int i = 0; i < count; ++i) {
    const double t = 0.1 * slice(rng);
    objects.push_back(Box({position(rng), position(rng)}, heading(rng), size(rng), size(rng),
                          t - 0.05, t + 0.05, weight(rng)));
  }
  return objects;
}

TEST(CollisionWorldTest, AgreesWithTheExactSeparatingAxisTestOnRandomWorlds) {
  std::mt19937_64 rng(20240607);
  std::uniform_real_distribution<double> position(-22.0, 22.0), heading(-M_PI, M_PI),
      time(-0.2, 4.2), threshold(0.0, 1.0);
  const CollisionWorld world(RandomWorld(rng, 400));
  int hits = 0;
  for (int q = 0; q < 3000; ++q) {
    const OrientedBox ego{{position(rng), position(rng)}, heading(rng), 4.5, 2.0};
    const double t = time(rng), w = threshold(rng);
    bool expected_hit = false;
    int expected_index = -1, expected_risk_count = 0;
    double expected_risk = 0.0;
    for (std::size_t i = 0; i < world.size(); ++i) {
      const WorldObject& object = world.objects()[i];
      if (!(object.t_begin_s <= t && t < object.t_end_s)) continue;
      if (!BoxesOverlap(ego, object.footprint)) continue;
      if (object.weight >= w) {
        if (!expected_hit) expected_index = static_cast<int>(i);
        expected_hit = true;
      } else {
        expected_risk += object.weight;
        ++expected_risk_count;
      }
    }
    hits += expected_hit;
    ASSERT_EQ(world.InCollision(ego, t, w), expected_hit) << "query " << q;
    const CollisionQueryResult result = world.Query(ego, t, w);
    ASSERT_EQ(result.in_collision, expected_hit) << "query " << q;
    ASSERT_EQ(result.hit_index, expected_index) << "query " << q;
    ASSERT_EQ(result.risk_count, expected_risk_count) << "query " << q;
    ASSERT_NEAR(result.risk, expected_risk, 1e-9) << "query " << q;
  }
  EXPECT_GT(hits, 100);  // the comparison exercised both answers
  EXPECT_LT(hits, 2900);
  EXPECT_EQ(world.collision_checks(), 6000);
}

TEST(CollisionWorldTest, ConcurrentQueriesGiveTheSerialAnswers) {
  std::mt19937_64 rng(99);
  const CollisionWorld world(RandomWorld(rng, 300));
  std::uniform_real_distribution<double> position(-20.0, 20.0), time(0.0, 4.0);
  std::vector<OrientedBox> egos;
  std::vector<double> times;
  for (int q = 0; q < 400; ++q) {
    egos.push_back({{position(rng), position(rng)}, 0.3, 4.5, 2.0});
    times.push_back(time(rng));
  }
  std::vector<char> serial(egos.size());
  for (std::size_t q = 0; q < egos.size(); ++q)
    serial[q] = world.InCollision(egos[q], times[q], 0.5);
  constexpr int kThreads = 4;
  std::vector<std::vector<char>> answers(kThreads, std::vector<char>(egos.size()));
  std::vector<std::thread> threads;
  for (int k = 0; k < kThreads; ++k) {
    threads.emplace_back([&, k] {
      for (std::size_t q = 0; q < egos.size(); ++q) {
        answers[k][q] = world.InCollision(egos[q], times[q], 0.5);
      }
    });
  }
  for (std::thread& thread : threads) thread.join();
  for (int k = 0; k < kThreads; ++k) EXPECT_EQ(answers[k], serial) << "thread " << k;
  EXPECT_EQ(world.collision_checks(), static_cast<std::int64_t>((kThreads + 1) * egos.size()));
}

}  // namespace
}  // namespace occplan::collision
