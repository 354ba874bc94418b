// The refinement NLP: every cost term and constraint row is a small function of at most six
// variables, written once as a template and evaluated with plain doubles (values), first-order
// jets (gradients, Jacobian rows) or second-order jets (Hessians). A jet carries the value, the
// gradient and the Hessian with respect to the term's own variables through each operation, so
// the derivatives are exact (no finite differences) and each term's Hessian is a 6 × 6 block.
#include "refinement_problem.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <initializer_list>
#include <map>
#include <stdexcept>
#include <utility>

namespace occplan::planners {

namespace internal {

/// Upper bound on the variables one term depends on (the dynamics rows: 6).
constexpr int kMaxTermVariables = 6;

enum class TermKind {
  kDynamicsX,            ///< x_{k+1}, x_k, θ_k, v_k, δ_k, a_k.
  kDynamicsY,            ///< y_{k+1}, y_k, θ_k, v_k, δ_k, a_k.
  kDynamicsHeading,      ///< θ_{k+1}, θ_k, v_k, δ_k, a_k, ω_k.
  kDynamicsSpeed,        ///< v_{k+1}, v_k, a_k (linear).
  kDynamicsSteering,     ///< δ_{k+1}, δ_k, ω_k (linear).
  kLateralAcceleration,  ///< v_k, δ_k.
  kClearance,            ///< x_k, y_k, θ_k; p = centre x, centre y, disc offset.
  /// x_k, y_k, θ_k; p = line point x, y, unit normal x, y, corner offset along, across the
  /// heading: the corner's signed distance from the line.
  kEdgeClearance,
  /// x_k, y_k, θ_k; p = disc offset, β; NlpTerm::targets = (centre x, centre y, required
  /// distance) per obstacle: the soft minimum of the disc's clearance gaps.
  kClearanceSoftMin,
  kSpeedCost,            ///< v_k; p = weight, reference speed.
  kLateralCost,          ///< x_k, y_k; p = weight, segment start x, y, unit normal x, y.
  kSquareCost,           ///< a_k or ω_k; p = weight.
  kJerkCost,             ///< a_{k−1}, a_k; p = weight / dt².
  kProximityCost,        ///< x_k, y_k, θ_k; p = centre x, y, disc offset, weight, reach, β.
};

struct NlpTerm {
  TermKind kind = TermKind::kSquareCost;
  int count = 0;  ///< Variables used.
  /// Variable indices; an index >= num_variables is a fixed start value (index − n).
  std::array<int, kMaxTermVariables> vars{};
  std::array<double, 6> p{};
  /// kClearanceSoftMin only: (centre x [m], centre y [m], required distance [m]) per obstacle.
  std::vector<std::array<double, 3>> targets;
  /// Hessian slots of the free local pairs (i, j <= i), in loop order; empty for linear terms.
  std::vector<int> hessian_slots;
};

namespace {

/// Value, gradient and (when kSecond) Hessian with respect to a term's local variables.
template <bool kSecond>
struct Jet {
  static constexpr int K = kMaxTermVariables;
  double v = 0.0;
  std::array<double, K> g{};
  std::array<double, kSecond ? K * K : 1> h{};
};

template <bool S>
Jet<S> operator+(const Jet<S>& a, const Jet<S>& b) {
  Jet<S> r;
  r.v = a.v + b.v;
  for (int i = 0; i < Jet<S>::K; ++i) r.g[i] = a.g[i] + b.g[i];
  if constexpr (S)
    for (std::size_t i = 0; i < r.h.size(); ++i) r.h[i] = a.h[i] + b.h[i];
  return r;
}

template <bool S>
Jet<S> operator*(double s, Jet<S> a) {
  a.v *= s;
  for (double& g : a.g) g *= s;
  if constexpr (S)
    for (double& h : a.h) h *= s;
  return a;
}

template <bool S>
Jet<S> operator-(const Jet<S>& a, const Jet<S>& b) {
  return a + (-1.0) * b;
}

template <bool S>
Jet<S> operator+(Jet<S> a, double b) {
  a.v += b;
  return a;
}

template <bool S>
Jet<S> operator-(Jet<S> a, double b) {
  a.v -= b;
  return a;
}

template <bool S>
Jet<S> operator*(const Jet<S>& a, const Jet<S>& b) {
  constexpr int K = Jet<S>::K;
  Jet<S> r;
  r.v = a.v * b.v;
  for (int i = 0; i < K; ++i) r.g[i] = a.v * b.g[i] + b.v * a.g[i];
  if constexpr (S)
    for (int i = 0; i < K; ++i)
      for (int j = 0; j < K; ++j)
        r.h[i * K + j] =
            a.v * b.h[i * K + j] + b.v * a.h[i * K + j] + a.g[i] * b.g[j] + b.g[i] * a.g[j];
  return r;
}

template <bool S>
Jet<S> operator-(double a, const Jet<S>& b) {
  return (-1.0) * b + a;
}
template <bool S>
Jet<S> operator+(double a, Jet<S> b) {
  b.v += a;
  return b;
}

/// f(a) for a scalar function with value f0, first derivative f1 and second f2 at a.v.
template <bool S>
Jet<S> Chain(const Jet<S>& a, double f0, double f1, double f2) {
  constexpr int K = Jet<S>::K;
  Jet<S> r;
  r.v = f0;
  for (int i = 0; i < K; ++i) r.g[i] = f1 * a.g[i];
  if constexpr (S)
    for (int i = 0; i < K; ++i)
      for (int j = 0; j < K; ++j) r.h[i * K + j] = f1 * a.h[i * K + j] + f2 * a.g[i] * a.g[j];
  else
    (void)f2;
  return r;
}

double Sin(double a) {
  return std::sin(a);
}
double Exp(double a) {
  return std::exp(a);
}
double Log(double a) {
  return std::log(a);
}
double ValueOf(double a) {
  return a;
}
double Cos(double a) {
  return std::cos(a);
}
double Tan(double a) {
  return std::tan(a);
}
double Sqrt(double a) {
  return std::sqrt(a);
}

template <bool S>
Jet<S> Exp(const Jet<S>& a) {
  const double e = std::exp(a.v);
  return Chain(a, e, e, e);
}
template <bool S>
Jet<S> Log(const Jet<S>& a) {
  return Chain(a, std::log(a.v), 1.0 / a.v, -1.0 / (a.v * a.v));
}
template <bool S>
double ValueOf(const Jet<S>& a) {
  return a.v;
}
template <bool S>
Jet<S> Sin(const Jet<S>& a) {
  return Chain(a, std::sin(a.v), std::cos(a.v), -std::sin(a.v));
}
template <bool S>
Jet<S> Cos(const Jet<S>& a) {
  return Chain(a, std::cos(a.v), -std::sin(a.v), -std::cos(a.v));
}
template <bool S>
Jet<S> Tan(const Jet<S>& a) {
  const double t = std::tan(a.v);
  const double d1 = 1.0 + t * t;
  return Chain(a, t, d1, 2.0 * t * d1);
}
template <bool S>
Jet<S> Sqrt(const Jet<S>& a) {
  const double s = std::sqrt(a.v);
  return Chain(a, s, 0.5 / s, -0.25 / (s * a.v));
}

/// softplus(g) = log(1 + exp(β g)) / β and its first two derivatives.
void SoftplusParts(double g, double beta, double* f0, double* f1, double* f2) {
  const double z = beta * g;
  if (z > 30.0) {
    *f0 = g;
    *f1 = 1.0;
    *f2 = 0.0;
    return;
  }
  const double e = std::exp(z);
  const double sigma = e / (1.0 + e);
  *f0 = std::log1p(e) / beta;
  *f1 = sigma;
  *f2 = beta * sigma * (1.0 - sigma);
}
double Softplus(double g, double beta) {
  double f0, f1, f2;
  SoftplusParts(g, beta, &f0, &f1, &f2);
  return f0;
}
template <bool S>
Jet<S> Softplus(const Jet<S>& g, double beta) {
  double f0, f1, f2;
  SoftplusParts(g.v, beta, &f0, &f1, &f2);
  return Chain(g, f0, f1, f2);
}

/// Keeps the distance smooth (and its Hessian bounded) when two centres coincide [m²].
constexpr double kDistanceRegularisation = 1e-6;

/// Distance [m] from the ego disc at offset p[2] along the heading to the centre (p[0], p[1]).
template <typename T>
T DiscDistance(const T* v, const std::array<double, 6>& p) {
  const T ex = v[0] + p[2] * Cos(v[2]) - p[0];
  const T ey = v[1] + p[2] * Sin(v[2]) - p[1];
  return Sqrt(ex * ex + ey * ey + kDistanceRegularisation);
}

template <typename T>
T TermValue(const NlpTerm& t, const T* v, double dt, double wheelbase_m) {
  const double h = 0.5 * dt;
  const auto& p = t.p;
  switch (t.kind) {
    case TermKind::kDynamicsX:
    case TermKind::kDynamicsY: {
      // Explicit midpoint: the rates at the state half a step ahead.
      const T speed_mid = v[3] + h * v[5];
      const T heading_mid = v[2] + (h / wheelbase_m) * (v[3] * Tan(v[4]));
      const T along = t.kind == TermKind::kDynamicsX ? Cos(heading_mid) : Sin(heading_mid);
      return v[0] - v[1] - dt * (speed_mid * along);
    }
    case TermKind::kDynamicsHeading: {
      const T speed_mid = v[2] + h * v[4];
      const T steering_mid = v[3] + h * v[5];
      return v[0] - v[1] - (dt / wheelbase_m) * (speed_mid * Tan(steering_mid));
    }
    case TermKind::kDynamicsSpeed:
    case TermKind::kDynamicsSteering:
      return v[0] - v[1] - dt * v[2];
    case TermKind::kLateralAcceleration:
      return (1.0 / wheelbase_m) * (v[0] * v[0] * Tan(v[1]));
    case TermKind::kClearance:
      return DiscDistance(v, p);
    case TermKind::kEdgeClearance: {
      const T c = Cos(v[2]), sn = Sin(v[2]);
      const T corner_x = v[0] + p[4] * c - p[5] * sn;
      const T corner_y = v[1] + p[4] * sn + p[5] * c;
      return p[2] * (corner_x - p[0]) + p[3] * (corner_y - p[1]);
    }
    case TermKind::kClearanceSoftMin: {
      // softmin_β(g_i) = m − log Σ exp(−β (g_i − m)) / β with m the least gap's value (any
      // constant m gives the same function; this one keeps the exponentials in (0, 1]).
      const double beta = p[1];
      const double plain[3] = {ValueOf(v[0]), ValueOf(v[1]), ValueOf(v[2])};
      double least = INFINITY;
      for (const auto& target : t.targets)
        least = std::min(least, DiscDistance(plain, {target[0], target[1], p[0]}) - target[2]);
      T sum = 0.0 * v[0];
      for (const auto& target : t.targets) {
        const T gap = DiscDistance(v, {target[0], target[1], p[0]}) - target[2];
        sum = sum + Exp((-beta) * (gap - least));
      }
      return least - (1.0 / beta) * Log(sum);
    }
    case TermKind::kSpeedCost: {
      const T e = v[0] - p[1];
      return p[0] * (e * e);
    }
    case TermKind::kLateralCost: {
      const T e = p[3] * (v[0] - p[1]) + p[4] * (v[1] - p[2]);
      return p[0] * (e * e);
    }
    case TermKind::kSquareCost:
      return p[0] * (v[0] * v[0]);
    case TermKind::kJerkCost: {
      const T e = v[1] - v[0];
      return p[0] * (e * e);
    }
    case TermKind::kProximityCost: {
      const T s = Softplus(p[4] - DiscDistance(v, p), p[5]);
      return p[3] * (s * s);
    }
  }
  return v[0];  // Unreachable: every kind is handled above.
}

bool IsLinear(TermKind kind) {
  return kind == TermKind::kDynamicsSpeed || kind == TermKind::kDynamicsSteering;
}

std::string FormatNumber(double value) {
  char buffer[64];
  std::snprintf(buffer, sizeof(buffer), "%.6g", value);
  return buffer;
}

void Require(bool ok, const std::string& field, double value, const char* rule) {
  if (!ok || std::isnan(value))
    throw std::invalid_argument(field + " = " + FormatNumber(value) + ": " + rule);
}

void RequireFinite(const std::string& field, double value) {
  Require(std::isfinite(value), field, value, "must be finite");
}

}  // namespace

template <typename Visitor>
void RefinementNlp::ForEachTermValue(const std::vector<NlpTerm>& terms, const double* x,
                                     Visitor visit) const {
  for (std::size_t i = 0; i < terms.size(); ++i) {
    const NlpTerm& t = terms[i];
    double local[kMaxTermVariables] = {};
    for (int j = 0; j < t.count; ++j)
      local[j] =
          t.vars[j] < num_variables_ ? x[t.vars[j]] : start_values_[t.vars[j] - num_variables_];
    visit(i, t, local);
  }
}

namespace {

/// A term's local variables as jets seeded on the free ones.
template <bool S>
void Seed(const NlpTerm& t, const double* local, int num_variables, Jet<S>* jets) {
  for (int j = 0; j < t.count; ++j) {
    jets[j].v = local[j];
    if (t.vars[j] < num_variables) jets[j].g[j] = 1.0;
  }
}

}  // namespace

RefinementNlp::~RefinementNlp() = default;

RefinementNlp::RefinementNlp(const RefinementProblem& problem, const RefinementOptions& options) {
  ValidateRefinement(problem, options);
  const VehicleLimits& limits = problem.limits;
  num_steps_ = static_cast<int>(problem.warm_start.controls.size());
  step_s_ = problem.warm_start.step_s;
  wheelbase_m_ = limits.wheelbase_m;
  const int n = 7 * num_steps_;
  num_variables_ = n;
  warm_start_rollout_ =
      RolloutTrajectory(problem.start, problem.warm_start.controls, step_s_, limits);
  const EgoState& s0 = warm_start_rollout_.states.front();
  start_values_ = {s0.x_m, s0.y_m, s0.heading_rad, s0.speed_mps, s0.steering_rad};

  // Bounds, per step: a, ω, x, y, θ, v, δ.
  const std::array<double, 7> lower = {limits.min_acceleration_mps2,
                                       -limits.max_steering_rate_radps,
                                       -kNoBound,
                                       -kNoBound,
                                       -kNoBound,
                                       limits.min_speed_mps,
                                       -limits.max_steering_rad};
  const std::array<double, 7> upper = {
      limits.max_acceleration_mps2, limits.max_steering_rate_radps, kNoBound, kNoBound, kNoBound,
      limits.max_speed_mps,         limits.max_steering_rad};
  for (int k = 0; k < num_steps_; ++k)
    for (int c = 0; c < 7; ++c) {
      variable_lower_.push_back(lower[c]);
      variable_upper_.push_back(upper[c]);
    }
  initial_point_ = PointOf(warm_start_rollout_);

  // Index of state component c (x, y, θ, v, δ) at step k, of control c (a, ω) at step k.
  auto state = [n](int k, int c) { return k == 0 ? n + c : 7 * (k - 1) + 2 + c; };
  auto control = [](int k, int c) { return 7 * k + c; };
  enum { kX, kY, kHeading, kSpeed, kSteering };

  auto add_row = [this](NlpTerm term, double lo, double hi, std::string label, const char* unit) {
    constraint_terms_.push_back(std::move(term));
    constraint_lower_.push_back(lo);
    constraint_upper_.push_back(hi);
    labels_.push_back(std::move(label));
    units_.push_back(unit);
  };
  auto make = [](TermKind kind, std::initializer_list<int> vars, std::array<double, 6> p = {}) {
    NlpTerm t;
    t.kind = kind;
    t.count = static_cast<int>(vars.size());
    std::copy(vars.begin(), vars.end(), t.vars.begin());
    t.p = p;
    return t;
  };

  for (int k = 0; k < num_steps_; ++k) {
    const std::string step = " step " + std::to_string(k + 1);
    const int a = control(k, 0), w = control(k, 1);
    add_row(make(TermKind::kDynamicsX, {state(k + 1, kX), state(k, kX), state(k, kHeading),
                                        state(k, kSpeed), state(k, kSteering), a}),
            0.0, 0.0, "dynamics x" + step, "m");
    add_row(make(TermKind::kDynamicsY, {state(k + 1, kY), state(k, kY), state(k, kHeading),
                                        state(k, kSpeed), state(k, kSteering), a}),
            0.0, 0.0, "dynamics y" + step, "m");
    add_row(make(TermKind::kDynamicsHeading, {state(k + 1, kHeading), state(k, kHeading),
                                              state(k, kSpeed), state(k, kSteering), a, w}),
            0.0, 0.0, "dynamics heading" + step, "rad");
    add_row(make(TermKind::kDynamicsSpeed, {state(k + 1, kSpeed), state(k, kSpeed), a}), 0.0, 0.0,
            "dynamics speed" + step, "m/s");
    add_row(make(TermKind::kDynamicsSteering, {state(k + 1, kSteering), state(k, kSteering), w}),
            0.0, 0.0, "dynamics steering" + step, "rad");
    add_row(make(TermKind::kLateralAcceleration, {state(k + 1, kSpeed), state(k + 1, kSteering)}),
            -limits.max_lateral_acceleration_mps2, limits.max_lateral_acceleration_mps2,
            "lateral acceleration" + step, "m/s²");
  }

  std::vector<double> disc_offsets;
  double ego_radius = 0.0;
  EgoDiscCover(problem.ego_length_m, problem.ego_width_m, options.ego_discs, &disc_offsets,
               &ego_radius);
  const bool soft_min = options.clearance_softmin_sharpness_per_m > 0.0;
  // Hard obstacles by step, for the soft-minimum rows.
  std::vector<std::vector<const RefinementObstacle*>> hard_by_step(num_steps_ + 1);
  for (const RefinementObstacle& obstacle : problem.obstacles) {
    if (!obstacle.hard) continue;
    const double required = ego_radius + obstacle.radius_m + options.clearance_margin_m;
    for (int d = 0; d < options.ego_discs; ++d) {
      const std::string label = "clearance '" + obstacle.label + "' step " +
                                std::to_string(obstacle.step) + " disc " + std::to_string(d);
      NlpTerm term =
          make(TermKind::kClearance,
               {state(obstacle.step, kX), state(obstacle.step, kY), state(obstacle.step, kHeading)},
               {obstacle.center.x, obstacle.center.y, disc_offsets[d]});
      if (obstacle.step == 0) {
        // Nothing can move the start: check it now instead of handing a constant row over.
        const double distance = DiscDistance(start_values_.data(), term.p);
        if (distance < required - kFeasibilityTolerance)
          start_violations_.push_back(label + ": violated by " + FormatNumber(required - distance) +
                                      " m");
        continue;
      }
      if (!soft_min) add_row(std::move(term), required, kNoBound, label, "m");
    }
    if (soft_min && obstacle.step > 0) hard_by_step[obstacle.step].push_back(&obstacle);
  }
  // Road edges: the two box corners nearest the line at the warm start, one row each.
  for (const RefinementEdge& edge : problem.edges) {
    const EgoState& at = warm_start_rollout_.states[edge.step];
    const double half_length = 0.5 * problem.ego_length_m, half_width = 0.5 * problem.ego_width_m;
    std::array<std::pair<double, int>, 4> corners;
    const double offsets[4][2] = {{half_length, half_width},
                                  {half_length, -half_width},
                                  {-half_length, half_width},
                                  {-half_length, -half_width}};
    for (int c = 0; c < 4; ++c) {
      const double x = at.x_m + offsets[c][0] * std::cos(at.heading_rad) -
                       offsets[c][1] * std::sin(at.heading_rad);
      const double y = at.y_m + offsets[c][0] * std::sin(at.heading_rad) +
                       offsets[c][1] * std::cos(at.heading_rad);
      corners[c] = {edge.normal.x * (x - edge.point.x) + edge.normal.y * (y - edge.point.y), c};
    }
    std::sort(corners.begin(), corners.end());
    for (int i = 0; i < 2; ++i) {
      const int c = corners[i].second;
      add_row(make(TermKind::kEdgeClearance,
                   {state(edge.step, kX), state(edge.step, kY), state(edge.step, kHeading)},
                   {edge.point.x, edge.point.y, edge.normal.x, edge.normal.y, offsets[c][0],
                    offsets[c][1]}),
              edge.half_thickness_m + options.clearance_margin_m, kNoBound,
              "clearance '" + edge.label + "' step " + std::to_string(edge.step) + " corner " +
                  std::to_string(c),
              "m");
    }
  }
  for (int k = 1; k <= num_steps_ && soft_min; ++k) {
    const std::vector<const RefinementObstacle*>& hard = hard_by_step[k];
    if (hard.empty()) continue;
    // The label names the obstacles the row stands for: the distinct labels, the first three.
    std::vector<std::string> names;
    for (const RefinementObstacle* obstacle : hard)
      if (std::find(names.begin(), names.end(), obstacle->label) == names.end())
        names.push_back(obstacle->label);
    std::string joined;
    for (std::size_t i = 0; i < names.size() && i < 3; ++i)
      joined += (i > 0 ? "', '" : "") + names[i];
    if (names.size() > 3) joined += "' and " + std::to_string(names.size() - 3) + " more '";
    for (int d = 0; d < options.ego_discs; ++d) {
      NlpTerm term = make(TermKind::kClearanceSoftMin,
                          {state(k, kX), state(k, kY), state(k, kHeading)},
                          {disc_offsets[d], options.clearance_softmin_sharpness_per_m});
      for (const RefinementObstacle* obstacle : hard)
        term.targets.push_back({obstacle->center.x, obstacle->center.y,
                                ego_radius + obstacle->radius_m + options.clearance_margin_m});
      add_row(std::move(term), 0.0, kNoBound,
              "clearance '" + joined + "' step " + std::to_string(k) + " disc " + std::to_string(d),
              "m");
    }
  }

  if (options.relax_clearance_to_warm_start) {
    // The warm start's own value is the bound of every clearance row it breaks.
    std::vector<double> g(constraint_terms_.size());
    Constraints(initial_point_.data(), g.data());
    for (std::size_t row = 0; row < g.size(); ++row) {
      if (std::string(units_[row]) != "m" || !IsInequality(static_cast<int>(row))) continue;
      if (std::isfinite(g[row]) && g[row] < constraint_lower_[row]) constraint_lower_[row] = g[row];
    }
  }

  // Cost terms.
  for (int k = 1; k <= num_steps_ && options.speed_weight > 0.0; ++k)
    cost_terms_.push_back(make(TermKind::kSpeedCost, {state(k, kSpeed)},
                               {options.speed_weight, problem.reference_speed_mps}));
  const ArcLengthPath path(problem.reference_path);
  if (!path.empty() && options.lateral_offset_weight > 0.0) {
    // Each step's lateral offset from the path's tangent line at the warm start's place on it,
    // followed step by step (a later leg passing nearer is not that place).
    const std::vector<double> arcs = RouteArcsOfStates(path, warm_start_rollout_.states);
    for (int k = 1; k <= num_steps_; ++k) {
      const Vec2 point = path.PointAt(arcs[k]);
      // At a vertex, the tangent of the segment that ends there (the nearest segment's, ties
      // to the earlier one).
      const double heading = path.HeadingAt(std::max(0.0, arcs[k] - 1e-9));
      cost_terms_.push_back(make(TermKind::kLateralCost, {state(k, kX), state(k, kY)},
                                 {options.lateral_offset_weight, point.x, point.y,
                                  -std::sin(heading), std::cos(heading)}));
    }
  }
  for (int k = 0; k < num_steps_; ++k) {
    if (options.acceleration_weight > 0.0)
      cost_terms_.push_back(
          make(TermKind::kSquareCost, {control(k, 0)}, {options.acceleration_weight}));
    if (options.steering_rate_weight > 0.0)
      cost_terms_.push_back(
          make(TermKind::kSquareCost, {control(k, 1)}, {options.steering_rate_weight}));
    if (k > 0 && options.jerk_weight > 0.0)
      cost_terms_.push_back(make(TermKind::kJerkCost, {control(k - 1, 0), control(k, 0)},
                                 {options.jerk_weight / (step_s_ * step_s_)}));
  }
  if (options.proximity_weight > 0.0) {
    for (const RefinementObstacle& obstacle : problem.obstacles) {
      if (obstacle.hard || obstacle.step == 0 || obstacle.weight <= 0.0) continue;
      const double reach = ego_radius + obstacle.radius_m + options.soft_margin_m;
      for (int d = 0; d < options.ego_discs; ++d)
        cost_terms_.push_back(make(
            TermKind::kProximityCost,
            {state(obstacle.step, kX), state(obstacle.step, kY), state(obstacle.step, kHeading)},
            {obstacle.center.x, obstacle.center.y, disc_offsets[d],
             options.proximity_weight * obstacle.weight, reach, options.softplus_sharpness_per_m}));
    }
  }

  // Sparsity.
  for (std::size_t row = 0; row < constraint_terms_.size(); ++row) {
    const NlpTerm& t = constraint_terms_[row];
    for (int j = 0; j < t.count; ++j)
      if (t.vars[j] < n) jacobian_structure_.push_back({static_cast<int>(row), t.vars[j]});
  }
  std::map<std::pair<int, int>, int> slots;
  auto assign_slots = [&](NlpTerm& t) {
    if (IsLinear(t.kind)) return;
    for (int i = 0; i < t.count; ++i) {
      if (t.vars[i] >= n) continue;
      for (int j = 0; j <= i; ++j) {
        if (t.vars[j] >= n) continue;
        const std::pair<int, int> key(std::max(t.vars[i], t.vars[j]),
                                      std::min(t.vars[i], t.vars[j]));
        auto [it, inserted] = slots.emplace(key, static_cast<int>(hessian_structure_.size()));
        if (inserted) hessian_structure_.push_back({key.first, key.second});
        t.hessian_slots.push_back(it->second);
      }
    }
  };
  for (NlpTerm& t : cost_terms_) assign_slots(t);
  for (NlpTerm& t : constraint_terms_) assign_slots(t);
}

double RefinementNlp::Cost(const double* x) const {
  double cost = 0.0;
  ForEachTermValue(cost_terms_, x, [&](std::size_t, const NlpTerm& t, const double* local) {
    cost += TermValue(t, local, step_s_, wheelbase_m_);
  });
  return cost;
}

void RefinementNlp::CostGradient(const double* x, double* gradient) const {
  std::fill(gradient, gradient + num_variables_, 0.0);
  ForEachTermValue(cost_terms_, x, [&](std::size_t, const NlpTerm& t, const double* local) {
    Jet<false> jets[kMaxTermVariables];
    Seed(t, local, num_variables_, jets);
    const Jet<false> value = TermValue(t, jets, step_s_, wheelbase_m_);
    for (int j = 0; j < t.count; ++j)
      if (t.vars[j] < num_variables_) gradient[t.vars[j]] += value.g[j];
  });
}

void RefinementNlp::Constraints(const double* x, double* values) const {
  ForEachTermValue(constraint_terms_, x,
                   [&](std::size_t row, const NlpTerm& t, const double* local) {
                     values[row] = TermValue(t, local, step_s_, wheelbase_m_);
                   });
}

void RefinementNlp::JacobianValues(const double* x, double* values) const {
  std::size_t next = 0;
  ForEachTermValue(constraint_terms_, x, [&](std::size_t, const NlpTerm& t, const double* local) {
    Jet<false> jets[kMaxTermVariables];
    Seed(t, local, num_variables_, jets);
    const Jet<false> value = TermValue(t, jets, step_s_, wheelbase_m_);
    for (int j = 0; j < t.count; ++j)
      if (t.vars[j] < num_variables_) values[next++] = value.g[j];
  });
}

void RefinementNlp::HessianValues(const double* x, double cost_factor, const double* multipliers,
                                  double* values) const {
  std::fill(values, values + hessian_structure_.size(), 0.0);
  constexpr int K = kMaxTermVariables;
  auto accumulate = [&](const NlpTerm& t, const double* local, double factor) {
    if (t.hessian_slots.empty() || factor == 0.0) return;
    Jet<true> jets[K];
    Seed(t, local, num_variables_, jets);
    const Jet<true> value = TermValue(t, jets, step_s_, wheelbase_m_);
    std::size_t next = 0;
    for (int i = 0; i < t.count; ++i) {
      if (t.vars[i] >= num_variables_) continue;
      for (int j = 0; j <= i; ++j) {
        if (t.vars[j] >= num_variables_) continue;
        values[t.hessian_slots[next++]] += factor * value.h[i * K + j];
      }
    }
  };
  ForEachTermValue(cost_terms_, x, [&](std::size_t, const NlpTerm& t, const double* local) {
    accumulate(t, local, cost_factor);
  });
  ForEachTermValue(constraint_terms_, x,
                   [&](std::size_t row, const NlpTerm& t, const double* local) {
                     accumulate(t, local, multipliers[row]);
                   });
}

std::vector<RefinementNlp::Violation> RefinementNlp::Violations(const double* x,
                                                                double threshold) const {
  std::vector<double> g(constraint_terms_.size());
  Constraints(x, g.data());
  std::vector<Violation> violations;
  for (std::size_t row = 0; row < g.size(); ++row) {
    const double amount =
        std::max(constraint_lower_[row] - g[row], g[row] - constraint_upper_[row]);
    if (amount > threshold || std::isnan(g[row]))
      violations.push_back({static_cast<int>(row), std::isnan(g[row]) ? INFINITY : amount});
  }
  std::stable_sort(violations.begin(), violations.end(),
                   [](const Violation& a, const Violation& b) { return a.amount > b.amount; });
  return violations;
}

double RefinementNlp::RolloutSlack(int row, const RefinementOptions& options) const {
  if (std::string(units_[row]) == "m") return options.rollout_tolerance;
  return std::max(1e-6, 1e-6 * std::fabs(constraint_upper_[row]));  // As CheckTrajectory.
}

std::vector<RefinementNlp::Violation> RefinementNlp::RolloutViolations(
    const EgoTrajectory& trajectory, const RefinementOptions& options) const {
  const std::vector<double> point = PointOf(trajectory);
  std::vector<Violation> broken;
  for (const Violation& v : Violations(point.data(), 0.0))
    if (IsInequality(v.row) && v.amount > RolloutSlack(v.row, options)) broken.push_back(v);
  return broken;
}

std::string RefinementNlp::Describe(const Violation& violation) const {
  return labels_[violation.row] + ": violated by " + FormatNumber(violation.amount) + " " +
         units_[violation.row];
}

std::vector<EgoControl> RefinementNlp::Controls(const double* x) const {
  std::vector<EgoControl> controls(num_steps_);
  for (int k = 0; k < num_steps_; ++k) {
    controls[k].acceleration_mps2 = x[7 * k];
    controls[k].steering_rate_radps = x[7 * k + 1];
  }
  return controls;
}

std::vector<double> RefinementNlp::PointOf(const EgoTrajectory& trajectory) const {
  if (static_cast<int>(trajectory.controls.size()) != num_steps_ ||
      trajectory.states.size() != trajectory.controls.size() + 1)
    throw std::logic_error("RefinementNlp::PointOf: the trajectory has " +
                           std::to_string(trajectory.controls.size()) + " controls, not " +
                           std::to_string(num_steps_));
  std::vector<double> x(num_variables_);
  double heading = start_values_[2];
  for (int k = 0; k < num_steps_; ++k) {
    const EgoState& s = trajectory.states[k + 1];
    heading += WrapAngle(s.heading_rad - heading);
    const double values[7] = {trajectory.controls[k].acceleration_mps2,
                              trajectory.controls[k].steering_rate_radps,
                              s.x_m,
                              s.y_m,
                              heading,
                              s.speed_mps,
                              s.steering_rad};
    std::copy(values, values + 7, x.begin() + 7 * k);
  }
  return x;
}

RefinementResult FinishRefinement(const RefinementNlp& nlp, const RefinementProblem& problem,
                                  const RefinementOptions& options, RefinementStatus status,
                                  const std::vector<double>& final_point, std::string message,
                                  int iterations, std::chrono::steady_clock::time_point started) {
  constexpr std::size_t kMaxReported = 20;
  RefinementResult result;
  result.status = status;
  result.iterations = iterations;
  const bool converged =
      status == RefinementStatus::kSolved || status == RefinementStatus::kAcceptable;
  const bool stopped_early =
      status == RefinementStatus::kMaxIterations || status == RefinementStatus::kTimeLimit;
  auto report = [&](const std::vector<RefinementNlp::Violation>& violations) {
    result.violated_constraints.clear();
    for (const auto& v : violations) {
      if (result.violated_constraints.size() == kMaxReported) break;
      result.violated_constraints.push_back(nlp.Describe(v));
    }
  };
  if (!final_point.empty() && !converged)
    report(nlp.Violations(final_point.data(), kFeasibilityTolerance));

  bool use_solution = !final_point.empty() && (converged || stopped_early);
  EgoTrajectory trajectory;
  if (use_solution) {
    trajectory = RolloutTrajectory(problem.start, nlp.Controls(final_point.data()), nlp.step_s(),
                                   problem.limits);
    const std::vector<RefinementNlp::Violation> broken = nlp.RolloutViolations(trajectory, options);
    if (!broken.empty()) {
      use_solution = false;
      message += "; the rollout of its controls breaks " + std::to_string(broken.size()) +
                 " inequalities (worst: " + nlp.Describe(broken.front()) + ")";
      if (converged) {
        result.status = RefinementStatus::kFailed;
        report(broken);
      }
    }
  }
  if (use_solution) {
    message += "; returned the optimised trajectory";
  } else {
    trajectory = nlp.warm_start_rollout();
    message += "; returned the warm start";
    // Say so when the fallback itself breaks a hard clearance or the lateral bound.
    const std::vector<RefinementNlp::Violation> broken = nlp.RolloutViolations(trajectory, options);
    if (!broken.empty())
      message += ", which breaks " + std::to_string(broken.size()) +
                 " inequalities (worst: " + nlp.Describe(broken.front()) + ")";
  }
  result.cost = nlp.Cost(nlp.PointOf(trajectory).data());
  result.trajectory = std::move(trajectory);
  result.message = std::move(message);
  result.solve_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - started).count();
  return result;
}

namespace {

/// "none": the warm start re-rolled, unrefined.
class NoRefiner : public Refiner {
 public:
  std::string name() const override { return "none"; }
  RefinementResult Refine(const RefinementProblem& problem,
                          const RefinementOptions& options) const override {
    const auto started = std::chrono::steady_clock::now();
    const RefinementNlp nlp(problem, options);
    RefinementResult result;
    result.status = RefinementStatus::kSkipped;
    result.message = "no refinement; returned the warm start";
    result.trajectory = nlp.warm_start_rollout();
    result.cost = nlp.Cost(nlp.initial_point().data());
    result.solve_ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - started)
            .count();
    return result;
  }
};

}  // namespace
std::optional<RefinementResult> RefuseInfeasibleStart(
    const RefinementNlp& nlp, const RefinementProblem& problem, const RefinementOptions& options,
    const std::string& backend, std::chrono::steady_clock::time_point started) {
  if (nlp.start_violations().empty()) return std::nullopt;
  RefinementResult result = FinishRefinement(
      nlp, problem, options, RefinementStatus::kInfeasible, {},
      backend + ": not run, the start state violates a hard clearance", 0, started);
  result.violated_constraints = nlp.start_violations();
  return result;
}

}  // namespace internal

