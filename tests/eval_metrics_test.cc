// The metric definitions of ../shared/reference/metrics.md on hand-built cases.
#include <gtest/gtest.h>

#include <cmath>

#include "occplan/eval/metrics.h"

namespace occplan::eval {
namespace {

TEST(ConfusionTest, MccOnKnownMatrices) {
  // TP 6, FP 2, FN 3, TN 89: (6·89 − 2·3) / sqrt(8·9·91·92) = 528 / sqrt(602784).
  const Confusion c{6, 2, 3, 89};
  EXPECT_NEAR(c.Mcc(), 528.0 / std::sqrt(602784.0), 1e-12);
  EXPECT_NEAR(c.Precision(), 6.0 / 8.0, 1e-12);
  EXPECT_NEAR(c.Sensitivity(), 6.0 / 9.0, 1e-12);
  EXPECT_NEAR(c.Specificity(), 89.0 / 91.0, 1e-12);
  EXPECT_NEAR(c.F1(), 12.0 / 17.0, 1e-12);
  EXPECT_DOUBLE_EQ((Confusion{5, 0, 0, 7}).Mcc(), 1.0);   // perfect
  EXPECT_DOUBLE_EQ((Confusion{0, 4, 3, 0}).Mcc(), -1.0);  // all wrong
}

TEST(ConfusionTest, ZeroDenominatorsGiveZero) {
  EXPECT_EQ((Confusion{0, 0, 0, 50}).Mcc(), 0.0);  // nothing hidden, nothing predicted
  EXPECT_EQ((Confusion{0, 0, 4, 10}).Mcc(), 0.0);  // nothing predicted
  EXPECT_EQ((Confusion{}).Precision(), 0.0);
  EXPECT_EQ((Confusion{}).Sensitivity(), 0.0);
  EXPECT_EQ((Confusion{}).Specificity(), 0.0);
  EXPECT_EQ((Confusion{}).F1(), 0.0);
  Confusion sum{1, 2, 3, 4};
  sum += Confusion{10, 20, 30, 40};
  EXPECT_EQ(sum.tp, 11);
  EXPECT_EQ(sum.tn, 44);
}

/// Anchors on a 1.5 m line at x = 0, 1.5, 3, ...; the agent at x = 0.2 labels anchor 0.
std::vector<OccupancyAnchor> Line(const std::vector<double>& probabilities) {
  std::vector<OccupancyAnchor> anchors;
  for (std::size_t i = 0; i < probabilities.size(); ++i)
    anchors.push_back({{1.5 * static_cast<double>(i), 0.0}, probabilities[i]});
  return anchors;
}

TEST(MatchOccupancyTest, AtZeroMetresOnlyTheLabelAnchorCounts) {
  const std::vector<HiddenTruth> agent = {{{0.2, 0.0}, 0}};
  // The label anchor predicted: a true positive.
  OccupancyOutcome o = MatchOccupancy(Line({0.9, 0.1, 0.1, 0.1}), agent, 0.0);
  EXPECT_EQ(o.confusion.tp, 1);
  EXPECT_EQ(o.confusion.fp, 0);
  EXPECT_EQ(o.confusion.fn, 0);
  EXPECT_EQ(o.confusion.tn, 3);
  EXPECT_EQ(o.match[0], 0);
  // Only the neighbour predicted (1.3 m away): at d = 0 a miss and a false alarm ...
  o = MatchOccupancy(Line({0.1, 0.9, 0.1, 0.1}), agent, 0.0);
  EXPECT_EQ(o.confusion.tp, 0);
  EXPECT_EQ(o.confusion.fp, 1);
  EXPECT_EQ(o.confusion.fn, 1);
  EXPECT_EQ(o.confusion.tn, 2);
  // ... and at d = 2 m an offset prediction within d is a true positive.
  o = MatchOccupancy(Line({0.1, 0.9, 0.1, 0.1}), agent, 2.0);
  EXPECT_EQ(o.confusion.tp, 1);
  EXPECT_EQ(o.confusion.fp, 0);
  EXPECT_EQ(o.match[0], 1);
}

TEST(MatchOccupancyTest, ADuplicateNearOneAgentIsAFalsePositive) {
  const std::vector<HiddenTruth> agent = {{{0.2, 0.0}, 0}};
  const OccupancyOutcome o = MatchOccupancy(Line({0.9, 0.8, 0.1, 0.1}), agent, 2.0);
  EXPECT_EQ(o.positives, 2);
  EXPECT_EQ(o.confusion.tp, 1);
  EXPECT_EQ(o.confusion.fp, 1);  // the second prediction of the same agent
  EXPECT_EQ(o.confusion.tn, 2);
  EXPECT_EQ(o.match[0], 0);  // the nearer of the two: minimal total distance
  EXPECT_EQ(o.duplicates, 1);
}

TEST(MatchOccupancyTest, PredictedPositionsAndTheThresholdAreUsed) {
  // Anchor 3 is 4.3 m from the agent, but its predicted position is moved onto it.
  std::vector<OccupancyAnchor> anchors = Line({0.1, 0.1, 0.1, 0.9});
  anchors[3].predicted_position = {0.5, 0.0};
  const std::vector<HiddenTruth> agent = {{{0.2, 0.0}, 0}};
  EXPECT_EQ(MatchOccupancy(anchors, agent, 1.0).confusion.tp, 1);
  // Exactly at the threshold is not positive (q > τ).
  anchors[3].probability = 0.5;
  EXPECT_EQ(MatchOccupancy(anchors, agent, 1.0).positives, 0);
  EXPECT_EQ(MatchOccupancy(anchors, agent, 1.0, 0.4).positives, 1);
}

TEST(MatchOccupancyTest, OneToOneAmongCloseAgentsAndNoDuplicateForAnotherAgentsMatch) {
  // Two agents 1.5 m apart, each predicted once: two true positives, no duplicate although each
  // prediction lies within 2 m of the other agent.
  const std::vector<HiddenTruth> agents = {{{0.0, 0.0}, 0}, {{1.5, 0.0}, 1}};
  const OccupancyOutcome o = MatchOccupancy(Line({0.9, 0.9, 0.1}), agents, 2.0);
  EXPECT_EQ(o.confusion.tp, 2);
  EXPECT_EQ(o.confusion.fp, 0);
  EXPECT_EQ(o.duplicates, 0);
  EXPECT_EQ(o.match[0], 0);
  EXPECT_EQ(o.match[1], 1);
  // One prediction between two agents serves only one of them.
  const OccupancyOutcome one =
      MatchOccupancy(Line({0.1, 0.9, 0.1}), {{{0.5, 0.0}, 0}, {{2.5, 0.0}, 2}}, 2.0);
  EXPECT_EQ(one.confusion.tp, 1);
  EXPECT_EQ(one.confusion.fn, 1);
}

TEST(MatchOccupancyTest, EmptyCasesAndBadInput) {
  const OccupancyOutcome none = MatchOccupancy(Line({0.1, 0.2}), {}, 2.0);
  EXPECT_EQ(none.confusion.tn, 2);
  EXPECT_EQ(none.confusion.Mcc(), 0.0);
  const OccupancyOutcome no_anchor = MatchOccupancy({}, {{{0.0, 0.0}, -1}}, 2.0);
  EXPECT_EQ(no_anchor.confusion.fn, 1);
  EXPECT_EQ(no_anchor.confusion.tn, 0);
  EXPECT_THROW(MatchOccupancy(Line({0.9}), {{{0.0, 0.0}, 3}}, 2.0), std::invalid_argument);
  EXPECT_THROW(MatchOccupancy(Line({0.9}), {}, -1.0), std::invalid_argument);
  EXPECT_THROW(MatchOccupancy(Line({0.9}), {}, 1.0, 1.5), std::invalid_argument);
}

TEST(DisplacementErrorsTest, MinOverModesWithInvalidSteps) {
  const std::vector<Vec2> truth = {{1, 0}, {2, 0}, {3, 0}, {4, 0}};
  const std::vector<std::vector<Vec2>> modes = {
      {{1, 1}, {2, 1}, {3, 1}, {4, 1}},  // 1 m off everywhere
      {{1, 0}, {2, 0}, {3, 0}, {4, 3}},  // exact but for the last step (3 m)
  };
  auto e = MinDisplacementErrors(modes, truth, {true, true, true, true});
  ASSERT_TRUE(e.has_value());
  EXPECT_NEAR(e->min_ade, 0.75, 1e-12);  // mode 2: (0 + 0 + 0 + 3) / 4
  ASSERT_TRUE(e->min_fde.has_value());
  EXPECT_NEAR(*e->min_fde, 1.0, 1e-12);  // mode 1
  // The last step invalid: no FDE, ADE over the three valid steps (mode 2 exact).
  e = MinDisplacementErrors(modes, truth, {true, true, true, false});
  ASSERT_TRUE(e.has_value());
  EXPECT_NEAR(e->min_ade, 0.0, 1e-12);
  EXPECT_FALSE(e->min_fde.has_value());
  // Only the second step valid.
  e = MinDisplacementErrors(modes, truth, {false, true, false, false});
  EXPECT_NEAR(e->min_ade, 0.0, 1e-12);
  EXPECT_FALSE(MinDisplacementErrors(modes, truth, {false, false, false, false}).has_value());
  EXPECT_FALSE(MinDisplacementErrors({}, truth, {true, true, true, true}).has_value());
  EXPECT_THROW(MinDisplacementErrors(modes, truth, {true}), std::invalid_argument);
  EXPECT_THROW(MinDisplacementErrors({{{0, 0}}}, truth, {true, true, true, true}),
               std::invalid_argument);
}

}  // namespace
}  // namespace occplan::eval
