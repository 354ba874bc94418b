// The space-time collision world at planner sizes: building a world of agent slices (25
// hypotheses × 5 modes × 40 slices = 5,000 objects, target <= 5 ms), and one ego query
// (InCollision, Query, ObjectsNear) among 1 k / 5 k / 20 k objects. Random poses in a 100 m
// square, fixed seed; the ego queries cycle through a fixed list of random poses and times.
// Also the query cost against the time axis scale (CollisionWorldOptions::time_scale_m_per_s).
//
//   taskset -c 1 build-col/bench/collision_bench --benchmark_repetitions=5
//       --benchmark_report_aggregates_only=true   (one command line)
#include <benchmark/benchmark.h>

#include <cmath>
#include <random>
#include <vector>

#include "occplan/collision/world.h"
#include "occplan/scene/geometry.h"

namespace occplan::collision {
namespace {

constexpr int kSlicesPerMode = 40;
constexpr int kModes = 5;

/// `objects` agent slices: hypotheses of kModes modes of kSlicesPerMode slices each, every
/// mode a random constant-velocity track through a 100 m square.
std::vector<WorldObject> AgentSlices(int objects, unsigned seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> position(0.0, 100.0), heading(-M_PI, M_PI),
      speed(0.0, 12.0), unit(0.0, 1.0);
  std::vector<WorldObject> world;
  world.reserve(objects);
  for (int hypothesis = 0; static_cast<int>(world.size()) < objects; ++hypothesis) {
    const Vec2 start{position(rng), position(rng)};
    const double existence = unit(rng);
    for (int mode = 0; mode < kModes && static_cast<int>(world.size()) < objects; ++mode) {
      const double yaw = heading(rng), v = speed(rng);
      std::vector<OrientedBox> boxes;
      for (int k = 0; k < kSlicesPerMode; ++k) {
        const double t = 0.1 * (k + 1);
        boxes.push_back({start + Vec2{std::cos(yaw), std::sin(yaw)} * (v * t), yaw, 4.5, 2.0});
      }
      const std::vector<WorldObject> slices =
          TrajectorySliceObjects(boxes, 0.1, existence / kModes, hypothesis, mode);
      for (const WorldObject& slice : slices) {
        if (static_cast<int>(world.size()) < objects) world.push_back(slice);
      }
    }
  }
  return world;
}

struct EgoQuery {
  OrientedBox ego;
  double t_s;
};

std::vector<EgoQuery> EgoQueries(unsigned seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> position(0.0, 100.0), heading(-M_PI, M_PI), time(0.1, 4.0);
  std::vector<EgoQuery> queries(1024);
  for (EgoQuery& query : queries) {
    query.ego = {{position(rng), position(rng)}, heading(rng), 4.8, 2.0};
    query.t_s = time(rng);
  }
  return queries;
}

void BM_BuildWorld(benchmark::State& state) {
  const std::vector<WorldObject> objects = AgentSlices(static_cast<int>(state.range(0)), 1);
  for (auto _ : state) {
    CollisionWorld world(objects);
    benchmark::DoNotOptimize(world.size());
  }
  state.counters["objects"] = static_cast<double>(objects.size());
}
BENCHMARK(BM_BuildWorld)->Arg(1000)->Arg(5000)->Arg(20000)->Arg(60000)->Unit(benchmark::kMillisecond);

void BM_InCollision(benchmark::State& state) {
  const CollisionWorld world(AgentSlices(static_cast<int>(state.range(0)), 2));
  const std::vector<EgoQuery> queries = EgoQueries(3);
  std::size_t next = 0;
  for (auto _ : state) {
    const EgoQuery& query = queries[next++ % queries.size()];
    benchmark::DoNotOptimize(world.InCollision(query.ego, query.t_s, 0.1));
  }
  state.counters["narrowphase_per_query"] = static_cast<double>(world.narrowphase_checks()) /
                                            static_cast<double>(world.collision_checks());
}
BENCHMARK(BM_InCollision)->Arg(1000)->Arg(5000)->Arg(20000)->Unit(benchmark::kMicrosecond);

// The time axis scale changes only the broad phase's tree, not the answers: the default (10 m/s)
// against slower and faster scales, at 5 k objects.
void BM_InCollisionByTimeScale(benchmark::State& state) {
  CollisionWorldOptions options;
  options.time_scale_m_per_s = static_cast<double>(state.range(1));
  const CollisionWorld world(AgentSlices(static_cast<int>(state.range(0)), 2), options);
  const std::vector<EgoQuery> queries = EgoQueries(3);
  std::size_t next = 0;
  for (auto _ : state) {
    const EgoQuery& query = queries[next++ % queries.size()];
    benchmark::DoNotOptimize(world.InCollision(query.ego, query.t_s, 0.1));
  }
}
BENCHMARK(BM_InCollisionByTimeScale)
    ->ArgsProduct({{5000}, {1, 3, 10, 30, 100}})
    ->Unit(benchmark::kMicrosecond);

void BM_Query(benchmark::State& state) {
  const CollisionWorld world(AgentSlices(static_cast<int>(state.range(0)), 2));
  const std::vector<EgoQuery> queries = EgoQueries(3);
  std::size_t next = 0;
  for (auto _ : state) {
    const EgoQuery& query = queries[next++ % queries.size()];
    benchmark::DoNotOptimize(world.Query(query.ego, query.t_s, 0.1));
  }
}
BENCHMARK(BM_Query)->Arg(1000)->Arg(5000)->Arg(20000)->Unit(benchmark::kMicrosecond);

void BM_ObjectsNear(benchmark::State& state) {
  const CollisionWorld world(AgentSlices(static_cast<int>(state.range(0)), 2));
  const std::vector<EgoQuery> queries = EgoQueries(3);
  std::size_t next = 0;
  for (auto _ : state) {
    const EgoQuery& query = queries[next++ % queries.size()];
    // A 5 m clearance disc over one refinement step (0.1 s).
    benchmark::DoNotOptimize(
        world.ObjectsNear(query.ego.center, 5.0, query.t_s, query.t_s + 0.1, 0.05));
  }
}
BENCHMARK(BM_ObjectsNear)->Arg(1000)->Arg(5000)->Arg(20000)->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace occplan::collision
