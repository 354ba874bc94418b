// What a learned predictor says about one observed scene, in the SCENE frame.
//
// A Prediction has one entry per anchor the model was queried with (observed-agent anchors
// first, then grid anchors over the occluded area, as in the Observation): the probability
// that an agent is there, its class, where exactly it is and where it goes. Positions are in
// metres and headings in radians in the scene frame of the Scene that was observed (the model
// works in the ego frame; the predictor maps everything back), times in seconds after the
// scene's current step.
#pragma once

#include <array>
#include <optional>
#include <string>
#include <vector>

#include "occplan/scene/geometry.h"

namespace occplan {

/// One trajectory mode of an anchor.
struct PredictedMode {
  double probability = 0.0;  ///< In [0, 1]; an anchor's modes sum to 1.
  /// Positions at 0.1 s, 0.2 s, ... after the current step (model::kFutureSteps of them) [m],
  /// scene frame.
  std::vector<Vec2> points;
};

/// The prediction at one anchor.
struct AnchorPrediction {
  Vec2 anchor;                 ///< The query point [m], scene frame.
  bool is_grid = false;        ///< A grid anchor (occluded area); else an observed agent's anchor.
  int observation_index = -1;  ///< Index into Observation::anchors.
  int track_index = -1;        ///< Observed-agent anchors: the observed track; -1 for grid anchors.
  /// Probability in [0, 1] that an agent is at this anchor (MatchInformer: 1 − p(no-class);
  /// SceneInformer: p(occupied)).
  double occupancy = 0.0;
  /// Probabilities of vehicle, pedestrian and cyclist given that an agent is there (they sum
  /// to 1). Empty for models without a class head (SceneInformer's two-way head).
  std::optional<std::array<double, 3>> class_given_occupied;
  /// Whether the model predicts the agent's own position and heading (MatchInformer). When
  /// false, `position` is the anchor and `heading` 0.
  bool has_pose = false;
  Vec2 position;                     ///< Predicted agent centre [m], scene frame.
  double heading = 0.0;              ///< Predicted heading [rad], scene frame, (-π, π].
  std::vector<PredictedMode> modes;  ///< Most likely first.
};

/// A model's prediction for one observation.
struct Prediction {
  std::string model;             ///< The model variant ("matchinformer" or "sceneinformer").
  std::string scenario_id;       ///< Scene::scenario_id() of the observed scene.
  int current_step = 0;          ///< The scene step predicted from.
  double step_duration_s = 0.1;  ///< Time between trajectory points [s].
  std::vector<AnchorPrediction> anchors;  ///< In the model's anchor order (see the file comment).

  /// Indices into `anchors` with occupancy > `threshold`, most probable first.
  std::vector<int> Positives(double threshold = 0.5) const;
};

/// The prediction as a JSON document (docs/predict.md gives the schema).
std::string PredictionToJson(const Prediction& prediction);

}  // namespace occplan
