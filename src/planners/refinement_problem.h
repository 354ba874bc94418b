// The refinement NLP shared by the Ipopt and NLopt backends (private to the planners module):
// variables, bounds, cost, constraints, their exact first and second derivatives, and labels.
#pragma once

#include <chrono>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "occplan/planners/refinement.h"

namespace occplan::planners::internal {

/// Largest constraint violation (in each row's unit: m, rad, m/s, m/s²) a solver's final point
/// may have and still count as feasible; Ipopt's default constr_viol_tol.
constexpr double kFeasibilityTolerance = 1e-4;

/// Stand-in for an infinite bound (Ipopt treats |bound| >= 1e19 as none).
constexpr double kNoBound = 1e20;

/// One scalar function of at most kMaxTermVariables variables: a constraint row or a cost term.
struct NlpTerm;

/// The NLP in the solver-neutral form min f(x) s.t. g_l <= g(x) <= g_u, x_l <= x <= x_u.
/// Variable layout, per step k = 0..N−1: [a_k, ω_k, x_{k+1}, y_{k+1}, θ_{k+1}, v_{k+1}, δ_{k+1}].
class RefinementNlp {
 public:
  /// A non-zero of a sparse matrix.
  struct Entry {
    int row;
    int col;
  };
  /// One violated constraint row.
  struct Violation {
    int row;        ///< Constraint row.
    double amount;  ///< How far outside [g_l, g_u], in the row's unit, > 0.
  };

  /// Validates (ValidateRefinement) and builds the NLP.
  RefinementNlp(const RefinementProblem& problem, const RefinementOptions& options);
  ~RefinementNlp();
  RefinementNlp(const RefinementNlp&) = delete;
  RefinementNlp& operator=(const RefinementNlp&) = delete;

  int num_variables() const { return num_variables_; }
  int num_constraints() const { return static_cast<int>(constraint_lower_.size()); }
  int num_steps() const { return num_steps_; }
  double step_s() const { return step_s_; }
  const std::vector<double>& variable_lower() const { return variable_lower_; }
  const std::vector<double>& variable_upper() const { return variable_upper_; }
  const std::vector<double>& constraint_lower() const { return constraint_lower_; }
  const std::vector<double>& constraint_upper() const { return constraint_upper_; }
  /// The warm start's controls rolled out from the start, as a point of the NLP.
  const std::vector<double>& initial_point() const { return initial_point_; }
  /// The warm start's controls rolled out from the start (RolloutTrajectory).
  const EgoTrajectory& warm_start_rollout() const { return warm_start_rollout_; }
  /// Hard obstacles at step 0 that the fixed start state already violates ("clearance 'a'
  /// step 0 disc 1: violated by 0.8 m"): the problem is infeasible before any solve.
  const std::vector<std::string>& start_violations() const { return start_violations_; }

  double Cost(const double* x) const;
  void CostGradient(const double* x, double* gradient) const;
  void Constraints(const double* x, double* values) const;
  /// Sparsity of the constraint Jacobian, one entry per (row, variable) pair.
  const std::vector<Entry>& jacobian_structure() const { return jacobian_structure_; }
  /// Values in the order of jacobian_structure().
  void JacobianValues(const double* x, double* values) const;
  /// Sparsity of the Lagrangian's Hessian, lower triangle (row >= col), each pair once.
  const std::vector<Entry>& hessian_structure() const { return hessian_structure_; }
  /// cost_factor · ∇²f + Σ multipliers[i] · ∇²g_i, in the order of hessian_structure().
  void HessianValues(const double* x, double cost_factor, const double* multipliers,
                     double* values) const;

  const std::string& ConstraintLabel(int row) const { return labels_[row]; }
  /// Rows outside their bounds by more than `threshold`, worst first.
  std::vector<Violation> Violations(const double* x, double threshold) const;
  /// "label: violated by 0.12 m".
  std::string Describe(const Violation& violation) const;
  /// True for the clearance and lateral-acceleration rows (the ones a rollout can break).
  bool IsInequality(int row) const { return constraint_lower_[row] != constraint_upper_[row]; }
  /// How far outside its bounds a rollout may take an inequality row: rollout_tolerance [m] for
  /// a clearance, CheckTrajectory's tolerance for the lateral acceleration.
  double RolloutSlack(int row, const RefinementOptions& options) const;
  /// The inequality rows a trajectory from the start breaks beyond RolloutSlack, worst first.
  std::vector<Violation> RolloutViolations(const EgoTrajectory& trajectory,
                                           const RefinementOptions& options) const;

  /// The controls of a point.
  std::vector<EgoControl> Controls(const double* x) const;
  /// A trajectory from the start (N controls, N + 1 states) as a point, headings unwrapped.
  std::vector<double> PointOf(const EgoTrajectory& trajectory) const;

 private:
  template <typename Visitor>
  void ForEachTermValue(const std::vector<NlpTerm>& terms, const double* x, Visitor visit) const;

  int num_steps_ = 0;
  int num_variables_ = 0;
  double step_s_ = 0.1;
  double wheelbase_m_ = 2.8;
  std::vector<double> variable_lower_, variable_upper_;
  std::vector<double> constraint_lower_, constraint_upper_;
  std::vector<std::string> labels_;
  std::vector<const char*> units_;
  std::vector<double> initial_point_;
  std::vector<double> start_values_;  ///< x_0, y_0, θ_0, v_0, δ_0 (fixed).
  EgoTrajectory warm_start_rollout_;
  std::vector<std::string> start_violations_;
  std::vector<NlpTerm> cost_terms_;
  std::vector<NlpTerm> constraint_terms_;  ///< constraint_terms_[i] is row i.
  std::vector<Entry> jacobian_structure_;
  std::vector<Entry> hessian_structure_;
};

/// The common end of every backend: rolls out the solver's controls (or the warm start's when
/// the solve failed), checks the rollout's inequalities, fills the cost, the violation report
/// and the timing. `final_point` may be empty when the solver produced none.
RefinementResult FinishRefinement(const RefinementNlp& nlp, const RefinementProblem& problem,
                                  const RefinementOptions& options, RefinementStatus status,
                                  const std::vector<double>& final_point, std::string message,
                                  int iterations, std::chrono::steady_clock::time_point started);

/// When the start state already violates a hard clearance, the kInfeasible result a backend
/// named `backend` returns without solving (the violations listed); nullopt otherwise.
std::optional<RefinementResult> RefuseInfeasibleStart(
    const RefinementNlp& nlp, const RefinementProblem& problem, const RefinementOptions& options,
    const std::string& backend, std::chrono::steady_clock::time_point started);

std::unique_ptr<Refiner> MakeIpoptRefiner();
std::unique_ptr<Refiner> MakeNloptRefiner();

}  // namespace occplan::planners::internal
