// Tests of the training losses: Hungarian matching (known assignments, edge cases, the
// λ_class trade-off of the paper's Fig. 3), SceneInformer's label assignment, hand-computed loss
// values and gradient flow.
#include <gtest/gtest.h>
#include <torch/torch.h>

#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

#include "occplan/train/losses.h"

namespace occplan::train {
namespace {

using model::kFutureSteps;
using model::kNoClass;
using model::kNumClasses;
using model::ModelOutput;
using model::TargetBatch;

/// Random outputs of the right shapes; every tensor is a leaf that requires grad.
ModelOutput RandomOutput(int64_t b, int64_t n, int64_t classes, int64_t modes) {
  ModelOutput out;
  out.class_logits = torch::randn({b, n, classes}).requires_grad_(true);
  out.position = (5.0 * torch::randn({b, n, 2})).requires_grad_(true);
  // Unit vectors, normalised by hand: torch::nn::functional::normalize's options (an empty
  // c10::optional) set off GCC's -Wmaybe-uninitialized in LibTorch's inline code under the asan
  // preset (-O1 with -fsanitize), a false positive that -Werror turns into a build failure.
  const torch::Tensor heading = torch::randn({b, n, 2});
  out.heading = (heading / heading.norm(2, -1, /*keepdim=*/true).clamp_min(1e-12))
                    .requires_grad_(true);
  out.trajectories = (5.0 * torch::randn({b, n, modes, kFutureSteps, 2})).requires_grad_(true);
  out.mode_logits = torch::randn({b, n, modes}).requires_grad_(true);
  return out;
}

/// Targets with every field defined: G agents per sample, all real, random positions.
TargetBatch RandomTargets(int64_t b, int64_t g) {
  TargetBatch t;
  t.gt_position = 5.0 * torch::randn({b, g, 2});
  t.gt_heading = torch::rand({b, g}) * 6.0 - 3.0;
  t.gt_class = torch::randint(0, 3, {b, g}, torch::kInt64);
  t.gt_future = 5.0 * torch::randn({b, g, kFutureSteps, 2});
  t.gt_future_valid = torch::rand({b, g, kFutureSteps}) > 0.2;
  t.gt_mask = torch::ones({b, g}, torch::kBool);
  t.gt_hidden = torch::rand({b, g}) > 0.5;
  t.gt_label_anchor = torch::full({b, g}, -1, torch::kInt64);
  return t;
}

/// Output for one sample whose anchors sit at `positions` with class probabilities `probs`
/// (one row of kNumClasses per anchor); trajectories and modes are zero.
ModelOutput FixedOutput(const std::vector<std::vector<float>>& positions,
                        const std::vector<std::vector<float>>& probs, int64_t modes = 2) {
  const int64_t n = static_cast<int64_t>(positions.size());
  ModelOutput out;
  out.position = torch::zeros({1, n, 2});
  out.class_logits = torch::zeros({1, n, kNumClasses});
  for (int64_t i = 0; i < n; ++i) {
    out.position[0][i][0] = positions[i][0];
    out.position[0][i][1] = positions[i][1];
    for (int c = 0; c < kNumClasses; ++c) out.class_logits[0][i][c] = std::log(probs[i][c]);
  }
  out.heading = torch::zeros({1, n, 2});
  out.heading.select(-1, 0).fill_(1.0);
  out.trajectories = torch::zeros({1, n, modes, kFutureSteps, 2});
  out.mode_logits = torch::zeros({1, n, modes});
  return out;
}

/// Targets for one sample with agents at `positions`, all class 0 (vehicle), heading 0, and a
/// future that stays at the current position (all steps valid).
TargetBatch FixedTargets(const std::vector<std::vector<float>>& positions) {
  const int64_t g = static_cast<int64_t>(positions.size());
  TargetBatch t = RandomTargets(1, g);
  t.gt_class.zero_();
  t.gt_heading.zero_();
  t.gt_future_valid.fill_(true);
  for (int64_t j = 0; j < g; ++j) {
    t.gt_position[0][j][0] = positions[j][0];
    t.gt_position[0][j][1] = positions[j][1];
    t.gt_future[0][j].select(-1, 0).fill_(positions[j][0]);
    t.gt_future[0][j].select(-1, 1).fill_(positions[j][1]);
  }
  return t;
}

std::vector<int64_t> Row(const torch::Tensor& sigma, int64_t b = 0) {
  std::vector<int64_t> row;
  for (int64_t i = 0; i < sigma.size(1); ++i) row.push_back(sigma[b][i].item<int64_t>());
  return row;
}

const std::vector<float> kUniform = {0.25f, 0.25f, 0.25f, 0.25f};

class LossTest : public ::testing::Test {
 protected:
  void SetUp() override {
    torch::set_num_threads(1);
    torch::manual_seed(7);
  }
};

TEST_F(LossTest, HandMadeMatchPairsTheAgentWithTheNearAnchor) {
  // Two anchors, one agent 0.2 m from anchor 1 and 4.8 m from anchor 0.
  const ModelOutput out = FixedOutput({{0, 0}, {5, 0}}, {kUniform, kUniform});
  const TargetBatch t = FixedTargets({{5.2f, 0}});
  const torch::Tensor mask = torch::ones({1, 2}, torch::kBool);
  const torch::Tensor sigma = HungarianMatch(out, mask, t, {});
  EXPECT_EQ(Row(sigma), (std::vector<int64_t>{-1, 0}));
}

TEST_F(LossTest, ZeroTargetsLeaveEveryAnchorUnmatched) {
  const ModelOutput out = RandomOutput(2, 5, kNumClasses, 3);
  const torch::Tensor mask = torch::ones({2, 5}, torch::kBool);
  // No agent column at all, and agents that are all padding.
  for (int64_t g : {0, 2}) {
    TargetBatch t = RandomTargets(2, g);
    t.gt_mask.fill_(false);
    const torch::Tensor sigma = HungarianMatch(out, mask, t, {});
    EXPECT_TRUE(sigma.eq(-1).all().item<bool>()) << "G = " << g;
    const LossTerms terms = MatchInformerLoss(out, mask, t, sigma, {});
    EXPECT_EQ(terms.num_assigned_anchors, 0);
    EXPECT_EQ(terms.num_real_anchors, 10);
    EXPECT_EQ(terms.position.item<double>(), 0.0);
    EXPECT_EQ(terms.trajectory.item<double>(), 0.0);
    // Only the no-class term is left: the mean no-class cross-entropy.
    const torch::Tensor expected =
        -torch::log_softmax(out.class_logits, -1).select(-1, kNoClass).mean();
    EXPECT_NEAR(terms.classification.item<double>(), expected.item<double>(), 1e-5);
    EXPECT_TRUE(std::isfinite(terms.total.item<double>()));
  }
}

TEST_F(LossTest, MoreTargetsThanAnchorsMatchesEveryRealAnchorOnce) {
  // Two real anchors (plus a padded one that sits exactly on an agent), three agents.
  const ModelOutput out = FixedOutput({{0, 0}, {10, 0}, {30, 0}}, {kUniform, kUniform, kUniform});
  const TargetBatch t = FixedTargets({{30, 0}, {10.1f, 0}, {0.1f, 0}});
  torch::Tensor mask = torch::ones({1, 3}, torch::kBool);
  mask[0][2] = false;
  const torch::Tensor sigma = HungarianMatch(out, mask, t, {});
  // Agent 0 (at the padded anchor, 20 m from any real one) stays unmatched.
  EXPECT_EQ(Row(sigma), (std::vector<int64_t>{2, 1, -1}));
  const LossTerms terms = MatchInformerLoss(out, mask, t, sigma, {});
  EXPECT_EQ(terms.num_assigned_anchors, 2);
  EXPECT_EQ(terms.num_real_anchors, 2);
  // Position MSE = mean over matched anchors of ½‖Δ‖² = ½ · 0.1².
  EXPECT_NEAR(terms.position.item<double>(), 0.5 * 0.01, 1e-6);
}

TEST_F(LossTest, ClassWeightTradesDistanceForConfidenceAsInFigure3) {
  // Anchor 0 sits on the car but is unconfident (p_car = 0.2); anchor 1 is 1 m away and
  // confident (p_car = 0.9). Costs with λ_pos = 1:
  //   λ_class = 1: anchor 0: 0 − 0.2 = −0.2, anchor 1: 1 − 0.9 = 0.1 → anchor 0 wins;
  //   λ_class = 3: anchor 0: 0 − 0.6 = −0.6, anchor 1: 1 − 2.7 = −1.7 → anchor 1 wins.
  const ModelOutput out =
      FixedOutput({{4, 2}, {4, 3}}, {{0.2f, 0.3f, 0.2f, 0.3f}, {0.9f, 0.03f, 0.03f, 0.04f}});
  const TargetBatch t = FixedTargets({{4, 2}});
  const torch::Tensor mask = torch::ones({1, 2}, torch::kBool);
  EXPECT_EQ(Row(HungarianMatch(out, mask, t, {1.0, 1.0})), (std::vector<int64_t>{0, -1}));
  EXPECT_EQ(Row(HungarianMatch(out, mask, t, {1.0, 3.0})), (std::vector<int64_t>{-1, 0}));
}

TEST_F(LossTest, MatchingIsOneToOneAndIgnoresPaddedAnchorsOnRandomInputs) {
  const ModelOutput out = RandomOutput(3, 12, kNumClasses, 4);
  TargetBatch t = RandomTargets(3, 5);
  t.gt_mask[1][4] = false;
  torch::Tensor mask = torch::rand({3, 12}) > 0.3;
  mask[0].fill_(true);
  const torch::Tensor sigma = HungarianMatch(out, mask, t, {1.0, 3.0});
  for (int64_t b = 0; b < 3; ++b) {
    std::vector<int> uses(5, 0);
    for (int64_t n = 0; n < 12; ++n) {
      const int64_t g = sigma[b][n].item<int64_t>();
      if (!mask[b][n].item<bool>()) {
        EXPECT_EQ(g, -1);
      }
      if (g >= 0) {
        ++uses[g];
        EXPECT_TRUE(t.gt_mask[b][g].item<bool>());
      }
    }
    const int real_anchors = mask[b].sum().item<int>();
    const int real_agents = t.gt_mask[b].sum().item<int>();
    int matched = 0;
    for (int u : uses) {
      EXPECT_LE(u, 1);
      matched += u;
    }
    EXPECT_EQ(matched, std::min(real_anchors, real_agents)) << "sample " << b;
  }
}

TEST_F(LossTest, MatchInformerLossIsFiniteAndSendsGradientsToEveryHead) {
  const ModelOutput out = RandomOutput(2, 16, kNumClasses, 3);
  const TargetBatch t = RandomTargets(2, 4);
  const torch::Tensor mask = torch::ones({2, 16}, torch::kBool);
  const torch::Tensor sigma = HungarianMatch(out, mask, t, {});
  const LossTerms terms = MatchInformerLoss(out, mask, t, sigma, {});
  for (const torch::Tensor* term : {&terms.classification, &terms.position, &terms.heading,
                                    &terms.trajectory, &terms.mode, &terms.total}) {
    ASSERT_TRUE(term->defined());
    EXPECT_EQ(term->dim(), 0);
    EXPECT_TRUE(std::isfinite(term->item<double>()));
  }
  EXPECT_EQ(terms.num_assigned_anchors, 8);
  terms.total.backward();
  for (const torch::Tensor* leaf :
       {&out.class_logits, &out.position, &out.heading, &out.trajectories, &out.mode_logits}) {
    ASSERT_TRUE(leaf->grad().defined());
    EXPECT_GT(leaf->grad().abs().sum().item<double>(), 0.0);
  }
  // Unmatched anchors get no positional gradient.
  for (int64_t n = 0; n < 16; ++n) {
    if (sigma[0][n].item<int64_t>() < 0) {
      EXPECT_EQ(out.position.grad()[0][n].abs().sum().item<double>(), 0.0);
    }
  }
}

TEST_F(LossTest, MatchInformerTermsMatchHandComputedValues) {
  // Anchor 0 matched to a pedestrian, anchor 1 unmatched; uniform class probabilities.
  ModelOutput out = FixedOutput({{1, 0}, {9, 0}}, {kUniform, kUniform}, 2);
  TargetBatch t = FixedTargets({{1.5f, 0}});
  t.gt_class[0][0] = 1;
  t.gt_heading[0][0] = static_cast<float>(M_PI / 2);  // heading (0, 1); prediction (1, 0)
  // Mode 1 follows the truth exactly; mode 0 is 2 m off everywhere. The truth's invalid last
  // step holds garbage that must not count.
  out.trajectories[0][0][0].copy_(t.gt_future[0][0] + 2.0);
  out.trajectories[0][0][1].copy_(t.gt_future[0][0]);
  t.gt_future_valid[0][0][kFutureSteps - 1] = false;
  out.trajectories[0][0][1][kFutureSteps - 1][0] = 100.0;
  out.mode_logits[0][0][1] = std::log(3.0);  // p(mode 1) = 3/4
  const torch::Tensor mask = torch::ones({1, 2}, torch::kBool);
  const torch::Tensor sigma = HungarianMatch(out, mask, t, {});
  ASSERT_EQ(Row(sigma), (std::vector<int64_t>{0, -1}));
  MatchInformerLossOptions options;
  options.no_class_weight = 0.1;
  options.omega_class = 2.0;
  options.omega_pos = 3.0;
  options.omega_traj = 5.0;
  const LossTerms terms = MatchInformerLoss(out, mask, t, sigma, options);
  const double ce = std::log(4.0);  // uniform over 4 classes, whatever the target
  EXPECT_NEAR(terms.classification.item<double>(), (1.0 * ce + 0.1 * ce) / 1.1, 1e-6);
  EXPECT_NEAR(terms.position.item<double>(), 0.5 * 0.25, 1e-6);
  EXPECT_NEAR(terms.heading.item<double>(), 1.0, 1e-6);
  EXPECT_NEAR(terms.trajectory.item<double>(), 0.0, 1e-6);
  EXPECT_NEAR(terms.mode.item<double>(), -std::log(0.75), 1e-6);
  const double expected_total = 2.0 * ce + 3.0 * (0.125 + 1.0) + 5.0 * (-std::log(0.75));
  EXPECT_NEAR(terms.total.item<double>(), expected_total, 1e-5);

  // Without the trajectory loss the terms are still reported but leave the total.
  options.trajectory_loss = false;
  const LossTerms no_traj = MatchInformerLoss(out, mask, t, sigma, options);
  EXPECT_NEAR(no_traj.mode.item<double>(), -std::log(0.75), 1e-6);
  EXPECT_NEAR(no_traj.total.item<double>(), 2.0 * ce + 3.0 * 1.125, 1e-5);
}

TEST_F(LossTest, AgentWithoutValidFutureAddsNoTrajectoryTerm) {
  ModelOutput out = FixedOutput({{0, 0}}, {kUniform}, 2);
  TargetBatch t = FixedTargets({{0, 0}});
  t.gt_future_valid.fill_(false);
  out.trajectories.fill_(50.0);
  const torch::Tensor mask = torch::ones({1, 1}, torch::kBool);
  const LossTerms terms = MatchInformerLoss(out, mask, t, HungarianMatch(out, mask, t, {}), {});
  EXPECT_EQ(terms.num_assigned_anchors, 1);
  EXPECT_EQ(terms.trajectory.item<double>(), 0.0);
  EXPECT_EQ(terms.mode.item<double>(), 0.0);
}

TEST_F(LossTest, NonFiniteCostIsReportedWithItsSample) {
  ModelOutput out = RandomOutput(2, 3, kNumClasses, 2);
  out.position = out.position.detach().clone();
  out.position[1][2][0] = std::nanf("");
  const TargetBatch t = RandomTargets(2, 1);
  const torch::Tensor mask = torch::ones({2, 3}, torch::kBool);
  try {
    HungarianMatch(out, mask, t, {});
    FAIL() << "expected std::invalid_argument";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("sample 1 anchor 2"), std::string::npos) << e.what();
  }
}

TEST_F(LossTest, WrongNumberOfClassesIsRejected) {
  const ModelOutput out = RandomOutput(1, 3, 2, 2);
  const TargetBatch t = RandomTargets(1, 1);
  const torch::Tensor mask = torch::ones({1, 3}, torch::kBool);
  const torch::Tensor sigma = torch::full({1, 3}, -1, torch::kInt64);
  EXPECT_THROW(MatchInformerLoss(out, mask, t, sigma, {}), std::invalid_argument);
  const ModelOutput four = RandomOutput(1, 3, kNumClasses, 2);
  EXPECT_THROW(SceneInformerLoss(four, mask, t, sigma, {}), std::invalid_argument);
}

TEST_F(LossTest, SceneInformerAssignmentKeepsTheNearestOfAgentsSharingAnAnchor) {
  // Anchors at x = 0, 1.5, 3 (the last one padded).
  torch::Tensor anchors = torch::zeros({1, 3, 2});
  anchors[0][1][0] = 1.5;
  anchors[0][2][0] = 3.0;
  torch::Tensor mask = torch::ones({1, 3}, torch::kBool);
  mask[0][2] = false;
  TargetBatch t = FixedTargets({{2.0f, 0}, {1.4f, 0}, {0.3f, 0}, {3.0f, 0}, {9.0f, 0}});
  t.gt_label_anchor[0][0] = 1;  // 0.5 m from anchor 1
  t.gt_label_anchor[0][1] = 1;  // 0.1 m from anchor 1: wins
  t.gt_label_anchor[0][2] = 0;
  t.gt_label_anchor[0][3] = 2;  // padded anchor: ignored
  t.gt_label_anchor[0][4] = -1;
  const torch::Tensor sigma = SceneInformerAssignment(anchors, mask, t);
  EXPECT_EQ(Row(sigma), (std::vector<int64_t>{2, 1, -1}));
}

TEST_F(LossTest, SceneInformerLossWeighsOccupiedAnchorsFiftyTimes) {
  ModelOutput out = RandomOutput(1, 3, 2, 2);
  TargetBatch t = RandomTargets(1, 1);
  t.gt_label_anchor[0][0] = 2;
  const torch::Tensor mask = torch::ones({1, 3}, torch::kBool);
  torch::Tensor anchors = torch::zeros({1, 3, 2});
  const torch::Tensor sigma = SceneInformerAssignment(anchors, mask, t);
  ASSERT_EQ(Row(sigma), (std::vector<int64_t>{-1, -1, 0}));
  const LossTerms terms = SceneInformerLoss(out, mask, t, sigma, {});
  const torch::Tensor logp = torch::log_softmax(out.class_logits.detach(), -1)[0];
  const double expected =
      -(logp[0][0].item<double>() + logp[1][0].item<double>() + 50.0 * logp[2][1].item<double>()) /
      52.0;
  EXPECT_NEAR(terms.classification.item<double>(), expected, 1e-5);
  EXPECT_EQ(terms.num_assigned_anchors, 1);
  EXPECT_EQ(terms.position.item<double>(), 0.0);
  EXPECT_NEAR(terms.total.item<double>(),
              (terms.classification + terms.trajectory + terms.mode).item<double>(), 1e-5);
}

TEST_F(LossTest, SceneInformerLossIsFiniteAndSendsGradients) {
  const ModelOutput out = RandomOutput(2, 20, 2, 4);
  TargetBatch t = RandomTargets(2, 6);
  t.gt_label_anchor = torch::randint(-1, 20, {2, 6}, torch::kInt64);
  t.gt_label_anchor[0][0] = 3;
  const torch::Tensor mask = torch::ones({2, 20}, torch::kBool);
  const torch::Tensor sigma = SceneInformerAssignment(out.position.detach(), mask, t);
  const LossTerms terms = SceneInformerLoss(out, mask, t, sigma, {});
  EXPECT_GE(terms.num_assigned_anchors, 1);
  EXPECT_TRUE(std::isfinite(terms.total.item<double>()));
  terms.total.backward();
  for (const torch::Tensor* leaf : {&out.class_logits, &out.trajectories, &out.mode_logits}) {
    ASSERT_TRUE(leaf->grad().defined());
    EXPECT_GT(leaf->grad().abs().sum().item<double>(), 0.0);
  }
}

TEST_F(LossTest, SceneInformerWinnerIsTheModeWithTheSmallestSummedDistance) {
  // Mode 0 is off by 1 m at all 40 steps: summed distance 40 m, MSE ½·1 = 0.5 m².
  // Mode 1 is exact except 3 steps off by 10 m: summed distance 30 m, MSE 3·50/40 = 3.75 m².
  // The summed-distance rule (SceneInformer) picks mode 1; the MSE rule would pick mode 0.
  ModelOutput out = FixedOutput({{0, 0}}, {kUniform}, 2);
  out.class_logits = torch::zeros({1, 1, 2});
  TargetBatch t = FixedTargets({{0, 0}});
  t.gt_label_anchor[0][0] = 0;
  out.trajectories[0][0][0].select(-1, 0).fill_(1.0);
  for (int s = 0; s < 3; ++s) out.trajectories[0][0][1][s][0] = 10.0;
  const torch::Tensor mask = torch::ones({1, 1}, torch::kBool);
  const torch::Tensor sigma = SceneInformerAssignment(torch::zeros({1, 1, 2}), mask, t);
  const LossTerms terms = SceneInformerLoss(out, mask, t, sigma, {});
  EXPECT_NEAR(terms.trajectory.item<double>(), 3.75, 1e-5);
  EXPECT_NEAR(terms.mode.item<double>(), std::log(2.0), 1e-6);

  // The same outputs under MatchInformer's rule: mode 0 wins.
  ModelOutput four = out;
  four.class_logits = torch::zeros({1, 1, kNumClasses});
  const LossTerms match = MatchInformerLoss(four, mask, t, sigma, {});
  EXPECT_NEAR(match.trajectory.item<double>(), 0.5, 1e-6);
}


/// Samples [first, first + count) of a batch: its outputs (views into the same leaves, so
/// gradients reach them), masks and targets.
struct BatchPart {
  ModelOutput output;
  torch::Tensor anchor_mask;
  TargetBatch targets;
  torch::Tensor sigma;
};
BatchPart Part(const ModelOutput& o, const torch::Tensor& mask, const TargetBatch& t,
               const torch::Tensor& sigma, int64_t first, int64_t count) {
  const auto cut = [&](const torch::Tensor& x) { return x.narrow(0, first, count); };
  BatchPart p;
  p.output.class_logits = cut(o.class_logits);
  p.output.position = cut(o.position);
  p.output.heading = cut(o.heading);
  p.output.trajectories = cut(o.trajectories);
  p.output.mode_logits = cut(o.mode_logits);
  p.anchor_mask = cut(mask);
  p.targets.gt_position = cut(t.gt_position);
  p.targets.gt_heading = cut(t.gt_heading);
  p.targets.gt_class = cut(t.gt_class);
  p.targets.gt_future = cut(t.gt_future);
  p.targets.gt_future_valid = cut(t.gt_future_valid);
  p.targets.gt_mask = cut(t.gt_mask);
  p.targets.gt_hidden = cut(t.gt_hidden);
  p.targets.gt_label_anchor = cut(t.gt_label_anchor);
  p.sigma = cut(sigma);
  return p;
}

std::vector<torch::Tensor> Leaves(const ModelOutput& o) {
  return {o.class_logits, o.position, o.heading, o.trajectories, o.mode_logits};
}

/// The leaves' gradients (zero for a leaf the loss does not reach).
std::vector<torch::Tensor> Gradients(const ModelOutput& o) {
  std::vector<torch::Tensor> grads;
  for (const torch::Tensor& leaf : Leaves(o))
    grads.push_back(leaf.grad().defined() ? leaf.grad().clone() : torch::zeros_like(leaf));
  return grads;
}

/// The largest gradient difference over the leaves, relative to the largest gradient.
double RelativeGradientDifference(const std::vector<torch::Tensor>& a,
                                  const std::vector<torch::Tensor>& b) {
  double diff = 0.0, scale = 0.0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    diff = std::max(diff, (a[i] - b[i]).abs().max().item<double>());
    scale = std::max(scale, a[i].abs().max().item<double>());
  }
  return diff / std::max(scale, 1e-30);
}

