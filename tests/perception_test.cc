// Tests of the observation model: known geometric answers for occlusion by agents and
// buildings, the range rule, the history window, the occluder draw (focal occluder, level,
// monotonicity, determinism), anchors and labels, options validation and YAML.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

#include "occplan/perception/observation.h"
#include "test_utils.h"

namespace occplan {
namespace {

using testing::MakeSceneData;
using testing::MakeState;
using testing::MakeStaticTrack;

Track Static(std::int64_t id, double x, double y, double heading = 0.0, double length = 4.5,
             double width = 1.9) {
  return MakeStaticTrack(id, AgentType::kVehicle, MakeState(x, y, heading, length, width));
}

MapFeature Building(std::int64_t id, std::vector<Vec2> points) {
  MapFeature f;
  f.id = id;
  f.type = MapFeatureType::kStaticObstacle;
  f.points = std::move(points);
  return f;
}

ObservationOptions Level(double level) {
  ObservationOptions o;
  o.occlusion_level = level;
  return o;
}

bool Contains(const std::vector<int>& v, int x) {
  return std::find(v.begin(), v.end(), x) != v.end();
}

bool IsHidden(const Observation& obs, int track) {
  for (const HiddenAgent& h : obs.hidden_agents)
    if (h.track_index == track) return true;
  return false;
}

/// A scene with many agents scattered around the ego, and two buildings (one concave).
Scene RandomScene(std::uint64_t seed, int num_agents) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> coordinate(-45.0, 45.0), heading(-M_PI, M_PI),
      length(0.6, 6.0), width(0.6, 2.4), speed(-3.0, 3.0);
  std::vector<Track> others;
  for (int i = 0; i < num_agents; ++i) {
    double x = 0, y = 0;
    do {
      x = coordinate(rng);
      y = coordinate(rng);
    } while (std::hypot(x, y) < 6.0);
    const double vx = speed(rng), vy = speed(rng);
    Track t;
    t.id = i + 1;
    t.type = AgentType::kVehicle;
    const double h = heading(rng), l = length(rng), w = width(rng);
    for (int s = 0; s < kWomdNumSteps; ++s) {
      const double dt = (s - kWomdCurrentIndex) * kWomdStepSeconds;
      t.states.push_back(MakeState(x + vx * dt, y + vy * dt, h, l, w, vx, vy));
    }
    others.push_back(t);
  }
  SceneData data = MakeSceneData(others);
  data.map_features.push_back(Building(100, {{20, 20}, {30, 20}, {30, 30}, {20, 30}}));
  data.map_features.push_back(  // an L shape whose notch faces the ego
      Building(101, {{-30, 10}, {-20, 10}, {-20, 14}, {-26, 14}, {-26, 24}, {-30, 24}}));
  return Scene(std::move(data));
}

// ---------------------------------------------------------------- known answers

TEST(ObserveTest, AgentStraightBehindABoxIsHiddenAtLevelOne) {
  const Scene scene(MakeSceneData({Static(1, 10, 0), Static(2, 20, 0), Static(3, 20, 8)}));
  const Observation obs = Observe(scene, Level(1.0), 7);
  EXPECT_TRUE(obs.visible[1].back());   // the box itself
  EXPECT_FALSE(obs.visible[2].back());  // straight behind it
  EXPECT_TRUE(obs.visible[3].back());   // beside: the ray passes x = 10 at y = 4
  EXPECT_TRUE(IsHidden(obs, 2));
  EXPECT_FALSE(IsHidden(obs, 3));
  EXPECT_EQ(obs.observed_agents, (std::vector<int>{1, 3}));
}

TEST(ObserveTest, FocalOccluderHidesAtLevelZero) {
  const Scene scene(MakeSceneData({Static(1, 10, 0), Static(2, 20, 0), Static(3, 20, 8)}));
  ObservationOptions options = Level(0.0);
  options.focal_occluder_radius_m = 15.0;  // only the box at x = 10 is a candidate
  for (std::uint64_t seed : {0, 1, 2, 3}) {
    const Observation obs = Observe(scene, options, seed);
    EXPECT_EQ(obs.focal_occluder, 1);
    EXPECT_EQ(obs.occluding_tracks, std::vector<int>{1});
    EXPECT_FALSE(obs.visible[2].back());
    EXPECT_TRUE(obs.visible[3].back());
  }
}

TEST(ObserveTest, AtLevelZeroOnlyTheFocalOccluderOccludes) {
  // Two candidate boxes at 10 m (ahead and to the left), each with an agent 10 m behind it.
  const Scene scene(MakeSceneData(
      {Static(1, 10, 0), Static(2, 20, 0), Static(3, 0, 10, M_PI_2), Static(4, 0, 20, M_PI_2)}));
  ObservationOptions options = Level(0.0);
  options.focal_occluder_radius_m = 12.0;
  std::set<int> focals;
  for (std::uint64_t seed = 0; seed < 20; ++seed) {
    const Observation obs = Observe(scene, options, seed);
    ASSERT_TRUE(obs.focal_occluder == 1 || obs.focal_occluder == 3);
    focals.insert(obs.focal_occluder);
    EXPECT_EQ(obs.occluding_tracks, std::vector<int>{obs.focal_occluder});
    const bool first_is_focal = obs.focal_occluder == 1;
    EXPECT_EQ(!obs.visible[2].back(), first_is_focal);
    EXPECT_EQ(!obs.visible[4].back(), !first_is_focal);
  }
  EXPECT_EQ(focals.size(), 2u);  // both candidates hide someone: both get drawn
}

TEST(ObserveTest, FocalOccluderPrefersCandidatesThatHideSomeone) {
  // Box 1 hides agent 2; box 3 hides nobody. P(focal = 1) = 0.5 + 0.5 / 2 = 0.75.
  const Scene scene(MakeSceneData({Static(1, 10, 0), Static(2, 20, 0), Static(3, 0, -10)}));
  ObservationOptions options = Level(0.0);
  options.focal_occluder_radius_m = 12.0;
  const int draws = 400;
  int hiding = 0;
  for (int seed = 0; seed < draws; ++seed) {
    const int focal = Observe(scene, options, seed).focal_occluder;
    ASSERT_TRUE(focal == 1 || focal == 3);
    hiding += focal == 1;
  }
  // 0.1 is more than four standard deviations of the fraction at 400 draws.
  EXPECT_NEAR(static_cast<double>(hiding) / draws, 0.75, 0.1);
}

TEST(ObserveTest, NoFocalOccluderWithoutCandidates) {
  const Scene scene(MakeSceneData({Static(1, 40, 0)}));
  const Observation obs = Observe(scene, Level(0.0), 3);
  EXPECT_EQ(obs.focal_occluder, -1);
  EXPECT_TRUE(obs.occluding_tracks.empty());
  EXPECT_EQ(obs.observed_agents, std::vector<int>{1});
}

TEST(ObserveTest, AgentAtExactlyTheRangeIsObservedJustBeyondIsNot) {
  const Scene scene(MakeSceneData({Static(1, 50, 0), Static(2, 0, -50.01)}));
  const Observation obs = Observe(scene, Level(1.0), 0);
  EXPECT_TRUE(obs.visible[1].back());
  EXPECT_FALSE(obs.visible[2].back());
  EXPECT_EQ(obs.observed_agents, std::vector<int>{1});
  EXPECT_TRUE(obs.hidden_agents.empty());  // out of range is not hidden
}

TEST(ObserveTest, BuildingHidesWhatIsBehindItAtEveryLevel) {
  SceneData data = MakeSceneData({Static(1, 20, 0), Static(2, 20, 10)});
  data.map_features.push_back(Building(7, {{10, -3}, {14, -3}, {14, 3}, {10, 3}}));
  const Scene scene(std::move(data));
  for (double level : {0.0, 0.5, 1.0}) {
    const Observation obs = Observe(scene, Level(level), 11);
    EXPECT_FALSE(obs.visible[1].back()) << level;
    EXPECT_TRUE(obs.visible[2].back()) << level;
    ASSERT_EQ(obs.current_occluder_polygons.size(), 1u);
    bool building_shadow = false;
    for (const Shadow& s : obs.current_shadows) building_shadow |= s.occluder_feature == 0;
    EXPECT_TRUE(building_shadow);
  }
  ObservationOptions off = Level(1.0);
  off.static_obstacles_occlude = false;
  EXPECT_TRUE(Observe(scene, off, 11).visible[1].back());
}

TEST(ObserveTest, PointsInsideAnOccluderAreOccluded) {
  const Scene scene(MakeSceneData({Static(1, 10, 0)}));
  const Observation obs = Observe(scene, Level(1.0), 0);
  EXPECT_TRUE(obs.IsOccludedNow({10, 0}));    // inside the box
  EXPECT_FALSE(obs.IsOccludedNow({7.7, 0}));  // in front of it
  EXPECT_TRUE(obs.IsOccludedNow({40, 0}));    // behind it
  EXPECT_FALSE(obs.IsOccludedNow({60, 0}));   // behind it but beyond the range
  // The silhouette corners are the near ones, (7.75, +-0.95): bearing atan(0.95 / 7.75).
  const double edge = std::atan2(0.95, 7.75);
  EXPECT_TRUE(obs.IsOccludedNow({40 * std::cos(edge - 1e-6), 40 * std::sin(edge - 1e-6)}));
  EXPECT_FALSE(obs.IsOccludedNow({40 * std::cos(edge + 1e-6), 40 * std::sin(edge + 1e-6)}));
}

TEST(ObserveTest, HistoryKeepsStatesSeenBeforeTheAgentWentBehindTheBox) {
  // Agent 2 walks from (20, 10) down to (20, 0) over the 11 history steps. The segment to
  // (20, y) passes the box's near face x = 7.75 at y * 7.75 / 20, inside |y| <= 0.95 once
  // y <= 2.45: steps 8, 9, 10 are hidden, steps 0..7 seen.
  Track walker;
  walker.id = 2;
  walker.type = AgentType::kPedestrian;
  for (int s = 0; s < kWomdNumSteps; ++s) {
    walker.states.push_back(MakeState(20, std::max(0.0, 10.0 - s), -M_PI_2, 0.5, 0.5));
  }
  const Scene scene(MakeSceneData({Static(1, 10, 0), walker}));
  const Observation obs = Observe(scene, Level(1.0), 0);
  ASSERT_EQ(obs.first_step, 0);
  ASSERT_EQ(obs.observed_tracks[2].states.size(), 11u);
  for (int h = 0; h <= 7; ++h) {
    EXPECT_TRUE(obs.observed_tracks[2].states[h].valid) << h;
    EXPECT_EQ(obs.observed_tracks[2].states[h], walker.states[h]) << h;
  }
  for (int h = 8; h <= 10; ++h) {
    EXPECT_FALSE(obs.observed_tracks[2].states[h].valid) << h;
    EXPECT_EQ(obs.observed_tracks[2].states[h].y, 0.0) << "hidden states must carry nothing";
  }
  EXPECT_TRUE(IsHidden(obs, 2));
  EXPECT_EQ(obs.observed_tracks[2].id, 2);
  EXPECT_EQ(obs.observed_tracks[2].type, AgentType::kPedestrian);
}

TEST(ObserveTest, HistoryWindowIsClippedAtStepZero) {
  const Scene scene(MakeSceneData({Static(1, 10, 0)}));
  ObservationOptions options;
  options.history_steps = 30;
  Observation obs = Observe(scene, options, 0);
  EXPECT_EQ(obs.first_step, 0);
  EXPECT_EQ(obs.current_step, 10);
  EXPECT_EQ(obs.sensor_positions.size(), 11u);
  options.history_steps = 3;
  obs = Observe(scene, options, 0);
  EXPECT_EQ(obs.first_step, 8);
  EXPECT_EQ(obs.visible[1].size(), 3u);
  EXPECT_EQ(obs.observed_tracks[1].states.size(), 3u);
}

TEST(ObserveTest, SensorSitsAheadOfTheEgoCentreByTheOffset) {
  SceneData data = MakeSceneData({});
  for (AgentState& s : data.tracks[0].states) s = MakeState(5, 5, M_PI_2);
  ObservationOptions options;
  options.sensor_forward_offset_m = 2.0;
  const Observation obs = Observe(Scene(std::move(data)), options, 0);
  for (const Vec2& p : obs.sensor_positions) {
    EXPECT_NEAR(p.x, 5.0, 1e-12);
    EXPECT_NEAR(p.y, 7.0, 1e-12);
  }
}

TEST(ObserveTest, EgoIsNeverAnOccluderAndAlwaysObserved) {
  const Scene scene = RandomScene(5, 60);
  const Observation obs = Observe(scene, Level(1.0), 1);
  EXPECT_FALSE(Contains(obs.occluding_tracks, scene.sdc_index()));
  EXPECT_FALSE(Contains(obs.observed_agents, scene.sdc_index()));
  EXPECT_NE(obs.focal_occluder, scene.sdc_index());
  for (std::uint8_t v : obs.visible[scene.sdc_index()]) EXPECT_TRUE(v);
  EXPECT_EQ(obs.observed_tracks[0].states.back(), scene.ego().states[scene.current_index()]);
}

/// Checks that the shadow polygons are CCW and that a random point within range lies in one
/// exactly when IsOccludedNow says so (points within 1e-6 m of a shadow edge are skipped).
void ExpectShadowsMatchOcclusion(const Observation& obs, std::uint64_t seed) {
  ASSERT_FALSE(obs.current_shadows.empty());
  for (const Shadow& s : obs.current_shadows) EXPECT_GT(SignedArea(s.polygon), 0.0);
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> offset(-obs.sensor_range_m, obs.sensor_range_m);
  int occluded = 0;
  for (int k = 0; k < 4000; ++k) {
    const Vec2 p = obs.current_sensor_position + Vec2{offset(rng), offset(rng)};
    if (Distance(p, obs.current_sensor_position) > obs.sensor_range_m) continue;
    bool in_shadow = false, near_edge = false;
    for (const Shadow& s : obs.current_shadows) {
      in_shadow |= PointInPolygon(p, s.polygon);
      std::vector<Vec2> closed = s.polygon;
      closed.push_back(closed.front());
      near_edge |= PointPolylineDistance(p, closed) < 1e-6;
    }
    if (near_edge) continue;
    EXPECT_EQ(in_shadow, obs.IsOccludedNow(p)) << p.x << ", " << p.y;
    occluded += in_shadow;
  }
  EXPECT_GT(occluded, 0);
}

TEST(ObserveTest, ShadowPolygonsAreCcwAndCoverExactlyTheOccludedPoints) {
  const Scene scene = RandomScene(9, 40);
  ExpectShadowsMatchOcclusion(Observe(scene, Level(1.0), 2), 4);
  ExpectShadowsMatchOcclusion(Observe(scene, Level(0.0), 2), 5);
}

TEST(ObserveTest, OccludersStraddlingTheBackwardBearingWork) {
  // Bearings jump from +pi to -pi along the -x axis; these shapes straddle it.
  SceneData data = MakeSceneData({Static(1, -10, 0), Static(2, -20, 0), Static(3, -20, 8),
                                  Static(4, 3, 30), Static(5, 3, 40)});
  data.map_features.push_back(Building(7, {{-40, -6}, {-34, -6}, {-34, 6}, {-40, 6}}));
  data.map_features.push_back(Building(8, {{-5, 20}, {5, 20}, {5, 25}, {-5, 25}}));
  const Scene scene(std::move(data));
  const Observation obs = Observe(scene, Level(1.0), 0);
  EXPECT_FALSE(obs.visible[2].back());
  EXPECT_TRUE(obs.visible[3].back());
  EXPECT_FALSE(obs.visible[4].back());  // behind building 8
  EXPECT_TRUE(obs.IsOccludedNow({-45, 0.1}));
  EXPECT_TRUE(obs.IsOccludedNow({-45, -0.1}));
  EXPECT_TRUE(obs.IsOccludedNow({-36, 5.9}));   // inside building 7
  EXPECT_FALSE(obs.IsOccludedNow({-33, 5.9}));  // in front of it
  ExpectShadowsMatchOcclusion(obs, 6);
  // Seen from close by, a box spans a wide bearing interval.
  const Scene close(MakeSceneData({Static(1, 2.5, 2.5, 0.3, 2.0, 2.0), Static(2, 20, 20)}));
  const Observation near = Observe(close, Level(1.0), 0);
  EXPECT_FALSE(near.visible[2].back());
  ExpectShadowsMatchOcclusion(near, 7);
}

// ---------------------------------------------------------------- anchors and labels

TEST(ObserveTest, GridAnchorsAreOccludedPointsOfTheSensorAlignedGrid) {
  const Scene scene = RandomScene(3, 30);
  ObservationOptions options = Level(1.0);
  options.max_grid_anchors = 1000000;
  // Every occluded point, buildings' interiors included (their exclusion is tested below).
  options.anchors_inside_static_obstacles = true;
  const Observation obs = Observe(scene, options, 0);
  ASSERT_GT(obs.num_grid_anchors, 0);
  const Vec2 sensor = obs.current_sensor_position;
  const std::size_t first_grid = obs.anchors.size() - obs.num_grid_anchors;
  std::set<std::pair<long, long>> cells;
  for (std::size_t k = first_grid; k < obs.anchors.size(); ++k) {
    const Anchor& a = obs.anchors[k];
    EXPECT_EQ(a.kind, AnchorKind::kGrid);
    EXPECT_LE(Distance(a.position, sensor), options.sensor_range_m);
    EXPECT_TRUE(obs.IsOccludedNow(a.position));
    const double i = (a.position.x - sensor.x) / 1.5, j = (a.position.y - sensor.y) / 1.5;
    EXPECT_NEAR(i, std::round(i), 1e-9);
    EXPECT_NEAR(j, std::round(j), 1e-9);
    cells.insert({std::lround(i), std::lround(j)});
  }
  // Nearest neighbours are exactly one spacing apart.
  int neighbours = 0;
  for (std::size_t k = first_grid + 1; k < obs.anchors.size(); ++k) {
    const double d = Distance(obs.anchors[k].position, obs.anchors[k - 1].position);
    if (std::abs(d - 1.5) < 1e-9) ++neighbours;
    EXPECT_GE(d, 1.5 - 1e-9);
  }
  EXPECT_GT(neighbours, 0);
  // Complete: every occluded grid point within range is an anchor (uncapped here).
  int expected = 0;
  for (int j = -40; j <= 40; ++j) {
    for (int i = -40; i <= 40; ++i) {
      const Vec2 p{sensor.x + i * 1.5, sensor.y + j * 1.5};
      if (Distance(p, sensor) <= options.sensor_range_m && obs.IsOccludedNow(p)) {
        ++expected;
        EXPECT_TRUE(cells.count({i, j})) << i << ", " << j;
      }
    }
  }
  EXPECT_EQ(obs.num_grid_anchors, expected);
}

TEST(ObserveTest, NoGridAnchorInsideAStaticObstacleWhenAsked) {
  // A building ahead and an L-shaped one to the side; the open ground behind them stays anchored.
  SceneData data = MakeSceneData({Static(1, 10, 0), Static(2, 30, 5)});
  const std::vector<Vec2> block = {{20, -6}, {28, -6}, {28, 6}, {20, 6}};
  const std::vector<Vec2> ell = {{-30, 10}, {-20, 10}, {-20, 14}, {-26, 14}, {-26, 24}, {-30, 24}};
  data.map_features.push_back(Building(7, block));
  data.map_features.push_back(Building(8, ell));
  const Scene scene(std::move(data));
  ObservationOptions with = Level(1.0);
  with.max_grid_anchors = 1000000;
  with.anchors_inside_static_obstacles = true;
  ObservationOptions without = with;
  without.anchors_inside_static_obstacles = false;
  const Observation all = Observe(scene, with, 3);
  const Observation open = Observe(scene, without, 3);
  auto grid_of = [](const Observation& obs) {
    return std::vector<Anchor>(obs.anchors.end() - obs.num_grid_anchors, obs.anchors.end());
  };
  // Uncapped, the open set is exactly the full set less the points inside either building.
  std::vector<Vec2> expected;
  int inside = 0;
  for (const Anchor& a : grid_of(all)) {
    if (PointInPolygon(a.position, block) || PointInPolygon(a.position, ell)) {
      ++inside;
    } else {
      expected.push_back(a.position);
    }
  }
  ASSERT_GT(inside, 20);  // the 8 m x 12 m block alone holds ~40 grid points
  const std::vector<Anchor> open_grid = grid_of(open);
  ASSERT_EQ(open_grid.size(), expected.size());
  for (std::size_t k = 0; k < expected.size(); ++k) {
    EXPECT_EQ(open_grid[k].position.x, expected[k].x) << k;
    EXPECT_EQ(open_grid[k].position.y, expected[k].y) << k;
  }
  // Observed-agent anchors, visibility and labels' hidden agents are untouched.
  EXPECT_EQ(open.anchors.size() - open.num_grid_anchors, all.anchors.size() - all.num_grid_anchors);
  EXPECT_EQ(open.visible, all.visible);
  ASSERT_EQ(open.hidden_agents.size(), all.hidden_agents.size());
  // Capped below the open count, the cap is filled from open ground only.
  without.max_grid_anchors = 100;
  const Observation capped = Observe(scene, without, 3);
  EXPECT_EQ(capped.num_grid_anchors, 100);
  for (const Anchor& a : grid_of(capped)) {
    EXPECT_FALSE(PointInPolygon(a.position, block) || PointInPolygon(a.position, ell));
  }
}

TEST(ObserveTest, ObservedAgentAnchorsComeFirst) {
  const Scene scene = RandomScene(3, 30);
  const Observation obs = Observe(scene, Level(0.5), 0);
  ASSERT_EQ(obs.anchors.size(), obs.observed_agents.size() + obs.num_grid_anchors);
  for (std::size_t k = 0; k < obs.observed_agents.size(); ++k) {
    const int track = obs.observed_agents[k];
    EXPECT_EQ(obs.anchors[k].kind, AnchorKind::kObservedAgent);
    EXPECT_EQ(obs.anchors[k].track_index, track);
    EXPECT_EQ(obs.anchors[k].position, scene.track(track).states[scene.current_index()].position());
  }
  for (std::size_t k = obs.observed_agents.size(); k < obs.anchors.size(); ++k) {
    EXPECT_EQ(obs.anchors[k].kind, AnchorKind::kGrid);
    EXPECT_EQ(obs.anchors[k].track_index, -1);
  }
}

TEST(ObserveTest, GridAnchorsAreCappedWithADeterministicSubsampleInGridOrder) {
  const Scene scene = RandomScene(3, 30);
  ObservationOptions all = Level(1.0);
  all.max_grid_anchors = 1000000;
  const Observation full = Observe(scene, all, 0);
  ObservationOptions capped = all;
  capped.max_grid_anchors = 50;
  ASSERT_GT(full.num_grid_anchors, 50);
  const Observation a = Observe(scene, capped, 10);
  const Observation b = Observe(scene, capped, 10);
  const Observation c = Observe(scene, capped, 11);
  ASSERT_EQ(a.num_grid_anchors, 50);
  ASSERT_EQ(c.num_grid_anchors, 50);
  auto grid_positions = [](const Observation& o) {
    std::vector<Vec2> p;
    for (const Anchor& anchor : o.anchors)
      if (anchor.kind == AnchorKind::kGrid) p.push_back(anchor.position);
    return p;
  };
  const std::vector<Vec2> full_grid = grid_positions(full);
  const std::vector<Vec2> ga = grid_positions(a), gb = grid_positions(b), gc = grid_positions(c);
  EXPECT_EQ(ga, gb);
  EXPECT_NE(ga, gc);
  for (const std::vector<Vec2>* sample : {&ga, &gc}) {
    // A subsequence of the full grid list: a subsample kept in grid order.
    std::size_t at = 0;
    for (const Vec2& p : *sample) {
      while (at < full_grid.size() && full_grid[at] != p) ++at;
      ASSERT_LT(at, full_grid.size()) << "not in the full grid, or out of grid order";
      ++at;
    }
  }
}

TEST(ObserveTest, LabelAnchorIsTheNearestGridAnchor) {
  const Scene scene = RandomScene(8, 80);
  for (int cap : {1000000, 40}) {
    ObservationOptions options = Level(1.0);
    options.max_grid_anchors = cap;
    const Observation obs = Observe(scene, options, 5);
    ASSERT_FALSE(obs.hidden_agents.empty());
    const std::size_t first_grid = obs.anchors.size() - obs.num_grid_anchors;
    for (const HiddenAgent& h : obs.hidden_agents) {
      const Vec2 p = scene.track(h.track_index).states[scene.current_index()].position();
      int best = -1;
      double best_distance = 1e300;
      for (std::size_t k = first_grid; k < obs.anchors.size(); ++k) {
        const double d = (obs.anchors[k].position - p).SquaredNorm();
        if (d < best_distance) {
          best_distance = d;
          best = static_cast<int>(k);
        }
      }
      EXPECT_EQ(h.label_anchor, best);
      EXPECT_EQ(obs.anchors[h.label_anchor].kind, AnchorKind::kGrid);
      EXPECT_TRUE(obs.IsOccludedNow(p));
    }
  }
}

TEST(ObserveTest, HiddenAgentsAreValidInRangeAndNotVisible) {
  const Scene scene = RandomScene(8, 80);
  const Observation obs = Observe(scene, Level(0.5), 5);
  const int now = scene.current_index();
  std::set<int> hidden, observed(obs.observed_agents.begin(), obs.observed_agents.end());
  for (const HiddenAgent& h : obs.hidden_agents) hidden.insert(h.track_index);
  for (int i = 0; i < static_cast<int>(scene.tracks().size()); ++i) {
    if (i == scene.sdc_index()) continue;
    const AgentState& s = scene.track(i).states[now];
    const bool in_range = s.valid && Distance(s.position(), obs.current_sensor_position) <= 50.0;
    EXPECT_EQ(hidden.count(i) + observed.count(i), in_range ? 1u : 0u) << i;
    EXPECT_EQ(observed.count(i) == 1, static_cast<bool>(obs.visible[i].back())) << i;
  }
}

// ---------------------------------------------------------------- the draw

void ExpectSameObservation(const Observation& a, const Observation& b) {
  EXPECT_EQ(a.first_step, b.first_step);
  EXPECT_EQ(a.sensor_positions, b.sensor_positions);
  EXPECT_EQ(a.focal_occluder, b.focal_occluder);
  EXPECT_EQ(a.occluding_tracks, b.occluding_tracks);
  EXPECT_EQ(a.visible, b.visible);
  EXPECT_EQ(a.observed_tracks, b.observed_tracks);
  ASSERT_EQ(a.current_shadows.size(), b.current_shadows.size());
  for (std::size_t k = 0; k < a.current_shadows.size(); ++k) {
    EXPECT_EQ(a.current_shadows[k].polygon, b.current_shadows[k].polygon);
    EXPECT_EQ(a.current_shadows[k].occluder_track, b.current_shadows[k].occluder_track);
    EXPECT_EQ(a.current_shadows[k].occluder_feature, b.current_shadows[k].occluder_feature);
  }
  ASSERT_EQ(a.anchors.size(), b.anchors.size());
  for (std::size_t k = 0; k < a.anchors.size(); ++k) {
    EXPECT_EQ(a.anchors[k].position, b.anchors[k].position);
    EXPECT_EQ(a.anchors[k].kind, b.anchors[k].kind);
    EXPECT_EQ(a.anchors[k].track_index, b.anchors[k].track_index);
  }
  EXPECT_EQ(a.num_grid_anchors, b.num_grid_anchors);
  ASSERT_EQ(a.hidden_agents.size(), b.hidden_agents.size());
  for (std::size_t k = 0; k < a.hidden_agents.size(); ++k) {
    EXPECT_EQ(a.hidden_agents[k].track_index, b.hidden_agents[k].track_index);
    EXPECT_EQ(a.hidden_agents[k].label_anchor, b.hidden_agents[k].label_anchor);
  }
  EXPECT_EQ(a.observed_agents, b.observed_agents);
}

TEST(ObserveTest, SameInputsGiveTheSameObservation) {
  const Scene scene = RandomScene(21, 70);
  ObservationOptions options = Level(0.4);
  options.max_grid_anchors = 100;
  ExpectSameObservation(Observe(scene, options, 99), Observe(scene, options, 99));
  const Scene copy(scene.data());
  ExpectSameObservation(Observe(scene, options, 99), Observe(copy, options, 99));
}

TEST(ObserveTest, RaisingTheLevelOnlyAddsOccluders) {
  const Scene scene = RandomScene(13, 70);
  for (std::uint64_t seed : {1, 2, 3}) {
    std::vector<Observation> by_level;
    for (double level : {0.0, 0.25, 0.5, 0.75, 1.0})
      by_level.push_back(Observe(scene, Level(level), seed));
    EXPECT_EQ(by_level.back().occluding_tracks.size(), scene.tracks().size() - 1);
    for (std::size_t k = 1; k < by_level.size(); ++k) {
      const Observation& lower = by_level[k - 1];
      const Observation& higher = by_level[k];
      EXPECT_EQ(lower.focal_occluder, higher.focal_occluder);
      for (int t : lower.occluding_tracks) EXPECT_TRUE(Contains(higher.occluding_tracks, t)) << t;
      for (std::size_t i = 0; i < lower.visible.size(); ++i) {
        for (std::size_t h = 0; h < lower.visible[i].size(); ++h) {
          EXPECT_FALSE(higher.visible[i][h] && !lower.visible[i][h]) << i << " at " << h;
        }
      }
      EXPECT_GE(higher.hidden_agents.size(), lower.hidden_agents.size());
    }
  }
}

// ---------------------------------------------------------------- options

TEST(ObservationOptionsTest, ValidationNamesTheFieldAndValue) {
  struct Case {
    void (*set)(ObservationOptions*);
    std::string field, value;
  };
  const std::vector<Case> cases = {
      {[](ObservationOptions* o) { o->occlusion_level = 1.5; }, "occlusion_level", "1.5"},
      {[](ObservationOptions* o) { o->occlusion_level = -0.25; }, "occlusion_level", "-0.25"},
      {[](ObservationOptions* o) { o->sensor_range_m = 0; }, "sensor_range_m", "0"},
      {[](ObservationOptions* o) { o->sensor_range_m = NAN; }, "sensor_range_m", "nan"},
      {[](ObservationOptions* o) { o->focal_occluder_radius_m = -1; }, "focal_occluder_radius_m",
       "-1"},
      {[](ObservationOptions* o) { o->history_steps = 0; }, "history_steps", "0"},
      {[](ObservationOptions* o) { o->sensor_forward_offset_m = INFINITY; },
       "sensor_forward_offset_m", "inf"},
      {[](ObservationOptions* o) { o->anchor_spacing_m = -1.5; }, "anchor_spacing_m", "-1.5"},
      {[](ObservationOptions* o) { o->anchor_spacing_m = 0.001; }, "anchor_spacing_m", "0.001"},
      {[](ObservationOptions* o) { o->max_grid_anchors = 0; }, "max_grid_anchors", "0"},
  };
  const Scene scene(MakeSceneData({}));
  for (const Case& c : cases) {
    ObservationOptions o;
    c.set(&o);
    try {
      ValidateObservationOptions(o);
      ADD_FAILURE() << c.field << " accepted";
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(c.field + " = " + c.value), std::string::npos)
          << e.what();
    }
    EXPECT_THROW(Observe(scene, o, 0), std::invalid_argument) << c.field;
  }
  EXPECT_NO_THROW(ValidateObservationOptions(ObservationOptions{}));
}

