// The Ipopt backend: the refinement NLP as an Ipopt::TNLP with the exact Hessian of the
// Lagrangian, started from the warm start (warm_start_init_point), adaptive barrier update.
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdarg>
#include <cstdio>
#include <mutex>
#include <stdexcept>
#include <string>
#include <vector>

#include <IpIpoptApplication.hpp>
#include <IpRegOptions.hpp>
#include <IpTNLP.hpp>

#include "refinement_problem.h"

namespace occplan::planners::internal {
namespace {

using Ipopt::Index;
using Ipopt::Number;

/// Collects whatever Ipopt prints to it (the derivative checker's report).
class CapturingJournal : public Ipopt::Journal {
 public:
  explicit CapturingJournal(std::string* text)
      : Ipopt::Journal("occplan_capture", Ipopt::J_WARNING), text_(text) {}

 protected:
  void PrintImpl(Ipopt::EJournalCategory, Ipopt::EJournalLevel, const char* str) override {
    *text_ += str;
  }
  void PrintfImpl(Ipopt::EJournalCategory, Ipopt::EJournalLevel, const char* format,
                  va_list ap) override {
    char buffer[4096];
    std::vsnprintf(buffer, sizeof(buffer), format, ap);
    *text_ += buffer;
  }
  void FlushBufferImpl() override {}

 private:
  std::string* text_;
};

/// The duration [s] of a solve's first iteration (its first factorisation included), learnt
/// from this process's solves: an exponential average starting from a pessimistic 20 ms. The
/// time-limit check after iteration 0 has no iteration of this solve to go by and uses it.
/// Shared by all threads (relaxed: a stale value moves one stop decision by one iteration). Only
/// time limits depend on it, and deterministic closed-loop runs set none that binds.
std::atomic<double>& FirstIterationSeconds() {
  static std::atomic<double> seconds{0.020};
  return seconds;
}

/// The time [s] from the start of Refine to Ipopt's iteration 0 (the NLP, the application, the
/// initial point's evaluations and factorisation), learnt the same way from 5 ms. A solve whose
/// limit is below this plus one first iteration is not started: it could only overrun.
std::atomic<double>& SetUpSeconds() {
  static std::atomic<double> seconds{0.005};
  return seconds;
}

void Learn(std::atomic<double>& learnt, double seconds) {
  learnt.store(0.8 * learnt.load(std::memory_order_relaxed) + 0.2 * seconds,
               std::memory_order_relaxed);
}

/// Thrown from an evaluation past the time limit; Refine catches it (Ipopt rethrows it).
struct TimeLimitReached {};

class RefinementTnlp : public Ipopt::TNLP {
 public:
  explicit RefinementTnlp(const RefinementNlp& nlp) : nlp_(nlp) {}

  bool get_nlp_info(Index& n, Index& m, Index& nnz_jac_g, Index& nnz_h_lag,
                    IndexStyleEnum& index_style) override {
    n = nlp_.num_variables();
    m = nlp_.num_constraints();
    nnz_jac_g = static_cast<Index>(nlp_.jacobian_structure().size());
    nnz_h_lag = static_cast<Index>(nlp_.hessian_structure().size());
    index_style = C_STYLE;
    return true;
  }

  bool get_bounds_info(Index n, Number* x_l, Number* x_u, Index m, Number* g_l,
                       Number* g_u) override {
    for (Index i = 0; i < n; ++i) {
      x_l[i] = nlp_.variable_lower()[i];
      x_u[i] = nlp_.variable_upper()[i];
    }
    for (Index i = 0; i < m; ++i) {
      g_l[i] = nlp_.constraint_lower()[i];
      g_u[i] = nlp_.constraint_upper()[i];
    }
    return true;
  }

