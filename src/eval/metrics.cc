#include "occplan/eval/metrics.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include "occplan/matching/assignment.h"

namespace occplan::eval {
namespace {

double Ratio(double numerator, double denominator) {
  return denominator > 0.0 ? numerator / denominator : 0.0;
}

void RequireDistance(double value, const char* name) {
  if (!std::isfinite(value) || value < 0.0)
    throw std::invalid_argument(std::string(name) + " must be finite and >= 0, is " +
                                std::to_string(value));
}

}  // namespace

Confusion& Confusion::operator+=(const Confusion& other) {
  tp += other.tp;
  fp += other.fp;
  fn += other.fn;
  tn += other.tn;
  return *this;
}

double Confusion::Mcc() const {
  const double TP = static_cast<double>(tp), FP = static_cast<double>(fp);
  const double FN = static_cast<double>(fn), TN = static_cast<double>(tn);
  const double denominator = (TP + FP) * (TP + FN) * (TN + FP) * (TN + FN);
  if (!(denominator > 0.0)) return 0.0;
  return (TP * TN - FP * FN) / std::sqrt(denominator);
}

double Confusion::Precision() const {
  return Ratio(double(tp), double(tp + fp));
}
double Confusion::Sensitivity() const {
  return Ratio(double(tp), double(tp + fn));
}
double Confusion::Specificity() const {
  return Ratio(double(tn), double(tn + fp));
}
double Confusion::F1() const {
  return Ratio(2.0 * double(tp), double(2 * tp + fp + fn));
}

OccupancyOutcome MatchOccupancy(const std::vector<OccupancyAnchor>& anchors,
                                const std::vector<HiddenTruth>& hidden, double tolerance_m,
                                double threshold, double duplicate_radius_m) {
  RequireDistance(tolerance_m, "tolerance_m");
  RequireDistance(duplicate_radius_m, "duplicate_radius_m");
  if (!(threshold >= 0.0 && threshold <= 1.0))
    throw std::invalid_argument("threshold must be in [0, 1], is " + std::to_string(threshold));
  const int num_anchors = static_cast<int>(anchors.size());
  for (std::size_t g = 0; g < hidden.size(); ++g) {
    if (hidden[g].label_anchor < -1 || hidden[g].label_anchor >= num_anchors)
      throw std::invalid_argument("hidden agent " + std::to_string(g) + ": label_anchor " +
                                  std::to_string(hidden[g].label_anchor) + " is not one of the " +
                                  std::to_string(num_anchors) + " anchors");
  }
  std::vector<int> positives;
  for (int a = 0; a < num_anchors; ++a)
    if (anchors[a].probability > threshold) positives.push_back(a);

  const int rows = static_cast<int>(positives.size());
  const int cols = static_cast<int>(hidden.size());
  matching::CostMatrix cost(rows, cols, std::numeric_limits<double>::infinity());
  for (int r = 0; r < rows; ++r) {
    const int a = positives[r];
    for (int g = 0; g < cols; ++g) {
      const double distance = Distance(anchors[a].predicted_position, hidden[g].position);
      if (a == hidden[g].label_anchor || distance <= tolerance_m) cost(r, g) = distance;
    }
  }
  const matching::AssignmentResult assignment = matching::SolveMaxCardinalityAssignment(cost);

  OccupancyOutcome out;
  out.positives = rows;
  out.hidden_agents = cols;
  out.match.assign(hidden.size(), -1);
  for (int g = 0; g < cols; ++g)
    if (assignment.col_to_row[g] >= 0) out.match[g] = positives[assignment.col_to_row[g]];
  const std::int64_t tp = assignment.num_assigned;
  out.confusion.tp = tp;
  out.confusion.fp = rows - tp;
  out.confusion.fn = cols - tp;
  out.confusion.tn =
      std::max<std::int64_t>(0, num_anchors - tp - out.confusion.fp - out.confusion.fn);
  for (int g = 0; g < cols; ++g) {
    for (int r = 0; r < rows; ++r) {
      if (assignment.row_to_col[r] >= 0) continue;  // some agent's match: not a duplicate
      if (Distance(anchors[positives[r]].predicted_position, hidden[g].position) <=
          duplicate_radius_m)
        ++out.duplicates;
    }
  }
  return out;
}

std::optional<DisplacementErrors> MinDisplacementErrors(const std::vector<std::vector<Vec2>>& modes,
                                                        const std::vector<Vec2>& truth,
                                                        const std::vector<bool>& valid) {
  if (valid.size() != truth.size())
    throw std::invalid_argument("MinDisplacementErrors: " + std::to_string(truth.size()) +
                                " truth steps but " + std::to_string(valid.size()) +
                                " valid flags");
  const std::size_t steps = truth.size();
  const std::size_t valid_steps =
      static_cast<std::size_t>(std::count(valid.begin(), valid.end(), true));
  if (modes.empty() || valid_steps == 0) return std::nullopt;
  DisplacementErrors errors;
  errors.min_ade = std::numeric_limits<double>::infinity();
  const bool last_valid = valid.back();
  double min_fde = std::numeric_limits<double>::infinity();
  for (std::size_t m = 0; m < modes.size(); ++m) {
    if (modes[m].size() != steps)
      throw std::invalid_argument("MinDisplacementErrors: mode " + std::to_string(m) + " has " +
                                  std::to_string(modes[m].size()) + " steps, the truth " +
                                  std::to_string(steps));
    double sum = 0.0;
    for (std::size_t t = 0; t < steps; ++t)
      if (valid[t]) sum += Distance(modes[m][t], truth[t]);
    errors.min_ade = std::min(errors.min_ade, sum / static_cast<double>(valid_steps));
    if (last_valid) min_fde = std::min(min_fde, Distance(modes[m].back(), truth.back()));
  }
  if (last_valid) errors.min_fde = min_fde;
  return errors;
}

}  // namespace occplan::eval