TEST(ObservationOptionsTest, YamlReadsRoundValues) {
  const ObservationOptions o = ParseObservationOptionsYaml(
      "occlusion_level: 0.5\nsensor_range_m: 40\nfocal_occluder_radius_m: 25\n"
      "history_steps: 5\nsensor_forward_offset_m: 1.5\nanchor_spacing_m: 2\n"
      "max_grid_anchors: 300\nstatic_obstacles_occlude: false\n"
      "anchors_inside_static_obstacles: false\n",
      "obs.yaml");
  EXPECT_EQ(o.occlusion_level, 0.5);
  EXPECT_EQ(o.sensor_range_m, 40.0);
  EXPECT_EQ(o.focal_occluder_radius_m, 25.0);
  EXPECT_EQ(o.history_steps, 5);
  EXPECT_EQ(o.sensor_forward_offset_m, 1.5);
  EXPECT_EQ(o.anchor_spacing_m, 2.0);
  EXPECT_EQ(o.max_grid_anchors, 300);
  EXPECT_FALSE(o.static_obstacles_occlude);
  EXPECT_FALSE(o.anchors_inside_static_obstacles);
  // Missing keys keep their defaults; an empty document is all defaults.
  const ObservationOptions partial = ParseObservationOptionsYaml("sensor_range_m: 30\n", "p.yaml");
  EXPECT_EQ(partial.sensor_range_m, 30.0);
  EXPECT_EQ(partial.history_steps, ObservationOptions{}.history_steps);
  EXPECT_EQ(ParseObservationOptionsYaml("", "empty.yaml").max_grid_anchors, 500);
}