Refiner::~Refiner() = default;

const char* RefinementStatusName(RefinementStatus status) {
  switch (status) {
    case RefinementStatus::kSolved:
      return "solved";
    case RefinementStatus::kAcceptable:
      return "acceptable";
    case RefinementStatus::kMaxIterations:
      return "max_iterations";
    case RefinementStatus::kTimeLimit:
      return "time_limit";
    case RefinementStatus::kInfeasible:
      return "infeasible";
    case RefinementStatus::kFailed:
      return "failed";
    case RefinementStatus::kSkipped:
      return "skipped";
  }
  return "unknown";
}

std::vector<std::string> RefinerNames() {
  return {"ipopt", "nlopt", "none"};
}

std::unique_ptr<Refiner> MakeRefiner(const std::string& name) {
  if (name == "ipopt") return internal::MakeIpoptRefiner();
  if (name == "nlopt") return internal::MakeNloptRefiner();
  if (name == "none") return std::make_unique<internal::NoRefiner>();
  std::string known;
  for (const std::string& n : RefinerNames()) known += (known.empty() ? "" : ", ") + n;
  throw std::invalid_argument("unknown refiner '" + name + "' (known: " + known + ")");
}

void EgoDiscCover(double length_m, double width_m, int count, std::vector<double>* offsets_m,
                  double* radius_m) {
  if (count < 1 || !(length_m > 0.0) || !(width_m > 0.0))
    throw std::invalid_argument("EgoDiscCover: need count >= 1 and a positive length and width");
  const double segment = length_m / count;
  offsets_m->resize(count);
  for (int i = 0; i < count; ++i) (*offsets_m)[i] = -0.5 * length_m + segment * (i + 0.5);
  *radius_m = std::hypot(0.5 * segment, 0.5 * width_m);
}