  bool get_starting_point(Index n, bool init_x, Number* x, bool init_z, Number* z_L, Number* z_U,
                          Index m, bool init_lambda, Number* lambda) override {
    // The warm start gives the primal point only; zero multipliers are pushed inside their
    // bounds by Ipopt's warm_start_mult_bound_push.
    if (init_x)
      for (Index i = 0; i < n; ++i) x[i] = nlp_.initial_point()[i];
    if (init_z)
      for (Index i = 0; i < n; ++i) z_L[i] = z_U[i] = 0.0;
    if (init_lambda)
      for (Index i = 0; i < m; ++i) lambda[i] = 0.0;
    return true;
  }

  bool eval_f(Index, const Number* x, bool, Number& obj_value) override {
    StopAtTimeLimit(x);
    obj_value = nlp_.Cost(x);
    return std::isfinite(obj_value);
  }

  bool eval_grad_f(Index, const Number* x, bool, Number* grad_f) override {
    StopAtTimeLimit(x);
    nlp_.CostGradient(x, grad_f);
    return true;
  }

  bool eval_g(Index, const Number* x, bool, Index, Number* g) override {
    StopAtTimeLimit(x);
    nlp_.Constraints(x, g);
    return true;
  }

  bool eval_jac_g(Index, const Number* x, bool, Index, Index, Index* iRow, Index* jCol,
                  Number* values) override {
    if (values == nullptr) {
      const auto& structure = nlp_.jacobian_structure();
      for (std::size_t i = 0; i < structure.size(); ++i) {
        iRow[i] = structure[i].row;
        jCol[i] = structure[i].col;
      }
      return true;
    }
    StopAtTimeLimit(x);
    nlp_.JacobianValues(x, values);
    return true;
  }

  bool eval_h(Index, const Number* x, bool, Number obj_factor, Index, const Number* lambda, bool,
              Index, Index* iRow, Index* jCol, Number* values) override {
    if (values == nullptr) {
      const auto& structure = nlp_.hessian_structure();
      for (std::size_t i = 0; i < structure.size(); ++i) {
        iRow[i] = structure[i].row;
        jCol[i] = structure[i].col;
      }
      return true;
    }
    StopAtTimeLimit(x);
    nlp_.HessianValues(x, obj_factor, lambda, values);
    return true;
  }

  void finalize_solution(Ipopt::SolverReturn, Index n, const Number* x, const Number*,
                         const Number*, Index, const Number*, const Number*, Number,
                         const Ipopt::IpoptData*, Ipopt::IpoptCalculatedQuantities*) override {
    final_point_.assign(x, x + n);
  }

  bool intermediate_callback(Ipopt::AlgorithmMode, Index iter, Number, Number, Number, Number,
                             Number, Number, Number, Number, Index, const Ipopt::IpoptData*,
                             Ipopt::IpoptCalculatedQuantities*) override {
    iterations_ = iter;
    // The iterate of this iteration is the point last evaluated (the accepted trial point).
    iterate_ = latest_point_;
    // Ipopt checks its own time limit only before an iteration, so it overruns by up to one.
    // Stop here instead when another iteration as long as the longest so far would end past
    // the limit.
    const auto now = std::chrono::steady_clock::now();
    if (iter == 0) Learn(SetUpSeconds(), std::chrono::duration<double>(now - started_).count());
    if (iter == 1)
      Learn(FirstIterationSeconds(), std::chrono::duration<double>(now - last_callback_).count());
    if (iter > 0) longest_iteration_ = std::max(longest_iteration_, now - last_callback_);
    last_callback_ = now;
    const std::chrono::steady_clock::duration next =
        iter > 0 ? longest_iteration_
                 : std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                       std::chrono::duration<double>(
                           FirstIterationSeconds().load(std::memory_order_relaxed)));
    if (now + next > time_limit_) {
      stopped_for_time_ = true;
      return false;
    }
    return true;
  }

