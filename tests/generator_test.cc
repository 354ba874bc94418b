// Tests of the procedural traffic generator (include/occplan/scenario/generator.h).
#include "occplan/scenario/generator.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <limits>
#include <set>
#include <string>
#include <vector>

#include "occplan/scenario/layout.h"
#include "occplan/scene/geometry.h"

namespace occplan {
namespace {

constexpr LayoutKind kAllLayouts[] = {LayoutKind::kStraight, LayoutKind::kTJunction,
                                      LayoutKind::kIntersection, LayoutKind::kParkingLot};

// Every field of a scene as text, doubles as their bit patterns: equal strings mean
// byte-identical scenes.
void AppendBits(double v, std::string* out) {
  std::uint64_t bits = 0;
  std::memcpy(&bits, &v, sizeof bits);
  *out += std::to_string(bits);
  *out += ',';
}

std::string Serialise(const Scene& scene) {
  std::string out = scene.scenario_id() + ";";
  for (double t : scene.timestamps_s()) AppendBits(t, &out);
  out += ";" + std::to_string(scene.current_index()) + ";" + std::to_string(scene.sdc_index());
  for (const Track& track : scene.tracks()) {
    out += ";T" + std::to_string(track.id) + ":" + std::to_string(static_cast<int>(track.type));
    for (const AgentState& s : track.states) {
      out += s.valid ? "v" : "i";
      for (double v : {s.x, s.y, s.heading, s.vx, s.vy, s.length, s.width}) AppendBits(v, &out);
    }
  }
  for (const MapFeature& f : scene.map_features()) {
    out += ";F" + std::to_string(f.id) + ":" + std::to_string(static_cast<int>(f.type));
    AppendBits(f.speed_limit_mps, &out);
    for (const Vec2& p : f.points) {
      AppendBits(p.x, &out);
      AppendBits(p.y, &out);
    }
  }
  if (scene.goal()) {
    const PlanningGoal& goal = *scene.goal();
    out += ";G";
    for (double v : {goal.position.x, goal.position.y, goal.tolerance_m, goal.desired_speed_mps})
      AppendBits(v, &out);
    for (const Vec2& p : goal.route) {
      AppendBits(p.x, &out);
      AppendBits(p.y, &out);
    }
  }
  for (int i : scene.data().tracks_to_predict) out += ";P" + std::to_string(i);
  for (std::int64_t id : scene.data().objects_of_interest) out += ";O" + std::to_string(id);
  return out;
}

GeneratorOptions OptionsFor(LayoutKind kind) {
  GeneratorOptions options;
  options.layout = kind;
  return options;
}

// True when the track's position changes during the scene.
bool Moves(const Track& track) {
  const AgentState* first = nullptr;
  for (const AgentState& s : track.states) {
    if (!s.valid) continue;
    if (first == nullptr) {
      first = &s;
    } else if (Distance(first->position(), s.position()) > 0.05) {
      return true;
    }
  }
  return false;
}

// Distance from p to the nearest lane centreline of the scene's map.
double DistanceToLanes(const Scene& scene, const Vec2& p) {
  double best = std::numeric_limits<double>::infinity();
  for (const MapFeature& f : scene.map_features()) {
    if (f.type == MapFeatureType::kLaneCenter)
      best = std::min(best, PointPolylineDistance(p, f.points));
  }
  return best;
}

TEST(GeneratorTest, SameSeedGivesByteIdenticalScene) {
  for (LayoutKind kind : kAllLayouts) {
    const GeneratorOptions options = OptionsFor(kind);
    const ScenarioSpec spec_a = GenerateScenarioSpec(options, 1234);
    const ScenarioSpec spec_b = GenerateScenarioSpec(options, 1234);
    EXPECT_EQ(spec_a, spec_b) << LayoutKindName(kind);
    const Scene a = GenerateScene(options, 1234);
    const Scene b = GenerateScene(options, 1234);
    EXPECT_TRUE(a == b) << LayoutKindName(kind);
    EXPECT_EQ(Serialise(a), Serialise(b)) << LayoutKindName(kind);
    // GenerateScene is the compiled spec.
    EXPECT_EQ(Serialise(a), Serialise(CompileScenario(spec_a))) << LayoutKindName(kind);
  }
  // Random layout too.
  EXPECT_EQ(Serialise(GenerateScene(GeneratorOptions{}, 99)),
            Serialise(GenerateScene(GeneratorOptions{}, 99)));
}

TEST(GeneratorTest, DifferentSeedsGiveDifferentScenes) {
  for (LayoutKind kind : kAllLayouts) {
    std::set<std::string> seen;
    for (std::uint64_t seed = 0; seed < 20; ++seed) {
      seen.insert(Serialise(GenerateScene(OptionsFor(kind), seed)).substr(0));
    }
    // scenario_id alone differs; compare the content without the id.
    std::set<std::string> contents;
    for (const std::string& s : seen) contents.insert(s.substr(s.find(';')));
    EXPECT_EQ(contents.size(), 20u) << LayoutKindName(kind);
  }
}

TEST(GeneratorTest, NameNamesLayoutAndSeed) {
  EXPECT_EQ(GenerateScenarioSpec(OptionsFor(LayoutKind::kTJunction), 42).name, "gen-t-junction-42");
  EXPECT_EQ(GenerateScene(OptionsFor(LayoutKind::kStraight), 7).scenario_id(), "gen-straight-7");
}

TEST(GeneratorTest, RandomLayoutCoversEveryLayout) {
  std::set<LayoutKind> kinds;
  for (std::uint64_t seed = 0; seed < 100; ++seed) {
    kinds.insert(GenerateScenarioSpec(GeneratorOptions{}, seed).layout.kind);
  }
  EXPECT_EQ(kinds.size(), 4u);
}

TEST(GeneratorTest, EveryLayoutCompilesFor500Seeds) {
  for (LayoutKind kind : kAllLayouts) {
    const GeneratorOptions options = OptionsFor(kind);
    for (std::uint64_t seed = 0; seed < 500; ++seed) {
      try {
        const Scene scene = GenerateScene(options, seed);
        ASSERT_EQ(scene.num_steps(), kWomdNumSteps);
        ASSERT_EQ(scene.current_index(), kWomdCurrentIndex);
        ASSERT_NO_THROW(Scene::Validate(scene.data()));
      } catch (const std::exception& e) {
        FAIL() << LayoutKindName(kind) << " seed " << seed << ": " << e.what();
      }
    }
  }
}

TEST(GeneratorTest, OptionErrorsNameTheField) {
  auto message = [](const GeneratorOptions& options) -> std::string {
    try {
      ValidateGeneratorOptions(options);
    } catch (const std::invalid_argument& e) {
      return e.what();
    }
    return "";
  };
  GeneratorOptions o;
  EXPECT_EQ(message(o), "");

  o = {};
  o.min_pedestrians = 5;
  o.max_pedestrians = 3;
  std::string m = message(o);
  EXPECT_NE(m.find("min_pedestrians"), std::string::npos) << m;
  EXPECT_NE(m.find("max_pedestrians"), std::string::npos) << m;
  EXPECT_NE(m.find("5"), std::string::npos) << m;

  o = {};
  o.min_moving_vehicles = -1;
  m = message(o);
  EXPECT_NE(m.find("min_moving_vehicles"), std::string::npos) << m;
  EXPECT_NE(m.find("-1"), std::string::npos) << m;

  o = {};
  o.queue_probability = 1.5;
  m = message(o);
  EXPECT_NE(m.find("queue_probability"), std::string::npos) << m;
  EXPECT_NE(m.find("1.5"), std::string::npos) << m;

  o = {};
  o.min_ego_speed_mps = std::nan("");
  m = message(o);
  EXPECT_NE(m.find("min_ego_speed_mps"), std::string::npos) << m;

  o = {};
  o.min_lane_width_m = 4.0;
  o.max_lane_width_m = 3.0;
  m = message(o);
  EXPECT_NE(m.find("min_lane_width_m"), std::string::npos) << m;

  o = {};
  o.max_lanes_per_direction = 9;
  EXPECT_NE(message(o).find("max_lanes_per_direction"), std::string::npos);

  // The generator validates too.
  o = {};
  o.min_parking_occupancy = -0.1;
  EXPECT_THROW(GenerateScenarioSpec(o, 1), std::invalid_argument);
}

TEST(GeneratorTest, FixedRangesAreHonoured) {
  GeneratorOptions o;
  o.layout = LayoutKind::kIntersection;
  o.min_lanes_per_direction = o.max_lanes_per_direction = 2;
  o.min_lane_width_m = o.max_lane_width_m = 3.4;
  o.min_ego_speed_mps = o.max_ego_speed_mps = 9.0;
  for (std::uint64_t seed = 0; seed < 20; ++seed) {
    const ScenarioSpec spec = GenerateScenarioSpec(o, seed);
    EXPECT_EQ(spec.layout.kind, LayoutKind::kIntersection);
    EXPECT_EQ(spec.layout.lanes_per_direction, 2);
    EXPECT_EQ(spec.layout.lane_width_m, 3.4);
    EXPECT_EQ(spec.ego.speed_mps, 9.0);
  }
  // No agents at all when every count is zero and nothing is parked.
  GeneratorOptions empty;
  empty.min_moving_vehicles = empty.max_moving_vehicles = 0;
  empty.min_pedestrians = empty.max_pedestrians = 0;
  empty.min_cyclists = empty.max_cyclists = 0;
  empty.min_parking_occupancy = empty.max_parking_occupancy = 0.0;
  empty.parked_truck_probability = 0.0;
  empty.crossing_between_parked_probability = 0.0;
  empty.crossing_at_crosswalk_probability = 0.0;
  empty.alley_crossing_probability = 0.0;
  for (std::uint64_t seed = 0; seed < 20; ++seed) {
    EXPECT_TRUE(GenerateScenarioSpec(empty, seed).agents.empty());
    EXPECT_EQ(GenerateScene(empty, seed).tracks().size(), 1u);
  }
}

TEST(GeneratorTest, ParkedVehiclesStandOnParkingSpacesWithoutOverlap) {
  int parked_total = 0;
  for (std::uint64_t seed = 0; seed < 200; ++seed) {
    const ScenarioSpec spec = GenerateScenarioSpec(GeneratorOptions{}, seed);
    const RoadMap map = BuildRoadMap(spec.layout);
    std::vector<OrientedBox> parked;
    for (const AgentSpec& agent : spec.agents) {
      if (agent.behavior != BehaviorKind::kParked) continue;
      parked.push_back(agent.pose);
      // Both halves of the vehicle stand on a space (a box truck may span two spaces).
      const Vec2 axis{std::cos(agent.pose.heading), std::sin(agent.pose.heading)};
      for (double quarter : {-0.25, 0.25}) {
        const Vec2 p = agent.pose.center + axis * (quarter * agent.pose.length);
        bool on_space = false;
        for (const OrientedBox& space : map.parking_spaces)
          on_space = on_space || space.Contains(p);
        EXPECT_TRUE(on_space) << spec.name << " agent " << agent.id;
      }
    }
    for (std::size_t i = 0; i < parked.size(); ++i) {
      for (std::size_t j = i + 1; j < parked.size(); ++j) {
        EXPECT_FALSE(BoxesOverlap(parked[i], parked[j])) << spec.name << " " << i << " " << j;
      }
    }
    parked_total += static_cast<int>(parked.size());
  }
  EXPECT_GT(parked_total, 200);
}

// A pedestrian steps out between parked vehicles: at some step it is within 1 m of two parked
// vehicles at once, and later it stands on a driving lane.
bool HasCrossingBetweenParked(const Scene& scene, double lane_half_width) {
  std::vector<OrientedBox> parked;
  for (const Track& track : scene.tracks()) {
    if (track.type == AgentType::kVehicle && !Moves(track) && track.states[0].valid) {
      parked.push_back(track.states[0].box());
    }
  }
  for (const Track& track : scene.tracks()) {
    if (track.type != AgentType::kPedestrian) continue;
    bool between = false;
    for (const AgentState& s : track.states) {
      if (!s.valid) continue;
      if (!between) {
        int near = 0;
        for (const OrientedBox& box : parked) {
          const OrientedBox grown{box.center, box.heading, box.length + 2.0, box.width + 2.0};
          if (grown.Contains(s.position())) ++near;
        }
        between = near >= 2;
      } else if (DistanceToLanes(scene, s.position()) < lane_half_width) {
        return true;
      }
    }
  }
  return false;
}

TEST(GeneratorTest, StatisticsShowTheMechanisms) {
  constexpr int kScenes = 200;
  int with_crossing_between_parked = 0;
  int with_crosswalk_pedestrian = 0;
  int with_stopping_vehicle = 0;
  int tracks_total = 0;
  int tracks_full_history = 0;
  int moving_overlaps = 0;
  std::vector<int> counts_within_50m;
  for (std::uint64_t seed = 0; seed < kScenes; ++seed) {
    const ScenarioSpec spec = GenerateScenarioSpec(GeneratorOptions{}, seed);
    const Scene scene = CompileScenario(spec);
    const int now = scene.current_index();
    if (HasCrossingBetweenParked(scene, 0.5 * spec.layout.lane_width_m)) {
      ++with_crossing_between_parked;
    }
    // A pedestrian inside a crosswalk polygon at some step.
    bool crosswalk = false;
    for (const Track& track : scene.tracks()) {
      if (track.type != AgentType::kPedestrian) continue;
      for (const AgentState& s : track.states) {
        for (const MapFeature& f : scene.map_features()) {
          if (s.valid && f.type == MapFeatureType::kCrosswalk &&
              PointInPolygon(s.position(), f.points)) {
            crosswalk = true;
          }
        }
      }
    }
    with_crosswalk_pedestrian += crosswalk;
    // A vehicle that moves, then stands still for at least a second, then moves again.
    bool stop_and_go = false;
    for (const Track& track : scene.tracks()) {
      if (track.type != AgentType::kVehicle || !Moves(track)) continue;
      int still = 0;
      bool moved_before = false, stopped = false;
      for (const AgentState& s : track.states) {
        if (!s.valid) continue;
        const double speed = std::hypot(s.vx, s.vy);
        if (speed > 1.0 && stopped) stop_and_go = true;
        if (speed > 1.0) moved_before = true;
        still = speed < 0.1 ? still + 1 : 0;
        if (moved_before && still >= 10) stopped = true;
      }
    }
    with_stopping_vehicle += stop_and_go;
    // History validity and overlaps of moving agents now.
    const Vec2 ego_now = scene.ego().states[now].position();
    int near = 0;
    std::vector<OrientedBox> moving_now;
    for (int i = 0; i < static_cast<int>(scene.tracks().size()); ++i) {
      const Track& track = scene.track(i);
      if (i == scene.sdc_index()) {
        if (Moves(track)) moving_now.push_back(track.states[now].box());
        continue;
      }
      ++tracks_total;
      bool full = true;
      for (int k = 0; k <= now; ++k) full = full && track.states[k].valid;
      tracks_full_history += full;
      if (!track.states[now].valid) continue;
      if (Distance(track.states[now].position(), ego_now) <= 50.0) ++near;
      if (Moves(track)) moving_now.push_back(track.states[now].box());
    }
    for (std::size_t a = 0; a < moving_now.size(); ++a) {
      for (std::size_t b = a + 1; b < moving_now.size(); ++b) {
        if (BoxesOverlap(moving_now[a], moving_now[b])) {
          ++moving_overlaps;
          ADD_FAILURE() << spec.name << ": moving agents overlap at the current step";
        }
      }
    }
    counts_within_50m.push_back(near);
  }
  // Thresholds follow from the default probabilities (docs/generator.md), with slack for
  // scenes where a mechanism finds no room.
  EXPECT_GE(with_crossing_between_parked, kScenes / 5);
  EXPECT_GE(with_crosswalk_pedestrian, kScenes / 5);
  EXPECT_GE(with_stopping_vehicle, kScenes / 5);
  EXPECT_EQ(moving_overlaps, 0);
  EXPECT_GE(tracks_full_history, 0.9 * tracks_total);
  // Density: typical scenes have 15..45 agents within 50 m of the ego (docs/generator.md).
  std::sort(counts_within_50m.begin(), counts_within_50m.end());
  const int median = counts_within_50m[counts_within_50m.size() / 2];
  EXPECT_GE(median, 15);
  EXPECT_LE(median, 45);
  const auto in_range = std::count_if(counts_within_50m.begin(), counts_within_50m.end(),
                                      [](int c) { return c >= 15 && c <= 45; });
  EXPECT_GE(in_range, 0.8 * kScenes);
}

// Alley crossers (GeneratorOptions::alley_crossing_probability): the agent starts inside an
// alley of the layout, reaches a driving lane, and never touches another agent's box.
TEST(GeneratorTest, AlleyCrossersComeOutOfAnAlleyCrossTheRoadAndKeepClear) {
  constexpr int kScenes = 200;
  int crossers = 0, cyclists = 0, pedestrians = 0;
  for (std::uint64_t seed = 0; seed < kScenes; ++seed) {
    const ScenarioSpec spec = GenerateScenarioSpec(GeneratorOptions{}, seed);
    if (spec.agents.empty() || spec.agents.back().behavior != BehaviorKind::kWalkPath) continue;
    const AgentSpec& last = spec.agents.back();
    const RoadMap map = BuildRoadMap(spec.layout);
    const Vec2 start = last.route.points.front();
    bool in_alley = false;
    for (const std::vector<Vec2>& alley : map.alley_paths)
      in_alley = in_alley || PointPolylineDistance(start, alley) < 0.5;
    if (!in_alley) continue;  // The last agent is a sidewalk pedestrian.
    ++crossers;
    (last.type == AgentType::kCyclist ? cyclists : pedestrians) += 1;
    // Behind the block fronts: farther from every lane centre than half a lane and the
    // sidewalk.
    const Scene scene = CompileScenario(spec);
    int index = -1;
    for (int i = 0; i < static_cast<int>(scene.tracks().size()); ++i)
      if (scene.track(i).id == last.id) index = i;
    ASSERT_GE(index, 0) << spec.name;
    const Track& crosser = scene.track(index);
    EXPECT_GT(DistanceToLanes(scene, start),
              0.5 * spec.layout.lane_width_m + spec.layout.sidewalk_width_m)
        << spec.name;
    bool on_lane = false;
    for (const AgentState& s : crosser.states)
      on_lane = on_lane ||
                (s.valid && DistanceToLanes(scene, s.position()) < 0.5 * spec.layout.lane_width_m);
    EXPECT_TRUE(on_lane) << spec.name << ": the alley crosser never reaches a lane";
    for (int i = 0; i < static_cast<int>(scene.tracks().size()); ++i) {
      if (i == index) continue;
      const Track& other = scene.track(i);
      for (std::size_t k = 0; k < crosser.states.size(); ++k) {
        if (!crosser.states[k].valid || !other.states[k].valid) continue;
        EXPECT_FALSE(BoxesOverlap(crosser.states[k].box(), other.states[k].box()))
            << spec.name << ": the alley crosser touches track " << other.id << " at step " << k;
      }
    }
  }
  // Default probability 0.4 in scenes with buildings (0.8) that have an alley ahead of the
  // ego; half of the crossers are cyclists. Slack for scenes where no crossing finds room.
  std::printf("alley crossers in %d of %d scenes: %d cyclists, %d pedestrians\n", crossers, kScenes,
              cyclists, pedestrians);
  EXPECT_GE(crossers, kScenes / 10);
  EXPECT_GE(cyclists, crossers / 4);
  EXPECT_GE(pedestrians, crossers / 4);
}

TEST(GeneratorTest, EgoIsValidThroughoutAndMovesAlongItsRoute) {
  for (LayoutKind kind : kAllLayouts) {
    for (std::uint64_t seed = 0; seed < 50; ++seed) {
      const ScenarioSpec spec = GenerateScenarioSpec(OptionsFor(kind), seed);
      const Scene scene = CompileScenario(spec);
      const RoadMap map = BuildRoadMap(spec.layout);
      const ArcLengthPath route(ResolveRoute(map, spec.ego.route, "ego"));
      const Track& ego = scene.ego();
      EXPECT_EQ(ego.id, spec.ego.id);
      double previous_s = -1.0;
      for (int k = 0; k < scene.num_steps(); ++k) {
        const AgentState& s = ego.states[k];
        ASSERT_TRUE(s.valid) << spec.name << " step " << k;
        double along = 0, lateral = 0;
        route.Project(s.position(), &along, &lateral);
        EXPECT_LT(std::abs(lateral), 0.5) << spec.name << " step " << k;
        EXPECT_GE(along, previous_s - 1e-6) << spec.name << " step " << k;
        previous_s = along;
      }
      // Starts 20..40 m before its point of interest at 6..12 m/s: it makes progress.
      double start = 0, end = 0, lateral = 0;
      route.Project(ego.states.front().position(), &start, &lateral);
      route.Project(ego.states[scene.current_index()].position(), &end, &lateral);
      EXPECT_GT(end - start, 3.0) << spec.name;
      EXPECT_GE(spec.ego.speed_mps, 6.0);
      EXPECT_LE(spec.ego.speed_mps, 12.0);
    }
  }
}

}  // namespace
}  // namespace occplan
