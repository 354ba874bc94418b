// Trajectory refinement: a smooth nonlinear program (NLP) that improves the sampler's
// trajectory — speed tracking, staying on the route, comfort, clearance to the predicted agents —
// solved by Ipopt (exact Hessian, warm-started) or by NLopt's SLSQP on the same problem.
//
// The NLP (docs/refinement.md has the details and the measured costs):
//   - variables: the controls (a, ω) at steps 0..N−1 and the states (x, y, θ, v, δ) at steps
//     1..N; the state at step 0 is the fixed start;
//   - equality constraints: the bicycle of trajectory.h discretised with the explicit RK2
//     midpoint rule, one row per state component and step;
//   - bounds on a, ω, v, δ; inequalities on the lateral acceleration and on the clearance to the
//     hard obstacles; a cost on speed error, lateral offset from the route, acceleration, jerk,
//     steering rate and proximity to the soft obstacles.
// Every constraint row has a label ("dynamics x step 12", "lateral acceleration step 7",
// "clearance 'hypothesis 3 mode 1' step 20 disc 2") so that a failure names what broke.
//
// Whatever the solver does, the returned trajectory is RolloutTrajectory(start, controls, dt,
// limits) of the chosen controls: it satisfies the dynamics and the control, speed and steering
// bounds by construction.
#pragma once

#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "occplan/planners/trajectory.h"
#include "occplan/scene/geometry.h"