  /// The wall-clock time by which the solve must have ended, and when Refine started.
  void set_time_limit(std::chrono::steady_clock::time_point started,
                      std::chrono::steady_clock::time_point limit) {
    started_ = started;
    time_limit_ = limit;
  }
  /// Throws TimeLimitReached when the time limit is near, and otherwise remembers x as the
  /// point last evaluated. Checked in every evaluation, because one iteration (a line search,
  /// the restoration phase) can call them many times between two intermediate_callback calls.
  /// The exception ends the solve at once; a refused evaluation (returning false) only makes
  /// Ipopt cut the step and try again.
  ///
  /// Between two evaluations Ipopt runs what no callback can interrupt: factorisations of the
  /// KKT system (2.4–3 ms each with a few hundred obstacles here, the first 7–9 ms), several in
  /// one iteration when it corrects the inertia. So the solve stops when twice the longest such
  /// gap of this solve so far, starting now, would end past the limit. Twice, because an
  /// iteration that needs more factorisations than any before takes several times the usual
  /// gap (12.6 ms after fourteen of 2.4–2.9 ms; docs/reliability.md); even twice does not cover
  /// every such burst.
  void StopAtTimeLimit(const Number* x) {
    const auto now = std::chrono::steady_clock::now();
    if (last_evaluation_ != std::chrono::steady_clock::time_point{})
      longest_gap_ = std::max(longest_gap_, now - last_evaluation_);
    if (now + kGapAllowance * longest_gap_ > time_limit_) {
      stopped_for_time_ = true;
      throw TimeLimitReached{};
    }
    latest_point_.assign(x, x + nlp_.num_variables());
    last_evaluation_ = std::chrono::steady_clock::now();
  }
  /// True when intermediate_callback stopped the solve for the time limit.
  bool stopped_for_time() const { return stopped_for_time_; }

  const std::vector<double>& final_point() const { return final_point_; }
  /// The iterate at the last intermediate_callback (empty before iteration 0): what a solve
  /// ended by TimeLimitReached returns, since Ipopt calls no finalize_solution then.
  const std::vector<double>& iterate() const { return iterate_; }
  int iterations() const { return iterations_; }

 private:
  /// How many of the longest gap between evaluations StopAtTimeLimit keeps free.
  static constexpr int kGapAllowance = 2;

