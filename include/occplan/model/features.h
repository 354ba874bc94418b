// From an Observation to the model's input tensors and labels (docs/model-inputs.md).
//
// MakeSceneSample() encodes what the ego saw as SceneInformer does (sceneinformer.md "Data"):
// per-step agent features of the observed histories, thinned and chunked map polylines, and
// the anchors, every value in the EGO FRAME at the current step (origin at the ego's current box
// centre, +x along its current heading; metres, radians, metres per second). MakeSampleTargets()
// builds the labels of the same sample; CollateScenes() / CollateTargets() pad and stack samples
// into the SceneBatch / TargetBatch of include/occplan/model/batch.h.
//
// A sample is plain data (no tensors): building it needs no LibTorch call, so samples can be
// made on any number of threads; only the collation creates tensors.
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include "occplan/model/batch.h"
#include "occplan/perception/observation.h"
#include "occplan/scene/geometry.h"
#include "occplan/scene/scene.h"

namespace occplan::model {

/// Number of map types in the one-hot part of a map point (SceneInformer's six slots).
inline constexpr int kMapTypes = 6;

/// The six one-hot map slots. occplan's ten MapFeatureTypes share them as MapTypeSlot() says;
/// slot 5 holds buildings and walls (occluders), which SceneInformer's maps lack.
enum class MapSlot : int {
  kLane = 0,            ///< Lane centrelines.
  kRoadLine = 1,        ///< Painted lines.
  kRoadEdge = 2,        ///< Road edges.
  kWalkway = 3,         ///< Crosswalks and sidewalks (where pedestrians walk).
  kOther = 4,           ///< Stop signs, speed bumps, driveways, parking spaces.
  kStaticObstacle = 5,  ///< Buildings, walls and other fixed occluders.
};

/// The one-hot slot of a map feature type (see MapSlot and docs/model-inputs.md).
MapSlot MapTypeSlot(MapFeatureType type);

/// The model's agent type index: 0 vehicle, 1 pedestrian, 2 cyclist; kOther counts as a vehicle.
int AgentTypeIndex(AgentType type);

/// How an Observation becomes a SceneSample. Sizes are caps; a sample is never padded.
struct FeatureOptions {
  /// Most agents kept, the ego included (always index 0); the others nearest to the ego first
  /// (distance of their last observed position to the ego's current position). >= 1.
  int max_agents = 64;
  /// Most map polylines (chunks) kept, nearest first by their closest point to the ego. >= 0.
  int max_polylines = 256;
  /// Points per polyline chunk: thinned polylines are split into chunks of at most this many
  /// points (consecutive chunks share no point). >= 2.
  int max_points_per_polyline = 20;
  /// Thinning: a map point is kept only when it is at least this far from the last kept point
  /// of its polyline [m] (SceneInformer: 1.5 m). The last point of a polyline is always kept.
  /// > 0.
  double min_point_spacing_m = 1.5;
  /// Densifying: after thinning, segments longer than this are split evenly [m], so that a long
  /// straight edge stays present near the ego. Must be >= 2 * min_point_spacing_m.
  double max_point_spacing_m = 3.0;
  /// Map points farther than this from the ego's current position are dropped [m]; a polyline
  /// is cut where points are dropped. > 0.
  double map_range_m = 90.0;
  /// Most anchors kept; 0 = all of the Observation's anchors (<= max_grid_anchors + observed).
  /// Above the cap the observed-agent anchors are kept first, then grid anchors at an even
  /// stride over the Observation's grid order. >= 0.
  int max_anchors = 0;
};

/// Throws std::invalid_argument naming the field and its value when an option is out of range.
void ValidateFeatureOptions(const FeatureOptions& options);

/// Indices of the per-step agent features (kAgentStepFeatures of them).
enum AgentFeature : int {
  kAgentX = 0,        ///< Box centre x [m], ego frame.
  kAgentY = 1,        ///< Box centre y [m], ego frame.
  kAgentHeading = 2,  ///< Heading [rad], ego frame, in (-pi, pi].
  kAgentVx = 3,       ///< Velocity x [m/s], ego frame.
  kAgentVy = 4,       ///< Velocity y [m/s], ego frame.
  kAgentValid = 5,    ///< 1 where the agent was observed at this step, else 0 (all features 0).
  kAgentDx = 6,       ///< x minus the previous step's x [m]; 0 at step 0 or next to an unseen step.
  kAgentDy = 7,       ///< y minus the previous step's y [m]; as kAgentDx.
  kAgentDheading = 8,  ///< Heading change from the previous step [rad], wrapped; as kAgentDx.
  kAgentWidth = 9,     ///< Box width [m].
  kAgentLength = 10,   ///< Box length [m].
};

/// Indices of the map point features (kMapPointFeatures of them).
enum MapPointFeature : int {
  kMapX = 0,   ///< Point x [m], ego frame.
  kMapY = 1,   ///< Point y [m], ego frame.
  kMapDx = 2,  ///< Next thinned point minus this one, x [m] (the last point: this minus previous).
  kMapDy = 3,  ///< As kMapDx, y [m]. Both 0 for a one-point feature (a stop sign).
  kMapOneHot = 4,  ///< First of the kMapTypes one-hot slots (slot s at kMapOneHot + s).
};

/// One observed agent of a sample.
struct SampleAgent {
  int track_index = -1;  ///< Index into Scene::tracks().
  int type = 0;          ///< AgentTypeIndex of the track's type.
  /// features[h][f]: history step h (0 oldest, kHistorySteps - 1 the current step), feature f
  /// (AgentFeature). Steps the ego did not see, or before the scene's first step, are all 0.
  std::array<std::array<float, kAgentStepFeatures>, kHistorySteps> features{};
};

/// One map polyline chunk of a sample.
struct SamplePolyline {
  int feature_index = -1;  ///< Index into Scene::map_features() it comes from.
  /// points[k][f]: point k in polyline order, feature f (MapPointFeature);
  /// 1 <= points.size() <= FeatureOptions::max_points_per_polyline.
  std::vector<std::array<float, kMapPointFeatures>> points;
  float closest_distance_m = 0.0f;  ///< Distance of its nearest point to the ego [m].
};

/// One anchor of a sample.
struct SampleAnchor {
  float x = 0.0f;              ///< [m], ego frame.
  float y = 0.0f;              ///< [m], ego frame.
  bool is_grid = false;        ///< Grid (occluded-area) anchor, else an observed-agent anchor.
  int observation_index = -1;  ///< Index into Observation::anchors.
  int track_index = -1;        ///< Observed-agent anchors: the agent's track index; else -1.
};

/// Ego frame → scene frame for points and headings, the inverse of SceneSample::ToEgoFrame:
/// p = R(ego_heading) p' + ego_position. Cos and sin are taken once, for loops over many points.
struct EgoToScene {
  EgoToScene(const Vec2& ego_position, double ego_heading);
  Vec2 Point(const Vec2& ego_point) const;       ///< [m], ego frame → scene frame.
  double Heading(double ego_heading_rad) const;  ///< [rad], wrapped to (−π, π].

