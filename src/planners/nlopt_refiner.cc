// The NLopt backend: the same NLP solved by SLSQP (sequential quadratic programming with a
// dense BFGS Hessian approximation) from first derivatives. Equalities and inequalities are
// vector-valued constraints (mconstraints); NLopt wants c(x) <= 0, so each bounded side of a
// row [g_l, g_u] becomes one inequality (g_l − g <= 0 or g − g_u <= 0).
#include <nlopt.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <new>
#include <stdexcept>
#include <string>
#include <vector>

#include "refinement_problem.h"

namespace occplan::planners::internal {
namespace {

/// One scalar NLopt constraint: sign · (g[row] − bound).
struct SideOfRow {
  int row;
  double sign;
  double bound;
};

struct Callbacks {
  const RefinementNlp* nlp = nullptr;
  std::vector<SideOfRow> equalities;
  std::vector<SideOfRow> inequalities;
  std::vector<double> g;         ///< Scratch: every constraint row.
  std::vector<double> jacobian;  ///< Scratch: the sparse Jacobian's values.
  int evaluations = 0;
  /// Stops the optimiser early (nlopt::opt::force_stop).
  nlopt::opt* optimizer = nullptr;
  /// The wall-clock time by which the solve must have ended.
  std::chrono::steady_clock::time_point time_limit = std::chrono::steady_clock::time_point::max();
  /// Time of the previous objective evaluation, and the longest gap between two.
  std::chrono::steady_clock::time_point last_evaluation;
  std::chrono::steady_clock::duration longest_gap{0};
  /// True when Objective stopped the solve for the time limit.
  bool stopped_for_time = false;
};

double Objective(unsigned, const double* x, double* gradient, void* data) {
  auto* c = static_cast<Callbacks*>(data);
  // NLopt checks maxtime only between evaluations, and one SLSQP step (its dense least-squares
  // subproblem) can take tens of milliseconds: stop when another gap as long as the longest so
  // far would end past the limit.
  const auto now = std::chrono::steady_clock::now();
  if (c->evaluations > 0) c->longest_gap = std::max(c->longest_gap, now - c->last_evaluation);
  c->last_evaluation = now;
  if (c->optimizer != nullptr && now + c->longest_gap > c->time_limit) {
    c->stopped_for_time = true;
    c->optimizer->force_stop();
  }
  ++c->evaluations;
  if (gradient != nullptr) c->nlp->CostGradient(x, gradient);
  return c->nlp->Cost(x);
}

/// Fills result (m values) and, when asked, the dense m × n row-major gradient.
void Sides(const std::vector<SideOfRow>& sides, Callbacks* c, double* result, unsigned n,
           const double* x, double* gradient) {
  c->nlp->Constraints(x, c->g.data());
  for (std::size_t i = 0; i < sides.size(); ++i)
    result[i] = sides[i].sign * (c->g[sides[i].row] - sides[i].bound);
  if (gradient == nullptr) return;
  std::fill(gradient, gradient + sides.size() * n, 0.0);
  c->nlp->JacobianValues(x, c->jacobian.data());
  // Rows -> their sides (at most two per row: a two-sided inequality).
  std::vector<int> first(c->g.size(), -1), second(c->g.size(), -1);
  for (std::size_t i = 0; i < sides.size(); ++i)
    (first[sides[i].row] < 0 ? first : second)[sides[i].row] = static_cast<int>(i);
  const auto& structure = c->nlp->jacobian_structure();
  for (std::size_t e = 0; e < structure.size(); ++e) {
    for (int side : {first[structure[e].row], second[structure[e].row]})
      if (side >= 0) gradient[side * n + structure[e].col] = sides[side].sign * c->jacobian[e];
  }
}

void EqualityConstraints(unsigned, double* result, unsigned n, const double* x, double* gradient,
                         void* data) {
  auto* c = static_cast<Callbacks*>(data);
  Sides(c->equalities, c, result, n, x, gradient);
}

void InequalityConstraints(unsigned, double* result, unsigned n, const double* x, double* gradient,
                           void* data) {
  auto* c = static_cast<Callbacks*>(data);
  Sides(c->inequalities, c, result, n, x, gradient);
}

const char* NloptResultName(nlopt::result result) {
  switch (result) {
    case nlopt::SUCCESS:
      return "SUCCESS";
    case nlopt::STOPVAL_REACHED:
      return "STOPVAL_REACHED";
    case nlopt::FTOL_REACHED:
      return "FTOL_REACHED";
    case nlopt::XTOL_REACHED:
      return "XTOL_REACHED";
    case nlopt::MAXEVAL_REACHED:
      return "MAXEVAL_REACHED";
    case nlopt::MAXTIME_REACHED:
      return "MAXTIME_REACHED";
    default:
      return "FAILURE";
  }
}

class NloptRefiner : public Refiner {
 public:
  std::string name() const override { return "nlopt"; }