  const RefinementNlp& nlp_;
  std::vector<double> final_point_;
  std::vector<double> latest_point_;
  /// When the last evaluation ended, and the longest time from one's end to the next's start.
  std::chrono::steady_clock::time_point last_evaluation_{};
  std::chrono::steady_clock::duration longest_gap_{0};
  std::vector<double> iterate_;
  int iterations_ = 0;
  std::chrono::steady_clock::time_point started_;
  std::chrono::steady_clock::time_point time_limit_ = std::chrono::steady_clock::time_point::max();
  std::chrono::steady_clock::time_point last_callback_;
  std::chrono::steady_clock::duration longest_iteration_{0};
  bool stopped_for_time_ = false;
};

const char* IpoptStatusName(Ipopt::ApplicationReturnStatus status) {
  switch (status) {
    case Ipopt::Solve_Succeeded:
      return "Solve_Succeeded";
    case Ipopt::Solved_To_Acceptable_Level:
      return "Solved_To_Acceptable_Level";
    case Ipopt::Infeasible_Problem_Detected:
      return "Infeasible_Problem_Detected";
    case Ipopt::Search_Direction_Becomes_Too_Small:
      return "Search_Direction_Becomes_Too_Small";
    case Ipopt::Diverging_Iterates:
      return "Diverging_Iterates";
    case Ipopt::User_Requested_Stop:
      return "User_Requested_Stop";
    case Ipopt::Feasible_Point_Found:
      return "Feasible_Point_Found";
    case Ipopt::Maximum_Iterations_Exceeded:
      return "Maximum_Iterations_Exceeded";
    case Ipopt::Restoration_Failed:
      return "Restoration_Failed";
    case Ipopt::Error_In_Step_Computation:
      return "Error_In_Step_Computation";
    case Ipopt::Maximum_CpuTime_Exceeded:
      return "Maximum_CpuTime_Exceeded";
    case Ipopt::Not_Enough_Degrees_Of_Freedom:
      return "Not_Enough_Degrees_Of_Freedom";
    case Ipopt::Invalid_Problem_Definition:
      return "Invalid_Problem_Definition";
    case Ipopt::Invalid_Option:
      return "Invalid_Option";
    case Ipopt::Invalid_Number_Detected:
      return "Invalid_Number_Detected";
    default:
      return "internal error or exception";
  }
}

RefinementStatus StatusOf(Ipopt::ApplicationReturnStatus status) {
  switch (status) {
    case Ipopt::Solve_Succeeded:
      return RefinementStatus::kSolved;
    case Ipopt::Solved_To_Acceptable_Level:
      return RefinementStatus::kAcceptable;
    case Ipopt::Maximum_Iterations_Exceeded:
      return RefinementStatus::kMaxIterations;
    case Ipopt::Maximum_CpuTime_Exceeded:
      return RefinementStatus::kTimeLimit;
    case Ipopt::Infeasible_Problem_Detected:
      return RefinementStatus::kInfeasible;
    default:
      return RefinementStatus::kFailed;
  }
}

/// Sets an Ipopt option from text, parsed as the option's registered type.
void SetByName(const Ipopt::SmartPtr<Ipopt::IpoptApplication>& app, const std::string& name,
               const std::string& value) {
  const std::string field = "RefinementOptions.ipopt_options '" + name + "' = '" + value + "'";
  const Ipopt::SmartPtr<const Ipopt::RegisteredOption> option = app->RegOptions()->GetOption(name);
  if (!Ipopt::IsValid(option)) throw std::invalid_argument(field + ": Ipopt has no such option");
  bool ok = false;
  try {
    std::size_t used = 0;
    switch (option->Type()) {
      case Ipopt::OT_Number: {
        const double number = std::stod(value, &used);
        ok = used == value.size() && option->IsValidNumberSetting(number) &&
             app->Options()->SetNumericValue(name, number);
        break;
      }
      case Ipopt::OT_Integer: {
        const int number = std::stoi(value, &used);
        ok = used == value.size() && option->IsValidIntegerSetting(number) &&
             app->Options()->SetIntegerValue(name, number);
        break;
      }
      default:
        ok = option->IsValidStringSetting(value) && app->Options()->SetStringValue(name, value);
    }
  } catch (const std::logic_error&) {
    ok = false;  // std::stod / std::stoi: not a number, or out of range.
  }
  if (!ok) throw std::invalid_argument(field + ": not a valid value for this option");
}

class IpoptRefiner : public Refiner {
 public:
  std::string name() const override { return "ipopt"; }

