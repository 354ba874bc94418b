// Observation → SceneSample / SampleTargets → SceneBatch / TargetBatch.
#include <gtest/gtest.h>
#include <torch/torch.h>

#include <algorithm>
#include <cmath>
#include <set>
#include <utility>
#include <vector>

#include "occplan/model/features.h"
#include "occplan/perception/observation.h"
#include "occplan/scene/scene.h"
#include "test_utils.h"

namespace occplan::model {
namespace {

using occplan::testing::MakeSceneData;
using occplan::testing::MakeState;
using occplan::testing::MakeStaticTrack;

class ModelFeaturesTest : public ::testing::Test {
 protected:
  void SetUp() override { torch::set_num_threads(1); }
};

/// A track moving at constant velocity along `heading`, at (x, y) at the current step (index 10).
Track MovingTrack(std::int64_t id, AgentType type, double x, double y, double heading, double speed,
                  double length = 4.5, double width = 1.9, int num_steps = kWomdNumSteps) {
  Track t;
  t.id = id;
  t.type = type;
  const double vx = speed * std::cos(heading), vy = speed * std::sin(heading);
  for (int s = 0; s < num_steps; ++s) {
    const double dt = (s - kWomdCurrentIndex) * kWomdStepSeconds;
    t.states.push_back(MakeState(x + vx * dt, y + vy * dt, heading, length, width, vx, vy));
  }
  return t;
}

MapFeature Feature(std::int64_t id, MapFeatureType type, std::vector<Vec2> points) {
  MapFeature f;
  f.id = id;
  f.type = type;
  f.points = std::move(points);
  return f;
}

std::vector<Vec2> Rectangle(double x0, double y0, double x1, double y1) {
  return {{x0, y0}, {x1, y0}, {x1, y1}, {x0, y1}};
}

ObservationOptions WideOpen() {
  ObservationOptions o;
  o.occlusion_level = 1.0;
  return o;
}

const SampleAgent* FindAgent(const SceneSample& s, int track) {
  for (const SampleAgent& a : s.agents) {
    if (a.track_index == track) return &a;
  }
  return nullptr;
}

// ---- Agent features.

TEST_F(ModelFeaturesTest, AgentStraightAheadInEgoFrame) {
  // The same situation twice: ego at the origin heading +x, and ego at (100, 50) heading +y.
  // Both times an agent 10 m straight ahead drives away at 5 m/s.
  for (const double ego_heading : {0.0, M_PI / 2}) {
    const Vec2 ego{ego_heading == 0.0 ? 0.0 : 100.0, ego_heading == 0.0 ? 0.0 : 50.0};
    const Vec2 ahead{std::cos(ego_heading), std::sin(ego_heading)};
    SceneData data = MakeSceneData({MovingTrack(7, AgentType::kCyclist, ego.x + 10 * ahead.x,
                                                ego.y + 10 * ahead.y, ego_heading, 5.0, 1.8, 0.7)});
    data.tracks[0] = MakeStaticTrack(0, AgentType::kVehicle, MakeState(ego.x, ego.y, ego_heading),
                                     kWomdNumSteps);
    const Scene scene(data);
    const Observation obs = Observe(scene, WideOpen(), 3);
    const SceneSample sample = MakeSceneSample(scene, obs);
    EXPECT_NEAR(sample.ego_position.x, ego.x, 1e-12);
    EXPECT_NEAR(sample.ego_heading, ego_heading, 1e-12);
    ASSERT_EQ(sample.agents.size(), 2u);
    EXPECT_EQ(sample.agents[0].track_index, 0);  // the ego first
    const SampleAgent& agent = sample.agents[1];
    EXPECT_EQ(agent.track_index, 1);
    EXPECT_EQ(agent.type, 2);  // cyclist
    const auto& now = agent.features[kHistorySteps - 1];
    EXPECT_NEAR(now[kAgentX], 10.0, 1e-4);
    EXPECT_NEAR(now[kAgentY], 0.0, 1e-4);
    EXPECT_NEAR(now[kAgentHeading], 0.0, 1e-5);
    EXPECT_NEAR(now[kAgentVx], 5.0, 1e-4);
    EXPECT_NEAR(now[kAgentVy], 0.0, 1e-4);
    EXPECT_EQ(now[kAgentValid], 1.0f);
    EXPECT_NEAR(now[kAgentDx], 0.5, 1e-4);
    EXPECT_NEAR(now[kAgentDy], 0.0, 1e-4);
    EXPECT_NEAR(now[kAgentDheading], 0.0, 1e-6);
    EXPECT_FLOAT_EQ(now[kAgentWidth], 0.7f);
    EXPECT_FLOAT_EQ(now[kAgentLength], 1.8f);
    for (int h = 0; h < kHistorySteps; ++h) {
      const auto& f = agent.features[h];
      EXPECT_EQ(f[kAgentValid], 1.0f) << h;
      EXPECT_NEAR(f[kAgentX], 10.0 - 0.5 * (kHistorySteps - 1 - h), 1e-4) << h;
      EXPECT_NEAR(f[kAgentDx], h == 0 ? 0.0 : 0.5, 1e-4) << h;  // no previous step at h = 0
    }
    // The (static) ego sits at the origin of its own frame.
    EXPECT_NEAR(sample.agents[0].features[kHistorySteps - 1][kAgentX], 0.0, 1e-6);
    EXPECT_EQ(sample.agents[0].features[kHistorySteps - 1][kAgentValid], 1.0f);
  }
}

TEST_F(ModelFeaturesTest, HiddenStepsAreZeroAndBreakTheDifferences) {
  const Scene scene(MakeSceneData({MovingTrack(1, AgentType::kVehicle, 10, 3, 0.3, 4.0)}));
  Observation obs = Observe(scene, WideOpen(), 1);
  ASSERT_EQ(obs.observed_tracks[1].states.size(), static_cast<std::size_t>(kHistorySteps));
  obs.observed_tracks[1].states[3].valid = false;
  obs.observed_tracks[1].states[4].valid = false;
  const SceneSample sample = MakeSceneSample(scene, obs);
  const SampleAgent* agent = FindAgent(sample, 1);
  ASSERT_NE(agent, nullptr);
  for (int h : {3, 4}) {
    for (int f = 0; f < kAgentStepFeatures; ++f)
      EXPECT_EQ(agent->features[h][f], 0.0f) << h << " " << f;
  }
  const double step = 4.0 * kWomdStepSeconds;
  // After the gap the differences restart at 0; elsewhere they are the motion per step.
  EXPECT_EQ(agent->features[5][kAgentValid], 1.0f);
  EXPECT_EQ(agent->features[5][kAgentDx], 0.0f);
  EXPECT_EQ(agent->features[5][kAgentDy], 0.0f);
  EXPECT_NEAR(std::hypot(agent->features[6][kAgentDx], agent->features[6][kAgentDy]), step, 1e-4);
  EXPECT_NEAR(std::hypot(agent->features[2][kAgentDx], agent->features[2][kAgentDy]), step, 1e-4);
}

TEST_F(ModelFeaturesTest, AgentsNeverObservedAreLeftOutAndShortHistoriesAreRightAligned) {
  // A pedestrian hidden behind a building the whole time; a visible car to the left.
  SceneData data =
      MakeSceneData({MakeStaticTrack(1, AgentType::kPedestrian, MakeState(20, 0, 0, 0.6, 0.6)),
                     MakeStaticTrack(2, AgentType::kOther, MakeState(0, 12, 0.5))});
  data.map_features.push_back(Feature(1, MapFeatureType::kStaticObstacle, Rectangle(5, -4, 8, 4)));
  const Scene scene(data);
  const Observation obs = Observe(scene, WideOpen(), 1);
  const SceneSample sample = MakeSceneSample(scene, obs);
  EXPECT_EQ(FindAgent(sample, 1), nullptr);
  const SampleAgent* car = FindAgent(sample, 2);
  ASSERT_NE(car, nullptr);
  EXPECT_EQ(car->type, 0);  // other → vehicle

  // A scene whose current step is 4 has 5 history entries: they fill the last 5 steps.
  SceneData short_data =
      MakeSceneData({MakeStaticTrack(1, AgentType::kVehicle, MakeState(9, 1), 30)}, 30);
  short_data.current_index = 4;
  const Scene short_scene(short_data);
  const SceneSample short_sample =
      MakeSceneSample(short_scene, Observe(short_scene, WideOpen(), 1));
  const SampleAgent* a = FindAgent(short_sample, 1);
  ASSERT_NE(a, nullptr);
  for (int h = 0; h < kHistorySteps; ++h) {
    EXPECT_EQ(a->features[h][kAgentValid], h >= kHistorySteps - 5 ? 1.0f : 0.0f) << h;
  }
}

TEST_F(ModelFeaturesTest, MaxAgentsKeepsTheEgoAndTheNearest) {
  std::vector<Track> others;
  const double distances[] = {30, 8, 22, 15, 40};
  for (int i = 0; i < 5; ++i) {
    others.push_back(MakeStaticTrack(
        i + 1, AgentType::kVehicle,
        MakeState(distances[i] * std::cos(i), distances[i] * std::sin(i), 0, 1, 1)));
  }
  const Scene scene(MakeSceneData(others));
  ObservationOptions open = WideOpen();
  open.occlusion_level = 0.0;
  const Observation obs = Observe(scene, open, 2);
  FeatureOptions options;
  options.max_agents = 3;
  const SceneSample sample = MakeSceneSample(scene, obs, options);
  std::vector<int> observed_anywhere;
  for (int i = 1; i <= 5; ++i) {
    for (const AgentState& s : obs.observed_tracks[i].states) {
      if (s.valid) {
        observed_anywhere.push_back(i);
        break;
      }
    }
  }
  ASSERT_GE(observed_anywhere.size(), 2u);
  std::sort(observed_anywhere.begin(), observed_anywhere.end(),
            [&](int a, int b) { return distances[a - 1] < distances[b - 1]; });
  ASSERT_EQ(sample.agents.size(), 3u);
  EXPECT_EQ(sample.agents[0].track_index, 0);
  EXPECT_EQ(sample.agents[1].track_index, observed_anywhere[0]);
  EXPECT_EQ(sample.agents[2].track_index, observed_anywhere[1]);
}

// ---- Map.

TEST_F(ModelFeaturesTest, MapTypeSlots) {
  EXPECT_EQ(MapTypeSlot(MapFeatureType::kLaneCenter), MapSlot::kLane);
  EXPECT_EQ(MapTypeSlot(MapFeatureType::kRoadLine), MapSlot::kRoadLine);
  EXPECT_EQ(MapTypeSlot(MapFeatureType::kRoadEdge), MapSlot::kRoadEdge);
  EXPECT_EQ(MapTypeSlot(MapFeatureType::kCrosswalk), MapSlot::kWalkway);
  EXPECT_EQ(MapTypeSlot(MapFeatureType::kSidewalk), MapSlot::kWalkway);
  EXPECT_EQ(MapTypeSlot(MapFeatureType::kStopSign), MapSlot::kOther);
  EXPECT_EQ(MapTypeSlot(MapFeatureType::kSpeedBump), MapSlot::kOther);
  EXPECT_EQ(MapTypeSlot(MapFeatureType::kDriveway), MapSlot::kOther);
  EXPECT_EQ(MapTypeSlot(MapFeatureType::kParkingSpace), MapSlot::kOther);
  EXPECT_EQ(MapTypeSlot(MapFeatureType::kStaticObstacle), MapSlot::kStaticObstacle);
  EXPECT_EQ(AgentTypeIndex(AgentType::kVehicle), 0);
  EXPECT_EQ(AgentTypeIndex(AgentType::kPedestrian), 1);
  EXPECT_EQ(AgentTypeIndex(AgentType::kCyclist), 2);
  EXPECT_EQ(AgentTypeIndex(AgentType::kOther), 0);
}

TEST_F(ModelFeaturesTest, PolylinesAreThinnedDensifiedChunkedCutAtRangeAndSortedNearestFirst) {
  SceneData data = MakeSceneData({});
  // A lane along y = 2 sampled every 0.5 m from x = 5 to x = 60: thinned to 1.5 m steps.
  std::vector<Vec2> dense;
  for (int k = 0; k <= 110; ++k) dense.push_back({5.0 + 0.5 * k, 2.0});
  data.map_features.push_back(Feature(1, MapFeatureType::kLaneCenter, dense));
  // A road edge of two points 300 m apart through y = -6: densified, cut at 90 m.
  data.map_features.push_back(Feature(2, MapFeatureType::kRoadEdge, {{-150, -6}, {150, -6}}));
  // A building (polygon: its outline closes), a stop sign (one point), a far crosswalk.
  data.map_features.push_back(
      Feature(3, MapFeatureType::kStaticObstacle, Rectangle(10, 8, 14, 12)));
  data.map_features.push_back(Feature(4, MapFeatureType::kStopSign, {{3, -3}}));
  data.map_features.push_back(Feature(5, MapFeatureType::kCrosswalk, Rectangle(95, -3, 99, 3)));
  const Scene scene(data);
  const Observation obs = Observe(scene, WideOpen(), 1);
  const FeatureOptions options;
  const SceneSample sample = MakeSceneSample(scene, obs, options);

  std::set<int> features_seen;
  float previous_distance = 0.0f;
  int edge_points = 0;
  for (const SamplePolyline& p : sample.polylines) {
    features_seen.insert(p.feature_index);
    ASSERT_FALSE(p.points.empty());
    ASSERT_LE(static_cast<int>(p.points.size()), options.max_points_per_polyline);
    EXPECT_GE(p.closest_distance_m, previous_distance);  // nearest first
    previous_distance = p.closest_distance_m;
    float closest = 1e9f;
    for (std::size_t k = 0; k < p.points.size(); ++k) {
      const auto& f = p.points[k];
      const double r = std::hypot(f[kMapX], f[kMapY]);
      closest = std::min(closest, static_cast<float>(r));
      EXPECT_LE(r, options.map_range_m + 1e-4);
      float one_hot_sum = 0.0f;
      for (int s = 0; s < kMapTypes; ++s) one_hot_sum += f[kMapOneHot + s];
      EXPECT_EQ(one_hot_sum, 1.0f);
      const MapSlot slot = MapTypeSlot(scene.map_features()[p.feature_index].type);
      EXPECT_EQ(f[kMapOneHot + static_cast<int>(slot)], 1.0f);
      if (k + 1 < p.points.size()) {
        // dx, dy point to the next point; consecutive points are 1.5 .. 3 m apart.
        const auto& g = p.points[k + 1];
        EXPECT_NEAR(f[kMapDx], g[kMapX] - f[kMapX], 1e-4);
        EXPECT_NEAR(f[kMapDy], g[kMapY] - f[kMapY], 1e-4);
        const double gap = std::hypot(g[kMapX] - f[kMapX], g[kMapY] - f[kMapY]);
        EXPECT_GE(gap, options.min_point_spacing_m - 1e-4);
        EXPECT_LE(gap, options.max_point_spacing_m + 1e-4);
      }
    }
    EXPECT_NEAR(p.closest_distance_m, closest, 1e-4);
    if (p.feature_index == 1) edge_points += static_cast<int>(p.points.size());
  }
  EXPECT_EQ(features_seen, (std::set<int>{0, 1, 2, 3}));  // the crosswalk at 95 m is gone
  // The 300 m edge keeps only its part within 90 m: |x| <= sqrt(90^2 - 6^2) ≈ 89.8 m, at most
  // 3 m apart → at least 2 * 89.8 / 3 points.
  EXPECT_GE(edge_points, static_cast<int>(2 * 89.8 / 3.0));
  // The 55 m lane thinned to 1.5 m steps: 37 points (x = 5, 6.5, ..., 59, and 60 at the end
  // in place of 59), in 2 chunks of at most 20.
  int lane_points = 0;
  for (const SamplePolyline& p : sample.polylines) {
    if (p.feature_index == 0) lane_points += static_cast<int>(p.points.size());
  }
  EXPECT_EQ(lane_points, 37);
  // The stop sign is one point with no direction.
  for (const SamplePolyline& p : sample.polylines) {
    if (p.feature_index != 3) continue;
    ASSERT_EQ(p.points.size(), 1u);
    EXPECT_NEAR(p.points[0][kMapX], 3.0, 1e-5);
    EXPECT_EQ(p.points[0][kMapDx], 0.0f);
    EXPECT_EQ(p.points[0][kMapDy], 0.0f);
    EXPECT_EQ(sample.polylines.front().feature_index, 3);  // nearest of all (4.2 m)
  }
  // The building's outline closes: its first and last point coincide.
  for (const SamplePolyline& p : sample.polylines) {
    if (p.feature_index != 2) continue;
    EXPECT_NEAR(p.points.front()[kMapX], p.points.back()[kMapX], 1e-5);
    EXPECT_NEAR(p.points.front()[kMapY], p.points.back()[kMapY], 1e-5);
  }

  FeatureOptions capped;
  capped.max_polylines = 2;
  const SceneSample few = MakeSceneSample(scene, obs, capped);
  ASSERT_EQ(few.polylines.size(), 2u);
  EXPECT_EQ(few.polylines[0].feature_index, sample.polylines[0].feature_index);
  EXPECT_EQ(few.polylines[1].closest_distance_m, sample.polylines[1].closest_distance_m);
}

// ---- Anchors.

TEST_F(ModelFeaturesTest, AnchorsInEgoFrameAndCapKeepsObservedAnchors) {
  SceneData data =
      MakeSceneData({MakeStaticTrack(1, AgentType::kPedestrian, MakeState(20, 0, 0, 0.6, 0.6)),
                     MakeStaticTrack(2, AgentType::kVehicle, MakeState(0, 12, 0.5))});
  data.tracks[0] = MakeStaticTrack(0, AgentType::kVehicle, MakeState(3, -2, 0.4));
  data.map_features.push_back(Feature(1, MapFeatureType::kStaticObstacle, Rectangle(9, -4, 12, 4)));
  const Scene scene(data);
  const Observation obs = Observe(scene, WideOpen(), 1);
  ASSERT_GT(obs.num_grid_anchors, 10);
  const SceneSample sample = MakeSceneSample(scene, obs);
  ASSERT_EQ(sample.anchors.size(), obs.anchors.size());
  for (std::size_t k = 0; k < obs.anchors.size(); ++k) {
    const Vec2 expected = sample.ToEgoFrame(obs.anchors[k].position);
    EXPECT_NEAR(sample.anchors[k].x, expected.x, 1e-4);
    EXPECT_NEAR(sample.anchors[k].y, expected.y, 1e-4);
    EXPECT_EQ(sample.anchors[k].is_grid, obs.anchors[k].kind == AnchorKind::kGrid);
    EXPECT_EQ(sample.AnchorOf(static_cast<int>(k)), static_cast<int>(k));
  }
  // The frame change by hand: ego at (3, -2) heading 0.4.
  const Vec2 p = obs.anchors.back().position - Vec2{3, -2};
  EXPECT_NEAR(sample.anchors.back().x, std::cos(0.4) * p.x + std::sin(0.4) * p.y, 1e-4);
  EXPECT_NEAR(sample.anchors.back().y, -std::sin(0.4) * p.x + std::cos(0.4) * p.y, 1e-4);

  FeatureOptions capped;
  capped.max_anchors = 5;
  const SceneSample few = MakeSceneSample(scene, obs, capped);
  ASSERT_EQ(few.anchors.size(), 5u);
  const std::size_t observed = obs.anchors.size() - obs.num_grid_anchors;
  for (std::size_t k = 0; k < few.anchors.size(); ++k) {
    EXPECT_EQ(few.anchors[k].is_grid, k >= observed) << k;
    if (k > 0) {
      EXPECT_LT(few.anchors[k - 1].observation_index, few.anchors[k].observation_index);
    }
  }
}

// ---- Ego-frame invariance.

/// Moves the whole scene by a rotation about the origin then a translation.
SceneData Transformed(const SceneData& in, double angle, const Vec2& shift) {
  const double c = std::cos(angle), s = std::sin(angle);
  auto point = [&](const Vec2& p) {
    return Vec2{c * p.x - s * p.y + shift.x, s * p.x + c * p.y + shift.y};
  };
  SceneData out = in;
  for (Track& t : out.tracks) {
    for (AgentState& st : t.states) {
      const Vec2 p = point({st.x, st.y});
      const double vx = c * st.vx - s * st.vy, vy = s * st.vx + c * st.vy;
      st.x = p.x;
      st.y = p.y;
      st.vx = vx;
      st.vy = vy;
      st.heading = WrapAngle(st.heading + angle);
    }
  }
  for (MapFeature& f : out.map_features) {
    for (Vec2& p : f.points) p = point(p);
  }
  return out;
}

SceneData BusyScene() {
  SceneData data =
      MakeSceneData({MovingTrack(1, AgentType::kVehicle, 14.3, 3.2, 0.1, 6.0),
                     MovingTrack(2, AgentType::kPedestrian, 9.1, -5.4, 1.2, 1.3, 0.6, 0.6),
                     MovingTrack(3, AgentType::kCyclist, -12.7, 2.9, -0.3, 4.2, 1.8, 0.7),
                     MovingTrack(4, AgentType::kVehicle, 26.9, -8.6, 2.4, 0.0, 8.0, 2.5),
                     MovingTrack(5, AgentType::kPedestrian, 33.1, -11.2, -2.0, 1.0, 0.6, 0.6),
                     MovingTrack(6, AgentType::kVehicle, 3.3, 17.6, -1.4, 3.0)});
  data.tracks[0] = MovingTrack(0, AgentType::kVehicle, 0.4, -0.7, 0.2, 7.0);
  std::vector<Vec2> lane;
  for (int k = 0; k < 90; ++k) lane.push_back({-33.3 + 1.0 * k, 1.7 + 0.01 * k});
  data.map_features.push_back(Feature(1, MapFeatureType::kLaneCenter, lane));
  data.map_features.push_back(Feature(2, MapFeatureType::kRoadEdge, {{-61.3, -4.1}, {72.9, -3.3}}));
  data.map_features.push_back(
      Feature(3, MapFeatureType::kStaticObstacle, Rectangle(18.2, 7.1, 29.6, 15.3)));
  data.map_features.push_back(
      Feature(4, MapFeatureType::kCrosswalk, Rectangle(40.1, -6.2, 43.7, 5.9)));
  data.map_features.push_back(Feature(5, MapFeatureType::kStopSign, {{37.3, -7.9}}));
  return data;
}

void ExpectSameSample(const SceneSample& a, const SceneSample& b, bool compare_grid) {
  ASSERT_EQ(a.agents.size(), b.agents.size());
  for (std::size_t i = 0; i < a.agents.size(); ++i) {
    EXPECT_EQ(a.agents[i].track_index, b.agents[i].track_index);
    EXPECT_EQ(a.agents[i].type, b.agents[i].type);
    for (int h = 0; h < kHistorySteps; ++h) {
      for (int f = 0; f < kAgentStepFeatures; ++f) {
        EXPECT_NEAR(a.agents[i].features[h][f], b.agents[i].features[h][f], 1e-4)
            << "agent " << i << " step " << h << " feature " << f;
      }
    }
  }
  ASSERT_EQ(a.polylines.size(), b.polylines.size());
  for (std::size_t p = 0; p < a.polylines.size(); ++p) {
    EXPECT_EQ(a.polylines[p].feature_index, b.polylines[p].feature_index);
    ASSERT_EQ(a.polylines[p].points.size(), b.polylines[p].points.size()) << p;
    for (std::size_t k = 0; k < a.polylines[p].points.size(); ++k) {
      for (int f = 0; f < kMapPointFeatures; ++f) {
        EXPECT_NEAR(a.polylines[p].points[k][f], b.polylines[p].points[k][f], 1e-4)
            << "polyline " << p << " point " << k << " feature " << f;
      }
    }
  }
  // Observed-agent anchors correspond one to one; the grid is axis-aligned in the scene frame,
  // so it is compared (as a set: each grid anchor has a partner within 1 mm) only for
  // quarter-turn rotations.
  auto observed_count = [](const SceneSample& s) {
    return std::count_if(s.anchors.begin(), s.anchors.end(),
                         [](const SampleAnchor& x) { return !x.is_grid; });
  };
  ASSERT_EQ(observed_count(a), observed_count(b));
  if (compare_grid) {
    ASSERT_EQ(a.anchors.size(), b.anchors.size());
  }
  for (std::size_t k = 0; k < a.anchors.size(); ++k) {
    if (!compare_grid && a.anchors[k].is_grid) continue;
    ASSERT_EQ(a.anchors[k].is_grid, b.anchors[k].is_grid);
    if (a.anchors[k].is_grid) {
      if (!compare_grid) continue;
      double nearest = 1e9;
      for (const SampleAnchor& other : b.anchors) {
        if (other.is_grid) {
          nearest = std::min<double>(
              nearest, std::hypot(other.x - a.anchors[k].x, other.y - a.anchors[k].y));
        }
      }
      EXPECT_LT(nearest, 1e-3) << "grid anchor " << k;
      continue;
    }
    EXPECT_NEAR(a.anchors[k].x, b.anchors[k].x, 1e-4);
    EXPECT_NEAR(a.anchors[k].y, b.anchors[k].y, 1e-4);
  }
}

TEST_F(ModelFeaturesTest, EgoFrameMakesTheSampleInvariantToMovingTheWholeScene) {
  const SceneData base = BusyScene();
  ObservationOptions options;
  options.occlusion_level = 1.0;
  options.max_grid_anchors = 100000;  // no subsampling: the grid order changes under rotation
  const Scene scene(base);
  const Observation obs = Observe(scene, options, 11);
  const SceneSample reference = MakeSceneSample(scene, obs);
  ASSERT_GE(reference.agents.size(), 4u);
  ASSERT_GE(reference.polylines.size(), 5u);
  ASSERT_GT(obs.num_grid_anchors, 0);
  const SampleTargets reference_targets = MakeSampleTargets(scene, obs, reference);
  for (const auto& [angle, compare_grid] :
       std::vector<std::pair<double, bool>>{{0.7, false}, {-2.3, false}, {M_PI / 2, true}}) {
    const Scene moved(Transformed(base, angle, {123.4, -56.7}));
    const Observation moved_obs = Observe(moved, options, 11);
    const SceneSample sample = MakeSceneSample(moved, moved_obs);
    SCOPED_TRACE(angle);
    ExpectSameSample(reference, sample, compare_grid);
    const SampleTargets targets = MakeSampleTargets(moved, moved_obs, sample);
    ASSERT_EQ(targets.agents.size(), reference_targets.agents.size());
    for (std::size_t g = 0; g < targets.agents.size(); ++g) {
      EXPECT_NEAR(targets.agents[g].position.x, reference_targets.agents[g].position.x, 1e-4);
      EXPECT_NEAR(targets.agents[g].position.y, reference_targets.agents[g].position.y, 1e-4);
      EXPECT_NEAR(targets.agents[g].heading, reference_targets.agents[g].heading, 1e-6);
      EXPECT_NEAR(targets.agents[g].future[20].x, reference_targets.agents[g].future[20].x, 1e-4);
    }
  }
}

TEST_F(ModelFeaturesTest, SceneFrameIsTheInverseOfTheEgoFrame) {
  SceneSample sample;
  sample.ego_position = {12.5, -3.25};
  sample.ego_heading = 2.9;
  const EgoToScene frame = sample.SceneFrame();
  for (const Vec2 p : {Vec2{0.0, 0.0}, Vec2{40.0, -7.5}, Vec2{-3.0, 18.0}}) {
    const Vec2 back = frame.Point(sample.ToEgoFrame(p));
    EXPECT_NEAR(back.x, p.x, 1e-12);
    EXPECT_NEAR(back.y, p.y, 1e-12);
  }
  // The ego frame's origin and +x axis land on the ego's pose.
  EXPECT_NEAR(frame.Point({0.0, 0.0}).x, 12.5, 1e-12);
  const Vec2 ahead = frame.Point({1.0, 0.0});
  EXPECT_NEAR(std::atan2(ahead.y + 3.25, ahead.x - 12.5), 2.9, 1e-12);
  // Headings add the ego's and wrap: 2.9 + 0.5 leaves (−π, π].
  EXPECT_NEAR(frame.Heading(0.5), 2.9 + 0.5 - 2.0 * M_PI, 1e-12);
  EXPECT_NEAR(frame.Heading(0.0), 2.9, 1e-12);
}

// ---- Targets.

TEST_F(ModelFeaturesTest, TargetsSplitHiddenAndObservedWithTheirLabelAnchors) {
  // Ego at (3, -2) heading 0.4. Behind the building: a walking pedestrian (hidden). To the
  // left: a car driving along +x (observed). Far away: a car beyond sensor range (no label).
  SceneData data =
      MakeSceneData({MovingTrack(1, AgentType::kPedestrian, 20, 3, M_PI / 2, 1.5, 0.6, 0.6),
                     MovingTrack(2, AgentType::kVehicle, 0, 14, 0.0, 8.0),
                     MakeStaticTrack(3, AgentType::kVehicle, MakeState(200, 0))});
  data.tracks[0] = MakeStaticTrack(0, AgentType::kVehicle, MakeState(3, -2, 0.4));
  data.map_features.push_back(
      Feature(1, MapFeatureType::kStaticObstacle, Rectangle(10, -2, 13, 10)));
  const Scene scene(data);
  const Observation obs = Observe(scene, WideOpen(), 5);
  ASSERT_EQ(obs.hidden_agents.size(), 1u);
  ASSERT_EQ(obs.observed_agents, std::vector<int>{2});
  const SceneSample sample = MakeSceneSample(scene, obs);
  const SampleTargets targets = MakeSampleTargets(scene, obs, sample);
  ASSERT_EQ(targets.agents.size(), 2u);

  const TargetAgent& hidden = targets.agents[0];
  EXPECT_TRUE(hidden.hidden);
  EXPECT_EQ(hidden.track_index, 1);
  EXPECT_EQ(hidden.class_index, 1);
  EXPECT_EQ(hidden.label_anchor, sample.AnchorOf(obs.hidden_agents[0].label_anchor));
  ASSERT_GE(hidden.label_anchor, 0);
  EXPECT_TRUE(sample.anchors[hidden.label_anchor].is_grid);
  // Position and future in the ego frame, by hand: p' = R(-0.4) (p - (3, -2)).
  auto ego_frame = [](double x, double y) {
    const double dx = x - 3, dy = y + 2;
    return Vec2{std::cos(0.4) * dx + std::sin(0.4) * dy, -std::sin(0.4) * dx + std::cos(0.4) * dy};
  };
  EXPECT_NEAR(hidden.position.x, ego_frame(20, 3).x, 1e-9);
  EXPECT_NEAR(hidden.position.y, ego_frame(20, 3).y, 1e-9);
  EXPECT_NEAR(hidden.heading, M_PI / 2 - 0.4, 1e-9);
  for (int t = 0; t < kFutureSteps; ++t) {
    const double y = 3 + 1.5 * (t + 1) * kWomdStepSeconds;
    EXPECT_TRUE(hidden.future_valid[t]);
    EXPECT_NEAR(hidden.future[t].x, ego_frame(20, y).x, 1e-9) << t;
    EXPECT_NEAR(hidden.future[t].y, ego_frame(20, y).y, 1e-9) << t;
  }

  const TargetAgent& observed = targets.agents[1];
  EXPECT_FALSE(observed.hidden);
  EXPECT_EQ(observed.track_index, 2);
  EXPECT_EQ(observed.class_index, 0);
  ASSERT_GE(observed.label_anchor, 0);
  EXPECT_FALSE(sample.anchors[observed.label_anchor].is_grid);
  EXPECT_EQ(sample.anchors[observed.label_anchor].track_index, 2);
  EXPECT_NEAR(sample.anchors[observed.label_anchor].x, observed.position.x, 1e-4);

  // With the anchors capped, the hidden agent's label is the nearest grid anchor kept.
  FeatureOptions capped;
  capped.max_anchors = 4;
  const SceneSample few = MakeSceneSample(scene, obs, capped);
  const SampleTargets few_targets = MakeSampleTargets(scene, obs, few);
  const int label = few_targets.agents[0].label_anchor;
  ASSERT_GE(label, 0);
  ASSERT_TRUE(few.anchors[label].is_grid);
  for (const SampleAnchor& a : few.anchors) {
    if (!a.is_grid) continue;
    EXPECT_LE(std::hypot(few.anchors[label].x - hidden.position.x,
                         few.anchors[label].y - hidden.position.y),
              std::hypot(a.x - hidden.position.x, a.y - hidden.position.y) + 1e-4);
  }

  // Collated: the same labels.
  const TargetBatch batch = CollateTargets({targets});
  EXPECT_EQ(batch.gt_label_anchor[0][0].item<std::int64_t>(), hidden.label_anchor);
  EXPECT_EQ(batch.gt_label_anchor[0][1].item<std::int64_t>(), observed.label_anchor);
  EXPECT_TRUE(batch.gt_hidden[0][0].item<bool>());
  EXPECT_FALSE(batch.gt_hidden[0][1].item<bool>());
  EXPECT_NEAR(batch.gt_future[0][0][39][1].item<float>(), hidden.future[39].y, 1e-4);
}

TEST_F(ModelFeaturesTest, FutureValidityFollowsTheTrackAndEndsWithTheScene) {
  // 30 steps: steps 11..29 exist (19 future steps); the car is untracked at step 15.
  Track car = MovingTrack(1, AgentType::kVehicle, 10, 0, 0.0, 5.0, 4.5, 1.9, 30);
  car.states[15].valid = false;
  const Scene scene(MakeSceneData({car}, 30));
  const Observation obs = Observe(scene, WideOpen(), 1);
  const SceneSample sample = MakeSceneSample(scene, obs);
  const SampleTargets targets = MakeSampleTargets(scene, obs, sample);
  ASSERT_EQ(targets.agents.size(), 1u);
  const TargetAgent& t = targets.agents[0];
  for (int k = 0; k < kFutureSteps; ++k) {
    const int step = 11 + k;
    EXPECT_EQ(t.future_valid[k], step < 30 && step != 15) << k;
    if (t.future_valid[k]) {
      EXPECT_NEAR(t.future[k].x, 10 + 0.5 * (k + 1), 1e-9);
    }
  }
  const TargetBatch batch = CollateTargets({targets});
  EXPECT_EQ(batch.gt_future_valid.sum().item<std::int64_t>(), 18);
  EXPECT_EQ(batch.gt_future[0][0][4].abs().sum().item<float>(), 0.0f);  // step 15: zeros
}

// ---- Collation.

TEST_F(ModelFeaturesTest, CollatePadsToTheLargestSampleWithMasksAndZeros) {
  SceneData big_data = BusyScene();
  const Scene big(big_data);
  const Scene small(
      MakeSceneData({MakeStaticTrack(1, AgentType::kPedestrian, MakeState(6, 1, 0, 0.6, 0.6))}));
  const Observation big_obs = Observe(big, WideOpen(), 4);
  const Observation small_obs = Observe(small, WideOpen(), 4);
  const SceneSample a = MakeSceneSample(big, big_obs);
  const SceneSample b = MakeSceneSample(small, small_obs);
  ASSERT_TRUE(b.polylines.empty());
  const SceneBatch batch = CollateScenes({a, b});
  const std::int64_t A = static_cast<std::int64_t>(a.agents.size());
  std::int64_t L = 0;
  for (const auto& p : a.polylines) L = std::max<std::int64_t>(L, p.points.size());
  EXPECT_EQ(batch.batch_size(), 2);
  EXPECT_EQ(batch.agent_features.sizes(),
            (std::vector<std::int64_t>{2, A, kHistorySteps, kAgentStepFeatures}));
  EXPECT_EQ(batch.map_features.sizes(),
            (std::vector<std::int64_t>{2, static_cast<std::int64_t>(a.polylines.size()), L,
                                       kMapPointFeatures}));
  EXPECT_EQ(batch.anchors.size(1),
            static_cast<std::int64_t>(std::max(a.anchors.size(), b.anchors.size())));
  EXPECT_EQ(batch.agent_features.dtype(), torch::kFloat32);
  EXPECT_EQ(batch.agent_type.dtype(), torch::kInt64);
  EXPECT_EQ(batch.agent_mask.dtype(), torch::kBool);
  EXPECT_EQ(batch.agent_mask[0].sum().item<std::int64_t>(), A);
  EXPECT_EQ(batch.agent_mask[1].sum().item<std::int64_t>(), 2);
  EXPECT_EQ(batch.agent_features[1].narrow(0, 2, A - 2).abs().sum().item<float>(), 0.0f);
  EXPECT_EQ(batch.agent_type[1][1].item<std::int64_t>(), 1);
  EXPECT_FALSE(batch.map_mask[1].any().item<bool>());
  EXPECT_EQ(batch.map_features[1].abs().sum().item<float>(), 0.0f);
  EXPECT_EQ(batch.anchor_mask[1].sum().item<std::int64_t>(),
            static_cast<std::int64_t>(b.anchors.size()));
  // Values land where they belong.
  EXPECT_EQ(batch.agent_features[0][1][10][kAgentX].item<float>(),
            a.agents[1].features[10][kAgentX]);
  for (std::size_t p = 0; p < a.polylines.size(); ++p) {
    const std::int64_t n = static_cast<std::int64_t>(a.polylines[p].points.size());
    EXPECT_EQ(batch.map_point_mask[0][p].sum().item<std::int64_t>(), n);
    EXPECT_EQ(batch.map_features[0][p][n - 1][kMapY].item<float>(),
              a.polylines[p].points[n - 1][kMapY]);
    if (n < L) {
      EXPECT_EQ(batch.map_features[0][p].narrow(0, n, L - n).abs().sum().item<float>(), 0.0f);
    }
  }
  for (std::size_t k = 0; k < a.anchors.size(); ++k) {
    EXPECT_EQ(batch.anchor_is_grid[0][k].item<bool>(), a.anchors[k].is_grid);
  }

  const SampleTargets ta = MakeSampleTargets(big, big_obs, a);
  const SampleTargets tb;  // nothing to label
  const TargetBatch targets = CollateTargets({ta, tb});
  const std::int64_t G = std::max<std::int64_t>(1, ta.agents.size());
  EXPECT_EQ(targets.gt_position.sizes(), (std::vector<std::int64_t>{2, G, 2}));
  EXPECT_EQ(targets.gt_future.sizes(), (std::vector<std::int64_t>{2, G, kFutureSteps, 2}));
  EXPECT_FALSE(targets.gt_mask[1].any().item<bool>());
  EXPECT_TRUE((targets.gt_label_anchor[1] == -1).all().item<bool>());
  EXPECT_EQ(targets.gt_mask[0].sum().item<std::int64_t>(),
            static_cast<std::int64_t>(ta.agents.size()));
  EXPECT_EQ(targets.gt_position[1].abs().sum().item<float>(), 0.0f);

  // Every size is at least 1, so a batch of empty samples still has tensors to index.
  const SceneBatch empty = CollateScenes({b});
  EXPECT_EQ(empty.map_features.size(1), 1);
  EXPECT_EQ(empty.map_features.size(2), 1);
  EXPECT_THROW(CollateScenes({}), std::invalid_argument);
  EXPECT_THROW(CollateTargets({}), std::invalid_argument);
}

TEST_F(ModelFeaturesTest, BadInputIsRejectedWithTheFieldNamed) {
  const Scene scene(MakeSceneData({}));
  const Observation obs = Observe(scene, WideOpen(), 1);
  FeatureOptions bad;
  bad.max_points_per_polyline = 1;
  try {
    MakeSceneSample(scene, obs, bad);
    FAIL() << "no throw";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("max_points_per_polyline = 1"), std::string::npos)
        << e.what();
  }
  bad = FeatureOptions{};
  bad.max_point_spacing_m = 2.0;
  EXPECT_THROW(ValidateFeatureOptions(bad), std::invalid_argument);
  bad = FeatureOptions{};
  bad.max_agents = 0;
  EXPECT_THROW(ValidateFeatureOptions(bad), std::invalid_argument);
  // An observation of another scene.
  const Scene other(MakeSceneData({MakeStaticTrack(1, AgentType::kVehicle, MakeState(5, 5))}));
  try {
    MakeSceneSample(other, obs);
    FAIL() << "no throw";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("observed tracks"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace occplan::model
