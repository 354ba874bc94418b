// Road layouts: the map features and the named lanes of each LayoutKind.
//
// Right-hand traffic. The layout's origin is the centre of the road (straight), of the junction
// box (t-junction, intersection), or of the lot (parking lot). Lane names (docs/scenario-format.md
// lists them for every layout):
//   straight:     "east_K" (drives +x, south half), "west_K" (drives -x, north half); K = 1 is
//                 the kerb-side lane.
//   junctions:    arms "west", "east", "south", "north" (a t-junction has west, east, south).
//                 "<arm>_in_K" leads towards the junction, "<arm>_out_K" away from it, and
//                 "<from>_to_<to>_K" crosses the junction box (through or turning).
//   parking lot:  see docs/scenario-format.md.
#pragma once

#include <string>
#include <vector>

#include "occplan/scenario/spec.h"
#include "occplan/scene/geometry.h"
#include "occplan/scene/scene.h"

namespace occplan {

/// A drivable lane with a name, for routes.
struct NamedLane {
  std::string name;                     ///< E.g. "east_1", "west_in_1", "west_to_north_1".
  std::vector<Vec2> points;             ///< Centreline in driving direction [m].
  double speed_limit_mps = 0.0;         ///< [m/s]
  std::vector<std::string> successors;  ///< Lanes one may continue on at the end.
  std::int64_t feature_id = 0;          ///< Id of its kLaneCenter MapFeature.
};

/// The built layout: map features plus the structure the compiler and generator need.
struct RoadMap {
  LayoutSpec spec;                               ///< What it was built from.
  std::vector<MapFeature> features;              ///< Every map feature (lanes, edges, buildings...).
  std::vector<NamedLane> lanes;                  ///< Drivable lanes by name.
  std::vector<OrientedBox> parking_spaces;       ///< Where a parked car may stand (heading along the kerb / into the space).
  std::vector<std::vector<Vec2>> sidewalk_paths; ///< Walking lines along the sidewalks [m].
  std::vector<std::vector<Vec2>> crossing_paths; ///< Walking lines across each crosswalk [m].
  /// The middle line of each alley between two building blocks, from the row's back to the
  /// block fronts facing the road [m]; where the generator's alley crossers come from.
  std::vector<std::vector<Vec2>> alley_paths;
  double half_extent_m = 0.0;                    ///< The map fits in [-half_extent, half_extent]^2.

  /// The lane with this name, or nullptr.
  const NamedLane* FindLane(const std::string& name) const;
  /// True when p lies on the map (inside the half extent); used to reject agents off the map.
  bool Contains(const Vec2& p) const;
};

/// Builds the layout. Throws InvalidScenarioError for geometry out of range (naming the field).
RoadMap BuildRoadMap(const LayoutSpec& spec);

/// The polyline a route follows: its lanes joined in order (each must be a successor of the
/// previous one), or its explicit points. Throws InvalidScenarioError naming an unknown lane.
std::vector<Vec2> ResolveRoute(const RoadMap& map, const RouteSpec& route,
                               const std::string& owner_for_errors);

/// Simulates the spec's behaviours into a Scene of 91 steps at 0.1 s, current index 10, the ego
/// at track index 0. Deterministic. Throws InvalidScenarioError naming the agent and field.
Scene CompileScenario(const ScenarioSpec& spec);

/// Opt-in allocator tuning for programs that build many scenes in a row (benchmarks, data
/// pipelines): with glibc, keeps up to 32 MiB of freed heap in the process instead of returning
/// it to the kernel after every scene (mallopt M_TRIM_THRESHOLD), which roughly doubles the
/// generator's throughput on junction layouts (docs/benchmarks.md). Process-wide; does nothing
/// and returns false when MALLOC_TRIM_THRESHOLD_, MALLOC_TOP_PAD_ or GLIBC_TUNABLES is set or
/// the C library is not glibc. Returns true when the setting was applied.
bool TuneAllocatorForSceneGeneration();

}  // namespace occplan