  Vec2 origin;           ///< The ego frame's origin in the scene frame [m].
  double heading = 0.0;  ///< The ego frame's +x direction in the scene frame [rad].
  double cos_h = 1.0, sin_h = 0.0;
};

/// The model input of one sample, unpadded, plus the frame change that produced it.
struct SceneSample {
  /// Ego pose at the current step in the scene frame: the ego frame's origin [m] and +x
  /// direction [rad]. Scene point p maps to R(-ego_heading) (p - ego_position).
  Vec2 ego_position;
  double ego_heading = 0.0;
  std::vector<SampleAgent> agents;        ///< The ego first, then by distance (see FeatureOptions).
  std::vector<SamplePolyline> polylines;  ///< Nearest first.
  std::vector<SampleAnchor> anchors;      ///< Observed-agent anchors first, then grid anchors.

  /// Scene frame → ego frame for a point [m].
  Vec2 ToEgoFrame(const Vec2& scene_point) const;
  /// The way back, ego frame → scene frame (the model's outputs are in the ego frame).
  EgoToScene SceneFrame() const { return EgoToScene(ego_position, ego_heading); }
  /// Index into `anchors` of Observation::anchors[observation_index]; -1 when not kept.
  int AnchorOf(int observation_index) const;
};

/// One ground-truth agent of a sample (ego frame).
struct TargetAgent {
  int track_index = -1;  ///< Index into Scene::tracks().
  Vec2 position;         ///< True box centre at the current step [m], ego frame.
  double heading = 0.0;  ///< True heading at the current step [rad], ego frame, (-pi, pi].
  int class_index = 0;   ///< AgentTypeIndex: 0 vehicle, 1 pedestrian, 2 cyclist (other → 0).
  /// True positions at steps current + 1 .. current + kFutureSteps [m], ego frame; (0, 0)
  /// where invalid.
  std::array<Vec2, kFutureSteps> future{};
  /// Whether the track is valid at that future step (false beyond the scene's last step).
  std::array<bool, kFutureSteps> future_valid{};
  bool hidden = false;  ///< Hidden at the current step (Observation::hidden_agents).
  /// Index into SceneSample::anchors: a hidden agent's nearest grid anchor
  /// (HiddenAgent::label_anchor; when FeatureOptions::max_anchors dropped that one, the nearest
  /// grid anchor kept), an observed agent's own observed-agent anchor; -1 when none (no grid
  /// anchor at all).
  int label_anchor = -1;
};

/// The labels of one sample: hidden agents first (Observation::hidden_agents order), then the
/// observed agents (Observation::observed_agents order, the ego excluded).
struct SampleTargets {
  std::vector<TargetAgent> agents;
};

/// Encodes `observation` of `scene` (see the file comment and docs/model-inputs.md). Throws
/// std::invalid_argument for bad options or an Observation that does not belong to the scene.
SceneSample MakeSceneSample(const Scene& scene, const Observation& observation,
                            const FeatureOptions& options = {});

/// The labels of `observation`, in the frame of `sample` (made from the same observation).
SampleTargets MakeSampleTargets(const Scene& scene, const Observation& observation,
                                const SceneSample& sample);

/// Pads and stacks samples. Padded sizes are the batch's largest A, P, L, N (each at least 1,
/// so that no tensor is empty); padded values are 0 and masks false. Throws
/// std::invalid_argument for an empty vector.
SceneBatch CollateScenes(const std::vector<SceneSample>& samples);

/// Pads and stacks labels to the batch's largest G (at least 1); padded values 0, masks false,
/// gt_label_anchor -1. Throws std::invalid_argument for an empty vector.
TargetBatch CollateTargets(const std::vector<SampleTargets>& targets);

}  // namespace occplan::model