namespace occplan::planners {

/// One disc to keep away from at one time step (a predicted agent's box is covered by a few
/// discs per time slice; static obstacles likewise, repeated at every step they matter).
struct RefinementObstacle {
  /// Time step k in [0, N]: the disc stands at t = k · dt after the start (the ego's state k).
  int step = 0;
  /// Disc centre [m], scene frame.
  Vec2 center;
  /// Disc radius [m], >= 0.
  double radius_m = 0.0;
  /// Probability-like weight >= 0 of the soft proximity cost (existence × mode probability).
  /// Ignored for hard obstacles.
  double weight = 1.0;
  /// True: a clearance constraint (the planner marks obstacles whose weight is above its
  /// threshold); false: a term of the soft proximity cost.
  bool hard = false;
  /// Names the obstacle in constraint labels and failure reports ("hypothesis 3 mode 1").
  std::string label;
};

/// A line the ego box must keep to one side of at one step: a road-edge segment alongside the
/// warm start. The two corners of the ego box nearest the line at the warm start's state each
/// get a row: normal · (corner − point) >= half_thickness_m + clearance_margin_m. Exact for a
/// box against a straight kerb, where a disc cover of the edge would narrow the road by the
/// discs' bulge (and the ego's discs by theirs).
struct RefinementEdge {
  /// Time step k in [1, N] (the ego's state k).
  int step = 1;
  /// A point on the segment's centre line [m], scene frame.
  Vec2 point;
  /// Unit normal of the line, pointing to the side the ego must keep to (the warm start's).
  Vec2 normal{0.0, 1.0};
  /// Half the edge's thickness [m], >= 0: the face the corners keep clear of.
  double half_thickness_m = 0.0;
  /// Names the edge in constraint labels ("road edge 12").
  std::string label;
};

/// Everything the refinement needs about one planning cycle.
struct RefinementProblem {
  /// The ego's state at t = 0 (scene frame). Its speed and steering are clamped to the limits,
  /// as RolloutTrajectory does.
  EgoState start;
  /// The sampler's trajectory: N controls and N + 1 states, step_s = dt [s] (N = 40 steps of
  /// 0.1 s in the planner). Only its controls and step are used: they are rolled out from
  /// `start` to initialise the solver.
  EgoTrajectory warm_start;
  /// Bounds of the bicycle.
  VehicleLimits limits;
  /// Ego box length [m] along the heading, > 0.
  double ego_length_m = 4.5;
  /// Ego box width [m], > 0.
  double ego_width_m = 1.8;
  /// The route ahead [m], scene frame: a polyline the ego should follow. Fewer than two
  /// distinct points disable the lateral-offset cost.
  std::vector<Vec2> reference_path;
  /// Desired speed [m/s], >= 0.
  double reference_speed_mps = 10.0;
  /// Discs to avoid (hard) or to stay away from (soft). Only those near the warm start should
  /// be given: each hard one is a constraint row, and rows cost solve time.
  std::vector<RefinementObstacle> obstacles;
  /// Road-edge lines near the warm start (two rows each).
  std::vector<RefinementEdge> edges;
};

/// Weights, tolerances and solver settings. Cost terms are summed over the N steps.
struct RefinementOptions {
  /// Weight of (v_k − v_ref)², k = 1..N [1/(m/s)²].
  double speed_weight = 1.0;
  /// Weight of the squared lateral offset [1/m²] of each state k = 1..N from the reference
  /// path's segment nearest to the warm start's state k (fixed, so the term is quadratic).
  double lateral_offset_weight = 0.5;
  /// Weight of a_k², k = 0..N−1 [1/(m/s²)²].
  double acceleration_weight = 0.2;
  /// Weight of the jerk ((a_k − a_{k−1}) / dt)², k = 1..N−1 [1/(m/s³)²].
  double jerk_weight = 0.05;
  /// Weight of ω_k², k = 0..N−1 [1/(rad/s)²].
  double steering_rate_weight = 1.0;
  /// Weight of the soft proximity cost [1/m²]: obstacle.weight · softplus(r_ego + r +
  /// soft_margin_m − d)² per soft obstacle and ego disc, d the centre distance.
  double proximity_weight = 10.0;
  /// Extra distance [m] the soft proximity cost reaches beyond contact.
  double soft_margin_m = 1.0;
  /// Sharpness β [1/m] of softplus(g) = log(1 + exp(β g)) / β: larger is closer to a hinge.
  double softplus_sharpness_per_m = 4.0;
  /// Clearance margin [m] kept beyond contact from hard obstacles: each ego disc keeps
  /// ‖c_ego − c‖ >= r_ego + r + clearance_margin_m.
  double clearance_margin_m = 0.2;
  /// How the hard clearances become rows, >= 0 [1/m]. 0: one row per hard obstacle and ego
  /// disc, ‖c_ego − c‖ − (r_ego + r + margin) >= 0. β > 0: one row per step and ego disc, the
  /// soft minimum −log Σ_i exp(−β g_i) / β >= 0 of that disc's gaps g_i to every hard obstacle
  /// of the step. The soft minimum is never above the least gap, so meeting the row meets every
  /// clearance; it is stricter by at most ln(n) / β where n gaps tie (0.07 m for two at β = 10),
  /// and exact for a single obstacle. It caps the rows at steps × ego discs: each row is a row
  /// of Ipopt's KKT system, and with MUMPS the solve time grows with them (docs/refinement.md).
  double clearance_softmin_sharpness_per_m = 10.0;
  /// Number of discs covering the ego box along its heading, >= 1 (docs/refinement.md).
  int ego_discs = 3;
  /// Where the warm start itself comes closer than a clearance row asks (the discs cover the
  /// boxes, so a warm start the planner verified box by box may still break them), lower that
  /// row's bound to the warm start's own value: the solve then starts feasible and may not come
  /// closer there than the warm start did. Off: such a problem starts infeasible, and Ipopt
  /// mostly ends at its iteration limit or declares it infeasible (docs/refinement.md).
  bool relax_clearance_to_warm_start = true;
  /// How far [m] the rolled-out trajectory may come inside a hard clearance (r_ego + r +
  /// clearance_margin_m) before a converged solve is reported as kFailed: the NLP's midpoint
  /// discretisation and the RK4 rollout drift apart by millimetres over 40 steps. The lateral
  /// acceleration is held to CheckTrajectory's own tolerance (speed and steering are exact).
  double rollout_tolerance = 0.05;
  /// Iteration limit of Ipopt (max_iter). NLopt counts evaluations: see max_evaluations.
  int max_iterations = 50;
  /// Objective-evaluation limit of NLopt's SLSQP (maxeval), >= 1.
  int max_evaluations = 400;
  /// Time limit [s] of one solve: Ipopt's max_cpu_time, NLopt's maxtime.
  double max_wall_time_s = 0.1;
  /// Convergence tolerance: Ipopt's tol; NLopt's ftol_rel and its constraint tolerances.
  double tolerance = 1e-6;
  /// Ipopt's print_level (0: silent; up to 12). NLopt prints nothing.
  int print_level = 0;
  /// Ipopt only: further options by name, applied after the ones above ({"mu_init", "1e-3"});
  /// the value is parsed as the option's registered type. An unknown name or a bad value makes
  /// the refinement throw std::invalid_argument.
  std::vector<std::pair<std::string, std::string>> ipopt_options;
  /// Ipopt only: run its second-order derivative checker at the starting point and return its
  /// output in RefinementResult::solver_log.
  bool derivative_test = false;
};

/// How a refinement ended.
enum class RefinementStatus {
  kSolved,         ///< Converged to tolerance; the result is the optimised trajectory.
  kAcceptable,     ///< Converged to the solver's looser acceptable level.
  kMaxIterations,  ///< Stopped at the iteration/evaluation limit.
  kTimeLimit,      ///< Stopped at max_wall_time_s.
  kInfeasible,     ///< The constraints cannot be met (e.g. a hard obstacle on the start).
  kFailed,         ///< Any other failure (numerical, or the rollout broke a constraint).
  kSkipped,        ///< No refinement was run ("none").
};

/// "solved", "acceptable", "max_iterations", "time_limit", "infeasible", "failed", "skipped".
const char* RefinementStatusName(RefinementStatus status);

/// What a refinement returns.
struct RefinementResult {
  /// How the solve ended.
  RefinementStatus status = RefinementStatus::kFailed;
  /// One line for a log: the solver's own status and what was returned.
  std::string message;
  /// Always a RolloutTrajectory from the start: of the optimised controls when the solve
  /// converged (or stopped early at a point whose rollout keeps every inequality), otherwise of
  /// the warm start's controls.
  EgoTrajectory trajectory;
  /// The NLP's cost of `trajectory` (its rollout evaluated in the cost function).
  double cost = 0.0;
  /// Solver iterations (Ipopt) or objective evaluations (NLopt); 0 when skipped.
  int iterations = 0;
  /// Wall time of the whole refinement [ms], set-up and rollout included.
  double solve_ms = 0.0;
  /// Violated constraints at the solver's final point, worst first, at most 20, each
  /// "label: violated by amount unit"; empty when the solve converged.
  std::vector<std::string> violated_constraints;
  /// Ipopt's derivative-checker output when RefinementOptions::derivative_test is set.
  std::string solver_log;
};

/// A refinement backend.
class Refiner {
 public:
  virtual ~Refiner();
  /// The registry name ("ipopt", "nlopt", "none").
  virtual std::string name() const = 0;
  /// Refines the warm start. Throws std::invalid_argument naming the field for a malformed
  /// problem or options (sizes, NaN, negative radii...); every expected failure is a status.
  virtual RefinementResult Refine(const RefinementProblem& problem,
                                  const RefinementOptions& options) const = 0;
};

/// The backend called `name`; throws std::invalid_argument listing RefinerNames() otherwise.
std::unique_ptr<Refiner> MakeRefiner(const std::string& name);

/// The known backend names: "ipopt", "nlopt", "none".
std::vector<std::string> RefinerNames();

/// Centres' offsets [m] along the heading from the box centre, and the common radius [m], of the
/// `count` discs covering an ego box of the given length and width: the box is cut into `count`
/// equal segments along its length, each covered by the disc through its corners.
void EgoDiscCover(double length_m, double width_m, int count, std::vector<double>* offsets_m,
                  double* radius_m);

/// Throws std::invalid_argument naming the field ("RefinementProblem.start.x_m = nan") for a
/// malformed problem or options.
void ValidateRefinement(const RefinementProblem& problem, const RefinementOptions& options);

}  // namespace occplan::planners
