// Speed of the scenario compiler: a dense intersection scene (ego + 39 agents: drivers on
// every kind of movement, parked cars along the kerbs, pedestrians on sidewalks and crosswalks),
// and the road map build alone for comparison.
#include <benchmark/benchmark.h>

#include <string>

#include "occplan/scenario/layout.h"

namespace occplan {
namespace {

ScenarioSpec DenseIntersection() {
  ScenarioSpec spec;
  spec.name = "bench-dense-intersection";
  spec.layout.kind = LayoutKind::kIntersection;
  spec.layout.lanes_per_direction = 2;
  const RoadMap map = BuildRoadMap(spec.layout);
  spec.ego.id = 0;
  spec.ego.route.lanes = {"south_in_1", "south_to_north_1", "north_out_1"};
  spec.ego.start_s = 20.0;
  spec.ego.speed_mps = 8.0;
  std::int64_t id = 1;
  // 14 drivers: two per approach and movement, queued on the same lanes.
  const char* arms[] = {"west", "east", "north", "south"};
  const char* targets[][3] = {{"east", "north", "south"},
                              {"west", "south", "north"},
                              {"south", "west", "east"},
                              {"north", "east", "west"}};
  for (int a = 0; a < 4; ++a) {
    for (int m = 0; m < 3 && id <= 14; ++m) {
      if (a == 3 && m == 0) continue;  // the ego's movement
      AgentSpec d;
      d.id = id++;
      d.behavior = BehaviorKind::kDriveRoute;
      const std::string k = m == 1 ? "2" : "1";
      d.route.lanes = {std::string(arms[a]) + "_in_" + k,
                       std::string(arms[a]) + "_to_" + targets[a][m] + "_" + k,
                       std::string(targets[a][m]) + "_out_" + k};
      d.start_s = 5.0 + 12.0 * m;
      d.speed_mps = 9.0 + m;
      if (m == 2) d.stops = {{50.0, 1.5}};
      spec.agents.push_back(d);
    }
  }
  // 15 parked cars in kerb-side spaces.
  for (std::size_t i = 0; i < map.parking_spaces.size() && id <= 29; i += 2) {
    AgentSpec p;
    p.id = id++;
    p.behavior = BehaviorKind::kParked;
    p.pose = map.parking_spaces[i];
    spec.agents.push_back(p);
  }
  // 10 pedestrians: on every crosswalk and along the sidewalks.
  for (std::size_t i = 0; id <= 39; ++i) {
    AgentSpec w;
    w.id = id++;
    w.type = AgentType::kPedestrian;
    w.length_m = w.width_m = 0.6;
    w.behavior = BehaviorKind::kWalkPath;
    w.route.points = i < map.crossing_paths.size()
                         ? map.crossing_paths[i]
                         : map.sidewalk_paths[i % map.sidewalk_paths.size()];
    w.start_s = 0.5 * i;
    w.speed_mps = 1.2 + 0.05 * i;
    w.start_time_s = 0.2 * i;
    spec.agents.push_back(w);
  }
  return spec;
}

void BM_CompileDenseIntersection(benchmark::State& state) {
  const ScenarioSpec spec = DenseIntersection();
  for (auto _ : state) {
    Scene scene = CompileScenario(spec);
    benchmark::DoNotOptimize(scene);
  }
  state.counters["agents"] = static_cast<double>(spec.agents.size() + 1);
}
BENCHMARK(BM_CompileDenseIntersection)->Unit(benchmark::kMicrosecond);

// The share of the compile spent validating the finished scene (Scene's constructor).
void BM_ValidateDenseIntersection(benchmark::State& state) {
  const SceneData data = CompileScenario(DenseIntersection()).data();
  for (auto _ : state) Scene::Validate(data);
}
BENCHMARK(BM_ValidateDenseIntersection)->Unit(benchmark::kMicrosecond);

void BM_BuildRoadMapIntersection(benchmark::State& state) {
  LayoutSpec layout;
  layout.kind = LayoutKind::kIntersection;
  layout.lanes_per_direction = 2;
  for (auto _ : state) {
    RoadMap map = BuildRoadMap(layout);
    benchmark::DoNotOptimize(map);
  }
}
BENCHMARK(BM_BuildRoadMapIntersection)->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace occplan