  RefinementResult Refine(const RefinementProblem& problem,
                          const RefinementOptions& options) const override {
    const auto started = std::chrono::steady_clock::now();
    const RefinementNlp nlp(problem, options);
    if (auto refused = RefuseInfeasibleStart(nlp, problem, options, "nlopt", started))
      return *refused;
    Callbacks callbacks;
    callbacks.nlp = &nlp;
    callbacks.g.resize(nlp.num_constraints());
    callbacks.jacobian.resize(nlp.jacobian_structure().size());
    for (int row = 0; row < nlp.num_constraints(); ++row) {
      const double lo = nlp.constraint_lower()[row], hi = nlp.constraint_upper()[row];
      if (lo == hi) {
        callbacks.equalities.push_back({row, 1.0, lo});
        continue;
      }
      if (lo > -kNoBound) callbacks.inequalities.push_back({row, -1.0, lo});
      if (hi < kNoBound) callbacks.inequalities.push_back({row, 1.0, hi});
    }

    const unsigned n = static_cast<unsigned>(nlp.num_variables());
    nlopt::opt optimizer(nlopt::LD_SLSQP, n);
    std::vector<double> lower = nlp.variable_lower(), upper = nlp.variable_upper();
    for (double& v : lower) v = v <= -kNoBound ? -HUGE_VAL : v;
    for (double& v : upper) v = v >= kNoBound ? HUGE_VAL : v;
    optimizer.set_lower_bounds(lower);
    optimizer.set_upper_bounds(upper);
    optimizer.set_min_objective(Objective, &callbacks);
    optimizer.add_equality_mconstraint(
        EqualityConstraints, &callbacks,
        std::vector<double>(callbacks.equalities.size(), options.tolerance));
    if (!callbacks.inequalities.empty())
      optimizer.add_inequality_mconstraint(
          InequalityConstraints, &callbacks,
          std::vector<double>(callbacks.inequalities.size(), options.tolerance));
    optimizer.set_ftol_rel(options.tolerance);
    optimizer.set_xtol_rel(options.tolerance);
    optimizer.set_maxeval(options.max_evaluations);
    optimizer.set_maxtime(options.max_wall_time_s);
    callbacks.optimizer = &optimizer;
    callbacks.time_limit =
        started + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                      std::chrono::duration<double>(options.max_wall_time_s));

    std::vector<double> x = nlp.initial_point();
    double cost = 0.0;
    RefinementStatus status = RefinementStatus::kFailed;
    std::string message;
    try {
      const nlopt::result result = optimizer.optimize(x, cost);
      message = std::string("nlopt SLSQP: ") + NloptResultName(result);
      if (result == nlopt::MAXEVAL_REACHED)
        status = RefinementStatus::kMaxIterations;
      else if (result == nlopt::MAXTIME_REACHED)
        status = RefinementStatus::kTimeLimit;
      else
        status = RefinementStatus::kSolved;
    } catch (const nlopt::forced_stop&) {
      message = "nlopt SLSQP: stopped before the time limit";
      status = RefinementStatus::kTimeLimit;
    } catch (const nlopt::roundoff_limited&) {
      // Progress stopped by rounding: the point is usually as good as it gets.
      message = "nlopt SLSQP: ROUNDOFF_LIMITED";
      status = RefinementStatus::kAcceptable;
    } catch (const std::bad_alloc&) {
      throw;
    } catch (const std::exception& e) {
      message = std::string("nlopt SLSQP: failure (") + e.what() + ")";
      status = RefinementStatus::kFailed;
    }
    // SLSQP does not prove feasibility: a converged point must keep every row.
    if ((status == RefinementStatus::kSolved || status == RefinementStatus::kAcceptable) &&
        !nlp.Violations(x.data(), kFeasibilityTolerance).empty()) {
      status = RefinementStatus::kFailed;
      message += ", at a point that violates constraints";
    }
    message += " after " + std::to_string(callbacks.evaluations) + " evaluations";
    return FinishRefinement(nlp, problem, options, status, x, message, callbacks.evaluations,
                            started);
  }
};

}  // namespace

std::unique_ptr<Refiner> MakeNloptRefiner() {
  return std::make_unique<NloptRefiner>();
}

}  // namespace occplan::planners::internal
