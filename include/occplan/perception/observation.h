// Observation: what the ego can see of a Scene, and the anchors a predictor reasons over.
//
// Bird's-eye occlusion from the ego sensor at each of the 11 history steps (current step and
// the 10 before it). Occluders follow SceneInformer's definition: one focal occluder (an agent
// within `focal_occluder_radius_m` of the ego) always casts its shadow, every other agent casts
// one with probability = the occlusion level, static obstacles always do. An agent is observed
// at a step when its box centre is within sensor range and not inside any shadow (its own
// shadow excepted). All positions are in the scene frame [m].
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "occplan/scene/geometry.h"
#include "occplan/scene/scene.h"

namespace occplan {

/// Options of the observation model. Loadable from YAML (see docs/).
struct ObservationOptions {
  double occlusion_level = 1.0;          ///< Probability p in [0, 1] that a non-focal agent occludes.
  double sensor_range_m = 50.0;          ///< Nothing beyond this distance from the sensor is seen [m].
  double focal_occluder_radius_m = 30.0; ///< The focal occluder is drawn among agents this close [m].
  int history_steps = 11;                ///< Steps observed: current and the (history_steps-1) before.
  double sensor_forward_offset_m = 0.0;  ///< Sensor position along the ego heading from its centre [m].
  double anchor_spacing_m = 1.5;         ///< Grid spacing of occluded-area anchors [m].
  int max_grid_anchors = 500;            ///< Cap on grid anchors (deterministic subsample above it).
  bool static_obstacles_occlude = true;  ///< Buildings and walls cast shadows (SceneInformer: no).
  /// Grid anchors may lie inside static obstacles (buildings, walls). false: none is placed
  /// there, since no agent can stand inside one, and the cap covers the open ground more densely.
  /// true by default: the shipped checkpoints were trained on anchors everywhere occluded.
  bool anchors_inside_static_obstacles = true;
};

/// One shadow cast at one step: the region behind an occluder, as a convex-ish polygon
/// (occluder's silhouette edge to the sensor range), with the occluder it comes from.
struct Shadow {
  std::vector<Vec2> polygon;  ///< CCW polygon [m], scene frame.
  int occluder_track = -1;    ///< Track index of the occluding agent; -1 for a static obstacle.
  int occluder_feature = -1;  ///< Map feature index of the static obstacle; -1 for an agent.
};

enum class AnchorKind : int {
  kGrid = 1,           ///< A point of the 1.5 m grid over the occluded region.
  kObservedAgent = 2,  ///< The last observed position of an observed agent.
};

/// A query point for the predictor.
struct Anchor {
  Vec2 position;                     ///< [m], scene frame.
  AnchorKind kind = AnchorKind::kGrid;
  int track_index = -1;              ///< Observed-agent anchors: the agent's track index.
};

/// A ground-truth agent hidden at the current step (a label for training and evaluation).
struct HiddenAgent {
  int track_index = -1;   ///< Index into Scene::tracks().
  int label_anchor = -1;  ///< Index into Observation::anchors of the nearest grid anchor; -1 if none.
};

/// Everything the ego knows at the current step, plus the labels.
struct Observation {
  int first_step = 0;                       ///< Scene step index of history entry 0.
  int current_step = 10;                    ///< Scene step index of "now" (last history entry).
  std::vector<Vec2> sensor_positions;       ///< Sensor position per history entry [m].
  int focal_occluder = -1;                  ///< Track index of the focal occluder; -1 when none exists.
  std::vector<int> occluding_tracks;        ///< Track indices that cast shadows (drawn once per observation).
  /// visible[track][h]: the agent is observed at history entry h (false where its state is invalid).
  std::vector<std::vector<std::uint8_t>> visible;
  /// Tracks restricted to the history window, states invalidated where not visible.
  /// observed_tracks[i] corresponds to Scene track i; the ego is always fully observed.
  std::vector<Track> observed_tracks;
  std::vector<Shadow> current_shadows;      ///< Shadows at the current step.
  std::vector<Anchor> anchors;              ///< Observed-agent anchors first, then grid anchors.
  int num_grid_anchors = 0;                 ///< How many of `anchors` are grid anchors.
  std::vector<HiddenAgent> hidden_agents;   ///< Agents valid but not visible at the current step, within range.
  std::vector<int> observed_agents;         ///< Track indices visible at the current step (ego excluded).
  double sensor_range_m = 50.0;             ///< Copied from the options, for consumers.

  // Occluder geometry at the current step, kept so that IsOccludedNow answers exactly (segment
  // tests against these shapes, not against the shadow polygons). Filled by Observe.
  Vec2 current_sensor_position;                    ///< Sensor at the current step [m], scene frame.
  /// Boxes of the agents occluding now [m], scene frame.
  std::vector<OrientedBox> current_occluder_boxes;
  std::vector<int> current_occluder_box_tracks;  ///< Track index of each current_occluder_boxes box.
  /// Static obstacle polygons occluding now [m], scene frame (closed: last vertex joins the first).
  std::vector<std::vector<Vec2>> current_occluder_polygons;

  /// Whether point p is inside the occluded region at the current step: within sensor range of
  /// the current sensor position and the segment sensor→p touches an occluder's box or polygon
  /// (points inside an occluder count as occluded). See docs/occlusion.md.
  bool IsOccludedNow(const Vec2& p) const;
};

/// Whether the segment from → to touches none of `boxes` and none of `polygons` (closed
/// polygons, as static obstacles): the line of sight between two points, with the ray-caster's
/// own segment tests. The closed loop's reactive agents use it to ask whether they can see the
/// ego (sim/reactive_agents.h).
bool SightLineClear(const Vec2& from, const Vec2& to, const std::vector<OrientedBox>& boxes,
                    const std::vector<const std::vector<Vec2>*>& polygons);

/// Checks every option; throws std::invalid_argument naming the field and its value: level in
/// [0, 1], range > 0, focal radius >= 0, history_steps >= 1, spacing > 0 (and not so small that
/// the anchor grid explodes), max_grid_anchors >= 1, every value finite.
void ValidateObservationOptions(const ObservationOptions& options);

/// Parses options from a YAML mapping whose keys are the field names (missing keys keep their
/// defaults, an empty document gives the defaults). Throws std::invalid_argument naming
/// `source_name`, the line, the field and the value for an unknown or repeated key, a value of
/// the wrong type, or a value out of range.
ObservationOptions ParseObservationOptionsYaml(const std::string& yaml_text,
                                               const std::string& source_name);

/// Writes every option as a YAML mapping that ParseObservationOptionsYaml reads back exactly.
std::string ObservationOptionsToYaml(const ObservationOptions& options);

/// Ray-casts the scene from the ego and builds anchors and labels. `seed` fixes the draw of
/// which agents occlude and of the focal occluder; the same inputs give the same Observation.
/// Throws std::invalid_argument for options out of range (naming the field and value).
Observation Observe(const Scene& scene, const ObservationOptions& options, std::uint64_t seed);

}  // namespace occplan