TEST(ObservationOptionsTest, YamlRoundTripsEveryValueExactly) {
  ObservationOptions o;
  o.occlusion_level = 0.1;
  o.sensor_range_m = 100.0 / 3.0;
  o.focal_occluder_radius_m = 29.999999999999996;
  o.history_steps = 7;
  o.sensor_forward_offset_m = -1.25e-3;
  o.anchor_spacing_m = std::sqrt(2.0);
  o.max_grid_anchors = 123;
  o.static_obstacles_occlude = false;
  o.anchors_inside_static_obstacles = !ObservationOptions{}.anchors_inside_static_obstacles;
  const ObservationOptions back =
      ParseObservationOptionsYaml(ObservationOptionsToYaml(o), "round-trip");
  EXPECT_EQ(back.occlusion_level, o.occlusion_level);
  EXPECT_EQ(back.sensor_range_m, o.sensor_range_m);
  EXPECT_EQ(back.focal_occluder_radius_m, o.focal_occluder_radius_m);
  EXPECT_EQ(back.history_steps, o.history_steps);
  EXPECT_EQ(back.sensor_forward_offset_m, o.sensor_forward_offset_m);
  EXPECT_EQ(back.anchor_spacing_m, o.anchor_spacing_m);
  EXPECT_EQ(back.max_grid_anchors, o.max_grid_anchors);
  EXPECT_EQ(back.static_obstacles_occlude, o.static_obstacles_occlude);
  EXPECT_EQ(back.anchors_inside_static_obstacles, o.anchors_inside_static_obstacles);
}

