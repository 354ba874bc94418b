// The procedural traffic generator: occplan's built-in default source of scenes.
//
// GenerateScenarioSpec() samples a random road layout (straight road, T-junction, four-way
// intersection or parking lot) and a random but plausible traffic situation on it, as a
// ScenarioSpec; GenerateScene() compiles that spec with CompileScenario(). Scenes are built so
// that hidden agents can be inferred from what the ego saw: pedestrians seen on the sidewalk
// who then step out between parked cars, vehicles seen early that pass behind a truck, cars
// that brake for a crossing pedestrian the ego cannot see, queues behind a stopped car.
// docs/generator.md lists every mechanism and the distribution of every random choice.
//
// Determinism: the same options and seed always give a byte-identical spec and Scene, on every
// standard library (the generator maps std::mt19937_64's raw output to numbers itself).
#pragma once

#include <cstdint>
#include <optional>

#include "occplan/scenario/spec.h"
#include "occplan/scene/scene.h"

namespace occplan {

/// What the generator may sample. Ranges are inclusive [min, max]; min == max fixes a value.
/// Counts are upper bounds of what is attempted: an agent that finds no free, conflict-free
/// place on the map is left out rather than placed badly.
struct GeneratorOptions {
  /// Road layout; sampled uniformly from the four layouts when unset.
  std::optional<LayoutKind> layout;

  /// Driving lanes each way, sampled uniformly (1..4; the parking lot ignores it).
  int min_lanes_per_direction = 1;
  int max_lanes_per_direction = 2;  ///< See min_lanes_per_direction.
  /// Driving lane width [m], sampled uniformly.
  double min_lane_width_m = 3.2;
  double max_lane_width_m = 3.8;  ///< See min_lane_width_m.
  /// Road arm length [m] (straight: half the road length), sampled uniformly. It must leave
  /// room for the ego to start max_ego_start_distance_m before the junction.
  double min_arm_length_m = 60.0;
  double max_arm_length_m = 80.0;  ///< See min_arm_length_m.
  /// Probability that the layout has a parking lane along each outer kerb.
  double parking_lane_probability = 0.9;
  /// Probability that the layout has buildings along the roads / at the corners.
  double buildings_probability = 0.8;
  /// Probability that the layout has crosswalks.
  double crosswalks_probability = 0.8;

  /// Fraction of parking spaces with a parked vehicle, sampled uniformly once per scene.
  double min_parking_occupancy = 0.45;
  double max_parking_occupancy = 0.9;  ///< See min_parking_occupancy.
  /// Probability that a parked vehicle is a van (larger box) instead of a car.
  double parked_van_probability = 0.2;
  /// Probability, per pair of free neighbouring spaces, of a parked box truck spanning both.
  double parked_truck_probability = 0.15;

  /// Moving vehicles besides the ego (queue followers included), sampled uniformly.
  int min_moving_vehicles = 3;
  int max_moving_vehicles = 10;  ///< See min_moving_vehicles.
  /// Probability that a moving vehicle is a truck (a long box that hides what follows it).
  double moving_truck_probability = 0.15;
  /// Probability that a moving vehicle heading into a junction stops at its stop line.
  double stop_at_junction_probability = 0.35;
  /// Probability that a vehicle stopped at a stop line has a queue of 1..3 followers.
  double queue_probability = 0.6;

  /// Pedestrians walking or standing on sidewalks, sampled uniformly.
  int min_pedestrians = 2;
  int max_pedestrians = 8;  ///< See min_pedestrians.
  /// Probability that a sidewalk pedestrian stands still for the whole scene.
  double standing_pedestrian_probability = 0.2;
  /// Probability that the scene has a pedestrian who walks along the sidewalk and then steps
  /// out into the road between two parked vehicles ahead of the ego.
  double crossing_between_parked_probability = 0.6;
  /// Probability that the scene has a pedestrian crossing at a crosswalk (needs crosswalks).
  double crossing_at_crosswalk_probability = 0.6;
  /// Probability that the scene has a cyclist or pedestrian who comes out of an alley between
  /// two buildings ahead of the ego and crosses the road (needs buildings with alleys).
  double alley_crossing_probability = 0.4;
  /// Probability that the alley crosser is a cyclist (3..6 m/s) rather than a pedestrian.
  double alley_cyclist_share = 0.5;
  /// Walking speed [m/s], sampled uniformly per pedestrian.
  double min_walking_speed_mps = 0.9;
  double max_walking_speed_mps = 1.7;  ///< See min_walking_speed_mps.

  /// Cyclists riding along the kerb lanes, sampled uniformly.
  int min_cyclists = 0;
  int max_cyclists = 2;  ///< See min_cyclists.

  /// The ego's desired and initial speed [m/s], sampled uniformly.
  double min_ego_speed_mps = 6.0;
  double max_ego_speed_mps = 12.0;  ///< See min_ego_speed_mps.
  /// Distance [m] from the ego's start to the junction entry (or the first crosswalk on its
  /// route, or the middle of its route), sampled uniformly.
  double min_ego_start_distance_m = 20.0;
  double max_ego_start_distance_m = 40.0;  ///< See min_ego_start_distance_m.
};

/// Throws std::invalid_argument naming the field and its value for a min above its max, a
/// negative count or length, a probability outside [0, 1], or a non-finite number.
void ValidateGeneratorOptions(const GeneratorOptions& options);

/// Samples a scenario; its name is "gen-<layout>-<seed>". Deterministic in (options, seed).
/// Throws std::invalid_argument for invalid options only.
ScenarioSpec GenerateScenarioSpec(const GeneratorOptions& options, std::uint64_t seed);

/// CompileScenario(GenerateScenarioSpec(options, seed)).
Scene GenerateScene(const GeneratorOptions& options, std::uint64_t seed);

}  // namespace occplan
