// Observation of a busy scene: 100 agents scattered in a 100 m box around the ego (random
// headings, box sizes and velocities) and a few buildings, ray-cast over the 11 history steps,
// with the anchor grid and labels. Target: at most 2 ms per observation on one core.
//
//   build/bench/perception_bench --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
#include <benchmark/benchmark.h>

#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

#include "occplan/perception/observation.h"
#include "occplan/scene/scene.h"

namespace occplan {
namespace {

AgentState StateAt(double x, double y, double heading, double length, double width, double vx,
                   double vy) {
  AgentState s;
  s.x = x;
  s.y = y;
  s.heading = heading;
  s.length = length;
  s.width = width;
  s.vx = vx;
  s.vy = vy;
  s.valid = true;
  return s;
}

Scene BusyScene(int num_agents, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> coordinate(-50.0, 50.0), heading(-M_PI, M_PI),
      length(0.5, 6.0), width(0.5, 2.5), speed(-8.0, 8.0);
  SceneData data;
  data.scenario_id = "bench-busy";
  data.timestamps_s = UniformTimestamps(kWomdNumSteps);
  data.current_index = kWomdCurrentIndex;
  data.sdc_index = 0;
  auto add_track = [&](std::int64_t id, double x, double y, double h, double l, double w, double vx,
                       double vy) {
    Track t;
    t.id = id;
    for (int s = 0; s < kWomdNumSteps; ++s) {
      const double dt = (s - kWomdCurrentIndex) * kWomdStepSeconds;
      t.states.push_back(StateAt(x + vx * dt, y + vy * dt, h, l, w, vx, vy));
    }
    data.tracks.push_back(t);
  };
  add_track(0, 0.0, 0.0, 0.0, 4.5, 1.9, 5.0, 0.0);  // the ego
  for (int i = 1; i < num_agents; ++i) {
    double x = 0.0, y = 0.0;
    do {
      x = coordinate(rng);
      y = coordinate(rng);
    } while (std::hypot(x, y) < 8.0);  // keep boxes off the ego's sensor
    add_track(i, x, y, heading(rng), length(rng), width(rng), speed(rng), speed(rng));
  }
  auto add_building = [&](std::int64_t id, std::vector<Vec2> points) {
    MapFeature f;
    f.id = id;
    f.type = MapFeatureType::kStaticObstacle;
    f.points = std::move(points);
    data.map_features.push_back(f);
  };
  add_building(1000, {{15, 15}, {35, 15}, {35, 30}, {15, 30}});
  add_building(1001, {{-40, 12}, {-18, 12}, {-18, 18}, {-32, 18}, {-32, 35}, {-40, 35}});
  add_building(1002, {{-30, -35}, {-12, -30}, {-15, -15}, {-28, -18}});
  add_building(1003, {{20, -40}, {40, -40}, {40, -20}, {32, -20}, {32, -32}, {20, -32}});
  return Scene(std::move(data));
}

void BM_Observe100Agents(benchmark::State& state) {
  const Scene scene = BusyScene(100, 42);
  ObservationOptions options;
  options.occlusion_level = state.range(0) / 100.0;
  std::uint64_t seed = 0;
  std::size_t anchors = 0, hidden = 0;
  for (auto _ : state) {
    const Observation obs = Observe(scene, options, seed++ % 16);
    anchors += obs.anchors.size();
    hidden += obs.hidden_agents.size();
    benchmark::DoNotOptimize(obs.anchors.data());
  }
  state.counters["anchors"] =
      benchmark::Counter(static_cast<double>(anchors), benchmark::Counter::kAvgIterations);
  state.counters["hidden"] =
      benchmark::Counter(static_cast<double>(hidden), benchmark::Counter::kAvgIterations);
}
BENCHMARK(BM_Observe100Agents)->Arg(100)->Arg(50)->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace occplan