void ExpectYamlError(const std::string& yaml, const std::vector<std::string>& parts) {
  try {
    ParseObservationOptionsYaml(yaml, "configs/obs.yaml");
    ADD_FAILURE() << "accepted: " << yaml;
  } catch (const std::invalid_argument& e) {
    for (const std::string& part : parts) {
      EXPECT_NE(std::string(e.what()).find(part), std::string::npos)
          << "'" << part << "' not in: " << e.what();
    }
  }
}

TEST(ObservationOptionsTest, YamlErrorsNameSourceLineFieldAndValue) {
  ExpectYamlError("sensor_range_m: 40\nocclusion_lvl: 0.5\n",
                  {"configs/obs.yaml:2", "unknown key 'occlusion_lvl'", "occlusion_level"});
  ExpectYamlError("occlusion_level: 1.5\n", {"configs/obs.yaml:1", "occlusion_level = 1.5"});
  ExpectYamlError("history_steps: 0\n", {"configs/obs.yaml:1", "history_steps = 0"});
  ExpectYamlError("sensor_range_m: far\n", {"configs/obs.yaml:1", "sensor_range_m", "'far'"});
  ExpectYamlError("history_steps: 2.5\n", {"history_steps", "'2.5'"});
  ExpectYamlError("static_obstacles_occlude: maybe\n", {"static_obstacles_occlude", "'maybe'"});
  ExpectYamlError("sensor_range_m: 40\nsensor_range_m: 30\n",
                  {"configs/obs.yaml:2", "repeated key 'sensor_range_m'"});
  ExpectYamlError("- 1\n- 2\n", {"configs/obs.yaml", "mapping"});
  ExpectYamlError("sensor_range_m: [1, 2]\n", {"sensor_range_m", "sequence"});
  ExpectYamlError("a: [1, 2\n", {"configs/obs.yaml", "malformed YAML"});
}

}  // namespace
}  // namespace occplan
