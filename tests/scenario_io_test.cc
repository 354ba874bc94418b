// Scenario files: exact round trips of specs and explicit scenes, and an error that names the
// file, the line and the field for every kind of bad input.
#include "occplan/scenario/io.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "occplan/scenario/generator.h"
#include "occplan/scenario/layout.h"
#include "occplan/scene/atomic_file.h"
#include "test_utils.h"

namespace occplan {
namespace {
namespace fs = std::filesystem;
using ::testing::HasSubstr;
using ::testing::StartsWith;

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kPi = 3.14159265358979323846;

std::uint64_t Bits(double v) {
  std::uint64_t b = 0;
  std::memcpy(&b, &v, sizeof b);
  return b;
}

// ---------------------------------------------------------------------------------------------
// Fixtures.

/// Doubles that a careless writer loses: non-terminating binary fractions, subnormals, signed
/// zero, the extremes of the range, integers beyond 2^53.
const std::vector<double>& AwkwardDoubles() {
  static const std::vector<double> values = {0.1,
                                             -0.0,
                                             1e-300,
                                             5e-324,
                                             2.2250738585072014e-308,
                                             1.7976931348623157e308,
                                             1.0 / 3,
                                             -2.0 / 3,
                                             1e21,
                                             123456789012345678.0,
                                             0.30000000000000004,
                                             -7.5};
  return values;
}

/// A spec that uses every field of the format at least once.
ScenarioSpec FullSpec() {
  ScenarioSpec spec;
  spec.name = "full-spec";
  spec.description = "Every field: quotes \" and backslashes \\, a colon: here, # not a comment";
  spec.layout.kind = LayoutKind::kParkingLot;
  spec.layout.lanes_per_direction = 2;
  spec.layout.lane_width_m = 0.1 + 3.2;
  spec.layout.parking_lanes = false;
  spec.layout.building_setback_m = -0.0;
  spec.layout.parking_rows = 6;
  spec.layout.aisle_width_m = 1.0 / 3 + 6;
  ObstacleSpec wall;
  wall.name = "construction wall";
  wall.box = {{1e-300, -12.25}, 0.1, 8.0, 0.3};
  spec.obstacles.push_back(wall);
  spec.ego.id = 100;
  spec.ego.route.lanes = {"west_in_1", "west_to_north_1", "north_out_1"};
  spec.ego.start_s = 5e-324;
  spec.ego.speed_mps = 8.3;
  spec.ego.goal_s = -1.0;
  spec.ego.stops = {{12.0, 1.5}, {40.0, kInf}};

  AgentSpec parked;
  parked.id = -3;
  parked.type = AgentType::kVehicle;
  parked.length_m = 12.0;
  parked.width_m = 2.5;
  parked.behavior = BehaviorKind::kParked;
  parked.pose = {{10.1, -4.4}, -kPi / 2, 12.0, 2.5};
  spec.agents.push_back(parked);

  AgentSpec car;
  car.id = 7;
  car.type = AgentType::kVehicle;
  car.behavior = BehaviorKind::kDriveRoute;
  car.route.lanes = {"east_in_1"};
  car.start_s = 0.30000000000000004;
  car.speed_mps = 11.1;
  car.start_time_s = 1.0 / 3;
  car.stops = {{30.0, 2.0}};
  car.idm.time_headway_s = 1.1;
  car.idm.exponent = 3.0;
  spec.agents.push_back(car);

  AgentSpec walker;
  walker.id = 8;
  walker.type = AgentType::kPedestrian;
  walker.length_m = 0.6;
  walker.width_m = 0.6;
  walker.behavior = BehaviorKind::kWalkPath;
  walker.route.points = {{-1.0, -9.0}, {-1.0, 9.0}, {2.5, 12.0}};
  walker.speed_mps = 1.4;
  walker.stops = {{3.0, 0.5}};
  spec.agents.push_back(walker);

  ExpectationsSpec x;
  x.no_collision = true;
  x.min_progress_m = 20.0;
  x.max_time_to_goal_s = 15.5;
  x.min_clearance_m = 0.25;
  x.predictors = {"matchinformer", "worst-case"};
  spec.expectations = x;
  return spec;
}

/// Random finite doubles: mostly ordinary magnitudes, sometimes raw bit patterns.
double RandomDouble(std::mt19937_64& rng) {
  const std::uint64_t r = rng();
  switch (r % 4) {
    case 0: {
      double v = 0.0;
      std::uint64_t bits = rng();
      std::memcpy(&v, &bits, sizeof v);
      return std::isfinite(v) ? v : 0.5;
    }
    case 1:
      return AwkwardDoubles()[rng() % AwkwardDoubles().size()];
    default:
      return std::uniform_real_distribution<double>(-100.0, 100.0)(rng);
  }
}
double RandomPositive(std::mt19937_64& rng) {
  const double v = std::abs(RandomDouble(rng));
  return v > 0.0 ? v : 1.25;
}

/// Random text that needs quoting: YAML indicators, keywords, numbers, escapes, non-ASCII.
std::string RandomText(std::mt19937_64& rng) {
  static const char* const kPieces[] = {
      "east_1", "a b",  ": ",   "#", "- ", "[",    "]", "{", "}",  ",",  "'",  "\"", "\\", "\n",
      "\t",     "true", "null", "~", "12", ".inf", "é", "→", "&x", "*y", "!t", "%",  "@",  "`"};
  std::string s;
  const int n = static_cast<int>(rng() % 4);
  for (int i = 0; i < n; ++i) s += kPieces[rng() % (sizeof kPieces / sizeof kPieces[0])];
  return s;
}

std::vector<StopSpec> RandomStops(std::mt19937_64& rng) {
  std::vector<StopSpec> stops;
  double at = 0.0;
  const int n = static_cast<int>(rng() % 3);
  for (int i = 0; i < n; ++i) {
    const double next = at + RandomPositive(rng);
    if (!std::isfinite(next) || !(next > at)) break;
    at = next;
    stops.push_back({at, rng() % 3 == 0 ? kInf : std::abs(RandomDouble(rng))});
  }
  return stops;
}

RouteSpec RandomRoute(std::mt19937_64& rng, bool lanes) {
  RouteSpec r;
  if (lanes) {
    const int n = 1 + static_cast<int>(rng() % 3);
    for (int i = 0; i < n; ++i) r.lanes.push_back(RandomText(rng) + "_" + std::to_string(i));
  } else {
    const int n = 2 + static_cast<int>(rng() % 4);
    for (int i = 0; i < n; ++i) r.points.push_back({RandomDouble(rng), RandomDouble(rng)});
  }
  return r;
}

ScenarioSpec RandomSpec(std::mt19937_64& rng) {
  ScenarioSpec spec;
  spec.name = "random-" + RandomText(rng);
  spec.description = RandomText(rng);
  LayoutSpec& l = spec.layout;
  l.kind = static_cast<LayoutKind>(1 + rng() % 4);
  l.lanes_per_direction = 1 + static_cast<int>(rng() % 4);
  l.lane_width_m = RandomPositive(rng);
  l.parking_lanes = rng() % 2;
  l.parking_lane_width_m = RandomPositive(rng);
  l.sidewalk_width_m = RandomPositive(rng);
  l.arm_length_m = RandomPositive(rng);
  l.speed_limit_mps = RandomPositive(rng);
  l.buildings = rng() % 2;
  l.building_setback_m = std::abs(RandomDouble(rng));
  l.building_depth_m = RandomPositive(rng);
  l.crosswalks = rng() % 2;
  if (rng() % 2) {
    l.parking_rows = 1 + static_cast<int>(rng() % 10);
    l.spaces_per_row = 1 + static_cast<int>(rng() % 50);
    l.space_width_m = RandomPositive(rng);
    l.space_length_m = RandomPositive(rng);
    l.aisle_width_m = RandomPositive(rng);
  }
  const int num_obstacles = static_cast<int>(rng() % 3);
  for (int i = 0; i < num_obstacles; ++i) {
    ObstacleSpec o;
    o.name = RandomText(rng);
    o.box = {{RandomDouble(rng), RandomDouble(rng)},
             RandomDouble(rng),
             RandomPositive(rng),
             RandomPositive(rng)};
    spec.obstacles.push_back(o);
  }
  spec.ego.id = static_cast<std::int64_t>(rng() % 1000);
  spec.ego.length_m = RandomPositive(rng);
  spec.ego.width_m = RandomPositive(rng);
  spec.ego.route = RandomRoute(rng, rng() % 2);
  spec.ego.start_s = std::abs(RandomDouble(rng));
  spec.ego.speed_mps = RandomPositive(rng);
  spec.ego.goal_s = RandomDouble(rng);
  spec.ego.goal_tolerance_m = RandomPositive(rng);
  spec.ego.stops = RandomStops(rng);
  const int num_agents = static_cast<int>(rng() % 5);
  for (int i = 0; i < num_agents; ++i) {
    AgentSpec a;
    a.id = spec.ego.id + 1 + i;
    a.type = static_cast<AgentType>(1 + rng() % 4);
    a.length_m = RandomPositive(rng);
    a.width_m = RandomPositive(rng);
    a.behavior = static_cast<BehaviorKind>(1 + rng() % 3);
    if (a.behavior == BehaviorKind::kParked) {
      a.pose = {{RandomDouble(rng), RandomDouble(rng)}, RandomDouble(rng), a.length_m, a.width_m};
    } else {
      a.route = RandomRoute(rng, a.behavior == BehaviorKind::kDriveRoute && rng() % 2);
      a.start_s = std::abs(RandomDouble(rng));
      a.speed_mps = RandomPositive(rng);
      a.start_time_s = std::abs(RandomDouble(rng));
      a.stops = RandomStops(rng);
      if (a.behavior == BehaviorKind::kDriveRoute && rng() % 2) {
        a.idm.time_headway_s = std::abs(RandomDouble(rng));
        a.idm.min_gap_m = std::abs(RandomDouble(rng));
        a.idm.max_accel_mps2 = RandomPositive(rng);
        a.idm.comfort_decel_mps2 = RandomPositive(rng);
        a.idm.exponent = RandomPositive(rng);
      }
    }
    spec.agents.push_back(a);
  }
  if (rng() % 3) {
    ExpectationsSpec x;
    x.no_collision = rng() % 2;
    x.min_progress_m = std::abs(RandomDouble(rng));
    if (rng() % 2) x.max_time_to_goal_s = RandomPositive(rng);
    if (rng() % 2) x.min_clearance_m = std::abs(RandomDouble(rng));
    if (rng() % 2) x.predictors = {RandomText(rng) + "p", "oracle"};
    spec.expectations = x;
  }
  return spec;
}

Scene AwkwardScene() {
  SceneData d = testing::MakeSceneData(
      {testing::MakeStaticTrack(5, AgentType::kPedestrian, testing::MakeState(3, 4, 0.5, 0.6, 0.6)),
       testing::MakeStaticTrack(9, AgentType::kCyclist, testing::MakeState(-10, 2, 1, 1.8, 0.7))});
  d.scenario_id = "womd: 4f2a \"converted\"";
  const auto& awkward = AwkwardDoubles();
  for (std::size_t s = 0; s < d.tracks[1].states.size(); ++s) {
    AgentState& st = d.tracks[1].states[s];
    st.x = awkward[s % awkward.size()];
    st.vx = awkward[(s + 3) % awkward.size()];
    st.heading = -0.0;
  }
  d.tracks[2].states[0] = AgentState{};  // an invalid state
  d.tracks[2].states[1].valid = false;   // invalid with leftover values
  d.map_features.push_back({11, MapFeatureType::kLaneCenter, {{-50, -1.75}, {50, 0.1}}, 13.9});
  d.map_features.push_back(
      {12, MapFeatureType::kStaticObstacle, {{1, 1}, {2, 1e-300}, {2, 2}, {1, 2}}, 0.0});
  d.map_features.push_back({13, MapFeatureType::kStopSign, {{5, 5}}, 0.0});
  PlanningGoal goal;
  goal.position = {40.0, 0.1};
  goal.tolerance_m = 2.5;
  goal.desired_speed_mps = 1.0 / 3;
  goal.route = {{0, 0}, {20, 0.1}, {40, 0.1}};
  d.goal = goal;
  d.tracks_to_predict = {1, 2};
  d.objects_of_interest = {5, -9000000000};
  return Scene(d);
}

// ---------------------------------------------------------------------------------------------
// Error helpers.

constexpr const char* kSource = "scenarios/bad-input.yaml";

/// The message of the ScenarioFileError that parsing `text` as a spec throws ("" if none).
std::string SpecError(const std::string& text) {
  try {
    ParseScenarioSpecYaml(text, kSource);
  } catch (const ScenarioFileError& e) {
    return e.what();
  }
  return "";
}
std::string SceneError(const std::string& text) {
  try {
    ParseSceneFile(text, kSource);
  } catch (const ScenarioFileError& e) {
    return e.what();
  }
  return "";
}

/// Asserts that `message` starts with "FILE:LINE:" and names `field`.
void ExpectLocated(const std::string& message, int line, const std::string& field,
                   const std::string& what = "") {
  EXPECT_THAT(message, StartsWith(std::string(kSource) + ":" + std::to_string(line) + ":"))
      << message;
  EXPECT_THAT(message, HasSubstr(field)) << message;
  if (!what.empty()) {
    EXPECT_THAT(message, HasSubstr(what)) << message;
  }
}

/// A small valid spec, one key per line, so tests can break a known line.
std::vector<std::string> ValidSpecLines() {
  return {
      "name: small",                                       // 1
      "layout:",                                           // 2
      "  kind: straight",                                  // 3
      "ego:",                                              // 4
      "  route: {lanes: [east_1]}",                        // 5
      "  speed_mps: 8",                                    // 6
      "agents:",                                           // 7
      "  - id: 1",                                         // 8
      "    type: pedestrian",                              // 9
      "    behavior: walk",                                // 10
      "    length_m: 0.6",                                 // 11
      "    width_m: 0.6",                                  // 12
      "    route: {points: [[0, -8], [0, 8]]}",            // 13
      "    speed_mps: 1.4",                                // 14
      "  - id: 2",                                         // 15
      "    type: vehicle",                                 // 16
      "    behavior: parked",                              // 17
      "    length_m: 4.5",                                 // 18
      "    width_m: 1.9",                                  // 19
      "    pose: {center: [10, -4.6], heading_deg: 180}",  // 20
      "expectations:",                                     // 21
      "  min_progress_m: 10",                              // 22
  };
}

std::string Join(const std::vector<std::string>& lines) {
  std::string text;
  for (const auto& l : lines) text += l + "\n";
  return text;
}
/// The valid spec with line `line` (1-based) replaced by `replacement`.
std::string WithLine(int line, const std::string& replacement) {
  std::vector<std::string> lines = ValidSpecLines();
  lines.at(line - 1) = replacement;
  return Join(lines);
}

// ---------------------------------------------------------------------------------------------
// Round trips.

TEST(ScenarioIoTest, ValidSmallSpecParsesWithDefaults) {
  const ScenarioSpec spec = ParseScenarioSpecYaml(Join(ValidSpecLines()), kSource);
  EXPECT_EQ(spec.name, "small");
  EXPECT_EQ(spec.layout, LayoutSpec{});
  EXPECT_EQ(spec.ego.route.lanes, std::vector<std::string>{"east_1"});
  EXPECT_EQ(spec.ego.length_m, EgoSpec{}.length_m);
  ASSERT_EQ(spec.agents.size(), 2u);
  EXPECT_EQ(spec.agents[0].behavior, BehaviorKind::kWalkPath);
  EXPECT_EQ(spec.agents[0].route.points, (std::vector<Vec2>{{0, -8}, {0, 8}}));
  EXPECT_EQ(spec.agents[0].idm, IdmParams{});
  EXPECT_EQ(spec.agents[1].pose.heading, kPi);  // 180 degrees
  EXPECT_EQ(spec.agents[1].pose.length, 4.5);   // a parked pose takes the agent's size
  EXPECT_EQ(spec.agents[1].pose.width, 1.9);
  ASSERT_TRUE(spec.expectations.has_value());
  EXPECT_TRUE(spec.expectations->no_collision);
  EXPECT_EQ(spec.expectations->min_progress_m, 10.0);
  EXPECT_FALSE(spec.expectations->max_time_to_goal_s.has_value());
}

TEST(ScenarioIoTest, FullSpecRoundTripsExactly) {
  const ScenarioSpec spec = FullSpec();
  const std::string text = ScenarioSpecToYaml(spec);
  const ScenarioSpec back = ParseScenarioSpecYaml(text, "full.yaml");
  EXPECT_TRUE(back == spec) << text;
  // operator== cannot see the sign of zero; the bits can.
  EXPECT_EQ(Bits(back.layout.building_setback_m), Bits(-0.0));
  EXPECT_EQ(Bits(back.ego.start_s), Bits(5e-324));
  EXPECT_EQ(back.ego.stops[1].duration_s, kInf);
  EXPECT_EQ(ScenarioSpecToYaml(back), text);  // the text is stable too
}

TEST(ScenarioIoTest, AwkwardDoublesRoundTripBitForBit) {
  for (double v : AwkwardDoubles()) {
    for (double sign : {1.0, -1.0}) {
      ScenarioSpec spec = FullSpec();
      spec.ego.goal_s = sign * v;
      spec.obstacles[0].box.center.x = sign * v;
      const ScenarioSpec back = ParseScenarioSpecYaml(ScenarioSpecToYaml(spec), "x.yaml");
      EXPECT_EQ(Bits(back.ego.goal_s), Bits(sign * v)) << v;
      EXPECT_EQ(Bits(back.obstacles[0].box.center.x), Bits(sign * v)) << v;
    }
  }
}

TEST(ScenarioIoTest, RandomSpecsRoundTripExactly) {
  std::mt19937_64 rng(20240601);
  for (int i = 0; i < 300; ++i) {
    const ScenarioSpec spec = RandomSpec(rng);
    const std::string text = ScenarioSpecToYaml(spec);
    ScenarioSpec back;
    ASSERT_NO_THROW(back = ParseScenarioSpecYaml(text, "random.yaml")) << text;
    ASSERT_TRUE(back == spec) << "spec " << i << ":\n" << text;
  }
}

TEST(ScenarioIoTest, WrittenSpecIsPlainYamlForOtherReaders) {
  // Another YAML reader sees the same numbers and strings.
  const ScenarioSpec spec = FullSpec();
  const YAML::Node root = YAML::Load(ScenarioSpecToYaml(spec));
  EXPECT_EQ(root["description"].as<std::string>(), spec.description);
  EXPECT_EQ(root["obstacles"][0]["name"].as<std::string>(), "construction wall");
  EXPECT_EQ(root["layout"]["lane_width_m"].as<double>(), spec.layout.lane_width_m);
  EXPECT_EQ(root["agents"][1]["route"]["lanes"][0].as<std::string>(), "east_in_1");
}

TEST(ScenarioIoTest, ExplicitSceneRoundTripsExactly) {
  const Scene scene = AwkwardScene();
  const std::string text = SceneToYaml(scene);
  EXPECT_EQ(DetectScenarioFileKind(text, "s.yaml"), ScenarioFileKind::kScene);
  const Scene back = ParseSceneYaml(text, "s.yaml");
  EXPECT_TRUE(back == scene);
  EXPECT_EQ(Bits(back.track(1).states[1].heading), Bits(-0.0));
  EXPECT_EQ(Bits(back.track(1).states[3].x), Bits(5e-324));
  EXPECT_EQ(ParseSceneFile(text, "s.yaml"), scene);
  EXPECT_EQ(SceneToYaml(back), text);
}

TEST(ScenarioIoTest, GoalRegionsAndRangesRoundTripExactly) {
  SceneData d = testing::MakeSceneData({}, 5);
  PlanningGoal goal;
  goal.position = {0.1, -1.0 / 3.0};
  goal.tolerance_m = 2.5;
  goal.regions = {{{0, 0}, {1e-300, 0.1}, {0.3, 7.0 / 3.0}}, {{-5, -5}, {5, -5}, {5, 5}, {-5, 5}}};
  goal.has_position_goal = false;
  goal.time_window_s = std::make_pair(0.1 * 3, 0.1 * 3);
  goal.orientation_range_rad = std::make_pair(-0.81093, 4.0);
  goal.speed_range_mps = std::make_pair(0.0, 1.0 / 7.0);
  d.goal = goal;
  const Scene scene(d);
  const std::string text = SceneToYaml(scene);
  const Scene back = ParseSceneYaml(text, "goal.yaml");
  EXPECT_TRUE(back == scene) << text;
  ASSERT_TRUE(back.goal()->time_window_s);
  EXPECT_EQ(Bits(back.goal()->time_window_s->first), Bits(0.1 * 3));
  EXPECT_EQ(Bits(back.goal()->regions[0][1].x), Bits(1e-300));
  EXPECT_EQ(SceneToYaml(back), text);

  // Each refinement alone round-trips, and a plain point goal writes none of the new keys.
  d.goal = PlanningGoal{};
  d.goal->position = {3, 4};
  const std::string plain = SceneToYaml(Scene(d));
  for (const char* key : {"regions", "has_position_goal", "time_window_s", "orientation_range_rad",
                          "speed_range_mps"})
    EXPECT_EQ(plain.find(key), std::string::npos) << key;
  d.goal->speed_range_mps = std::make_pair(1.0, 2.0);
  EXPECT_EQ(ParseSceneYaml(SceneToYaml(Scene(d)), "g.yaml"), Scene(d));
}

TEST(ScenarioIoTest, GoalRangeWithStartAfterEndIsRejectedAtTheGoal) {
  SceneData d = testing::MakeSceneData({}, 5);
  d.goal = PlanningGoal{};
  d.goal->speed_range_mps = std::make_pair(1.0, 2.0);
  std::string text = SceneToYaml(Scene(d));
  const std::size_t at = text.find("speed_range_mps: [1, 2]");
  ASSERT_NE(at, std::string::npos) << text;
  text.replace(at, 23, "speed_range_mps: [3, 2]");
  try {
    ParseSceneYaml(text, "g.yaml");
    FAIL() << "no error";
  } catch (const std::exception& e) {
    EXPECT_THAT(e.what(), HasSubstr("scene.goal"));
    EXPECT_THAT(e.what(), HasSubstr("speed_range_mps [3, 2] has start > end"));
  }
}

TEST(ScenarioIoTest, RandomScenesRoundTripExactly) {
  std::mt19937_64 rng(77);
  for (int i = 0; i < 20; ++i) {
    SceneData d = testing::MakeSceneData({}, 5 + static_cast<int>(rng() % 20));
    d.scenario_id = RandomText(rng) + "id";
    const int tracks = 1 + static_cast<int>(rng() % 4);
    for (int t = 0; t < tracks; ++t) {
      Track track;
      track.id = 1000 + t;
      track.type = static_cast<AgentType>(1 + rng() % 4);
      for (std::size_t s = 0; s < d.timestamps_s.size(); ++s)
        track.states.push_back(testing::MakeState(
            RandomDouble(rng), RandomDouble(rng), RandomDouble(rng), RandomPositive(rng),
            RandomPositive(rng), RandomDouble(rng), RandomDouble(rng)));
      track.states[rng() % track.states.size()].valid = false;
      d.tracks.push_back(track);
    }
    for (int f = 0; f < 3; ++f)
      d.map_features.push_back({f,
                                static_cast<MapFeatureType>(1 + rng() % 10),
                                {{RandomDouble(rng), RandomDouble(rng)},
                                 {RandomDouble(rng), RandomDouble(rng)},
                                 {RandomDouble(rng), RandomDouble(rng)}},
                                std::abs(RandomDouble(rng))});
    const Scene scene(d);
    const std::string text = SceneToYaml(scene);
    ASSERT_EQ(ParseSceneYaml(text, "random.yaml"), scene) << text;
  }
}

TEST(ScenarioIoTest, GeneratedSpecsRoundTripExactly) {
  for (std::uint64_t seed = 0; seed < 12; ++seed) {
    const ScenarioSpec spec = GenerateScenarioSpec(GeneratorOptions{}, seed);
    const std::string text = ScenarioSpecToYaml(spec);
    ASSERT_TRUE(ParseScenarioSpecYaml(text, "generated.yaml") == spec) << "seed " << seed;
    EXPECT_EQ(ParseSceneFile(text, "generated.yaml"), CompileScenario(spec)) << "seed " << seed;
  }
}

TEST(ScenarioIoTest, HeadingInDegreesOrRadians) {
  const ScenarioSpec deg = ParseScenarioSpecYaml(
      WithLine(20, "    pose: {center: [10, -4.6], heading_deg: 90}"), kSource);
  EXPECT_EQ(deg.agents[1].pose.heading, kPi / 2);
  const ScenarioSpec rad = ParseScenarioSpecYaml(
      WithLine(20, "    pose: {center: [10, -4.6], heading_rad: 0.25}"), kSource);
  EXPECT_EQ(rad.agents[1].pose.heading, 0.25);
  ExpectLocated(
      SpecError(WithLine(20, "    pose: {center: [1, 2], heading_deg: 90, heading_rad: 1}")), 20,
      "agents[1].pose.heading_deg", "not both");
}

TEST(ScenarioIoTest, SpecSaveAndLoadThroughFiles) {
  const std::string dir = testing::TempDir();
  const std::string path = dir + "/full.yaml";
  SaveScenarioSpecYaml(FullSpec(), path);
  EXPECT_TRUE(LoadScenarioSpecYaml(path) == FullSpec());
  ScenarioSpec other = FullSpec();
  other.name = "replaced";
  SaveScenarioSpecYaml(other, path);  // replaces the old file
  EXPECT_EQ(LoadScenarioSpecYaml(path).name, "replaced");
  SaveSceneYaml(AwkwardScene(), dir + "/scene.yml");
  EXPECT_EQ(LoadSceneFile(dir + "/scene.yml"), AwkwardScene());
  int files = 0;
  for (const auto& entry : fs::directory_iterator(dir)) files += entry.is_regular_file();
  EXPECT_EQ(files, 2);  // no temporary files left behind
}

TEST(ScenarioIoTest, SavingIntoAMissingDirectoryThrowsAndWritesNothing) {
  const std::string dir = testing::TempDir();
  const std::string missing = dir + "/no/such/dir";
  EXPECT_THROW(SaveScenarioSpecYaml(FullSpec(), missing + "/x.yaml"), std::runtime_error);
  EXPECT_THROW(SaveSceneYaml(AwkwardScene(), missing + "/s.yaml"), std::runtime_error);
  EXPECT_FALSE(fs::exists(dir + "/no"));
  EXPECT_TRUE(fs::is_empty(dir));
}

TEST(ScenarioIoTest, WriterRefusesWhatTheFormatCannotHold) {
  ScenarioSpec spec = FullSpec();
  spec.ego.speed_mps = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(ScenarioSpecToYaml(spec), std::invalid_argument);
  spec = FullSpec();
  spec.agents[1].pose.center = {3, 4};  // a driving agent with a pose
  EXPECT_THROW(ScenarioSpecToYaml(spec), std::invalid_argument);
  spec = FullSpec();
  spec.agents[0].speed_mps = 2.0;  // a parked agent with a speed
  EXPECT_THROW(ScenarioSpecToYaml(spec), std::invalid_argument);
  spec = FullSpec();
  spec.ego.route.points = {{0, 0}, {1, 1}};  // lanes and points at once
  EXPECT_THROW(ScenarioSpecToYaml(spec), std::invalid_argument);
  spec = FullSpec();
  spec.name = "bad \xff utf-8";
  EXPECT_THROW(ScenarioSpecToYaml(spec), std::invalid_argument);
}

// ---------------------------------------------------------------------------------------------
// Bad input: each error names the file, the line and the field.

TEST(ScenarioIoTest, UnknownKeysAreNamedWithTheAllowedOnes) {
  std::string e = SpecError(WithLine(14, "    sped_mps: 1.4"));
  ExpectLocated(e, 14, "agents[0].sped_mps", "unknown key");
  EXPECT_THAT(e, HasSubstr("speed_mps"));
  EXPECT_THAT(e, HasSubstr("start_time_s"));
  e = SpecError(WithLine(1, "nam: small"));
  ExpectLocated(e, 1, "nam", "allowed here: name, description, layout");
  ExpectLocated(SpecError(WithLine(3, "  knd: straight")), 3, "layout.knd", "unknown key");
}

TEST(ScenarioIoTest, MissingRequiredFieldsAreNamed) {
  ExpectLocated(SpecError(WithLine(14, "    start_s: 0")), 8, "agents[0].speed_mps", "missing");
  ExpectLocated(SpecError(WithLine(5, "  start_s: 3")), 5, "ego.route", "missing");
  ExpectLocated(SpecError(WithLine(3, "  lane_width_m: 3")), 3, "layout.kind", "missing");
  ExpectLocated(SpecError(WithLine(20, "    start_s: 1")), 20, "agents[1].start_s",
                "not used by behavior 'parked'");
  std::vector<std::string> no_ego = ValidSpecLines();
  no_ego.erase(no_ego.begin() + 3, no_ego.begin() + 6);
  ExpectLocated(SpecError(Join(no_ego)), 1, "ego", "missing");
}

TEST(ScenarioIoTest, WrongTypesAreNamed) {
  ExpectLocated(SpecError(WithLine(14, "    speed_mps: fast")), 14, "agents[0].speed_mps",
                "expected a number, got 'fast'");
  ExpectLocated(SpecError(WithLine(14, "    speed_mps: \"1.4\"")), 14, "agents[0].speed_mps",
                "expected a number, got the quoted string '1.4'");
  ExpectLocated(SpecError(WithLine(14, "    speed_mps: [1.4]")), 14, "agents[0].speed_mps",
                "expected a number, got a list");
  std::vector<std::string> lines = ValidSpecLines();
  lines.resize(6);
  ExpectLocated(SpecError(Join(lines) + "agents: {id: 1}\n"), 7, "agents", "expected a list");
  ExpectLocated(SpecError("name: x\nlayout: [straight]\n"), 2, "layout", "expected a mapping");
  ExpectLocated(SpecError(WithLine(13, "    route: {points: [[0, -8, 1], [0, 8]]}")), 13,
                "agents[0].route.points[0]", "expected a point [x, y]");
  ExpectLocated(SpecError(WithLine(3, "  kind: roundabout")), 3, "layout.kind",
                "unknown layout kind 'roundabout'");
  ExpectLocated(SpecError(WithLine(9, "    type: tram")), 9, "agents[0].type",
                "unknown agent type 'tram'");
  ExpectLocated(SpecError(WithLine(10, "    behavior: fly")), 10, "agents[0].behavior",
                "unknown behavior kind 'fly'");
  ExpectLocated(SpecError(WithLine(8, "  - id: one")), 8, "agents[0].id", "expected an integer");
  ExpectLocated(SpecError(WithLine(8, "  - id: 1.5")), 8, "agents[0].id", "expected an integer");
  ExpectLocated(SpecError(WithLine(3, "  kind: straight\n  lanes_per_direction: 9")), 4,
                "layout.lanes_per_direction", "must be in [1, 4]");
  ExpectLocated(SpecError(WithLine(3, "  kind: straight\n  buildings: yes")), 4, "layout.buildings",
                "expected true or false");
  ExpectLocated(SpecError(WithLine(14, "    speed_mps:")), 14, "agents[0].speed_mps",
                "got nothing");
}

TEST(ScenarioIoTest, NonFiniteNumbersAreRejected) {
  ExpectLocated(SpecError(WithLine(14, "    speed_mps: .nan")), 14, "agents[0].speed_mps",
                "finite");
  ExpectLocated(SpecError(WithLine(11, "    length_m: .inf")), 11, "agents[0].length_m", "finite");
  ExpectLocated(SpecError(WithLine(20, "    pose: {center: [-.inf, 0]}")), 20,
                "agents[1].pose.center[0]", "finite");
  ExpectLocated(SpecError(WithLine(14, "    speed_mps: 1e400")), 14, "agents[0].speed_mps",
                "out of a double's range");
  // A stop may last for ever, but not for minus ever.
  EXPECT_EQ(SpecError(WithLine(14, "    speed_mps: 1.4\n    stops: [{at_s: 2, duration_s: .inf}]")),
            "");
  ExpectLocated(
      SpecError(WithLine(14, "    speed_mps: 1.4\n    stops: [{at_s: 2, duration_s: -.inf}]")), 15,
      "agents[0].stops[0].duration_s");
}

TEST(ScenarioIoTest, NonPositiveSizesAreRejected) {
  ExpectLocated(SpecError(WithLine(11, "    length_m: 0")), 11, "agents[0].length_m",
                "must be > 0");
  ExpectLocated(SpecError(WithLine(12, "    width_m: -0.6")), 12, "agents[0].width_m",
                "must be > 0");
  ExpectLocated(SpecError(WithLine(3, "  kind: straight\n  lane_width_m: 0")), 4,
                "layout.lane_width_m", "must be > 0");
  ExpectLocated(SpecError(WithLine(14, "    speed_mps: 0")), 14, "agents[0].speed_mps",
                "must be > 0");
  ExpectLocated(SpecError(WithLine(6, "  start_s: -1")), 6, "ego.start_s", "must be >= 0");
  ExpectLocated(
      SpecError(Join(ValidSpecLines()) +
                "obstacles:\n  - {name: wall, center: [0, 9], length_m: 5, width_m: 0}\n"),
      24, "obstacles[0].width_m", "must be > 0");
}

TEST(ScenarioIoTest, DuplicatesAndOrderAreChecked) {
  ExpectLocated(SpecError(WithLine(14, "    speed_mps: 1.4\n    speed_mps: 1.5")), 15,
                "agents[0].speed_mps", "duplicate key (first given at line 14)");
  ExpectLocated(SpecError(WithLine(15, "  - id: 1")), 15, "agents[1].id",
                "id 1 is already used by agents[0] (line 8)");
  ExpectLocated(SpecError(WithLine(15, "  - id: 0")), 15, "agents[1].id", "the ego");
  ExpectLocated(
      SpecError(WithLine(14,
                         "    speed_mps: 1.4\n"
                         "    stops: [{at_s: 5, duration_s: 1}, {at_s: 4, duration_s: 1}]")),
      15, "agents[0].stops[1].at_s", "increasing");
  ExpectLocated(SpecError(WithLine(5, "  route: {lanes: [east_1], points: [[0, 0], [1, 0]]}")), 5,
                "ego.route.points", "not both");
}

TEST(ScenarioIoTest, EmptyGarbageAndSyntaxErrorsGiveALine) {
  for (const std::string text : {"", "\n\n", "# only a comment\n"}) {
    const std::string e = SpecError(text);
    EXPECT_THAT(e, StartsWith(std::string(kSource) + ":1:1:")) << e;
    EXPECT_THAT(e, HasSubstr("empty"));
  }
  std::string garbage = "name: x\n";
  for (int i = 0; i < 64; ++i) garbage += static_cast<char>((i * 37) & 0xff);
  ExpectLocated(SpecError(garbage), 2, "", "not a text file");
  ExpectLocated(SpecError("name: x\nlayout: \xc3\x28\n"), 2, "", "not UTF-8");
  ExpectLocated(SpecError("\xff\xfe\x00\x61"), 1, "", "");
  // The parser reports a syntax error where it notices it, at or after the broken line.
  const auto syntax_error =
      ::testing::ContainsRegex("^scenarios/bad-input\\.yaml:[3-9]:[0-9]+: YAML syntax error: ");
  EXPECT_THAT(SpecError("name: x\nlayout:\n  kind: [straight\nego: {}\n"), syntax_error);
  EXPECT_THAT(SpecError("name: x\nlayout: {kind: straight}\n  bad indent: 1\n"), syntax_error);
  ExpectLocated(SpecError("- a\n- b\n"), 1, "", "top level must be a mapping");
  ExpectLocated(SpecError("just text"), 1, "", "top level must be a mapping");
  ExpectLocated(SpecError(Join(ValidSpecLines()) + "---\nname: second\n"), 24, "",
                "2 YAML documents");
  // A ',' where no node can start: yaml-cpp 0.7's LoadAll never returns on it, allocating
  // until the process is killed (found by tests/fuzz/scenario_fuzz.cc).
  ExpectLocated(SpecError(",N0b\n"), 1, "", "YAML syntax error: unexpected ','");
  ExpectLocated(SpecError("&a ,\n"), 1, "", "YAML syntax error: unexpected ','");
  ExpectLocated(SpecError(Join(ValidSpecLines()) + "---\n , b\n"), 24, "",
                "YAML syntax error: unexpected ','");
  EXPECT_THAT(SceneError("scene:\n---\n,\n"), StartsWith(std::string(kSource) + ":3:1:"));
  // Deep nesting must not overflow the stack.
  const std::string deep = "name: " + std::string(100000, '[') + std::string(100000, ']') + "\n";
  EXPECT_THAT(SpecError(deep), StartsWith(std::string(kSource) + ":"));
}

TEST(ScenarioIoTest, MissingAndMisnamedFilesAreNamed) {
  const std::string dir = testing::TempDir();
  try {
    LoadScenarioSpecYaml(dir + "/absent.yaml");
    FAIL() << "no exception";
  } catch (const ScenarioFileError& e) {
    EXPECT_THAT(e.what(), HasSubstr(dir + "/absent.yaml"));
  }
  EXPECT_THROW(LoadSceneFile(dir + "/absent.yaml"), ScenarioFileError);
  testing::WriteFile(dir + "/scene.json", "{}");
  try {
    LoadSceneFile(dir + "/scene.json");
    FAIL() << "no exception";
  } catch (const ScenarioFileError& e) {
    EXPECT_THAT(e.what(), HasSubstr("scene.json"));
    EXPECT_THAT(e.what(), HasSubstr(".yaml"));
  }
}

TEST(ScenarioIoTest, ExplicitSceneErrorsPointAtTheState) {
  std::string text = SceneToYaml(AwkwardScene());
  // Break one state: find track 1's 4th state line and give it 7 fields.
  const std::vector<std::string> lines = [&] {
    std::vector<std::string> out;
    std::size_t start = 0;
    for (std::size_t nl; (nl = text.find('\n', start)) != std::string::npos; start = nl + 1)
      out.push_back(text.substr(start, nl - start));
    return out;
  }();
  int track1_states = -1;  // 0-based line index of "states:" of track index 1
  int tracks_seen = 0;
  for (std::size_t i = 0; i < lines.size(); ++i) {
    if (lines[i].find("    - id: ") == 0) ++tracks_seen;
    if (tracks_seen == 2 && lines[i] == "      states:") {
      track1_states = static_cast<int>(i);
      break;
    }
  }
  ASSERT_GE(track1_states, 0);
  const int state3_line = track1_states + 1 + 3 + 1;  // 1-based line of states[3]
  auto with_state3 = [&](const std::string& replacement) {
    std::vector<std::string> copy = lines;
    copy[state3_line - 1] = replacement;
    return Join(copy);
  };
  ExpectLocated(SceneError(with_state3("        - [1, 2, 3, 4, 5, 6, 7]")), state3_line,
                "scene.tracks[1].states[3]",
                "expected [x, y, heading, vx, vy, length, width, valid]");
  ExpectLocated(SceneError(with_state3("        - [1, 2, 3, 4, 5, 6, 7, maybe]")), state3_line,
                "scene.tracks[1].states[3][7]", "expected true or false");
  // A state the Scene rules reject (zero width while valid) is located by its track and step.
  ExpectLocated(SceneError(with_state3("        - [1, 2, 3, 4, 5, 6, 0, true]")), state3_line,
                "scene.tracks[1].states[3]", "width is 0");
  // An unknown map feature type.
  const std::size_t lane = text.find("type: lane");
  ASSERT_NE(lane, std::string::npos);
  std::string bad_feature = text;
  bad_feature.replace(lane, 10, "type: river");
  const int feature_line =
      1 + static_cast<int>(std::count(text.begin(), text.begin() + lane, '\n'));
  ExpectLocated(SceneError(bad_feature), feature_line, "scene.map_features[0].type",
                "unknown map feature type 'river'");
  // Extra top-level keys beside `scene`.
  ExpectLocated(SceneError("scene: {}\nname: x\n"), 2, "name", "allowed here: scene");
}

TEST(ScenarioIoTest, DetectsTheFileKind) {
  EXPECT_EQ(DetectScenarioFileKind(Join(ValidSpecLines()), "a.yaml"), ScenarioFileKind::kSpec);
  EXPECT_EQ(DetectScenarioFileKind("scene: {}\n", "a.yaml"), ScenarioFileKind::kScene);
  EXPECT_THROW(DetectScenarioFileKind("a: [", "a.yaml"), ScenarioFileError);
  // A spec parser given a scene file names the unexpected key.
  ExpectLocated(SpecError("scene:\n  tracks: []\n"), 1, "scene", "unknown key");
}

// ---------------------------------------------------------------------------------------------
// Errors found by the compiler reach the user with the file and the entry's line.

TEST(ScenarioIoTest, SpecFilesCompileIntoScenes) {
  const Scene scene = ParseSceneFile(Join(ValidSpecLines()), kSource);
  EXPECT_EQ(scene.scenario_id(), "small");
  EXPECT_EQ(scene.num_steps(), kWomdNumSteps);
  EXPECT_EQ(scene.tracks().size(), 3u);
}

TEST(ScenarioIoTest, CompilerErrorsNameTheFileAndTheAgentLine) {
  // The parked car far outside the map.
  std::string e = SceneError(WithLine(20, "    pose: {center: [5000, -4.6], heading_deg: 180}"));
  ExpectLocated(e, 15, "agents[1]");
  // An unknown lane in the ego's route.
  e = SceneError(WithLine(5, "  route: {lanes: [no_such_lane]}"));
  ExpectLocated(e, 5, "ego", "no_such_lane");
}

// ---------------------------------------------------------------------------------------------
// The format's documentation: its examples load as written.

TEST(ScenarioIoTest, DocumentedExamplesLoad) {
  const std::string doc = ReadWholeFile(testing::SourceDir() + "/docs/scenario-format.md");
  std::vector<std::string> examples;
  const std::string open = "```yaml\n";
  for (std::size_t at = doc.find(open); at != std::string::npos; at = doc.find(open, at)) {
    at += open.size();
    const std::size_t end = doc.find("```", at);
    ASSERT_NE(end, std::string::npos);
    examples.push_back(doc.substr(at, end - at));
  }
  ASSERT_EQ(examples.size(), 2u);
  EXPECT_EQ(DetectScenarioFileKind(examples[0], "spec example"), ScenarioFileKind::kSpec);
  const ScenarioSpec spec = ParseScenarioSpecYaml(examples[0], "spec example");
  EXPECT_EQ(spec.agents.size(), 4u);
  EXPECT_EQ(spec.agents[2].stops.at(0).duration_s, kInf);
  EXPECT_EQ(ParseSceneFile(examples[0], "spec example").tracks().size(), 5u);
  const Scene scene = ParseSceneFile(examples[1], "scene example");
  EXPECT_EQ(scene.num_steps(), 3);
  EXPECT_FALSE(scene.track(0).states[2].valid);
}

}  // namespace
}  // namespace occplan
