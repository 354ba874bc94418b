// Training losses of the two model configurations (docs/training.md gives the equations).
//
// MatchInformer (the paper, eqs. 4–8): every real anchor is first paired one-to-one with a
// ground-truth agent or with "no object" by Hungarian matching on a position + class cost; the
// loss then asks matched anchors for their agent's class, position, heading and future, and
// unmatched anchors for the no-class label.
// SceneInformer (the baseline, ../shared/reference/sceneinformer.md): every agent labels its
// nearest anchor (not one-to-one); a two-way weighted cross-entropy asks for occupied/free and a
// winner-takes-all trajectory loss is applied to the labelled anchors.
//
// Both losses share one shape: an assignment σ [B, N] (for every anchor, the index of the
// ground-truth agent it answers for, or −1) followed by per-anchor terms. All tensors follow
// include/occplan/model/batch.h (ego frame, metres, radians).
#pragma once

#include <torch/torch.h>

#include "occplan/model/batch.h"

namespace occplan::train {

/// Weights of the Hungarian matching cost C[g, n] = λ_pos·‖p̂_n − p_g‖₂ − λ_class·p̂_n[class_g].
struct MatchCostWeights {
  /// λ_pos, per metre of distance between the predicted anchor position and the agent.
  double lambda_pos = 1.0;
  /// λ_class, per unit of predicted probability of the agent's class (dimensionless).
  double lambda_class = 1.0;
};

/// Options of the MatchInformer loss.
struct MatchInformerLossOptions {
  /// Matching cost weights (λ_pos, λ_class).
  MatchCostWeights matching;
  /// ω1: weight of the class cross-entropy (all real anchors).
  double omega_class = 1.0;
  /// ω2: weight of the positional loss (position MSE + heading term) of matched anchors.
  double omega_pos = 1.0;
  /// ω3: weight of the trajectory loss (mode CE + WTA regression) of matched anchors.
  double omega_traj = 1.0;
  /// Weight of the no-class term relative to a matched anchor's class term (DETR uses 0.1).
  double no_class_weight = 0.1;
  /// Whether the trajectory terms enter the total (false = the paper's "w/o traj" ablation;
  /// the terms are still computed and reported).
  bool trajectory_loss = true;
};

/// Options of the SceneInformer loss.
struct SceneInformerLossOptions {
  /// Cross-entropy weight of the "free" class (class 0).
  double free_weight = 1.0;
  /// Cross-entropy weight of the "occupied" class (class 1); the baseline uses 50.
  double occupied_weight = 50.0;
  /// Whether the trajectory terms enter the total.
  bool trajectory_loss = true;
};

/// Every term of a loss, as scalar tensors (the weighted ones enter `total`). Terms that do
/// not apply (e.g. heading for SceneInformer, or no matched anchor in the batch) are zero.
struct LossTerms {
  torch::Tensor classification;  ///< Class cross-entropy, weighted mean over real anchors.
  torch::Tensor position;        ///< Position MSE (m²), mean over matched anchors.
  torch::Tensor heading;         ///< 1 − û·u (dimensionless), mean over matched anchors.
  torch::Tensor trajectory;      ///< WTA trajectory MSE (m²), mean over anchors with a future.
  torch::Tensor mode;            ///< Mode cross-entropy (nats), mean over anchors with a future.
  torch::Tensor total;           ///< The weighted sum that is minimised.
  /// Number of anchors paired with an agent (matched / labelled) in the batch.
  int num_assigned_anchors = 0;
  /// Number of real anchors in the batch.
  int num_real_anchors = 0;
};

/// The counts a loss divides its sums by. Without them a loss uses its own batch's counts;
/// data-parallel training passes the counts summed over every rank's batch (and the world size
/// as `scale`), so that each rank's loss is its share of the loss of the whole global batch
/// and the mean of the ranks' gradients is that loss's gradient (docs/distributed.md).
struct LossNormalizers {
  /// Σ w over the real anchors: the divisor of the class cross-entropy (<= 0: the term is 0).
  double class_weight = 0.0;
  /// Anchors paired with an agent: the divisor of the position and heading terms.
  double assigned_anchors = 0.0;
  /// Paired anchors whose agent has at least one valid future step: the divisor of the
  /// trajectory and mode terms.
  double anchors_with_future = 0.0;
  /// Factor on every term (> 0): the world size in data-parallel training, 1 otherwise.
  double scale = 1.0;
};

/// Hungarian matching of every sample of a batch (MatchInformer). Rows are the real
/// ground-truth agents (hidden and observed), columns the real anchors; the cost uses the
/// detached CPU copies of `output.position` and softmax(`output.class_logits`). With more
/// agents than anchors every anchor is matched and the extra agents stay unmatched; with no
/// agent every anchor is unmatched. Returns σ [B, N] int64 (CPU): the matched agent index in
/// [0, G) or −1. Throws std::invalid_argument naming the sample when a cost is NaN/infinite,
/// and std::invalid_argument on inconsistent shapes.
torch::Tensor HungarianMatch(const model::ModelOutput& output, const torch::Tensor& anchor_mask,
                             const model::TargetBatch& targets, const MatchCostWeights& weights);

/// SceneInformer's labels as an assignment: σ [B, N] int64 (CPU), for every anchor the agent
/// that labels it (via `targets.gt_label_anchor`) or −1. When several agents label the same
/// anchor, the agent whose current position is nearest to the anchor wins (ties: lower index).
/// Labels pointing at a padded anchor or outside [0, N) are ignored.
torch::Tensor SceneInformerAssignment(const torch::Tensor& anchors,
                                      const torch::Tensor& anchor_mask,
                                      const model::TargetBatch& targets);

/// The MatchInformer loss for a given assignment σ (from HungarianMatch). With `normalizers`
/// the terms are sums over this batch divided by those counts (times their scale); without,
/// by this batch's own counts (MatchInformerLossNormalizers).
LossTerms MatchInformerLoss(const model::ModelOutput& output, const torch::Tensor& anchor_mask,
                            const model::TargetBatch& targets, const torch::Tensor& assignment,
                            const MatchInformerLossOptions& options,
                            const LossNormalizers* normalizers = nullptr);

/// The SceneInformer loss for a given assignment σ (from SceneInformerAssignment).
/// `output.class_logits` must have 2 classes (free, occupied). `normalizers` as for
/// MatchInformerLoss.
LossTerms SceneInformerLoss(const model::ModelOutput& output, const torch::Tensor& anchor_mask,
                            const model::TargetBatch& targets, const torch::Tensor& assignment,
                            const SceneInformerLossOptions& options,
                            const LossNormalizers* normalizers = nullptr);

/// This batch's own counts for MatchInformerLoss (scale 1): the loss divides by exactly these
/// when it is given none.
LossNormalizers MatchInformerLossNormalizers(const torch::Tensor& anchor_mask,
                                             const model::TargetBatch& targets,
                                             const torch::Tensor& assignment,
                                             const MatchInformerLossOptions& options);

/// This batch's own counts for SceneInformerLoss (scale 1).
LossNormalizers SceneInformerLossNormalizers(const torch::Tensor& anchor_mask,
                                             const model::TargetBatch& targets,
                                             const torch::Tensor& assignment,
                                             const SceneInformerLossOptions& options);

}  // namespace occplan::train