// Data-parallel training splits a batch over ranks and sums the ranks' normalising counts
// (docs/distributed.md): the shares' losses must then add up to the whole batch's loss, term by
// term, and so must their gradients — for both losses, with unequal halves.
TEST_F(LossTest, SharesWithSummedNormalisersAddUpToTheWholeBatch) {
  const int64_t b = 4, n = 9, g = 3, modes = 2;
  for (const bool match : {true, false}) {
    SCOPED_TRACE(match ? "MatchInformer" : "SceneInformer");
    const ModelOutput out = RandomOutput(b, n, match ? kNumClasses : 2, modes);
    TargetBatch t = RandomTargets(b, g);
    t.gt_future_valid[1][0].fill_(false);  // a matched agent may have no future
    t.gt_mask[3][2] = false;
    t.gt_label_anchor = torch::randint(0, n, {b, g}, torch::kInt64);
    torch::Tensor mask = torch::rand({b, n}) > 0.3;
    mask.select(1, 0).fill_(true);
    const MatchInformerLossOptions match_options;
    SceneInformerLossOptions scene_options;
    scene_options.occupied_weight = 5.0;
    const torch::Tensor sigma = match ? HungarianMatch(out, mask, t, match_options.matching)
                                      : SceneInformerAssignment(out.position.detach(), mask, t);
    const auto loss = [&](const BatchPart& p, const LossNormalizers* normalizers) {
      return match ? MatchInformerLoss(p.output, p.anchor_mask, p.targets, p.sigma,
                                       match_options, normalizers)
                   : SceneInformerLoss(p.output, p.anchor_mask, p.targets, p.sigma,
                                       scene_options, normalizers);
    };
    const auto counts = [&](const BatchPart& p) {
      return match ? MatchInformerLossNormalizers(p.anchor_mask, p.targets, p.sigma, match_options)
                   : SceneInformerLossNormalizers(p.anchor_mask, p.targets, p.sigma,
                                                  scene_options);
    };

    const BatchPart whole = Part(out, mask, t, sigma, 0, b);
    const LossTerms full = loss(whole, nullptr);
    // The batch's own counts reproduce its loss exactly.
    const LossNormalizers own = counts(whole);
    EXPECT_EQ(own.assigned_anchors, full.num_assigned_anchors);
    const LossTerms full_again = loss(whole, &own);
    EXPECT_NEAR(full_again.total.item<double>(), full.total.item<double>(),
                1e-6 * std::abs(full.total.item<double>()));
    full.total.backward();
    const std::vector<torch::Tensor> full_grads = Gradients(out);

    // Two unequal shares (1 and 3 samples), each normalised by the summed counts.
    const BatchPart first = Part(out, mask, t, sigma, 0, 1);
    const BatchPart second = Part(out, mask, t, sigma, 1, 3);
    const LossNormalizers a = counts(first), c = counts(second);
    LossNormalizers sum;
    sum.class_weight = a.class_weight + c.class_weight;
    sum.assigned_anchors = a.assigned_anchors + c.assigned_anchors;
    sum.anchors_with_future = a.anchors_with_future + c.anchors_with_future;
    EXPECT_NEAR(sum.class_weight, own.class_weight, 1e-4);
    EXPECT_EQ(sum.assigned_anchors, own.assigned_anchors);
    EXPECT_EQ(sum.anchors_with_future, own.anchors_with_future);
    EXPECT_GT(own.anchors_with_future, 0.0);
    sum.scale = 2.0;  // two ranks: the mean of the shares is the whole
    const LossTerms x = loss(first, &sum), y = loss(second, &sum);
    const auto mean = [](const torch::Tensor& p, const torch::Tensor& q) {
      return 0.5 * (p.item<double>() + q.item<double>());
    };
    const double tolerance = 1e-5;
    EXPECT_NEAR(mean(x.total, y.total), full.total.item<double>(), tolerance);
    EXPECT_NEAR(mean(x.classification, y.classification), full.classification.item<double>(),
                tolerance);
    EXPECT_NEAR(mean(x.position, y.position), full.position.item<double>(), tolerance);
    EXPECT_NEAR(mean(x.heading, y.heading), full.heading.item<double>(), tolerance);
    EXPECT_NEAR(mean(x.trajectory, y.trajectory), full.trajectory.item<double>(), tolerance);
    EXPECT_NEAR(mean(x.mode, y.mode), full.mode.item<double>(), tolerance);

    for (const torch::Tensor& leaf : Leaves(out)) leaf.mutable_grad().reset();
    (0.5 * (x.total + y.total)).backward();
    EXPECT_LT(RelativeGradientDifference(full_grads, Gradients(out)), 1e-5);

    // Each share's own mean is not the whole batch's: the summed counts are what makes it add up.
    const LossTerms x_own = loss(first, nullptr), y_own = loss(second, nullptr);
    EXPECT_GT(std::abs(mean(x_own.total, y_own.total) - full.total.item<double>()), 1e-3);
  }
}

TEST_F(LossTest, BadNormalisersAreRejected) {
  const ModelOutput out = RandomOutput(1, 3, kNumClasses, 2);
  const TargetBatch t = RandomTargets(1, 2);
  const torch::Tensor mask = torch::ones({1, 3}, torch::kBool);
  const torch::Tensor sigma = HungarianMatch(out, mask, t, {});
  LossNormalizers bad;
  bad.assigned_anchors = -1.0;
  EXPECT_THROW(MatchInformerLoss(out, mask, t, sigma, {}, &bad), std::invalid_argument);
  bad.assigned_anchors = 1.0;
  bad.scale = 0.0;
  EXPECT_THROW(MatchInformerLoss(out, mask, t, sigma, {}, &bad), std::invalid_argument);
}

}  // namespace
}  // namespace occplan::train
