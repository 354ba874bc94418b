// The paper's metrics, exactly as ../shared/reference/metrics.md defines them (docs/evaluation.md
// says where an interpretation was needed): occupancy in the occluded area as a confusion matrix
// at a matching tolerance d (MCC@d), redundancy (positives and duplicates per hidden agent), and
// minADE / minFDE over trajectory modes. Plain data in, plain numbers out: no model, no tensors,
// so the definitions can be tested on hand-built cases.
#pragma once

#include <cstdint>
#include <optional>
#include <vector>

#include "occplan/scene/geometry.h"

namespace occplan::eval {

/// Summed counts of one occlusion level (or one sample).
struct Confusion {
  std::int64_t tp = 0;  ///< Hidden agents matched to a predicted positive.
  std::int64_t fp = 0;  ///< Predicted positives matched to no hidden agent.
  std::int64_t fn = 0;  ///< Hidden agents matched to no predicted positive.
  std::int64_t tn = 0;  ///< Remaining grid anchors: |A| − TP − FP − FN, never below 0.

  Confusion& operator+=(const Confusion& other);
  /// Matthews correlation coefficient; 0 when its denominator is 0.
  double Mcc() const;
  double Precision() const;    ///< TP / (TP + FP); 0 when there is no positive.
  double Sensitivity() const;  ///< TP / (TP + FN) (recall); 0 when there is no hidden agent.
  double Specificity() const;  ///< TN / (TN + FP); 0 when both are 0.
  double F1() const;           ///< 2·TP / (2·TP + FP + FN); 0 when that is 0/0.
};

/// One grid anchor of the occluded area (the set A) with the model's prediction there.
struct OccupancyAnchor {
  Vec2 predicted_position;   ///< p̂_a [m]: the anchor plus the model's offset, or the anchor.
  double probability = 0.0;  ///< q_a: predicted occupancy in [0, 1].
};

/// One ground-truth agent hidden at the current step (the set G).
struct HiddenTruth {
  Vec2 position;          ///< p_g [m], same frame as the anchors.
  int label_anchor = -1;  ///< a*(g): index into the anchors of its nearest grid anchor; −1: none.
};

/// The outcome of one sample at one tolerance.
struct OccupancyOutcome {
  Confusion confusion;
  std::int64_t positives = 0;      ///< |P|.
  std::int64_t hidden_agents = 0;  ///< |G|.
  /// Σ over hidden agents g of the positives within `duplicate_radius_m` of p_g that are
  /// matched to no agent at all (docs/evaluation.md: a positive that is another agent's match
  /// is a true positive, not a duplicate).
  std::int64_t duplicates = 0;
  /// For each hidden agent, the anchor index it was matched to, or −1.
  std::vector<int> match;
};

/// Matches the predicted positives P = {a : q_a > threshold} to the hidden agents at tolerance
/// d = `tolerance_m`: (a, g) is admissible when a = a*(g) or ‖p̂_a − p_g‖ ≤ d; TP is the size of
/// a maximum one-to-one matching over admissible pairs, of minimal total distance among those.
/// Throws std::invalid_argument for a negative or non-finite tolerance or radius, a threshold
/// outside [0, 1], or a label anchor outside the anchors.
OccupancyOutcome MatchOccupancy(const std::vector<OccupancyAnchor>& anchors,
                                const std::vector<HiddenTruth>& hidden, double tolerance_m,
                                double threshold = 0.5, double duplicate_radius_m = 2.0);

/// minADE and minFDE of one agent over its predicted modes.
struct DisplacementErrors {
  double min_ade = 0.0;           ///< min over modes of the mean L2 over the valid steps [m].
  std::optional<double> min_fde;  ///< min over modes of the L2 at the last step [m]; unset when
                                  ///< the last step is not valid.
};

/// `modes[m][t]` and `truth[t]` are positions at the same T future steps, `valid[t]` whether the
/// truth exists there. Returns nothing when no step is valid or there is no mode. Throws
/// std::invalid_argument when the lengths differ.
std::optional<DisplacementErrors> MinDisplacementErrors(const std::vector<std::vector<Vec2>>& modes,
                                                        const std::vector<Vec2>& truth,
                                                        const std::vector<bool>& valid);

}  // namespace occplan::eval
