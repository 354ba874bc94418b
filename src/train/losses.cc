#include "occplan/train/losses.h"

#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

#include "occplan/matching/assignment.h"

namespace occplan::train {
namespace {

using torch::indexing::Slice;

/// Throws std::invalid_argument unless `t` is defined with `dims` dimensions.
void CheckDims(const torch::Tensor& t, int64_t dims, const char* name) {
  if (!t.defined()) throw std::invalid_argument(std::string("loss: ") + name + " is undefined");
  if (t.dim() != dims) {
    throw std::invalid_argument(std::string("loss: ") + name + " has " + std::to_string(t.dim()) +
                                " dimensions, expected " + std::to_string(dims));
  }
}

/// Checks the shapes the losses rely on and returns {B, N}.
std::pair<int64_t, int64_t> CheckShapes(const model::ModelOutput& output,
                                        const torch::Tensor& anchor_mask,
                                        const model::TargetBatch& targets) {
  CheckDims(output.class_logits, 3, "class_logits");
  CheckDims(output.position, 3, "position");
  CheckDims(output.heading, 3, "heading");
  CheckDims(output.trajectories, 5, "trajectories");
  CheckDims(output.mode_logits, 3, "mode_logits");
  CheckDims(anchor_mask, 2, "anchor_mask");
  CheckDims(targets.gt_position, 3, "gt_position");
  CheckDims(targets.gt_heading, 2, "gt_heading");
  CheckDims(targets.gt_class, 2, "gt_class");
  CheckDims(targets.gt_future, 4, "gt_future");
  CheckDims(targets.gt_future_valid, 3, "gt_future_valid");
  CheckDims(targets.gt_mask, 2, "gt_mask");
  const int64_t b = anchor_mask.size(0), n = anchor_mask.size(1);
  const auto same_bn = [&](const torch::Tensor& t, const char* name) {
    if (t.size(0) != b || t.size(1) != n) {
      throw std::invalid_argument(std::string("loss: ") + name + " is [" +
                                  std::to_string(t.size(0)) + ", " + std::to_string(t.size(1)) +
                                  ", ...], anchor_mask is [" + std::to_string(b) + ", " +
                                  std::to_string(n) + "]");
    }
  };
  same_bn(output.class_logits, "class_logits");
  same_bn(output.position, "position");
  same_bn(output.heading, "heading");
  same_bn(output.trajectories, "trajectories");
  same_bn(output.mode_logits, "mode_logits");
  if (targets.gt_mask.size(0) != b) {
    throw std::invalid_argument("loss: targets have batch size " +
                                std::to_string(targets.gt_mask.size(0)) + ", outputs " +
                                std::to_string(b));
  }
  if (output.trajectories.size(3) != targets.gt_future.size(2)) {
    throw std::invalid_argument("loss: trajectories have " +
                                std::to_string(output.trajectories.size(3)) + " steps, gt_future " +
                                std::to_string(targets.gt_future.size(2)));
  }
  if (output.trajectories.size(2) != output.mode_logits.size(2)) {
    throw std::invalid_argument(
        "loss: trajectories have " + std::to_string(output.trajectories.size(2)) +
        " modes, mode_logits " + std::to_string(output.mode_logits.size(2)));
  }
  return {b, n};
}

/// How the winner-takes-all mode is chosen.
enum class WinnerRule {
  kMeanSquaredError,  ///< MatchInformer: smallest mean squared error over valid steps.
  kSummedDistance,    ///< SceneInformer: smallest summed L2 distance over valid steps.
};

/// A scalar zero on the device and dtype of `like`.
torch::Tensor Zero(const torch::Tensor& like) {
  return torch::zeros({}, like.options());
}

/// Per-anchor terms of anchors carrying an agent: fills position, heading, trajectory and mode
/// of `terms` (means over the relevant anchors, or sums divided by `normalizers`' counts when
/// given; zero when there is none).
void AssignedAnchorTerms(const model::ModelOutput& output, const torch::Tensor& assigned_mask,
                         const torch::Tensor& assignment, const model::TargetBatch& targets,
                         WinnerRule rule, const LossNormalizers* normalizers, LossTerms* terms) {
  const torch::Tensor zero = Zero(output.position);
  terms->position = zero;
  terms->heading = zero;
  terms->trajectory = zero;
  terms->mode = zero;
  const torch::Tensor where = assigned_mask.nonzero();  // [K, 2]: (sample, anchor)
  if (where.size(0) == 0) return;
  const torch::Tensor b_idx = where.select(1, 0);
  const torch::Tensor n_idx = where.select(1, 1);
  const torch::Tensor g_idx = assignment.index({b_idx, n_idx});

  // Position: MSE over (x, y) = ½‖p̂ − p‖².
  const torch::Tensor pred_pos = output.position.index({b_idx, n_idx});
  const torch::Tensor gt_pos = targets.gt_position.index({b_idx, g_idx}).to(pred_pos.dtype());
  const torch::Tensor position_mse = (pred_pos - gt_pos).pow(2).mean(-1);  // [K]
  terms->position =
      normalizers ? position_mse.sum() * (normalizers->scale / normalizers->assigned_anchors)
                  : position_mse.mean();

  // Heading: 1 − û·u with u = (cos θ, sin θ).
  const torch::Tensor gt_theta = targets.gt_heading.index({b_idx, g_idx}).to(pred_pos.dtype());
  const torch::Tensor u = torch::stack({torch::cos(gt_theta), torch::sin(gt_theta)}, -1);
  const torch::Tensor pred_u = output.heading.index({b_idx, n_idx});
  const torch::Tensor heading_error = 1.0 - (pred_u * u).sum(-1);  // [K]
  terms->heading =
      normalizers ? heading_error.sum() * (normalizers->scale / normalizers->assigned_anchors)
                  : heading_error.mean();

  // Trajectory: winner-takes-all over modes, valid future steps only.
  const torch::Tensor pred_traj = output.trajectories.index({b_idx, n_idx});  // [K, M, T, 2]
  const torch::Tensor gt_future =
      targets.gt_future.index({b_idx, g_idx}).to(pred_traj.dtype());  // [K, T, 2]
  const torch::Tensor valid =
      targets.gt_future_valid.index({b_idx, g_idx}).to(pred_traj.dtype());  // [K, T]
  const torch::Tensor valid_count = valid.sum(-1);                          // [K]
  const torch::Tensor has_future = valid_count > 0;
  const int64_t num_with_future = has_future.sum().item<int64_t>();
  if (num_with_future == 0) return;
  const torch::Tensor diff = pred_traj - gt_future.unsqueeze(1);             // [K, M, T, 2]
  const torch::Tensor step_mse = diff.pow(2).mean(-1) * valid.unsqueeze(1);  // [K, M, T]
  const torch::Tensor mode_mse =
      step_mse.sum(-1) / valid_count.clamp_min(1.0).unsqueeze(1);  // [K, M]
  torch::Tensor winner;
  {
    torch::NoGradGuard no_grad;
    if (rule == WinnerRule::kMeanSquaredError) {
      winner = mode_mse.detach().argmin(-1);
    } else {
      const torch::Tensor dist = diff.detach().pow(2).sum(-1).sqrt() * valid.unsqueeze(1);
      winner = dist.sum(-1).argmin(-1);
    }
  }
  const torch::Tensor winner_mse = mode_mse.gather(1, winner.unsqueeze(1)).squeeze(1);  // [K]
  const torch::Tensor mode_logp = torch::log_softmax(output.mode_logits.index({b_idx, n_idx}), -1);
  const torch::Tensor mode_ce = -mode_logp.gather(1, winner.unsqueeze(1)).squeeze(1);  // [K]
  const torch::Tensor w = has_future.to(pred_traj.dtype());
  if (normalizers) {
    const double factor = normalizers->scale / normalizers->anchors_with_future;
    terms->trajectory = (winner_mse * w).sum() * factor;
    terms->mode = (mode_ce * w).sum() * factor;
    return;
  }
  terms->trajectory = (winner_mse * w).sum() / static_cast<double>(num_with_future);
  terms->mode = (mode_ce * w).sum() / static_cast<double>(num_with_future);
}

/// Weighted-mean cross-entropy Σ w·CE / Σ w over anchors with w > 0 (PyTorch's
/// CrossEntropyLoss(weight) convention); zero when all weights are zero. With `normalizers`,
/// Σ w·CE · scale / normalizers->class_weight.
torch::Tensor WeightedCrossEntropy(const torch::Tensor& logits, const torch::Tensor& target,
                                   const torch::Tensor& weight,
                                   const LossNormalizers* normalizers) {
  const torch::Tensor logp = torch::log_softmax(logits, -1);
  const torch::Tensor ce = -logp.gather(-1, target.unsqueeze(-1)).squeeze(-1);
  const torch::Tensor w = weight.to(logits.dtype());
  if (normalizers) {
    if (normalizers->class_weight <= 0.0) return Zero(logits);
    return (ce * w).sum() * (normalizers->scale / normalizers->class_weight);
  }
  const double weight_sum = w.sum().item<double>();
  if (weight_sum <= 0.0) return Zero(logits);
  return (ce * w).sum() / weight_sum;
}

/// Anchors of `assigned` whose agent (σ) has at least one valid future step.
double AnchorsWithFuture(const torch::Tensor& assigned, const torch::Tensor& assignment,
                         const model::TargetBatch& targets) {
  const torch::Tensor where = assigned.nonzero();
  if (where.size(0) == 0) return 0.0;
  const torch::Tensor b_idx = where.select(1, 0);
  const torch::Tensor g_idx = assignment.index({b_idx, where.select(1, 1)});
  const torch::Tensor valid = targets.gt_future_valid.index({b_idx, g_idx}).to(torch::kFloat);
  return static_cast<double>((valid.sum(-1) > 0).sum().item<std::int64_t>());
}

/// Throws std::invalid_argument unless `normalizers` (when given) are usable.
void CheckNormalizers(const LossNormalizers* normalizers, const char* loss) {
  if (!normalizers) return;
  const LossNormalizers& n = *normalizers;
  for (double v : {n.class_weight, n.assigned_anchors, n.anchors_with_future}) {
    if (!std::isfinite(v) || v < 0.0)
      throw std::invalid_argument(std::string(loss) + ": a normaliser count is " +
                                  std::to_string(v) + ", must be finite and >= 0");
  }
  if (!std::isfinite(n.scale) || n.scale <= 0.0) {
    throw std::invalid_argument(std::string(loss) + ": normalisers' scale = " +
                                std::to_string(n.scale) + ": must be > 0");
  }
}

/// Assigned-anchor mask on the output device: σ ≥ 0 and the anchor is real.
torch::Tensor AssignedMask(const torch::Tensor& assignment, const torch::Tensor& anchor_mask) {
  return assignment.ge(0).logical_and(anchor_mask.to(torch::kBool));
}

}  // namespace

torch::Tensor HungarianMatch(const model::ModelOutput& output, const torch::Tensor& anchor_mask,
                             const model::TargetBatch& targets, const MatchCostWeights& weights) {
  const auto [b, n] = CheckShapes(output, anchor_mask, targets);
  const int64_t g = targets.gt_mask.size(1);
  torch::Tensor sigma = torch::full({b, n}, -1, torch::kInt64);
  if (g == 0 || n == 0) return sigma;

  torch::NoGradGuard no_grad;
  const torch::Tensor pos = output.position.detach().to(torch::kCPU, torch::kDouble).contiguous();
  const torch::Tensor prob =
      torch::softmax(output.class_logits.detach().to(torch::kCPU, torch::kDouble), -1).contiguous();
  const torch::Tensor amask = anchor_mask.to(torch::kCPU, torch::kBool).contiguous();
  const torch::Tensor gmask = targets.gt_mask.to(torch::kCPU, torch::kBool).contiguous();
  const torch::Tensor gpos = targets.gt_position.to(torch::kCPU, torch::kDouble).contiguous();
  const torch::Tensor gclass = targets.gt_class.to(torch::kCPU, torch::kInt64).contiguous();
  const auto pos_a = pos.accessor<double, 3>();
  const auto prob_a = prob.accessor<double, 3>();
  const auto amask_a = amask.accessor<bool, 2>();
  const auto gmask_a = gmask.accessor<bool, 2>();
  const auto gpos_a = gpos.accessor<double, 3>();
  const auto gclass_a = gclass.accessor<int64_t, 2>();
  auto sigma_a = sigma.accessor<int64_t, 2>();
  const int64_t num_classes = prob.size(2);

  std::vector<int> anchors, agents;
  for (int64_t s = 0; s < b; ++s) {
    anchors.clear();
    agents.clear();
    for (int64_t i = 0; i < n; ++i)
      if (amask_a[s][i]) anchors.push_back(static_cast<int>(i));
    for (int64_t j = 0; j < g; ++j)
      if (gmask_a[s][j]) agents.push_back(static_cast<int>(j));
    if (anchors.empty() || agents.empty()) continue;
    matching::CostMatrix cost(static_cast<int>(agents.size()), static_cast<int>(anchors.size()));
    for (std::size_t r = 0; r < agents.size(); ++r) {
      const int agent = agents[r];
      const int64_t cls = gclass_a[s][agent];
      if (cls < 0 || cls >= num_classes) {
        throw std::invalid_argument("HungarianMatch: sample " + std::to_string(s) + " agent " +
                                    std::to_string(agent) + " has class " + std::to_string(cls) +
                                    ", outside [0, " + std::to_string(num_classes) + ")");
      }
      for (std::size_t c = 0; c < anchors.size(); ++c) {
        const int anchor = anchors[c];
        const double dist = std::hypot(pos_a[s][anchor][0] - gpos_a[s][agent][0],
                                       pos_a[s][anchor][1] - gpos_a[s][agent][1]);
        const double value =
            weights.lambda_pos * dist - weights.lambda_class * prob_a[s][anchor][cls];
        if (!std::isfinite(value)) {
          throw std::invalid_argument("HungarianMatch: sample " + std::to_string(s) + " anchor " +
                                      std::to_string(anchor) + " agent " + std::to_string(agent) +
                                      " has a non-finite cost (" + std::to_string(value) +
                                      "); the predictions diverged");
        }
        cost(static_cast<int>(r), static_cast<int>(c)) = value;
      }
    }
    const matching::AssignmentResult result = matching::SolveAssignment(cost);
    for (std::size_t r = 0; r < agents.size(); ++r) {
      const int c = result.row_to_col[r];
      if (c >= 0) sigma_a[s][anchors[c]] = agents[r];
    }
  }
  return sigma;
}

torch::Tensor SceneInformerAssignment(const torch::Tensor& anchors,
                                      const torch::Tensor& anchor_mask,
                                      const model::TargetBatch& targets) {
  CheckDims(anchors, 3, "anchors");
  CheckDims(anchor_mask, 2, "anchor_mask");
  CheckDims(targets.gt_label_anchor, 2, "gt_label_anchor");
  CheckDims(targets.gt_position, 3, "gt_position");
  const int64_t b = anchor_mask.size(0), n = anchor_mask.size(1);
  const int64_t g = targets.gt_label_anchor.size(1);
  torch::Tensor sigma = torch::full({b, n}, -1, torch::kInt64);
  if (g == 0 || n == 0) return sigma;
  const torch::Tensor apos = anchors.detach().to(torch::kCPU, torch::kDouble).contiguous();
  const torch::Tensor amask = anchor_mask.to(torch::kCPU, torch::kBool).contiguous();
  const torch::Tensor gmask = targets.gt_mask.to(torch::kCPU, torch::kBool).contiguous();
  const torch::Tensor gpos = targets.gt_position.to(torch::kCPU, torch::kDouble).contiguous();
  const torch::Tensor label = targets.gt_label_anchor.to(torch::kCPU, torch::kInt64).contiguous();
  const auto apos_a = apos.accessor<double, 3>();
  const auto amask_a = amask.accessor<bool, 2>();
  const auto gmask_a = gmask.accessor<bool, 2>();
  const auto gpos_a = gpos.accessor<double, 3>();
  const auto label_a = label.accessor<int64_t, 2>();
  auto sigma_a = sigma.accessor<int64_t, 2>();
  std::vector<double> best(static_cast<std::size_t>(n));
  for (int64_t s = 0; s < b; ++s) {
    std::fill(best.begin(), best.end(), std::numeric_limits<double>::infinity());
    for (int64_t j = 0; j < g; ++j) {
      if (!gmask_a[s][j]) continue;
      const int64_t a = label_a[s][j];
      if (a < 0 || a >= n || !amask_a[s][a]) continue;
      const double d =
          std::hypot(gpos_a[s][j][0] - apos_a[s][a][0], gpos_a[s][j][1] - apos_a[s][a][1]);
      if (d < best[a]) {  // strict: ties keep the lower agent index
        best[a] = d;
        sigma_a[s][a] = j;
      }
    }
  }
  return sigma;
}

LossTerms MatchInformerLoss(const model::ModelOutput& output, const torch::Tensor& anchor_mask,
                            const model::TargetBatch& targets, const torch::Tensor& assignment,
                            const MatchInformerLossOptions& options,
                            const LossNormalizers* normalizers) {
  const auto [b, n] = CheckShapes(output, anchor_mask, targets);
  CheckNormalizers(normalizers, "MatchInformerLoss");
  if (output.class_logits.size(2) != model::kNumClasses) {
    throw std::invalid_argument("MatchInformerLoss: class_logits have " +
                                std::to_string(output.class_logits.size(2)) +
                                " classes, expected " + std::to_string(model::kNumClasses));
  }
  const torch::Device device = output.class_logits.device();
  const torch::Tensor sigma = assignment.to(device, torch::kInt64);
  if (sigma.dim() != 2 || sigma.size(0) != b || sigma.size(1) != n)
    throw std::invalid_argument("MatchInformerLoss: assignment must be [B, N]");
  const torch::Tensor real = anchor_mask.to(device, torch::kBool);
  const torch::Tensor assigned = AssignedMask(sigma, real);
  const model::TargetBatch t = targets.To(device);

  // Class target: the matched agent's class, else no-class.
  torch::Tensor target_class = torch::full({b, n}, model::kNoClass, sigma.options());
  if (t.gt_class.size(1) > 0) {
    const torch::Tensor gathered = t.gt_class.to(torch::kInt64).gather(1, sigma.clamp_min(0));
    target_class = torch::where(assigned, gathered, target_class);
  }
  const torch::Tensor weight =
      torch::where(assigned, torch::ones({b, n}, output.class_logits.options()),
                   torch::full({b, n}, options.no_class_weight, output.class_logits.options())) *
      real.to(output.class_logits.dtype());

  LossTerms terms;
  terms.classification =
      WeightedCrossEntropy(output.class_logits, target_class, weight, normalizers);
  AssignedAnchorTerms(output, assigned, sigma, t, WinnerRule::kMeanSquaredError, normalizers,
                      &terms);
  terms.total = options.omega_class * terms.classification +
                options.omega_pos * (terms.position + terms.heading);
  if (options.trajectory_loss)
    terms.total = terms.total + options.omega_traj * (terms.trajectory + terms.mode);
  terms.num_assigned_anchors = static_cast<int>(assigned.sum().item<int64_t>());
  terms.num_real_anchors = static_cast<int>(real.sum().item<int64_t>());
  return terms;
}

LossTerms SceneInformerLoss(const model::ModelOutput& output, const torch::Tensor& anchor_mask,
                            const model::TargetBatch& targets, const torch::Tensor& assignment,
                            const SceneInformerLossOptions& options,
                            const LossNormalizers* normalizers) {
  const auto [b, n] = CheckShapes(output, anchor_mask, targets);
  CheckNormalizers(normalizers, "SceneInformerLoss");
  if (output.class_logits.size(2) != 2) {
    throw std::invalid_argument("SceneInformerLoss: class_logits have " +
                                std::to_string(output.class_logits.size(2)) +
                                " classes, expected 2 (free, occupied)");
  }
  const torch::Device device = output.class_logits.device();
  const torch::Tensor sigma = assignment.to(device, torch::kInt64);
  if (sigma.dim() != 2 || sigma.size(0) != b || sigma.size(1) != n)
    throw std::invalid_argument("SceneInformerLoss: assignment must be [B, N]");
  const torch::Tensor real = anchor_mask.to(device, torch::kBool);
  const torch::Tensor assigned = AssignedMask(sigma, real);
  const model::TargetBatch t = targets.To(device);

  const auto fopts = output.class_logits.options();
  const torch::Tensor target_class = assigned.to(torch::kInt64);
  const torch::Tensor weight =
      torch::where(assigned, torch::full({b, n}, options.occupied_weight, fopts),
                   torch::full({b, n}, options.free_weight, fopts)) *
      real.to(fopts.dtype());

  LossTerms terms;
  terms.classification =
      WeightedCrossEntropy(output.class_logits, target_class, weight, normalizers);
  AssignedAnchorTerms(output, assigned, sigma, t, WinnerRule::kSummedDistance, normalizers,
                      &terms);
  // The baseline has no positional head: its position and heading are not trained.
  terms.position = Zero(output.position);
  terms.heading = Zero(output.position);
  terms.total = terms.classification;
  if (options.trajectory_loss) terms.total = terms.total + terms.trajectory + terms.mode;
  terms.num_assigned_anchors = static_cast<int>(assigned.sum().item<int64_t>());
  terms.num_real_anchors = static_cast<int>(real.sum().item<int64_t>());
  return terms;
}

namespace {

/// The normalisers of a class loss that weighs assigned real anchors `assigned_weight` and the
/// other real anchors `unassigned_weight`.
LossNormalizers Normalizers(const torch::Tensor& anchor_mask, const model::TargetBatch& targets,
                            const torch::Tensor& assignment, double assigned_weight,
                            double unassigned_weight) {
  const torch::Tensor real = anchor_mask.to(torch::kCPU, torch::kBool);
  const torch::Tensor sigma = assignment.to(torch::kCPU, torch::kInt64);
  const torch::Tensor assigned = AssignedMask(sigma, real);
  const int64_t b = real.size(0), n = real.size(1);
  const auto fopts = torch::TensorOptions().dtype(torch::kFloat);
  const torch::Tensor weight =
      torch::where(assigned, torch::full({b, n}, assigned_weight, fopts),
                   torch::full({b, n}, unassigned_weight, fopts)) *
      real.to(torch::kFloat);
  LossNormalizers result;
  result.class_weight = weight.sum().item<double>();
  result.assigned_anchors = static_cast<double>(assigned.sum().item<int64_t>());
  result.anchors_with_future = AnchorsWithFuture(assigned, sigma, targets.To(torch::kCPU));
  return result;
}

}  // namespace

LossNormalizers MatchInformerLossNormalizers(const torch::Tensor& anchor_mask,
                                             const model::TargetBatch& targets,
                                             const torch::Tensor& assignment,
                                             const MatchInformerLossOptions& options) {
  return Normalizers(anchor_mask, targets, assignment, 1.0, options.no_class_weight);
}

LossNormalizers SceneInformerLossNormalizers(const torch::Tensor& anchor_mask,
                                             const model::TargetBatch& targets,
                                             const torch::Tensor& assignment,
                                             const SceneInformerLossOptions& options) {
  return Normalizers(anchor_mask, targets, assignment, options.occupied_weight,
                     options.free_weight);
}

}  // namespace occplan::train