  RefinementResult Refine(const RefinementProblem& problem,
                          const RefinementOptions& options) const override {
    const auto started = std::chrono::steady_clock::now();
    const RefinementNlp nlp(problem, options);
    const double one_iteration_s = SetUpSeconds().load(std::memory_order_relaxed) +
                                   FirstIterationSeconds().load(std::memory_order_relaxed);
    if (options.max_wall_time_s < one_iteration_s)
      return FinishRefinement(nlp, problem, options, RefinementStatus::kTimeLimit, {},
                              "ipopt: not started: the time limit of " +
                                  std::to_string(1e3 * options.max_wall_time_s) +
                                  " ms is below the set-up and first iteration (" +
                                  std::to_string(1e3 * one_iteration_s) + " ms, learnt)",
                              0, started);
    if (auto refused = RefuseInfeasibleStart(nlp, problem, options, "ipopt", started))
      return *refused;

    std::string log;  // Outlives the application and its journals.
    // MUMPS (sequential, through Ipopt) keeps global state and is not thread-safe: solves from
    // several threads (a parallel comparison) take turns. The turn covers the application's
    // whole life, not the solve alone: Ipopt ends its MUMPS instance when the application is
    // destroyed, and that end running beside another thread's solve made MUMPS abort the
    // process ("Instance Error 1 in DMUMPS_F77", exit status 0) in `occplan compare
    // --threads 2`. Declared before the application, the lock is released after it is gone.
    static std::mutex mumps_mutex;
    const std::lock_guard<std::mutex> lock(mumps_mutex);
    Ipopt::SmartPtr<Ipopt::IpoptApplication> app = IpoptApplicationFactory();
    Ipopt::SmartPtr<Ipopt::OptionsList> o = app->Options();
    o->SetIntegerValue("print_level", options.print_level);
    o->SetStringValue("sb", "yes");
    o->SetStringValue("hessian_approximation", "exact");
    o->SetStringValue("mu_strategy", "adaptive");
    o->SetStringValue("warm_start_init_point", "yes");
    o->SetIntegerValue("max_iter", options.max_iterations);
    o->SetNumericValue("max_cpu_time", options.max_wall_time_s);
    o->SetNumericValue("tol", options.tolerance);
    o->SetNumericValue("constr_viol_tol", kFeasibilityTolerance);
    // MUMPS allocates its work space anew at every factorisation; Ipopt's default of 10× the
    // estimate made that allocation a fifth of the solve time here (docs/refinement.md). Ipopt
    // grows it again by itself when a factorisation needs more.
    o->SetIntegerValue("mumps_mem_percent", 20);
    for (const auto& [option, value] : options.ipopt_options) SetByName(app, option, value);
    if (options.derivative_test) {
      o->SetStringValue("derivative_test", "second-order");
      o->SetStringValue("derivative_test_print_all", "no");
    }
    // An empty options file name: no stray ipopt.opt in the working directory is read.
    if (app->Initialize("") != Ipopt::Solve_Succeeded)
      return FinishRefinement(nlp, problem, options, RefinementStatus::kFailed, {},
                              "ipopt: initialisation failed", 0, started);
    if (options.derivative_test) {
      Ipopt::SmartPtr<Ipopt::Journal> journal = new CapturingJournal(&log);
      journal->SetAllPrintLevels(Ipopt::J_WARNING);
      app->Jnlst()->AddJournal(journal);
    }

    Ipopt::SmartPtr<RefinementTnlp> tnlp = new RefinementTnlp(nlp);
    tnlp->set_time_limit(started,
                         started + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                       std::chrono::duration<double>(options.max_wall_time_s)));
    // TimeLimitReached passes through Ipopt (which would otherwise report it as an unknown
    // exception) to here.
    app->RethrowNonIpoptException(true);
    bool reached_time_limit = false;
    Ipopt::ApplicationReturnStatus status = Ipopt::User_Requested_Stop;
    try {
      status = app->OptimizeTNLP(tnlp);
    } catch (const TimeLimitReached&) {
      reached_time_limit = true;
    }
    const RefinementStatus refinement_status =
        // A solve stopped for time ends as the callback's User_Requested_Stop or, stopped in an
        // evaluation, by TimeLimitReached.
        reached_time_limit || (tnlp->stopped_for_time() && status != Ipopt::Solve_Succeeded &&
                               status != Ipopt::Solved_To_Acceptable_Level)
            ? RefinementStatus::kTimeLimit
            : StatusOf(status);
    const std::string ended =
        reached_time_limit ? std::string("stopped in an evaluation at the time limit")
                           : std::string(IpoptStatusName(status));
    RefinementResult result = FinishRefinement(
        nlp, problem, options, refinement_status,
        reached_time_limit ? tnlp->iterate() : tnlp->final_point(),
        "ipopt: " + ended + " after " + std::to_string(tnlp->iterations()) + " iterations",
        tnlp->iterations(), started);
    result.solver_log = std::move(log);
    return result;
  }
};

}  // namespace

std::unique_ptr<Refiner> MakeIpoptRefiner() {
  return std::make_unique<IpoptRefiner>();
}

}  // namespace occplan::planners::internal