void ValidateRefinement(const RefinementProblem& problem, const RefinementOptions& options) {
  using internal::Require;
  using internal::RequireFinite;
  const std::string p = "RefinementProblem.";
  const EgoTrajectory& warm = problem.warm_start;
  if (warm.controls.empty())
    throw std::invalid_argument(p + "warm_start.controls is empty (need N >= 1 controls)");
  if (warm.states.size() != warm.controls.size() + 1)
    throw std::invalid_argument(p + "warm_start.controls: " + std::to_string(warm.controls.size()) +
                                " controls for " + std::to_string(warm.states.size()) +
                                " states (need one control fewer than states)");
  Require(warm.step_s > 0.0 && std::isfinite(warm.step_s), p + "warm_start.step_s", warm.step_s,
          "must be a positive number of seconds");
  for (std::size_t k = 0; k < warm.controls.size(); ++k) {
    const std::string c = p + "warm_start.controls[" + std::to_string(k) + "].";
    RequireFinite(c + "acceleration_mps2", warm.controls[k].acceleration_mps2);
    RequireFinite(c + "steering_rate_radps", warm.controls[k].steering_rate_radps);
  }
  const EgoState& s = problem.start;
  RequireFinite(p + "start.t_s", s.t_s);
  RequireFinite(p + "start.x_m", s.x_m);
  RequireFinite(p + "start.y_m", s.y_m);
  RequireFinite(p + "start.heading_rad", s.heading_rad);
  RequireFinite(p + "start.speed_mps", s.speed_mps);
  RequireFinite(p + "start.steering_rad", s.steering_rad);
  try {
    ValidateVehicleLimits(problem.limits);
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(p + "limits: " + e.what());
  }
  Require(problem.ego_length_m > 0.0 && std::isfinite(problem.ego_length_m), p + "ego_length_m",
          problem.ego_length_m, "must be a positive length");
  Require(problem.ego_width_m > 0.0 && std::isfinite(problem.ego_width_m), p + "ego_width_m",
          problem.ego_width_m, "must be a positive width");
  for (std::size_t i = 0; i < problem.reference_path.size(); ++i) {
    const std::string r = p + "reference_path[" + std::to_string(i) + "]";
    RequireFinite(r + ".x", problem.reference_path[i].x);
    RequireFinite(r + ".y", problem.reference_path[i].y);
  }
  Require(problem.reference_speed_mps >= 0.0 && std::isfinite(problem.reference_speed_mps),
          p + "reference_speed_mps", problem.reference_speed_mps, "must be finite and >= 0");
  const int steps = static_cast<int>(warm.controls.size());
  for (std::size_t i = 0; i < problem.obstacles.size(); ++i) {
    const RefinementObstacle& o = problem.obstacles[i];
    const std::string r = p + "obstacles[" + std::to_string(i) + "] ('" + o.label + "').";
    Require(o.step >= 0 && o.step <= steps, r + "step", o.step,
            "must be a step of the warm start, in [0, N]");
    RequireFinite(r + "center.x", o.center.x);
    RequireFinite(r + "center.y", o.center.y);
    Require(o.radius_m >= 0.0 && std::isfinite(o.radius_m), r + "radius_m", o.radius_m,
            "must be finite and >= 0");
    Require(o.weight >= 0.0 && std::isfinite(o.weight), r + "weight", o.weight,
            "must be finite and >= 0");
  }
  for (std::size_t i = 0; i < problem.edges.size(); ++i) {
    const RefinementEdge& e = problem.edges[i];
    const std::string r = p + "edges[" + std::to_string(i) + "] ('" + e.label + "').";
    Require(e.step >= 1 && e.step <= steps, r + "step", e.step,
            "must be a step of the warm start after the start, in [1, N]");
    RequireFinite(r + "point.x", e.point.x);
    RequireFinite(r + "point.y", e.point.y);
    const double norm = std::hypot(e.normal.x, e.normal.y);
    Require(std::isfinite(norm) && std::fabs(norm - 1.0) <= 1e-6, r + "normal length", norm,
            "must be a unit vector");
    Require(e.half_thickness_m >= 0.0 && std::isfinite(e.half_thickness_m),
            r + "half_thickness_m", e.half_thickness_m, "must be finite and >= 0");
  }
  const std::string q = "RefinementOptions.";
  auto weight = [&](const char* field, double value) {
    Require(value >= 0.0 && std::isfinite(value), q + field, value, "must be finite and >= 0");
  };
  weight("speed_weight", options.speed_weight);
  weight("lateral_offset_weight", options.lateral_offset_weight);
  weight("acceleration_weight", options.acceleration_weight);
  weight("jerk_weight", options.jerk_weight);
  weight("steering_rate_weight", options.steering_rate_weight);
  weight("proximity_weight", options.proximity_weight);
  weight("rollout_tolerance", options.rollout_tolerance);
  RequireFinite(q + "soft_margin_m", options.soft_margin_m);
  RequireFinite(q + "clearance_margin_m", options.clearance_margin_m);
  Require(options.softplus_sharpness_per_m > 0.0 && std::isfinite(options.softplus_sharpness_per_m),
          q + "softplus_sharpness_per_m", options.softplus_sharpness_per_m, "must be > 0");
  Require(options.ego_discs >= 1, q + "ego_discs", options.ego_discs, "must be >= 1");
  Require(options.clearance_softmin_sharpness_per_m >= 0.0 &&
              std::isfinite(options.clearance_softmin_sharpness_per_m),
          q + "clearance_softmin_sharpness_per_m", options.clearance_softmin_sharpness_per_m,
          "must be >= 0 and finite");
  Require(options.max_iterations >= 0, q + "max_iterations", options.max_iterations,
          "must be >= 0");
  Require(options.max_evaluations >= 1, q + "max_evaluations", options.max_evaluations,
          "must be >= 1");
  Require(options.max_wall_time_s > 0.0, q + "max_wall_time_s", options.max_wall_time_s,
          "must be > 0");
  Require(options.tolerance > 0.0 && std::isfinite(options.tolerance), q + "tolerance",
          options.tolerance, "must be > 0");
  Require(options.print_level >= 0 && options.print_level <= 12, q + "print_level",
          options.print_level, "must be in [0, 12]");
}

}  // namespace occplan::planners
