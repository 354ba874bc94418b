#include "occplan/commonroad/commonroad.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <sstream>

#include "occplan/render/picture.h"
#include "test_utils.h"

namespace occplan {
namespace {
using ::testing::HasSubstr;

// ---------------------------------------------------------------------------------------------
// Helpers: small CommonRoad documents written out in the test.

std::string Pt(double x, double y) {
  std::ostringstream s;
  s.precision(17);
  s << "<point><x>" << x << "</x><y>" << y << "</y></point>";
  return s.str();
}

std::string Exact(const char* name, double v) {
  std::ostringstream s;
  s.precision(17);
  s << "<" << name << "><exact>" << v << "</exact></" << name << ">";
  return s.str();
}

std::string Rect(double length, double width) {
  std::ostringstream s;
  s << "<rectangle><length>" << length << "</length><width>" << width << "</width></rectangle>";
  return s.str();
}

/// A state with position, orientation, time and velocity; element name `tag`.
std::string StateXml(const char* tag, int time, double x, double y, double heading, double v) {
  return std::string("<") + tag + "><position>" + Pt(x, y) + "</position>" +
         Exact("orientation", heading) + Exact("time", time) + Exact("velocity", v) + "</" + tag +
         ">";
}

std::string Dynamic(int id, const std::string& type, const std::string& shape,
                    const std::string& initial, const std::string& trajectory = "") {
  return "<dynamicObstacle id=\"" + std::to_string(id) + "\"><type>" + type + "</type><shape>" +
         shape + "</shape>" + initial +
         (trajectory.empty() ? "" : "<trajectory>" + trajectory + "</trajectory>") +
         "</dynamicObstacle>";
}

std::string TimeGoal(int start, int end) {
  return "<goalState><time><intervalStart>" + std::to_string(start) +
         "</intervalStart><intervalEnd>" + std::to_string(end) +
         "</intervalEnd></time></goalState>";
}

std::string Problem(int id, int time, double x = 0.0, double y = 0.0, double heading = 0.0,
                    double v = 5.0, const std::string& goal = TimeGoal(20, 30)) {
  return "<planningProblem id=\"" + std::to_string(id) + "\">" +
         StateXml("initialState", time, x, y, heading, v) + goal + "</planningProblem>";
}

std::string Lanelet(int id, const std::vector<std::pair<double, double>>& left,
                    const std::vector<std::pair<double, double>>& right,
                    const std::string& extra = "") {
  std::string s = "<lanelet id=\"" + std::to_string(id) + "\"><leftBound>";
  for (const auto& p : left) s += Pt(p.first, p.second);
  s += "</leftBound><rightBound>";
  for (const auto& p : right) s += Pt(p.first, p.second);
  return s + "</rightBound>" + extra + "</lanelet>";
}

std::string Doc(const std::string& body, const std::string& step = "0.1",
                const std::string& version = "2020a") {
  return "<?xml version=\"1.0\"?>\n<commonRoad commonRoadVersion=\"" + version +
         "\" benchmarkID=\"ZAM_Test-1_1_T-1\" timeStepSize=\"" + step + "\">\n" + body +
         "\n</commonRoad>\n";
}

Scene Parse(const std::string& xml, const CommonRoadOptions& options = {}) {
  return ParseCommonRoadXml(xml, "test.xml", options);
}

std::string ErrorOf(const std::string& xml, const CommonRoadOptions& options = {}) {
  try {
    Parse(xml, options);
  } catch (const CommonRoadError& e) {
    return e.what();
  }
  return "(no error)";
}

// A reference into `scene`, which must outlive it: a temporary scene (the one a parser or the
// compiler just returned) is refused at compile time, since it is gone at the end of the
// caller's statement (AddressSanitizer found such reads: heap-use-after-free).
const Track& TrackById(Scene&& scene, std::int64_t id) = delete;
const Track& TrackById(const Scene& scene, std::int64_t id) {
  for (const Track& t : scene.tracks())
    if (t.id == id) return t;
  throw std::runtime_error("no track " + std::to_string(id));
}

const MapFeature& FeatureById(const Scene& scene, std::int64_t id) {
  for (const MapFeature& f : scene.map_features())
    if (f.id == id) return f;
  throw std::runtime_error("no map feature " + std::to_string(id));
}

std::map<AgentType, int> CountTracks(const Scene& scene) {
  std::map<AgentType, int> count;
  for (std::size_t i = 0; i < scene.tracks().size(); ++i)
    if (static_cast<int>(i) != scene.sdc_index()) ++count[scene.tracks()[i].type];
  return count;
}

std::map<MapFeatureType, int> CountFeatures(const Scene& scene) {
  std::map<MapFeatureType, int> count;
  for (const MapFeature& f : scene.map_features()) ++count[f.type];
  return count;
}

double AngleDiff(double a, double b) {
  return std::abs(WrapAngle(a - b));
}

/// One car on a lanelet, a planning problem at time 0.
std::string MinimalBody() {
  return Lanelet(1, {{0, 2}, {50, 2}}, {{0, -2}, {50, -2}}) +
         Dynamic(7, "car", Rect(4.0, 2.0), StateXml("initialState", 0, 10, 0, 0, 3),
                 StateXml("state", 1, 10.5, 0, 0, 3)) +
         Problem(100, 0);
}

// ---------------------------------------------------------------------------------------------
// The three real scenarios (read from ../shared; skipped when it is absent).

std::string SharedFile(const std::string& name) {
  return testing::SharedDir() + "/data/commonroad/" + name;
}

TEST(CommonRoadRealTest, Us101Highway) {
  OCCPLAN_REQUIRE_SHARED();
  const Scene scene = LoadCommonRoadScene(SharedFile("USA_US101-4_1_T-1.xml"));
  EXPECT_EQ(scene.scenario_id(), "USA_US101-4_1_T-1");
  EXPECT_EQ((CountTracks(scene)), (std::map<AgentType, int>{{AgentType::kVehicle, 22}}));
  // 12 lanelets with 9 adjacentLeft and 9 adjacentRight, all reciprocal: 24 bounds, 6 with no
  // neighbour (edges), 18 shared pairwise (9 lines).
  const auto features = CountFeatures(scene);
  EXPECT_EQ(features.at(MapFeatureType::kLaneCenter), 12);
  EXPECT_EQ(features.at(MapFeatureType::kRoadEdge), 6);
  EXPECT_EQ(features.at(MapFeatureType::kRoadLine), 9);
  EXPECT_EQ(scene.map_features().size(), 27u);

  // The ego: planning problem 458, initial state at the origin, time step 0.
  EXPECT_EQ(scene.current_index(), 0);
  EXPECT_EQ(scene.num_steps(), 101);  // Obstacles and the goal window reach time step 100.
  const Track& ego = scene.ego();
  EXPECT_EQ(ego.id, 458);
  const AgentState& e = ego.states[0];
  EXPECT_TRUE(e.valid);
  EXPECT_DOUBLE_EQ(e.x, 0.0);
  EXPECT_DOUBLE_EQ(e.heading, -0.76501);
  EXPECT_NEAR(std::hypot(e.vx, e.vy), 5.331, 1e-12);
  EXPECT_FALSE(ego.states[1].valid);

  // dynamicObstacle 427 at time step 50: (35.3867, -31.9723), orientation -0.71494, 1.6703 m/s,
  // rectangle 4.8768 x 1.9507.
  const AgentState& s = TrackById(scene, 427).states[50];
  ASSERT_TRUE(s.valid);
  EXPECT_DOUBLE_EQ(s.x, 35.3867);
  EXPECT_DOUBLE_EQ(s.y, -31.9723);
  EXPECT_DOUBLE_EQ(s.heading, -0.71494);
  EXPECT_NEAR(s.vx, 1.6703 * std::cos(-0.71494), 1e-12);
  EXPECT_NEAR(s.vy, 1.6703 * std::sin(-0.71494), 1e-12);
  EXPECT_DOUBLE_EQ(s.length, 4.8768);
  EXPECT_DOUBLE_EQ(s.width, 1.9507);
  // dynamicObstacle 373's trajectory ends at time step 7.
  EXPECT_TRUE(TrackById(scene, 373).states[7].valid);
  EXPECT_FALSE(TrackById(scene, 373).states[8].valid);

  // Goal: rectangle 2.2678 x 1.7444 at (17.836, -17.2178), orientation -0.73431; heading
  // [-0.81093, -0.63639]; time steps [90, 100]; velocity [0, 3].
  ASSERT_TRUE(scene.goal());
  const PlanningGoal& g = *scene.goal();
  EXPECT_TRUE(g.has_position_goal);
  ASSERT_EQ(g.regions.size(), 1u);
  EXPECT_EQ(g.regions[0].size(), 4u);
  EXPECT_NEAR(g.position.x, 17.836, 1e-9);
  EXPECT_NEAR(g.position.y, -17.2178, 1e-9);
  EXPECT_NEAR(g.tolerance_m, 0.5 * std::hypot(2.2678, 1.7444), 1e-9);
  ASSERT_TRUE(g.time_window_s);
  EXPECT_NEAR(g.time_window_s->first, 9.0, 1e-12);
  EXPECT_NEAR(g.time_window_s->second, 10.0, 1e-12);
  ASSERT_TRUE(g.orientation_range_rad);
  EXPECT_DOUBLE_EQ(g.orientation_range_rad->first, -0.81093);
  EXPECT_DOUBLE_EQ(g.orientation_range_rad->second, -0.63639);
  ASSERT_TRUE(g.speed_range_mps);
  EXPECT_DOUBLE_EQ(g.speed_range_mps->second, 3.0);
  EXPECT_DOUBLE_EQ(g.desired_speed_mps, 1.5);
}

TEST(CommonRoadRealTest, PeachUrbanIntersection) {
  OCCPLAN_REQUIRE_SHARED();
  const Scene scene = LoadCommonRoadScene(SharedFile("USA_Peach-4_8_T-1.xml"));
  EXPECT_EQ((CountTracks(scene)), (std::map<AgentType, int>{{AgentType::kVehicle, 9}}));
  // 79 lanelets, 71 adjacentLeft and 43 adjacentRight, all reciprocal: 158 - 114 = 44 edges,
  // 114 / 2 = 57 lines.
  const auto features = CountFeatures(scene);
  EXPECT_EQ(features.at(MapFeatureType::kLaneCenter), 79);
  EXPECT_EQ(features.at(MapFeatureType::kRoadEdge), 44);
  EXPECT_EQ(features.at(MapFeatureType::kRoadLine), 57);
  EXPECT_EQ(scene.ego().id, 603);
  EXPECT_DOUBLE_EQ(scene.ego().states[0].heading, 1.5217);

  // dynamicObstacle 560 at time step 30: (-4.9498, 20.7272), orientation -1.6402, 0.53645 m/s.
  const AgentState& s = TrackById(scene, 560).states[30];
  ASSERT_TRUE(s.valid);
  EXPECT_DOUBLE_EQ(s.x, -4.9498);
  EXPECT_DOUBLE_EQ(s.y, 20.7272);
  EXPECT_DOUBLE_EQ(s.heading, -1.6402);
  EXPECT_NEAR(std::hypot(s.vx, s.vy), 0.53645, 1e-12);
  EXPECT_DOUBLE_EQ(s.length, 4.511);

  // Lanelet 43349 refers to trafficSign 43839: R2-1 (maximum speed) 15.6464 m/s.
  EXPECT_DOUBLE_EQ(FeatureById(scene, 43349 * 1000).speed_limit_mps, 15.6464);

  // Goal: lanelets 43616, 43482, 43474, 43478 at time step 52.
  ASSERT_TRUE(scene.goal());
  const PlanningGoal& g = *scene.goal();
  EXPECT_TRUE(g.has_position_goal);
  ASSERT_EQ(g.regions.size(), 4u);
  EXPECT_EQ(g.regions[0].size(), FeatureById(scene, 43616 * 1000).points.size() * 2);
  ASSERT_TRUE(g.time_window_s);
  EXPECT_NEAR(g.time_window_s->first, 5.2, 1e-12);
  EXPECT_NEAR(g.time_window_s->second, 5.2, 1e-12);
  EXPECT_FALSE(g.orientation_range_rad);
  EXPECT_FALSE(g.speed_range_mps);
  // Every region vertex lies within the tolerance of the position.
  for (const auto& region : g.regions)
    for (const Vec2& p : region) EXPECT_LE(Distance(p, g.position), g.tolerance_m + 1e-9);
}

TEST(CommonRoadRealTest, AngletTimeOnlyGoal) {
  OCCPLAN_REQUIRE_SHARED();
  const Scene scene = LoadCommonRoadScene(SharedFile("FRA_Anglet-1_1_T-1.xml"));
  // 6 cars, 1 truck, 1 motorcycle: all vehicles.
  EXPECT_EQ((CountTracks(scene)), (std::map<AgentType, int>{{AgentType::kVehicle, 8}}));
  // 20 lanelets, each with an adjacentLeft and no adjacentRight: 20 edges, 10 shared lines.
  const auto features = CountFeatures(scene);
  EXPECT_EQ(features.at(MapFeatureType::kLaneCenter), 20);
  EXPECT_EQ(features.at(MapFeatureType::kRoadEdge), 20);
  EXPECT_EQ(features.at(MapFeatureType::kRoadLine), 10);
  EXPECT_EQ(scene.num_steps(), 34);

  // dynamicObstacle 30 (truck, 7.5 x 1.8261...) at time step 2: (386.28156, 789.53917),
  // orientation -3.1793275 (wrapped into (-pi, pi]), 1.5129896 m/s.
  const AgentState& s = TrackById(scene, 30).states[2];
  ASSERT_TRUE(s.valid);
  EXPECT_DOUBLE_EQ(s.x, 386.28156);
  EXPECT_DOUBLE_EQ(s.y, 789.53917);
  EXPECT_NEAR(s.heading, -3.1793275 + 2 * M_PI, 1e-12);
  EXPECT_NEAR(s.vx, 1.5129896 * std::cos(-3.1793275), 1e-12);
  EXPECT_NEAR(s.vy, 1.5129896 * std::sin(-3.1793275), 1e-12);
  EXPECT_DOUBLE_EQ(s.length, 7.5);

  // Goal: time step 33 only.
  ASSERT_TRUE(scene.goal());
  const PlanningGoal& g = *scene.goal();
  EXPECT_FALSE(g.has_position_goal);
  EXPECT_TRUE(g.regions.empty());
  EXPECT_DOUBLE_EQ(g.position.x, 428.76203);
  EXPECT_DOUBLE_EQ(g.position.y, 796.20261);
  ASSERT_TRUE(g.time_window_s);
  EXPECT_NEAR(g.time_window_s->first, 3.3, 1e-12);
  EXPECT_DOUBLE_EQ(g.desired_speed_mps, 7.0088298);  // The ego's initial speed.
}

TEST(CommonRoadRealTest, RendersAPicture) {
  OCCPLAN_REQUIRE_SHARED();
  const Scene scene = LoadCommonRoadScene(SharedFile("USA_Peach-4_8_T-1.xml"));
  RenderOptions options;
  options.title = scene.scenario_id();
  const std::string path = testing::TempDir() + "/peach.png";
  MakeScenePicture(scene, nullptr, options).Save(path);
  EXPECT_GT(testing::ReadFile(path).size(), 1000u);
}

TEST(CommonRoadRealTest, LoadingIsDeterministic) {
  OCCPLAN_REQUIRE_SHARED();
  const std::string path = SharedFile("USA_Peach-4_8_T-1.xml");
  EXPECT_TRUE(LoadCommonRoadScene(path) == LoadCommonRoadScene(path));
  EXPECT_TRUE(LoadCommonRoadScene(path) ==
              ParseCommonRoadXml(testing::ReadFile(path), path, CommonRoadOptions{}));
}

// ---------------------------------------------------------------------------------------------
// Lanelets.

TEST(CommonRoadLaneletTest, EqualPointCountsGivePointwiseMean) {
  const Scene scene =
      Parse(Doc(Lanelet(1, {{0, 2}, {10, 3}}, {{0, 0}, {10, -1}}) + Problem(100, 0)));
  const MapFeature& center = FeatureById(scene, 1000);
  EXPECT_EQ(center.type, MapFeatureType::kLaneCenter);
  EXPECT_EQ(center.points, (std::vector<Vec2>{{0, 1}, {10, 1}}));
  EXPECT_EQ(FeatureById(scene, 1001).type, MapFeatureType::kRoadEdge);
  EXPECT_EQ(FeatureById(scene, 1002).type, MapFeatureType::kRoadEdge);
  EXPECT_EQ(FeatureById(scene, 1001).points, (std::vector<Vec2>{{0, 2}, {10, 3}}));
}

TEST(CommonRoadLaneletTest, UnequalPointCountsAreResampledByArcLength) {
  // Left: 2 points over 10 m; right: 3 points, the middle one at 20 % of its length. The centre
  // takes both bounds at the parameters {0, 0.2, 1}.
  const Scene scene =
      Parse(Doc(Lanelet(1, {{0, 2}, {10, 2}}, {{0, 0}, {2, 0}, {10, 0}}) + Problem(100, 0)));
  const std::vector<Vec2>& c = FeatureById(scene, 1000).points;
  ASSERT_EQ(c.size(), 3u);
  EXPECT_NEAR(c[0].x, 0.0, 1e-12);
  EXPECT_NEAR(c[1].x, 2.0, 1e-12);
  EXPECT_NEAR(c[1].y, 1.0, 1e-12);
  EXPECT_NEAR(c[2].x, 10.0, 1e-12);
  EXPECT_NEAR(c[2].y, 1.0, 1e-12);
}

TEST(CommonRoadLaneletTest, CenterlineSpacingSubdivides) {
  CommonRoadOptions options;
  options.centerline_spacing_m = 1.0;
  const Scene scene =
      Parse(Doc(Lanelet(1, {{0, 2}, {10, 2}}, {{0, 0}, {10, 0}}) + Problem(100, 0)), options);
  const std::vector<Vec2>& c = FeatureById(scene, 1000).points;
  ASSERT_EQ(c.size(), 11u);
  for (std::size_t i = 0; i < c.size(); ++i) EXPECT_NEAR(c[i].x, double(i), 1e-12);
}

TEST(CommonRoadLaneletTest, SharedBoundIsOneRoadLine) {
  // Lanelet 2 lies left of lanelet 1; they share y = 2.
  const std::string body = Lanelet(1, {{0, 2}, {10, 2}}, {{0, -2}, {10, -2}},
                                   "<adjacentLeft ref=\"2\" drivingDir=\"same\"/>") +
                           Lanelet(2, {{0, 6}, {10, 6}}, {{0, 2}, {10, 2}},
                                   "<adjacentRight ref=\"1\" drivingDir=\"same\"/>") +
                           Problem(100, 0);
  const Scene scene = Parse(Doc(body));
  const auto counts = CountFeatures(scene);
  EXPECT_EQ(counts.at(MapFeatureType::kLaneCenter), 2);
  EXPECT_EQ(counts.at(MapFeatureType::kRoadEdge), 2);
  EXPECT_EQ(counts.at(MapFeatureType::kRoadLine), 1);
  EXPECT_EQ(FeatureById(scene, 1001).type, MapFeatureType::kRoadLine);  // Written by the lower id.
  EXPECT_EQ(FeatureById(scene, 1002).type, MapFeatureType::kRoadEdge);
  EXPECT_EQ(FeatureById(scene, 2001).type, MapFeatureType::kRoadEdge);
}

TEST(CommonRoadLaneletTest, OneSidedAdjacencyStillGivesALine) {
  // Lanelet 2 names 1 as its right neighbour but 1 does not name 2: 2 writes the line itself.
  const std::string body = Lanelet(1, {{0, 2}, {10, 2}}, {{0, -2}, {10, -2}}) +
                           Lanelet(2, {{0, 6}, {10, 6}}, {{0, 2}, {10, 2}},
                                   "<adjacentRight ref=\"1\" drivingDir=\"same\"/>") +
                           Problem(100, 0);
  const Scene scene = Parse(Doc(body));
  EXPECT_EQ(FeatureById(scene, 2002).type, MapFeatureType::kRoadLine);
  EXPECT_EQ(FeatureById(scene, 1001).type, MapFeatureType::kRoadEdge);
}

TEST(CommonRoadLaneletTest, CrosswalkAndSidewalkBecomePolygons) {
  const std::string body =
      Lanelet(1, {{0, 1}, {4, 1}}, {{0, 0}, {4, 0}}, "<laneletType>crosswalk</laneletType>") +
      Lanelet(2, {{0, 9}, {4, 9}}, {{0, 8}, {4, 8}}, "<laneletType>sidewalk</laneletType>") +
      Problem(100, 0);
  const Scene scene = Parse(Doc(body));
  EXPECT_EQ(scene.map_features().size(), 2u);
  const MapFeature& crosswalk = FeatureById(scene, 1003);
  EXPECT_EQ(crosswalk.type, MapFeatureType::kCrosswalk);
  EXPECT_EQ(crosswalk.points, (std::vector<Vec2>{{0, 1}, {4, 1}, {4, 0}, {0, 0}}));
  EXPECT_EQ(FeatureById(scene, 2004).type, MapFeatureType::kSidewalk);
}

TEST(CommonRoadLaneletTest, SpeedLimitFromMaximumSpeedSign) {
  const std::string sign =
      "<trafficSign id=\"50\"><trafficSignElement><trafficSignID>274</trafficSignID>"
      "<additionalValue>13.5</additionalValue></trafficSignElement></trafficSign>"
      "<trafficSign id=\"51\"><trafficSignElement><trafficSignID>206</trafficSignID>"
      "</trafficSignElement></trafficSign>";
  const std::string body =
      Lanelet(1, {{0, 2}, {10, 2}}, {{0, 0}, {10, 0}},
              "<trafficSignRef ref=\"50\"/><trafficSignRef ref=\"51\"/>") +
      Lanelet(2, {{0, 6}, {10, 6}}, {{0, 4}, {10, 4}}, "<trafficSignRef ref=\"51\"/>") + sign +
      Problem(100, 0);
  const Scene scene = Parse(Doc(body));
  EXPECT_DOUBLE_EQ(FeatureById(scene, 1000).speed_limit_mps, 13.5);
  EXPECT_DOUBLE_EQ(FeatureById(scene, 2000).speed_limit_mps, 0.0);  // Stop sign only: unknown.
  CommonRoadOptions options;
  options.read_speed_limits = false;
  EXPECT_DOUBLE_EQ(FeatureById(Parse(Doc(body), options), 1000).speed_limit_mps, 0.0);
}

// ---------------------------------------------------------------------------------------------
// Obstacles and time.

TEST(CommonRoadObstacleTest, TypesMapToAgentClasses) {
  std::string body;
  const char* types[] = {"car",  "truck",   "bus",        "motorcycle", "priorityVehicle",
                         "taxi", "bicycle", "pedestrian", "train",      "unknown"};
  int id = 1;
  for (const char* type : types) {
    body += Dynamic(id, type, Rect(2, 1), StateXml("initialState", 0, id * 10.0, 0, 0, 1));
    ++id;
  }
  const Scene scene = Parse(Doc(body + Problem(100, 0)));
  EXPECT_EQ((CountTracks(scene)), (std::map<AgentType, int>{{AgentType::kVehicle, 6},
                                                            {AgentType::kCyclist, 1},
                                                            {AgentType::kPedestrian, 1},
                                                            {AgentType::kOther, 2}}));
  EXPECT_EQ(TrackById(scene, 7).type, AgentType::kCyclist);
  EXPECT_EQ(TrackById(scene, 8).type, AgentType::kPedestrian);
}

TEST(CommonRoadObstacleTest, ObstacleWithoutTrajectoryIsValidAtItsInitialStepOnly) {
  const std::string body =
      Dynamic(7, "car", Rect(4, 2), StateXml("initialState", 3, 5, 6, 0.5, 2)) + Problem(100, 0);
  const Scene scene = Parse(Doc(body));
  EXPECT_EQ(scene.num_steps(), 31);  // Up to the goal window's end, time step 30.
  const Track& t = TrackById(scene, 7);
  for (int k = 0; k < scene.num_steps(); ++k) EXPECT_EQ(t.states[k].valid, k == 3) << k;
  EXPECT_DOUBLE_EQ(t.states[3].x, 5.0);
  EXPECT_DOUBLE_EQ(t.states[3].heading, 0.5);
}

TEST(CommonRoadObstacleTest, ResamplesFromTwoTenthsOfASecond) {
  // Steps 0, 1, 2 at 0.2 s: x = 0, 2, 6; heading 3.0 then -3.0 (across the +-pi seam).
  const std::string body =
      Dynamic(7, "car", Rect(4, 2), StateXml("initialState", 0, 0, 0, 3.0, 10),
              StateXml("state", 1, 2, 0, -3.0, 20) + StateXml("state", 2, 6, 0, -3.0, 20)) +
      Problem(100, 0, 0, 0, 0, 5, TimeGoal(1, 2));
  const Scene scene = Parse(Doc(body, "0.2"));
  ASSERT_EQ(scene.num_steps(), 5);  // 0 ... 0.4 s.
  EXPECT_NEAR(scene.timestamps_s()[3], 0.3, 1e-12);
  const Track& t = TrackById(scene, 7);
  EXPECT_NEAR(t.states[1].x, 1.0, 1e-12);
  EXPECT_NEAR(t.states[3].x, 4.0, 1e-12);
  EXPECT_DOUBLE_EQ(t.states[4].x, 6.0);
  // Halfway between 3.0 and -3.0 by the short way is pi, not 0.
  EXPECT_LT(AngleDiff(t.states[1].heading, M_PI), 1e-12);
  // Velocity components interpolate linearly.
  const double vx1 = 0.5 * (10 * std::cos(3.0) + 20 * std::cos(-3.0));
  EXPECT_NEAR(t.states[1].vx, vx1, 1e-12);
  EXPECT_NEAR(t.states[2].vx, 20 * std::cos(-3.0), 1e-12);
  // The goal window is converted with the file's step: time steps [1, 2] -> [0.2, 0.4] s.
  EXPECT_NEAR(scene.goal()->time_window_s->first, 0.2, 1e-12);
}

TEST(CommonRoadObstacleTest, ResamplesFromFourHundredthsOfASecond) {
  // 11 states at 0.04 s moving at 10 m/s along +y: y = 10 t.
  std::string trajectory;
  for (int i = 1; i <= 10; ++i) trajectory += StateXml("state", i, 0, 0.4 * i, M_PI / 2, 10);
  const std::string body =
      Dynamic(7, "car", Rect(4, 2), StateXml("initialState", 0, 0, 0, M_PI / 2, 10), trajectory) +
      Problem(100, 0, 0, -20, 0, 5, TimeGoal(0, 5));
  const Scene scene = Parse(Doc(body, "0.04"));
  ASSERT_EQ(scene.num_steps(), 5);  // 0, 0.1, ..., 0.4 s (time step 10).
  const Track& t = TrackById(scene, 7);
  for (int k = 0; k < 5; ++k) {
    ASSERT_TRUE(t.states[k].valid) << k;
    EXPECT_NEAR(t.states[k].y, 10.0 * 0.1 * k, 1e-9) << k;
    EXPECT_NEAR(t.states[k].vy, 10.0, 1e-9) << k;
  }
}

TEST(CommonRoadObstacleTest, HistoryBeforeTheInitialStateSetsTheCurrentIndex) {
  std::string trajectory;
  for (int i = 1; i <= 20; ++i) trajectory += StateXml("state", i, i * 1.0, 0, 0, 10);
  const std::string body =
      Dynamic(7, "car", Rect(4, 2), StateXml("initialState", 0, 0, 0, 0, 10), trajectory) +
      Problem(100, 5, 0, -10, 0, 5, TimeGoal(10, 12));
  const Scene a = Parse(Doc(body));
  EXPECT_EQ(a.current_index(), 5);
  EXPECT_EQ(a.num_steps(), 21);
  EXPECT_DOUBLE_EQ(a.timestamps_s()[5], 0.5);
  for (int k = 0; k < a.num_steps(); ++k) EXPECT_EQ(a.ego().states[k].valid, k == 5) << k;
  EXPECT_DOUBLE_EQ(TrackById(a, 7).states[0].x, 0.0);

  CommonRoadOptions options;
  options.max_history_steps = 3;
  options.max_future_steps = 4;
  const Scene b = Parse(Doc(body), options);
  EXPECT_EQ(b.current_index(), 3);
  EXPECT_EQ(b.num_steps(), 8);
  EXPECT_NEAR(b.timestamps_s()[0], 0.2, 1e-12);
  EXPECT_DOUBLE_EQ(TrackById(b, 7).states[0].x, 2.0);
}

TEST(CommonRoadObstacleTest, GapsInATrajectoryAreInvalid) {
  const std::string body =
      Dynamic(7, "car", Rect(4, 2), StateXml("initialState", 0, 0, 0, 0, 1),
              StateXml("state", 1, 1, 0, 0, 1) + StateXml("state", 4, 4, 0, 0, 1)) +
      Problem(100, 0, 0, -10, 0, 5, TimeGoal(4, 5));
  const Scene scene = Parse(Doc(body));
  const Track& t = TrackById(scene, 7);
  EXPECT_TRUE(t.states[1].valid);
  EXPECT_FALSE(t.states[2].valid);
  EXPECT_FALSE(t.states[3].valid);
  EXPECT_TRUE(t.states[4].valid);
  EXPECT_FALSE(t.states[5].valid);
}

TEST(CommonRoadObstacleTest, IntervalValuesUseTheirCentre) {
  const std::string initial =
      "<initialState><position><rectangle><length>2</length><width>1</width>"
      "<center><x>4</x><y>6</y></center></rectangle></position>"
      "<orientation><intervalStart>0.2</intervalStart><intervalEnd>0.4</intervalEnd></orientation>"
      "<time><exact>0</exact></time>"
      "<velocity><intervalStart>1</intervalStart><intervalEnd>3</intervalEnd></velocity>"
      "</initialState>";
  const Scene scene = Parse(Doc(Dynamic(7, "car", Rect(4, 2), initial) + Problem(100, 0)));
  const AgentState& s = TrackById(scene, 7).states[0];
  EXPECT_NEAR(s.x, 4.0, 1e-12);
  EXPECT_NEAR(s.y, 6.0, 1e-12);
  EXPECT_NEAR(s.heading, 0.3, 1e-12);
  EXPECT_NEAR(std::hypot(s.vx, s.vy), 2.0, 1e-12);
}

TEST(CommonRoadObstacleTest, CirclePolygonAndShapeGroupBoxes) {
  const std::string circle =
      "<circle><radius>0.4</radius><center><x>1</x><y>0</y></center></circle>";
  const std::string polygon =
      "<polygon>" + Pt(-2, -1) + Pt(2, -1) + Pt(2, 1) + Pt(-1, 1.5) + "</polygon>";
  const std::string body =
      Dynamic(1, "pedestrian", circle, StateXml("initialState", 0, 10, 10, M_PI / 2, 1)) +
      Dynamic(2, "car", polygon, StateXml("initialState", 0, 20, 20, M_PI / 2, 1)) +
      Dynamic(3, "bus", Rect(4, 2) + circle, StateXml("initialState", 0, 30, 30, 0, 1)) +
      Problem(100, 0);
  const Scene scene = Parse(Doc(body));
  // Circle: a square of the diameter, centred on the circle's centre (1 m ahead of the position).
  const AgentState& c = TrackById(scene, 1).states[0];
  EXPECT_DOUBLE_EQ(c.length, 0.8);
  EXPECT_DOUBLE_EQ(c.width, 0.8);
  EXPECT_NEAR(c.x, 10.0, 1e-12);
  EXPECT_NEAR(c.y, 11.0, 1e-12);
  // Polygon: its bounding box in the obstacle's frame, x [-2, 2], y [-1, 1.5]; the box centre
  // (0, 0.25) turned by pi/2 lies 0.25 m to -x of the position.
  const AgentState& p = TrackById(scene, 2).states[0];
  EXPECT_DOUBLE_EQ(p.length, 4.0);
  EXPECT_DOUBLE_EQ(p.width, 2.5);
  EXPECT_NEAR(p.x, 19.75, 1e-12);
  EXPECT_NEAR(p.y, 20.0, 1e-12);
  EXPECT_NEAR(p.heading, M_PI / 2, 1e-12);
  // Group of a 4 x 2 rectangle and the circle (reaching x = 1.4): still x [-2, 2], y [-1, 1].
  const AgentState& g = TrackById(scene, 3).states[0];
  EXPECT_DOUBLE_EQ(g.length, 4.0);
  EXPECT_DOUBLE_EQ(g.width, 2.0);
}

TEST(CommonRoadObstacleTest, MissingOrientationAndVelocityAreDerivedFromMotion) {
  const auto bare = [](const char* tag, int time, double x, double y) {
    return std::string("<") + tag + "><position>" + Pt(x, y) + "</position>" + Exact("time", time) +
           "</" + tag + ">";
  };
  const std::string body = Dynamic(7, "car", Rect(4, 2), bare("initialState", 0, 0, 0),
                                   bare("state", 1, 0, 1) + bare("state", 2, 0, 2)) +
                           Problem(100, 0, 0, -10, 0, 5, TimeGoal(1, 2));
  const Scene scene = Parse(Doc(body));
  const Track& t = TrackById(scene, 7);
  for (int k = 0; k < 3; ++k) {
    EXPECT_NEAR(t.states[k].heading, M_PI / 2, 1e-12) << k;
    EXPECT_NEAR(t.states[k].vy, 10.0, 1e-9) << k;  // 1 m per 0.1 s.
    EXPECT_NEAR(t.states[k].vx, 0.0, 1e-9) << k;
  }
}

TEST(CommonRoadObstacleTest, StaticObstacles) {
  const std::string body =
      "<staticObstacle id=\"8\"><type>parkedVehicle</type><shape>" + Rect(4, 2) + "</shape>" +
      StateXml("initialState", 0, 3, 4, 1.0, 0) + "</staticObstacle>" +
      "<staticObstacle id=\"9\"><type>building</type><shape>" + Rect(10, 6) + "</shape>" +
      StateXml("initialState", 0, 50, 0, 0, 0) + "</staticObstacle>" + Problem(100, 0);
  const Scene scene = Parse(Doc(body));
  const Track& parked = TrackById(scene, 8);
  EXPECT_EQ(parked.type, AgentType::kVehicle);
  for (const AgentState& s : parked.states) {
    EXPECT_TRUE(s.valid);
    EXPECT_DOUBLE_EQ(s.x, 3.0);
    EXPECT_DOUBLE_EQ(s.heading, 1.0);
    EXPECT_EQ(s.vx, 0.0);
  }
  const MapFeature& building = FeatureById(scene, 9000);
  EXPECT_EQ(building.type, MapFeatureType::kStaticObstacle);
  ASSERT_EQ(building.points.size(), 4u);
  EXPECT_NEAR(building.points[0].x, 55.0, 1e-12);
  EXPECT_NEAR(building.points[0].y, -3.0, 1e-12);
  EXPECT_EQ(scene.tracks().size(), 2u);  // The ego and the parked car.
}

// ---------------------------------------------------------------------------------------------
// Planning problems and goals.

TEST(CommonRoadGoalTest, ChoosesThePlanningProblemById) {
  const std::string body = Lanelet(1, {{0, 2}, {50, 2}}, {{0, -2}, {50, -2}}) +
                           Problem(100, 0, 1, 0) + Problem(200, 0, 9, 0);
  const Scene first = Parse(Doc(body));
  EXPECT_EQ(first.ego().id, 100);
  EXPECT_EQ(first.scenario_id(), "ZAM_Test-1_1_T-1#100");
  CommonRoadOptions options;
  options.planning_problem_id = 200;
  const Scene second = Parse(Doc(body), options);
  EXPECT_EQ(second.ego().id, 200);
  EXPECT_DOUBLE_EQ(second.ego().states[0].x, 9.0);
  options.planning_problem_id = 300;
  EXPECT_THAT(ErrorOf(Doc(body), options),
              HasSubstr("no planningProblem 300 (the file has 100, 200)"));
}

TEST(CommonRoadGoalTest, CirclePolygonAndPointGoals) {
  const auto with_goal = [](const std::string& position) {
    return Doc(Problem(100, 0, 0, 0, 0, 5,
                       "<goalState><position>" + position + "</position>" +
                           "<time><intervalStart>5</intervalStart><intervalEnd>9</intervalEnd>"
                           "</time></goalState>"));
  };
  const Scene circle =
      Parse(with_goal("<circle><radius>3</radius><center><x>20</x><y>5</y></center></circle>"));
  const PlanningGoal& c = *circle.goal();
  ASSERT_EQ(c.regions.size(), 1u);
  EXPECT_EQ(c.regions[0].size(), 16u);
  for (const Vec2& p : c.regions[0]) EXPECT_NEAR(Distance(p, {20, 5}), 3.0, 1e-12);
  EXPECT_NEAR(c.position.x, 20.0, 1e-9);
  EXPECT_NEAR(c.position.y, 5.0, 1e-9);
  EXPECT_NEAR(c.tolerance_m, 3.0, 1e-9);
  EXPECT_DOUBLE_EQ(c.desired_speed_mps, 5.0);  // No speed range: the initial speed.

  // A triangle (0,0), (6,0), (0,6): centroid (2, 2); farthest vertices sqrt(20) away.
  const Scene polygon =
      Parse(with_goal("<polygon>" + Pt(0, 0) + Pt(6, 0) + Pt(0, 6) + "</polygon>"));
  EXPECT_NEAR(polygon.goal()->position.x, 2.0, 1e-12);
  EXPECT_NEAR(polygon.goal()->position.y, 2.0, 1e-12);
  EXPECT_NEAR(polygon.goal()->tolerance_m, std::sqrt(20.0), 1e-12);

  const Scene point = Parse(with_goal(Pt(7, 8)));
  EXPECT_TRUE(point.goal()->regions.empty());
  EXPECT_TRUE(point.goal()->has_position_goal);
  EXPECT_EQ(point.goal()->position, (Vec2{7, 8}));
  EXPECT_DOUBLE_EQ(point.goal()->tolerance_m, PlanningGoal{}.tolerance_m);
}

TEST(CommonRoadGoalTest, LaneletGoalAndGoalStateIndex) {
  const std::string goals = "<goalState><position><lanelet ref=\"1\"/></position>" +
                            Exact("time", 10) + "</goalState>" + TimeGoal(3, 4);
  const std::string body =
      Lanelet(1, {{0, 2}, {10, 2}}, {{0, 0}, {10, 0}}) + Problem(100, 0, 0, 0, 0, 5, goals);
  const Scene first = Parse(Doc(body));
  ASSERT_EQ(first.goal()->regions.size(), 1u);
  EXPECT_EQ(first.goal()->regions[0], (std::vector<Vec2>{{0, 2}, {10, 2}, {10, 0}, {0, 0}}));
  EXPECT_NEAR(first.goal()->position.x, 5.0, 1e-12);
  EXPECT_NEAR(first.goal()->time_window_s->first, 1.0, 1e-12);
  CommonRoadOptions options;
  options.goal_state_index = 1;
  EXPECT_FALSE(Parse(Doc(body), options).goal()->has_position_goal);
  options.goal_state_index = 2;
  EXPECT_THAT(ErrorOf(Doc(body), options), HasSubstr("has 2 <goalState>, goal_state_index is 2"));
  EXPECT_THAT(ErrorOf(Doc(Problem(100, 0, 0, 0, 0, 5,
                                  "<goalState><position><lanelet ref=\"44\"/></position>"
                                  "</goalState>"))),
              HasSubstr("planningProblem 100: goalState 0: position: lanelet 44 does not exist"));
}

// ---------------------------------------------------------------------------------------------
// Errors: each names the file, the element and its id, and what is wrong.

TEST(CommonRoadErrorTest, MissingPositionNamesObstacleAndState) {
  const std::string trajectory =
      StateXml("state", 1, 1, 0, 0, 1) + "<state>" + Exact("time", 2) + "</state>";
  const std::string xml =
      Doc(Dynamic(325, "car", Rect(4, 2), StateXml("initialState", 0, 0, 0, 0, 1), trajectory) +
          Problem(100, 0));
  const std::string error = ErrorOf(xml);
  EXPECT_THAT(error, HasSubstr("test.xml:"));
  EXPECT_THAT(error, HasSubstr("dynamicObstacle 325: state 1: missing <position>"));
}

TEST(CommonRoadErrorTest, BadNumbersNameElementAndId) {
  std::string xml = Doc(MinimalBody());
  xml.replace(xml.find("<x>10.5</x>"), 11, "<x>1O.5</x>");
  EXPECT_THAT(
      ErrorOf(xml),
      HasSubstr("dynamicObstacle 7: state 0: position: point: <x> '1O.5' is not a finite number"));
  xml = Doc(MinimalBody());
  xml.replace(xml.find("<length>4</length>"), 18, "<length>-4</length>");
  EXPECT_THAT(ErrorOf(xml), HasSubstr("dynamicObstacle 7: shape: rectangle: <length> is -4"));
  xml = Doc(MinimalBody());
  xml.replace(xml.find("<x>50</x>"), 9, "<x>nan</x>");
  EXPECT_THAT(ErrorOf(xml), HasSubstr("lanelet 1: leftBound point 1: <x> 'nan' is not a finite"));
  xml = Doc(MinimalBody());
  xml.replace(xml.find("<exact>1</exact></time>"), 16, "<exact>1.5</exact>");
  EXPECT_THAT(ErrorOf(xml), HasSubstr("dynamicObstacle 7: state 0: <time> 1.5 is not a time step"));
  xml = Doc(MinimalBody());
  xml.replace(xml.find("id=\"7\""), 6, "id=\"seven\"");
  EXPECT_THAT(ErrorOf(xml), HasSubstr("<dynamicObstacle> id 'seven' is not an integer"));
}

TEST(CommonRoadErrorTest, MissingElements) {
  EXPECT_THAT(ErrorOf(Doc(Lanelet(1, {{0, 2}, {50, 2}}, {{0, -2}}) + Problem(100, 0))),
              HasSubstr("lanelet 1: <rightBound> has 1 points, needs at least 2"));
  EXPECT_THAT(ErrorOf(Doc("<dynamicObstacle id=\"4\"><type>car</type>" +
                          StateXml("initialState", 0, 0, 0, 0, 0) + "</dynamicObstacle>" +
                          Problem(100, 0))),
              HasSubstr("dynamicObstacle 4: missing <shape>"));
  EXPECT_THAT(ErrorOf(Doc(Lanelet(1, {{0, 2}, {50, 2}}, {{0, -2}, {50, -2}}))),
              HasSubstr("no <planningProblem>"));
  EXPECT_THAT(ErrorOf(Doc("<planningProblem id=\"5\"><initialState><position>" + Pt(0, 0) +
                          "</position>" + Exact("time", 0) + Exact("orientation", 0) +
                          "</initialState>" + TimeGoal(1, 2) + "</planningProblem>")),
              HasSubstr("planningProblem 5: initialState: missing <velocity>"));
}

TEST(CommonRoadErrorTest, UnsupportedVariants) {
  EXPECT_THAT(ErrorOf(Doc(MinimalBody(), "0.1", "2018b")),
              HasSubstr("commonRoadVersion '2018b' is not supported"));
  std::string xml = Doc(MinimalBody());
  xml.replace(xml.find("<rectangle>"), 11, "<ellipse>");
  xml.replace(xml.find("</rectangle>"), 12, "</ellipse>");
  EXPECT_THAT(ErrorOf(xml), HasSubstr("dynamicObstacle 7: shape: unsupported shape <ellipse>"));
  xml = Doc(MinimalBody());
  xml.replace(xml.find("<type>car</type>"), 16, "<type>hovercraft</type>");
  EXPECT_THAT(ErrorOf(xml), HasSubstr("dynamicObstacle 7: unsupported obstacle type 'hovercraft'"));
  EXPECT_THAT(ErrorOf(Doc(MinimalBody(), "0")), HasSubstr("timeStepSize '0' is not a time step"));
}

TEST(CommonRoadErrorTest, InconsistentDocuments) {
  std::string dup = Doc(Dynamic(7, "car", Rect(4, 2), StateXml("initialState", 0, 0, 0, 0, 1),
                                StateXml("state", 0, 1, 0, 0, 1)) +
                        Problem(100, 0));
  EXPECT_THAT(ErrorOf(dup), HasSubstr("dynamicObstacle 7: state 0: time step 0 repeats"));
  EXPECT_THAT(ErrorOf(Doc(MinimalBody() + Lanelet(7, {{0, 2}, {5, 2}}, {{0, 0}, {5, 0}}))),
              HasSubstr("lanelet 7: id 7 is already used by another element"));
}

TEST(CommonRoadErrorTest, GarbageNeverCrashes) {
  EXPECT_THAT(ErrorOf(""), HasSubstr("test.xml:1: not well-formed XML"));
  EXPECT_THAT(ErrorOf(std::string("\x89PNG\r\n\x1a\n\0\0\0\rIHDR", 16)),
              HasSubstr("not well-formed XML"));
  EXPECT_THAT(ErrorOf("<commonRoad commonRoadVersion=\"2020a\"><lanelet id=\"1\">"),
              HasSubstr("test.xml:1: not well-formed XML"));
  EXPECT_THAT(ErrorOf("<osm version=\"0.6\"/>"), HasSubstr("the root element is <osm>"));
  // Every prefix of a valid document fails cleanly or parses.
  const std::string xml = Doc(MinimalBody());
  for (std::size_t n = 0; n < xml.size(); n += 7) {
    try {
      Parse(xml.substr(0, n));
    } catch (const CommonRoadError&) {
    }
  }
  EXPECT_THROW(LoadCommonRoadScene(testing::TempDir() + "/absent.xml"), CommonRoadError);
}

TEST(CommonRoadErrorTest, OptionsOutOfRange) {
  CommonRoadOptions options;
  options.output_step_s = 0.0;
  EXPECT_THROW(Parse(Doc(MinimalBody()), options), std::invalid_argument);
  options = {};
  options.max_history_steps = -1;
  EXPECT_THROW(Parse(Doc(MinimalBody()), options), std::invalid_argument);
}

TEST(CommonRoadTest, FuzzSeedsParseOrFailAsTheirNamesSay) {
  const std::string dir = testing::SourceDir() + "/tests/fuzz/corpus/commonroad/";
  for (const char* name : {"valid_minimal.xml", "valid_variants.xml"})
    EXPECT_NO_THROW(LoadCommonRoadScene(dir + name)) << name;
  for (const char* name : {"invalid_version.xml", "invalid_missing_position.xml",
                           "invalid_truncated.xml", "invalid_bad_number.xml"})
    EXPECT_THROW(LoadCommonRoadScene(dir + name), CommonRoadError) << name;

  // The variants seed: 0.2 s steps, the ego starting at time step 2 (0.4 s), obstacles from 0.
  const Scene scene = LoadCommonRoadScene(dir + "valid_variants.xml");
  EXPECT_EQ(scene.current_index(), 4);
  EXPECT_EQ(scene.scenario_id(), "ZAM_Fuzz-2_1_T-1#100");
  EXPECT_EQ(scene.ego().id, 100);
  EXPECT_EQ(TrackById(scene, 10).type, AgentType::kPedestrian);
  EXPECT_EQ(TrackById(scene, 11).type, AgentType::kCyclist);
  EXPECT_EQ(FeatureById(scene, 3003).type, MapFeatureType::kCrosswalk);
  EXPECT_EQ(FeatureById(scene, 8000).type, MapFeatureType::kStaticObstacle);
  // Lanelets 1 and 2 share y = 2 (opposite directions): one line, written by lanelet 1.
  EXPECT_EQ(FeatureById(scene, 1001).type, MapFeatureType::kRoadLine);
  EXPECT_EQ(std::count_if(scene.map_features().begin(), scene.map_features().end(),
                          [](const MapFeature& f) { return f.id == 2001; }),
            0);
  EXPECT_DOUBLE_EQ(FeatureById(scene, 1000).speed_limit_mps, 13.9);
  EXPECT_EQ(scene.goal()->regions.size(), 2u);
}

TEST(CommonRoadTest, MinimalDocumentGivesAValidScene) {
  const Scene scene = Parse(Doc(MinimalBody()));
  EXPECT_NO_THROW(Scene::Validate(scene.data()));
  EXPECT_EQ(scene.sdc_index(), 0);
  EXPECT_EQ(scene.ego().id, 100);
  EXPECT_DOUBLE_EQ(scene.ego().states[0].length, CommonRoadOptions{}.ego_length_m);
  EXPECT_EQ(scene.scenario_id(), "ZAM_Test-1_1_T-1");
  EXPECT_EQ(scene.timestamps_s(), UniformTimestamps(31));
}

}  // namespace
}  // namespace occplan
