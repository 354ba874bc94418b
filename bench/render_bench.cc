// Cost of drawing a scene picture: a street with 40 agents, two shadows and 500 grid anchors,
// encoded as a default-sized (1200 x 1200) PNG and as SVG.
#include <benchmark/benchmark.h>

#include <cmath>

#include "occplan/render/picture.h"

namespace {

using occplan::AgentState;
using occplan::AgentType;
using occplan::Vec2;

occplan::Track StaticTrack(std::int64_t id, AgentType type, Vec2 p, double heading, double length,
                           double width) {
  occplan::Track t;
  t.id = id;
  t.type = type;
  AgentState s;
  s.x = p.x;
  s.y = p.y;
  s.heading = heading;
  s.length = length;
  s.width = width;
  s.valid = true;
  t.states.assign(occplan::kWomdNumSteps, s);
  return t;
}

struct Fixture {
  occplan::Scene scene;
  occplan::Observation observation;
};

Fixture MakeFixture() {
  occplan::SceneData d;
  d.scenario_id = "bench";
  d.timestamps_s = occplan::UniformTimestamps(occplan::kWomdNumSteps);
  d.tracks.push_back(StaticTrack(0, AgentType::kVehicle, {0, 0}, 0.0, 4.8, 1.9));
  for (int k = 1; k <= 40; ++k) {
    const bool ped = k % 4 == 0;
    d.tracks.push_back(StaticTrack(k, ped ? AgentType::kPedestrian : AgentType::kVehicle,
                                   {-50.0 + 2.5 * k, (k % 2 ? 6.5 : -6.5)}, 0.0, ped ? 0.6 : 4.5,
                                   ped ? 0.6 : 1.9));
  }
  int id = 1000;
  auto add = [&](occplan::MapFeatureType type, std::vector<Vec2> pts) {
    occplan::MapFeature f;
    f.id = id++;
    f.type = type;
    f.points = std::move(pts);
    d.map_features.push_back(std::move(f));
  };
  add(occplan::MapFeatureType::kLaneCenter, {{-80, 0}, {80, 0}});
  add(occplan::MapFeatureType::kLaneCenter, {{80, 3.6}, {-80, 3.6}});
  add(occplan::MapFeatureType::kRoadEdge, {{-80, -1.8}, {80, -1.8}});
  add(occplan::MapFeatureType::kRoadEdge, {{-80, 5.4}, {80, 5.4}});
  add(occplan::MapFeatureType::kCrosswalk, {{28, -1.8}, {32, -1.8}, {32, 5.4}, {28, 5.4}});
  add(occplan::MapFeatureType::kStaticObstacle, {{25, 12}, {40, 12}, {40, 22}, {25, 22}});
  occplan::Observation obs;
  obs.sensor_positions.assign(11, Vec2{0, 0});
  obs.visible.assign(d.tracks.size(), std::vector<std::uint8_t>(11, 1));
  obs.current_shadows.push_back({{{14, 5.5}, {100, 40}, {60, 80}, {10, 7.5}}, 1, -1});
  obs.current_shadows.push_back({{{40, 12}, {100, 30}, {60, 60}, {25, 22}}, -1, 5});
  for (int k = 0; k < 500; ++k)
    obs.anchors.push_back(
        {{15.0 + (k % 25) * 1.5, 8.0 + (k / 25) * 1.5}, occplan::AnchorKind::kGrid, -1});
  obs.num_grid_anchors = 500;
  for (int k = 1; k <= 40; ++k) obs.observed_agents.push_back(k);
  return {occplan::Scene(std::move(d)), std::move(obs)};
}

void BM_EncodePng(benchmark::State& state) {
  const Fixture f = MakeFixture();
  const occplan::Picture picture =
      occplan::MakeScenePicture(f.scene, &f.observation, occplan::RenderOptions{});
  for (auto _ : state) benchmark::DoNotOptimize(picture.EncodePng());
}
BENCHMARK(BM_EncodePng)->Unit(benchmark::kMillisecond);

void BM_Rasterize(benchmark::State& state) {
  const Fixture f = MakeFixture();
  const occplan::Picture picture =
      occplan::MakeScenePicture(f.scene, &f.observation, occplan::RenderOptions{});
  for (auto _ : state) benchmark::DoNotOptimize(picture.Rasterize());
}
BENCHMARK(BM_Rasterize)->Unit(benchmark::kMillisecond);

void BM_EncodeSvg(benchmark::State& state) {
  const Fixture f = MakeFixture();
  const occplan::Picture picture =
      occplan::MakeScenePicture(f.scene, &f.observation, occplan::RenderOptions{});
  for (auto _ : state) benchmark::DoNotOptimize(picture.EncodeSvg());
}
BENCHMARK(BM_EncodeSvg)->Unit(benchmark::kMillisecond);

}  // namespace
