// Tests of the road layouts (BuildRoadMap, ResolveRoute) and the scenario compiler.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <set>
#include <string>

#include "occplan/scenario/layout.h"
#include "occplan/scenario/spec.h"

namespace occplan {
namespace {

using ::testing::HasSubstr;

LayoutSpec Layout(LayoutKind kind) {
  LayoutSpec layout;
  layout.kind = kind;
  return layout;
}

// A straight road scenario with the ego parked far back on east_1, out of everyone's way.
ScenarioSpec StraightScenario() {
  ScenarioSpec spec;
  spec.name = "test-straight";
  spec.layout = Layout(LayoutKind::kStraight);
  spec.ego.id = 100;
  spec.ego.route.lanes = {"west_1"};
  spec.ego.start_s = 0.0;
  spec.ego.speed_mps = 1.0;
  return spec;
}

AgentSpec Driver(std::int64_t id, const std::string& lane, double start_s, double speed) {
  AgentSpec a;
  a.id = id;
  a.behavior = BehaviorKind::kDriveRoute;
  a.route.lanes = {lane};
  a.start_s = start_s;
  a.speed_mps = speed;
  return a;
}

// A reference into `scene`, which must outlive it: a temporary scene (the one a parser or the
// compiler just returned) is refused at compile time, since it is gone at the end of the
// caller's statement (AddressSanitizer found such reads: heap-use-after-free).
const Track& TrackWithId(Scene&& scene, std::int64_t id) = delete;
const Track& TrackWithId(const Scene& scene, std::int64_t id) {
  for (const Track& t : scene.tracks())
    if (t.id == id) return t;
  throw std::runtime_error("no track " + std::to_string(id));
}

std::string CompileError(const ScenarioSpec& spec) {
  try {
    CompileScenario(spec);
  } catch (const InvalidScenarioError& e) {
    return e.what();
  }
  return "(no error)";
}

std::string LayoutError(const LayoutSpec& layout) {
  try {
    BuildRoadMap(layout);
  } catch (const InvalidScenarioError& e) {
    return e.what();
  }
  return "(no error)";
}

// ---------------------------------------------------------------------------------------------
// Names and equality.

TEST(SpecNames, RoundTrip) {
  for (LayoutKind k : {LayoutKind::kStraight, LayoutKind::kTJunction, LayoutKind::kIntersection,
                       LayoutKind::kParkingLot})
    EXPECT_EQ(ParseLayoutKind(LayoutKindName(k)), k);
  EXPECT_STREQ(LayoutKindName(LayoutKind::kTJunction), "t-junction");
  EXPECT_STREQ(LayoutKindName(LayoutKind::kParkingLot), "parking-lot");
  for (BehaviorKind k : {BehaviorKind::kParked, BehaviorKind::kDriveRoute, BehaviorKind::kWalkPath})
    EXPECT_EQ(ParseBehaviorKind(BehaviorKindName(k)), k);
  EXPECT_STREQ(BehaviorKindName(BehaviorKind::kWalkPath), "walk");
  EXPECT_THROW(ParseLayoutKind("roundabout"), std::invalid_argument);
  EXPECT_THROW(ParseBehaviorKind("fly"), std::invalid_argument);
}

TEST(SpecEquality, DetectsEveryChange) {
  ScenarioSpec a = StraightScenario();
  a.agents.push_back(Driver(1, "east_1", 5.0, 8.0));
  a.obstacles.push_back({"wall", {{1, 2}, 0.3, 4, 1}});
  ScenarioSpec b = a;
  EXPECT_EQ(a, b);
  b.agents[0].idm.min_gap_m = 3.0;
  EXPECT_FALSE(a == b);
  b = a;
  b.layout.aisle_width_m = 8.0;
  EXPECT_FALSE(a == b);
  b = a;
  b.ego.stops.push_back({10.0, 1.0});
  EXPECT_FALSE(a == b);
  b = a;
  b.obstacles[0].box.width = 2.0;
  EXPECT_FALSE(a == b);
  b = a;
  b.expectations = ExpectationsSpec{};
  EXPECT_FALSE(a == b);
}

// ---------------------------------------------------------------------------------------------
// Layouts.

class EveryLayout : public ::testing::TestWithParam<LayoutKind> {};

TEST_P(EveryLayout, UniqueFeatureIdsAndLaneFeatures) {
  for (int lanes = 1; lanes <= 3; ++lanes) {
    LayoutSpec layout = Layout(GetParam());
    layout.lanes_per_direction = lanes;
    const RoadMap map = BuildRoadMap(layout);
    std::set<std::int64_t> ids;
    for (const MapFeature& f : map.features) EXPECT_TRUE(ids.insert(f.id).second) << f.id;
    ASSERT_FALSE(map.lanes.empty());
    std::set<std::string> names;
    for (const NamedLane& lane : map.lanes) {
      EXPECT_TRUE(names.insert(lane.name).second) << lane.name;
      const MapFeature* feature = nullptr;
      for (const MapFeature& f : map.features)
        if (f.id == lane.feature_id) feature = &f;
      ASSERT_NE(feature, nullptr) << lane.name;
      EXPECT_EQ(feature->type, MapFeatureType::kLaneCenter);
      EXPECT_EQ(feature->points, lane.points);
      for (const std::string& next : lane.successors)
        EXPECT_NE(map.FindLane(next), nullptr) << lane.name << " -> " << next;
    }
    // Everything fits in the half extent.
    for (const MapFeature& f : map.features)
      for (const Vec2& p : f.points) EXPECT_TRUE(map.Contains(p));
    EXPECT_FALSE(map.Contains({map.half_extent_m + 1.0, 0.0}));
    EXPECT_FALSE(map.parking_spaces.empty());
    EXPECT_FALSE(map.sidewalk_paths.empty());
    // The map makes a valid scene.
    SceneData data;
    data.timestamps_s = {0.0};
    data.current_index = 0;
    Track ego;
    ego.states.push_back({0, 0, 0, 0, 0, 4, 2, true});
    data.tracks.push_back(ego);
    data.map_features = map.features;
    EXPECT_NO_THROW(Scene::Validate(data));
  }
}

TEST_P(EveryLayout, BuildIsDeterministic) {
  const RoadMap a = BuildRoadMap(Layout(GetParam()));
  const RoadMap b = BuildRoadMap(Layout(GetParam()));
  EXPECT_EQ(a.features, b.features);
  ASSERT_EQ(a.lanes.size(), b.lanes.size());
  for (std::size_t i = 0; i < a.lanes.size(); ++i) EXPECT_EQ(a.lanes[i].points, b.lanes[i].points);
}

// Every lane's successors start where it ends (or, in the parking lot, branch off / merge
// into the middle of a road lane), and headings change smoothly along every lane.
TEST_P(EveryLayout, LanesAreContinuousAndSmooth) {
  const RoadMap map = BuildRoadMap(Layout(GetParam()));
  for (const NamedLane& lane : map.lanes) {
    for (const std::string& next_name : lane.successors) {
      const NamedLane& next = *map.FindLane(next_name);
      const double join = std::min({Distance(lane.points.back(), next.points.front()),
                                    PointPolylineDistance(next.points.front(), lane.points),
                                    PointPolylineDistance(lane.points.back(), next.points)});
      EXPECT_LT(join, 1e-6) << lane.name << " -> " << next_name;
    }
    for (std::size_t i = 1; i + 1 < lane.points.size(); ++i) {
      const Vec2 d0 = lane.points[i] - lane.points[i - 1], d1 = lane.points[i + 1] - lane.points[i];
      const double turn = std::abs(WrapAngle(std::atan2(d1.y, d1.x) - std::atan2(d0.y, d0.x)));
      EXPECT_LT(turn, 0.35) << lane.name << " at point " << i;  // < 20 degrees per ~1 m
      EXPECT_LT(d0.Norm(), 1.0 + 1e-9) << lane.name;
    }
  }
}

// Buildings and parking spaces never cover a lane; sidewalks and crosswalk lines lie off the
// driving lanes except where they cross them.
TEST_P(EveryLayout, BuildingsAndSpacesKeepClearOfLanes) {
  const RoadMap map = BuildRoadMap(Layout(GetParam()));
  for (const MapFeature& f : map.features) {
    if (f.type != MapFeatureType::kStaticObstacle && f.type != MapFeatureType::kSidewalk) continue;
    for (const NamedLane& lane : map.lanes)
      for (const Vec2& q : lane.points)
        ASSERT_FALSE(PointInPolygon(q, f.points))
            << MapFeatureTypeName(f.type) << " " << f.id << " covers " << lane.name;
  }
  for (const OrientedBox& space : map.parking_spaces)
    for (const NamedLane& lane : map.lanes)
      for (const Vec2& q : lane.points) ASSERT_FALSE(space.Contains(q)) << lane.name;
}

INSTANTIATE_TEST_SUITE_P(Layouts, EveryLayout,
                         ::testing::Values(LayoutKind::kStraight, LayoutKind::kTJunction,
                                           LayoutKind::kIntersection, LayoutKind::kParkingLot));

TEST(Layout, StraightLaneNamesAndPositions) {
  LayoutSpec layout = Layout(LayoutKind::kStraight);
  layout.lanes_per_direction = 2;
  layout.lane_width_m = 3.0;
  layout.arm_length_m = 50.0;
  const RoadMap map = BuildRoadMap(layout);
  ASSERT_NE(map.FindLane("east_1"), nullptr);
  ASSERT_NE(map.FindLane("east_2"), nullptr);
  ASSERT_NE(map.FindLane("west_1"), nullptr);
  ASSERT_NE(map.FindLane("west_2"), nullptr);
  EXPECT_EQ(map.FindLane("east_3"), nullptr);
  // east_1: kerb side of the south half, driving +x from -50 to 50.
  const NamedLane& east1 = *map.FindLane("east_1");
  EXPECT_DOUBLE_EQ(east1.points.front().x, -50.0);
  EXPECT_DOUBLE_EQ(east1.points.back().x, 50.0);
  EXPECT_DOUBLE_EQ(east1.points.front().y, -4.5);
  EXPECT_DOUBLE_EQ(map.FindLane("east_2")->points.front().y, -1.5);
  EXPECT_DOUBLE_EQ(map.FindLane("west_1")->points.front().x, 50.0);
  EXPECT_DOUBLE_EQ(map.FindLane("west_1")->points.front().y, 4.5);
  // Parking spaces lie in the parking lanes, clear of the crosswalk at x = 0.
  for (const OrientedBox& space : map.parking_spaces) {
    EXPECT_NEAR(std::abs(space.center.y), 6.0 + layout.parking_lane_width_m / 2, 1e-9);
    EXPECT_GT(std::abs(space.center.x) - space.length / 2, 2.0);
  }
  ASSERT_EQ(map.crossing_paths.size(), 1u);
  EXPECT_NEAR(map.crossing_paths[0].front().x, 0.0, 1e-12);
  int crosswalks = 0, buildings = 0;
  for (const MapFeature& f : map.features) {
    crosswalks += f.type == MapFeatureType::kCrosswalk;
    buildings += f.type == MapFeatureType::kStaticObstacle;
  }
  EXPECT_EQ(crosswalks, 1);
  EXPECT_GT(buildings, 4);
}

TEST(Layout, JunctionLaneNamesExist) {
  const RoadMap cross = BuildRoadMap(Layout(LayoutKind::kIntersection));
  for (const char* arm : {"west", "east", "south", "north"}) {
    EXPECT_NE(cross.FindLane(std::string(arm) + "_in_1"), nullptr) << arm;
    EXPECT_NE(cross.FindLane(std::string(arm) + "_out_1"), nullptr) << arm;
  }
  for (const char* name : {"west_to_north_1", "west_to_east_1", "west_to_south_1",
                           "north_to_south_1", "south_to_west_1", "east_to_north_1"})
    EXPECT_NE(cross.FindLane(name), nullptr) << name;
  EXPECT_EQ(cross.FindLane("west_to_west_1"), nullptr);  // no U-turns

  const RoadMap t = BuildRoadMap(Layout(LayoutKind::kTJunction));
  for (const char* name :
       {"west_in_1", "east_out_1", "south_in_1", "west_to_south_1", "east_to_south_1",
        "south_to_west_1", "south_to_east_1", "west_to_east_1", "east_to_west_1"})
    EXPECT_NE(t.FindLane(name), nullptr) << name;
  EXPECT_EQ(t.FindLane("north_in_1"), nullptr);
  EXPECT_EQ(t.FindLane("west_to_north_1"), nullptr);
}

TEST(Layout, TurningConnectorsAreQuarterCirclesJoiningTheirLanes) {
  LayoutSpec layout = Layout(LayoutKind::kIntersection);
  layout.lanes_per_direction = 2;
  const RoadMap map = BuildRoadMap(layout);
  for (const char* name : {"west_to_north_1", "west_to_south_2", "south_to_east_1"}) {
    const NamedLane& c = *map.FindLane(name);
    ASSERT_EQ(c.successors.size(), 1u);
    const NamedLane& out = *map.FindLane(c.successors[0]);
    EXPECT_LT(Distance(c.points.back(), out.points.front()), 1e-6) << name;
    // Heading at the start equals the in lane's, at the end the out lane's; a quarter turn.
    const auto heading = [](const Vec2& a, const Vec2& b) {
      return std::atan2(b.y - a.y, b.x - a.x);
    };
    const double h_out = heading(out.points[0], out.points[1]);
    const double h_end = heading(c.points[c.points.size() - 2], c.points.back());
    EXPECT_LT(std::abs(WrapAngle(h_out - h_end)), 0.2) << name;
    const double h0 = heading(c.points[0], c.points[1]);
    EXPECT_NEAR(std::abs(WrapAngle(h_end - h0)), M_PI_2, 0.2) << name;
  }
  // The in lane continues into the connector.
  const NamedLane& in = *map.FindLane("west_in_1");
  EXPECT_LT(Distance(in.points.back(), map.FindLane("west_to_north_1")->points.front()), 1e-6);
  EXPECT_THAT(in.successors, ::testing::Contains("west_to_north_1"));
}

TEST(Layout, ResolveRouteJoinsLanes) {
  const RoadMap map = BuildRoadMap(Layout(LayoutKind::kTJunction));
  RouteSpec route;
  route.lanes = {"west_in_1", "west_to_south_1", "south_out_1"};
  const std::vector<Vec2> line = ResolveRoute(map, route, "agent 1");
  const double expected = PolylineLength(map.FindLane("west_in_1")->points) +
                          PolylineLength(map.FindLane("west_to_south_1")->points) +
                          PolylineLength(map.FindLane("south_out_1")->points);
  EXPECT_NEAR(PolylineLength(line), expected, 1e-9);
  for (std::size_t i = 1; i < line.size(); ++i) EXPECT_GT(Distance(line[i - 1], line[i]), 1e-9);

  route.lanes = {"west_in_1", "south_out_1"};
  try {
    ResolveRoute(map, route, "agent 1");
    FAIL() << "expected an error";
  } catch (const InvalidScenarioError& e) {
    EXPECT_THAT(e.what(), HasSubstr("agent 1"));
    EXPECT_THAT(e.what(), HasSubstr("'south_out_1' does not follow 'west_in_1'"));
  }
}

TEST(Layout, ParkingLotRoutesBranchAndMerge) {
  LayoutSpec layout = Layout(LayoutKind::kParkingLot);
  const RoadMap map = BuildRoadMap(layout);
  EXPECT_EQ(map.parking_spaces.size(),
            static_cast<std::size_t>(layout.parking_rows * layout.spaces_per_row));
  RouteSpec route;
  route.lanes = {"road_south",   "aisle_1_entry", "aisle_1_west", "aisle_1_turn",
                 "aisle_1_east", "aisle_1_exit",  "road_north"};
  const std::vector<Vec2> line = ResolveRoute(map, route, "ego 0");
  for (std::size_t i = 1; i < line.size(); ++i)
    EXPECT_LT(Distance(line[i - 1], line[i]), 1.0 + 1e-6) << i;
  EXPECT_LT(Distance(line.back(), map.FindLane("road_north")->points.back()), 1e-9);
  // Every space is clear of the aisle lanes.
  for (const OrientedBox& space : map.parking_spaces)
    for (const NamedLane& lane : map.lanes)
      if (lane.name.rfind("aisle_", 0) == 0 && lane.name.find("_e") != std::string::npos &&
          lane.name.find("exit") == std::string::npos &&
          lane.name.find("entry") == std::string::npos) {
        EXPECT_GT(PointPolylineDistance(space.center, lane.points), space.length / 2) << lane.name;
      }
}

TEST(Layout, RejectsOutOfRangeFields) {
  LayoutSpec layout;
  layout.lane_width_m = -3.0;
  EXPECT_THAT(LayoutError(layout), HasSubstr("layout.lane_width_m is -3 (must be in [2, 6])"));
  layout = LayoutSpec{};
  layout.lanes_per_direction = 5;
  EXPECT_THAT(LayoutError(layout), HasSubstr("layout.lanes_per_direction is 5"));
  layout = LayoutSpec{};
  layout.arm_length_m = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THAT(LayoutError(layout), HasSubstr("layout.arm_length_m is nan"));
  layout = LayoutSpec{};
  layout.kind = LayoutKind::kIntersection;
  layout.lanes_per_direction = 4;
  layout.lane_width_m = 6.0;
  layout.arm_length_m = 30.0;
  EXPECT_THAT(LayoutError(layout), HasSubstr("layout.arm_length_m is 30"));
  layout = LayoutSpec{};
  layout.aisle_width_m = 100.0;
  EXPECT_THAT(LayoutError(layout), HasSubstr("layout.aisle_width_m"));
}

// ---------------------------------------------------------------------------------------------
// The compiler: known answers.

TEST(Compile, SceneShape) {
  ScenarioSpec spec = StraightScenario();
  spec.agents.push_back(Driver(1, "east_1", 5.0, 8.0));
  spec.obstacles.push_back({"container", {{10, 20}, 0.0, 6.0, 2.5}});
  const Scene scene = CompileScenario(spec);
  EXPECT_EQ(scene.scenario_id(), "test-straight");
  EXPECT_EQ(scene.num_steps(), 91);
  EXPECT_EQ(scene.current_index(), 10);
  EXPECT_DOUBLE_EQ(scene.timestamps_s()[90], 9.0);
  ASSERT_EQ(scene.tracks().size(), 2u);
  EXPECT_EQ(scene.ego().id, 100);
  EXPECT_EQ(scene.track(1).id, 1);
  const RoadMap map = BuildRoadMap(spec.layout);
  ASSERT_EQ(scene.map_features().size(), map.features.size() + 1);
  const MapFeature& obstacle = scene.map_features().back();
  EXPECT_EQ(obstacle.type, MapFeatureType::kStaticObstacle);
  EXPECT_EQ(obstacle.points.size(), 4u);
  ASSERT_TRUE(scene.goal().has_value());
  const NamedLane& west1 = *map.FindLane("west_1");
  EXPECT_EQ(scene.goal()->route, west1.points);
  EXPECT_LT(Distance(scene.goal()->position, west1.points.back()), 1e-9);
  EXPECT_DOUBLE_EQ(scene.goal()->desired_speed_mps, 1.0);
}

TEST(Compile, LoneDriverMovesAtConstantSpeed) {
  ScenarioSpec spec = StraightScenario();
  spec.agents.push_back(Driver(1, "east_1", 5.0, 8.0));
  const Scene scene = CompileScenario(spec);
  const Track& t = TrackWithId(scene, 1);
  const double y = BuildRoadMap(spec.layout).FindLane("east_1")->points[0].y;
  for (int k = 0; k < 91; ++k) {
    const AgentState& s = t.states[k];
    ASSERT_TRUE(s.valid);
    EXPECT_NEAR(s.x, -70.0 + 5.0 + 8.0 * 0.1 * k, 1e-9) << k;
    EXPECT_NEAR(s.y, y, 1e-12);
    EXPECT_NEAR(s.heading, 0.0, 1e-12);
    EXPECT_NEAR(s.vx, 8.0, 1e-12);
    EXPECT_NEAR(s.vy, 0.0, 1e-12);
    EXPECT_DOUBLE_EQ(s.length, 4.5);
    EXPECT_DOUBLE_EQ(s.width, 1.9);
  }
}

// A vehicle cannot turn on the spot: through a route's corner its box turns gradually, by at
// most the corner's turn over the blending window (± half the shorter segment) per metre, is
// halfway round at the vertex, and drives with its segments' headings away from the corner.
TEST(Compile, DriverHeadingTurnsGraduallyThroughACorner) {
  ScenarioSpec spec = StraightScenario();
  AgentSpec a = Driver(1, "east_1", 0.0, 5.0);
  a.route.lanes.clear();
  // 20 m east, then 8 m north: a 90° corner at (0, 0), blended over 8 m (± 4 m).
  a.route.points = {{-20.0, 0.0}, {0.0, 0.0}, {0.0, 8.0}};
  spec.agents.push_back(a);
  const Scene scene = CompileScenario(spec);
  const Track& t = TrackWithId(scene, 1);
  const double per_step_bound = (M_PI / 2) / 8.0 * (5.0 * 0.1);  // [rad] at 5 m/s
  double largest_step = 0.0;
  for (int k = 0; k + 1 < 91; ++k) {
    const AgentState& s = t.states[k];
    ASSERT_TRUE(s.valid);
    largest_step = std::max(largest_step, std::abs(WrapAngle(t.states[k + 1].heading - s.heading)));
    const double along = 5.0 * 0.1 * k;  // arc length from the start [m]
    if (along < 16.0 - 1e-9) {
      EXPECT_NEAR(s.heading, 0.0, 1e-12) << k;
    } else if (std::abs(along - 20.0) < 1e-9) {
      EXPECT_NEAR(s.heading, M_PI / 4, 1e-9) << k;
    } else if (along > 24.0 + 1e-9 && along < 28.0 - 1e-9) {
      EXPECT_NEAR(s.heading, M_PI / 2, 1e-12) << k;
    }
  }
  EXPECT_LE(largest_step, per_step_bound + 1e-9);
  EXPECT_GT(largest_step, 0.5 * per_step_bound);  // it does turn
}

TEST(Compile, DriverStopsBehindParkedCarWithMinGap) {
  ScenarioSpec spec = StraightScenario();
  const RoadMap map = BuildRoadMap(spec.layout);
  const Vec2 p = map.FindLane("east_1")->points.front();
  AgentSpec parked;
  parked.id = 2;
  parked.behavior = BehaviorKind::kParked;
  parked.pose = {{p.x + 30.0, p.y + 0.4}, 0.1, 1.0, 1.0};  // pose length/width are ignored
  parked.length_m = 5.0;
  parked.width_m = 2.0;
  spec.agents.push_back(parked);
  AgentSpec driver = Driver(1, "east_1", 5.0, 10.0);
  spec.agents.push_back(driver);
  const Scene scene = CompileScenario(spec);
  const Track& d = TrackWithId(scene, 1);
  const Track& q = TrackWithId(scene, 2);
  for (int k = 0; k < 91; ++k) {
    const double gap = (q.states[k].x - d.states[k].x) - (5.0 + 4.5) / 2;
    EXPECT_GE(gap, driver.idm.min_gap_m - 1e-6) << k;
    EXPECT_FALSE(BoxesOverlap(d.states[k].box(), q.states[k].box())) << k;
    EXPECT_GE(d.states[k].vx, 0.0);
    if (k > 0) {
      EXPECT_LE(d.states[k].vx, d.states[k - 1].vx + 1e-12) << k;  // only brakes
    }
  }
  EXPECT_LT(d.states[90].vx, 0.5 * driver.speed_mps);
  // The parked car stands still with its own size.
  EXPECT_DOUBLE_EQ(q.states[0].x, p.x + 30.0);
  EXPECT_DOUBLE_EQ(q.states[90].x, p.x + 30.0);
  EXPECT_DOUBLE_EQ(q.states[45].heading, 0.1);
  EXPECT_DOUBLE_EQ(q.states[45].length, 5.0);
  EXPECT_DOUBLE_EQ(q.states[45].vx, 0.0);
}

TEST(Compile, FollowerNeverOverlapsSlowerLeader) {
  ScenarioSpec spec = StraightScenario();
  spec.agents.push_back(Driver(1, "east_1", 30.0, 3.0));  // slow leader
  spec.agents.push_back(Driver(2, "east_1", 5.0, 12.0));
  const Scene scene = CompileScenario(spec);
  const Track& lead = TrackWithId(scene, 1);
  const Track& follow = TrackWithId(scene, 2);
  for (int k = 0; k < 91; ++k) {
    EXPECT_GT(lead.states[k].x - follow.states[k].x, 4.5) << k;
    EXPECT_NEAR(lead.states[k].x, -70.0 + 30.0 + 0.3 * k, 1e-9);  // the leader is free
  }
  // The follower has slowed to about the leader's speed.
  EXPECT_NEAR(follow.states[90].vx, 3.0, 1.0);
}

TEST(Compile, StopWithDurationStandsThenGoesOn) {
  ScenarioSpec spec = StraightScenario();
  AgentSpec driver = Driver(1, "east_1", 0.0, 5.0);
  driver.stops = {{10.0, 2.0}};
  spec.agents.push_back(driver);
  const Scene scene = CompileScenario(spec);
  const Track& t = TrackWithId(scene, 1);
  const double stop_x = -70.0 + 10.0;
  int first = -1, last = -1;
  for (int k = 0; k < 91; ++k) {
    if (first < 0) {
      EXPECT_LE(t.states[k].x, stop_x + 1e-9) << k;  // never passes before arriving
    }
    if (std::abs(t.states[k].x - stop_x) < 1e-9) {
      if (first < 0) first = k;
      last = k;
      EXPECT_DOUBLE_EQ(t.states[k].vx, 0.0);
    }
  }
  ASSERT_GE(first, 0) << "never reached the stop";
  ASSERT_LT(last, 90) << "never went on";
  // It stands at the stop from its arrival for the stop's duration, then drives on.
  EXPECT_NEAR((last - first + 1) * 0.1, 2.0, 1e-9);
  EXPECT_GT(t.states[90].x, stop_x);
  EXPECT_GT(t.states[90].vx, 0.0);
}

TEST(Compile, InfiniteStopStays) {
  ScenarioSpec spec = StraightScenario();
  AgentSpec driver = Driver(1, "east_1", 0.0, 5.0);
  driver.stops = {{15.0, std::numeric_limits<double>::infinity()}};
  spec.agents.push_back(driver);
  const Scene scene = CompileScenario(spec);
  const Track& t = TrackWithId(scene, 1);
  EXPECT_NEAR(t.states[90].x, -70.0 + 15.0, 1e-9);
}

TEST(Compile, WalkerPositionAtTime) {
  ScenarioSpec spec = StraightScenario();
  AgentSpec walker;
  walker.id = 7;
  walker.type = AgentType::kPedestrian;
  walker.length_m = 0.6;
  walker.width_m = 0.6;
  walker.behavior = BehaviorKind::kWalkPath;
  walker.route.points = {{2.0, -12.0}, {2.0, 12.0}};
  walker.start_s = 1.0;
  walker.speed_mps = 1.5;
  walker.start_time_s = 2.0;
  spec.agents.push_back(walker);
  const Scene scene = CompileScenario(spec);
  const Track& t = TrackWithId(scene, 7);
  for (int k = 0; k < 91; ++k) {
    const double time = 0.1 * k;
    const double s = 1.0 + 1.5 * std::max(0.0, time - 2.0);
    EXPECT_NEAR(t.states[k].x, 2.0, 1e-12);
    EXPECT_NEAR(t.states[k].y, -12.0 + std::min(s, 24.0), 1e-9) << k;
    EXPECT_NEAR(t.states[k].heading, M_PI_2, 1e-12);
    // The speed of the step that led here: 0 up to the start, then the walking speed.
    if (k != 20) {
      EXPECT_NEAR(t.states[k].vy, k < 20 ? 0.0 : 1.5, 1e-12) << k;
    }
  }
}

TEST(Compile, AgentReachingPathEndStopsThere) {
  ScenarioSpec spec = StraightScenario();
  AgentSpec walker;
  walker.id = 7;
  walker.type = AgentType::kPedestrian;
  walker.length_m = walker.width_m = 0.5;
  walker.behavior = BehaviorKind::kWalkPath;
  walker.route.points = {{0.0, -12.0}, {0.0, -8.0}, {3.0, -8.0}};  // 7 m long
  walker.speed_mps = 1.0;
  spec.agents.push_back(walker);
  AgentSpec driver = Driver(8, "east_1", 130.0, 10.0);  // 10 m before the end
  spec.agents.push_back(driver);
  const Scene scene = CompileScenario(spec);
  const Track& w = TrackWithId(scene, 7);
  EXPECT_NEAR(w.states[40].y, -8.0, 1e-9);  // 4 m walked: at the corner
  EXPECT_NEAR(w.states[40].x, 0.0, 1e-9);
  EXPECT_NEAR(w.states[70].x, 3.0, 1e-9);  // 7 m walked: at the end
  EXPECT_NEAR(w.states[90].x, 3.0, 1e-9);
  EXPECT_NEAR(w.states[90].y, -8.0, 1e-9);
  EXPECT_DOUBLE_EQ(w.states[90].vx, 0.0);
  EXPECT_TRUE(w.states[90].valid);
  EXPECT_NEAR(w.states[90].heading, 0.0, 1e-12);
  const Track& d = TrackWithId(scene, 8);
  EXPECT_NEAR(d.states[90].x, 70.0, 1e-9);
  EXPECT_DOUBLE_EQ(d.states[90].vx, 0.0);
  EXPECT_TRUE(d.states[90].valid);
}

// Without braking ahead of the end a driver stopped from full speed within one step: a
// deceleration of 60 m/s² for a cyclist at 6 m/s, which no rider can and no planner expects.
TEST(Compile, DriverBrakesTowardsItsPathEnd) {
  ScenarioSpec spec = StraightScenario();
  AgentSpec driver = Driver(8, "east_1", 100.0, 8.0);  // 40 m before the end at 8 m/s
  spec.agents.push_back(driver);
  const Scene scene = CompileScenario(spec);
  const Track& d = TrackWithId(scene, 8);
  const double comfort_decel = IdmParams{}.comfort_decel_mps2;
  double largest_decel = 0.0;
  for (int k = 1; k < static_cast<int>(d.states.size()); ++k) {
    const double decel = (d.states[k - 1].vx - d.states[k].vx) / 0.1;
    largest_decel = std::max(largest_decel, decel);
    EXPECT_LE(d.states[k].x, 70.0 + 1e-9) << k;  // never past the end
  }
  // The stop envelope brakes at about the comfortable deceleration (one step's discretisation
  // aside); twice it is the bound asserted (the clamped stop was 80 m/s² here).
  EXPECT_LE(largest_decel, 2.0 * comfort_decel);
  EXPECT_GT(largest_decel, 0.0);
  EXPECT_NEAR(d.states.back().x, 70.0, 0.5);  // it does arrive
  EXPECT_LT(d.states.back().vx, 0.5);
}

// A driver that starts closer to its end than its braking distance (10 m at 10 m/s, where the
// comfortable deceleration needs 25 m) used to drop onto that envelope in its first step, from
// 10 to 6.1 m/s (39 m/s²). It brakes at the deceleration that stops it at the end, v²/2d = 5
// m/s², evenly, instead.
TEST(Compile, DriverInsideItsBrakingDistanceBrakesEvenlyToTheEnd) {
  ScenarioSpec spec = StraightScenario();
  spec.agents.push_back(Driver(8, "east_1", 130.0, 10.0));  // 10 m before the end at 10 m/s
  const Scene scene = CompileScenario(spec);
  const Track& d = TrackWithId(scene, 8);
  const double needed_decel = 10.0 * 10.0 / (2.0 * 10.0);
  int braking_steps = 0;
  for (int k = 1; k < static_cast<int>(d.states.size()); ++k) {
    const double decel = (d.states[k - 1].vx - d.states[k].vx) / 0.1;
    EXPECT_LE(d.states[k].x, 70.0 + 1e-9) << k;  // never past the end
    if (d.states[k - 1].vx > 1.0) {              // the discretisation's last steps aside
      EXPECT_NEAR(decel, needed_decel, 0.25 * needed_decel) << k;
      ++braking_steps;
    }
  }
  EXPECT_GE(braking_steps, 15);  // about 2 s of braking, not one step
  EXPECT_NEAR(d.states.back().x, 70.0, 0.1);
  EXPECT_DOUBLE_EQ(d.states.back().vx, 0.0);
}

TEST(Compile, DriverWaitsForStartTimeThenAccelerates) {
  ScenarioSpec spec = StraightScenario();
  AgentSpec driver = Driver(1, "east_1", 10.0, 8.0);
  driver.start_time_s = 1.5;
  spec.agents.push_back(driver);
  const Scene scene = CompileScenario(spec);
  const Track& t = TrackWithId(scene, 1);
  for (int k = 0; k <= 15; ++k) EXPECT_DOUBLE_EQ(t.states[k].x, -60.0) << k;
  EXPECT_DOUBLE_EQ(t.states[0].vx, 0.0);
  EXPECT_GT(t.states[17].x, -60.0);
  for (int k = 17; k < 91; ++k) EXPECT_GE(t.states[k].vx, t.states[k - 1].vx - 1e-12);
  EXPECT_LE(t.states[90].vx, 8.0 + 1e-9);
}

TEST(Compile, DriverBrakesForWalkerCrossingItsLane) {
  ScenarioSpec spec = StraightScenario();
  const double lane_y = BuildRoadMap(spec.layout).FindLane("east_1")->points[0].y;
  AgentSpec walker;
  walker.id = 7;
  walker.type = AgentType::kPedestrian;
  walker.length_m = walker.width_m = 0.6;
  walker.behavior = BehaviorKind::kWalkPath;
  walker.route.points = {{-40.0, lane_y - 0.5}, {-40.0, lane_y + 0.5}};
  walker.speed_mps = 0.01;  // effectively standing on the lane
  spec.agents.push_back(walker);
  spec.agents.push_back(Driver(1, "east_1", 0.0, 10.0));
  const Scene scene = CompileScenario(spec);
  const Track& d = TrackWithId(scene, 1);
  for (int k = 0; k < 91; ++k) EXPECT_LT(d.states[k].x, -40.0 - (4.5 + 0.6) / 2) << k;
}

TEST(Compile, TurningRouteAtIntersection) {
  ScenarioSpec spec;
  spec.name = "turn";
  spec.layout = Layout(LayoutKind::kIntersection);
  spec.ego.route.lanes = {"west_in_1", "west_to_north_1", "north_out_1"};
  spec.ego.start_s = 30.0;
  spec.ego.speed_mps = 6.0;
  const Scene scene = CompileScenario(spec);
  const Track& ego = scene.ego();
  for (int k = 1; k < 91; ++k) {
    const double dh = std::abs(WrapAngle(ego.states[k].heading - ego.states[k - 1].heading));
    EXPECT_LT(dh, 0.25) << k;
    EXPECT_NEAR(std::hypot(ego.states[k].vx, ego.states[k].vy), 6.0, 1e-9);
  }
  EXPECT_NEAR(ego.states[90].heading, M_PI_2, 1e-9);  // heading north at the end
}

TEST(Compile, DeterministicAndOrderIndependentOfIteration) {
  ScenarioSpec spec;
  spec.name = "busy";
  spec.layout = Layout(LayoutKind::kIntersection);
  spec.ego.route.lanes = {"south_in_1", "south_to_north_1", "north_out_1"};
  spec.ego.start_s = 20.0;
  spec.agents.push_back(Driver(1, "west_in_1", 10.0, 9.0));
  spec.agents.back().route.lanes = {"west_in_1", "west_to_east_1", "east_out_1"};
  spec.agents.push_back(Driver(2, "west_in_1", 0.0, 12.0));
  spec.agents.back().route.lanes = {"west_in_1", "west_to_north_1", "north_out_1"};
  AgentSpec walker;
  walker.id = 3;
  walker.type = AgentType::kPedestrian;
  walker.length_m = walker.width_m = 0.6;
  walker.behavior = BehaviorKind::kWalkPath;
  walker.route.points = BuildRoadMap(spec.layout).crossing_paths[0];
  walker.speed_mps = 1.3;
  spec.agents.push_back(walker);
  const Scene a = CompileScenario(spec);
  const Scene b = CompileScenario(spec);
  EXPECT_TRUE(a == b);
  EXPECT_EQ(a.data(), b.data());
  // Swapping the order of two agents swaps their tracks and changes nothing else.
  ScenarioSpec swapped = spec;
  std::swap(swapped.agents[0], swapped.agents[2]);
  const Scene c = CompileScenario(swapped);
  EXPECT_EQ(TrackWithId(a, 1), TrackWithId(c, 1));
  EXPECT_EQ(TrackWithId(a, 2), TrackWithId(c, 2));
  EXPECT_EQ(TrackWithId(a, 3), TrackWithId(c, 3));
}

// ---------------------------------------------------------------------------------------------
// The compiler: errors name the agent and field.

struct ErrorCase {
  const char* name;
  void (*edit)(ScenarioSpec*);
  std::vector<const char*> expected;
};

class CompileErrors : public ::testing::TestWithParam<ErrorCase> {};

TEST_P(CompileErrors, MessageNamesAgentAndField) {
  ScenarioSpec spec = StraightScenario();
  spec.agents.push_back(Driver(1, "east_1", 5.0, 8.0));
  AgentSpec walker;
  walker.id = 2;
  walker.type = AgentType::kPedestrian;
  walker.behavior = BehaviorKind::kWalkPath;
  walker.route.points = {{0.0, -10.0}, {0.0, 10.0}};
  walker.speed_mps = 1.4;
  spec.agents.push_back(walker);
  AgentSpec parked;
  parked.id = 3;
  parked.behavior = BehaviorKind::kParked;
  parked.pose = {{10.0, -6.5}, 0.0, 0.0, 0.0};
  spec.agents.push_back(parked);
  ASSERT_NO_THROW(CompileScenario(spec));
  GetParam().edit(&spec);
  const std::string message = CompileError(spec);
  for (const char* part : GetParam().expected) EXPECT_THAT(message, HasSubstr(part));
}

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

INSTANTIATE_TEST_SUITE_P(
    Cases, CompileErrors,
    ::testing::Values(ErrorCase{"UnknownLane",
                                [](ScenarioSpec* s) { s->agents[0].route.lanes = {"east_9"}; },
                                {"agent 1", "route.lanes[0] 'east_9' is not a lane"}},
                      ErrorCase{"NotASuccessor",
                                [](ScenarioSpec* s) {
                                  s->agents[0].route.lanes = {"east_1", "west_1"};
                                },
                                {"agent 1", "'west_1' does not follow 'east_1'"}},
                      ErrorCase{"ShortExplicitRoute",
                                [](ScenarioSpec* s) {
                                  s->agents[1].route.points = {{0.0, 0.0}};
                                },
                                {"agent 2", "route.points has 1 points"}},
                      ErrorCase{"StartBeyondRoute",
                                [](ScenarioSpec* s) { s->agents[0].start_s = 500.0; },
                                {"agent 1", "start_s is 500"}},
                      ErrorCase{"NegativeStart",
                                [](ScenarioSpec* s) { s->agents[1].start_s = -1.0; },
                                {"agent 2", "start_s is -1"}},
                      ErrorCase{"NegativeLength",
                                [](ScenarioSpec* s) { s->agents[2].length_m = -1.0; },
                                {"agent 3", "length_m is -1"}},
                      ErrorCase{"ZeroWidth",
                                [](ScenarioSpec* s) { s->agents[0].width_m = 0.0; },
                                {"agent 1", "width_m is 0"}},
                      ErrorCase{"ZeroSpeed",
                                [](ScenarioSpec* s) { s->agents[1].speed_mps = 0.0; },
                                {"agent 2", "speed_mps is 0"}},
                      ErrorCase{"NegativeSpeed",
                                [](ScenarioSpec* s) { s->agents[0].speed_mps = -2.0; },
                                {"agent 1", "speed_mps is -2"}},
                      ErrorCase{"NaNSpeed",
                                [](ScenarioSpec* s) { s->agents[0].speed_mps = kNaN; },
                                {"agent 1", "speed_mps is nan"}},
                      ErrorCase{"EgoZeroSpeed",
                                [](ScenarioSpec* s) { s->ego.speed_mps = 0.0; },
                                {"ego 100", "speed_mps is 0"}},
                      ErrorCase{"EgoNaNLength",
                                [](ScenarioSpec* s) { s->ego.length_m = kNaN; },
                                {"ego 100", "length_m is nan"}},
                      ErrorCase{"DuplicateId",
                                [](ScenarioSpec* s) { s->agents[2].id = 1; },
                                {"agent 1 (agents[2])", "already used by agent 1 (agents[0])"}},
                      ErrorCase{"DuplicatesEgoId",
                                [](ScenarioSpec* s) { s->agents[1].id = 100; },
                                {"agent 100", "already used by ego 100"}},
                      ErrorCase{"ParkedOffMap",
                                [](ScenarioSpec* s) {
                                  s->agents[2].pose.center = {500.0, 0.0};
                                },
                                {"agent 3", "start position (500, 0) lies off the map"}},
                      ErrorCase{"WalkerOffMap",
                                [](ScenarioSpec* s) {
                                  s->agents[1].route.points = {{0.0, 300.0}, {0.0, 310.0}};
                                },
                                {"agent 2", "lies off the map"}},
                      ErrorCase{"StopsNotIncreasing",
                                [](ScenarioSpec* s) {
                                  s->agents[0].stops = {{30.0, 1.0}, {20.0, 1.0}};
                                },
                                {"agent 1", "stops[1].at_s is 20", "increasing"}},
                      ErrorCase{"NaNStop",
                                [](ScenarioSpec* s) {
                                  s->agents[1].stops = {{kNaN, 1.0}};
                                },
                                {"agent 2", "stops[0].at_s is nan"}},
                      ErrorCase{"NaNDuration",
                                [](ScenarioSpec* s) {
                                  s->agents[1].stops = {{3.0, kNaN}};
                                },
                                {"agent 2", "stops[0].duration_s is nan"}},
                      ErrorCase{"NaNPose",
                                [](ScenarioSpec* s) { s->agents[2].pose.heading = kNaN; },
                                {"agent 3", "pose.heading is nan"}},
                      ErrorCase{"NaNRoutePoint",
                                [](ScenarioSpec* s) { s->agents[1].route.points[1].y = kNaN; },
                                {"agent 2", "route.points[1].y is nan"}},
                      ErrorCase{"NaNStartTime",
                                [](ScenarioSpec* s) { s->agents[0].start_time_s = kNaN; },
                                {"agent 1", "start_time_s is nan"}},
                      ErrorCase{"BadIdm",
                                [](ScenarioSpec* s) { s->agents[0].idm.max_accel_mps2 = 0.0; },
                                {"agent 1", "idm.max_accel_mps2 is 0"}},
                      ErrorCase{"EgoGoalBeyondRoute",
                                [](ScenarioSpec* s) { s->ego.goal_s = 1000.0; },
                                {"ego 100", "goal_s is 1000"}},
                      ErrorCase{"EgoUnknownLane",
                                [](ScenarioSpec* s) { s->ego.route.lanes = {"north_1"}; },
                                {"ego 100", "'north_1' is not a lane"}},
                      ErrorCase{"BadObstacle",
                                [](ScenarioSpec* s) {
                                  s->obstacles.push_back({"wall", {{0, 0}, 0, -1, 1}});
                                },
                                {"obstacle 'wall'", "box.length is -1"}},
                      ErrorCase{"BadLayout",
                                [](ScenarioSpec* s) { s->layout.lane_width_m = -3.0; },
                                {"layout.lane_width_m is -3"}}),
    [](const ::testing::TestParamInfo<ErrorCase>& param_info) { return param_info.param.name; });

}  // namespace
}  // namespace occplan
