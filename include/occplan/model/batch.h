// Tensors at the seam between perception and the learned predictors.
//
// An Observation (include/occplan/perception/observation.h) becomes a SceneSample: every
// position, heading and velocity in the EGO FRAME at the current step (origin at the ego's
// current centre, +x along its current heading; metres, radians, metres per second). Samples
// are padded and stacked into a SceneBatch; masks say what is real. TargetBatch holds the labels
// the losses and the metrics need, in the same frame. All tensors are float32 on the CPU unless
// moved; shapes are written as [B, ...] with B the batch size.
#pragma once

#include <torch/torch.h>

#include <cstdint>
#include <string>
#include <vector>

namespace occplan::model {

/// Fixed sizes of the input encoding (SceneInformer's layout, sceneinformer.md "Data").
inline constexpr int kHistorySteps = 11;      ///< Current step + 10 before it (1 s at 10 Hz).
inline constexpr int kFutureSteps = 40;       ///< Predicted steps (4 s at 10 Hz).
inline constexpr int kAgentStepFeatures = 11; ///< x, y, heading, vx, vy, valid, dx, dy, dheading, width, length.
inline constexpr int kMapPointFeatures = 10;  ///< x, y, dx, dy, one-hot of 6 map types.
inline constexpr int kNumClasses = 4;         ///< vehicle, pedestrian, cyclist, no-class (last).
inline constexpr int kNoClass = 3;            ///< Index of the no-class (empty anchor) class.

/// One padded batch of model inputs.
struct SceneBatch {
  torch::Tensor agent_features;  ///< [B, A, kHistorySteps, kAgentStepFeatures]; hidden steps zeroed, valid = 0.
  torch::Tensor agent_type;      ///< [B, A] int64: 0 vehicle, 1 pedestrian, 2 cyclist (other → vehicle).
  torch::Tensor agent_mask;      ///< [B, A] bool: true for a real observed agent (ego included, at index 0).
  torch::Tensor map_features;    ///< [B, P, L, kMapPointFeatures]: P polylines of up to L points.
  torch::Tensor map_point_mask;  ///< [B, P, L] bool: real points.
  torch::Tensor map_mask;        ///< [B, P] bool: real polylines.
  torch::Tensor anchors;         ///< [B, N, 2] anchor positions (ego frame, metres).
  torch::Tensor anchor_mask;     ///< [B, N] bool: real anchors.
  torch::Tensor anchor_is_grid;  ///< [B, N] bool: grid (occluded-area) anchor, else an observed-agent anchor.

  int batch_size() const { return static_cast<int>(anchors.size(0)); }
  /// Moves every tensor to `device`.
  SceneBatch To(const torch::Device& device) const;
};

/// Labels for one batch (ego frame). G = the most ground-truth agents of any sample in the batch.
struct TargetBatch {
  torch::Tensor gt_position;      ///< [B, G, 2] current position.
  torch::Tensor gt_heading;       ///< [B, G] current heading (rad).
  torch::Tensor gt_class;         ///< [B, G] int64 in [0, 3): vehicle, pedestrian, cyclist.
  torch::Tensor gt_future;        ///< [B, G, kFutureSteps, 2] future positions (ego frame).
  torch::Tensor gt_future_valid;  ///< [B, G, kFutureSteps] bool.
  torch::Tensor gt_mask;          ///< [B, G] bool: a real ground-truth agent.
  torch::Tensor gt_hidden;        ///< [B, G] bool: hidden at the current step (else observed).
  /// [B, G] int64: SceneInformer's label anchor — for a hidden agent the nearest grid anchor,
  /// for an observed agent its own observed-agent anchor; −1 when there is none.
  torch::Tensor gt_label_anchor;

  TargetBatch To(const torch::Device& device) const;
};

/// What every model configuration returns. N = anchors, M = trajectory modes.
struct ModelOutput {
  /// [B, N, C] class logits: C = kNumClasses for MatchInformer (no-class last), C = 2 for
  /// SceneInformer (free, occupied).
  torch::Tensor class_logits;
  /// [B, N, 2] predicted agent position (ego frame): the anchor plus the positional head's
  /// offset; the anchor itself for configurations without a positional head.
  torch::Tensor position;
  /// [B, N, 2] predicted heading as (cos, sin) on the unit circle; (1, 0) when not predicted.
  torch::Tensor heading;
  /// [B, N, M, kFutureSteps, 2] trajectory modes as absolute positions in the ego frame.
  torch::Tensor trajectories;
  torch::Tensor mode_logits;  ///< [B, N, M].
  /// The same heads on the tokens of each earlier decoder layer (layer 1 first; decoder_layers
  /// − 1 entries), for ModelConfig::auxiliary_losses. Filled only in training mode with that
  /// setting on; empty otherwise (inference never computes them). Their own `auxiliary` is empty.
  std::vector<ModelOutput> auxiliary;

  /// [B, N] probability that the anchor holds an agent (1 − p(no-class), or p(occupied)).
  torch::Tensor OccupancyProbability() const;
};

/// The occupancy rule of ModelOutput::OccupancyProbability on class probabilities [..., C]
/// (softmax of `class_logits`, any dtype): p(occupied) for C = 2, else 1 − p(no-class, last).
torch::Tensor OccupancyFromClassProbabilities(const torch::Tensor& probabilities);

}  // namespace occplan::model
