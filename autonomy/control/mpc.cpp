#include "autonomy/control/mpc.h"

#include "autonomy/control/ipopt_clock.h"
#include "autonomy/control/ma27_on_mumps.h"

#include <coin/IpIpoptApplication.hpp>
#include <coin/IpSolveStatistics.hpp>
#include <coin/IpTNLP.hpp>
#include <coin/IpUtils.hpp>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <stdexcept>

#include "autonomy/planning/speed_profile.h"
#include "common/math.h"

namespace shark::autonomy {

using namespace mpc;

namespace {

double sq(double v) { return v * v; }

// The node block of each row of the KKT system Ipopt factorizes, in its
// augmented system's order (StdAugSystemSolver): the free variables x (Ipopt
// takes a variable with equal bounds out of the problem,
// fixed_variable_treatment make_parameter), the slacks s of the
// inequalities, the multipliers y_c of the equalities, then y_d of the
// inequalities (Ipopt splits g by g_l == g_u, each part in g's order). A
// variable's block is its node; a defect's (between nodes k and k+1) and an
// inequality's (node k) the later node's. kkt_block_ldl.h then finds every
// entry within a block or between neighbours; ma27_on_mumps.cpp checks it.
void kkt_node_blocks(const MpcTranscription& nlp, const std::vector<double>& x_l,
                     const std::vector<double>& x_u, const std::vector<double>& g_l,
                     const std::vector<double>& g_u, std::vector<int>& out) {
  const int N = nlp.horizon();
  out.clear();
  for (int v = 0; v < nlp.num_variables(); ++v)
    if (x_l[v] != x_u[v]) out.push_back(v / kNode);
  const int ineq_per_node = (nlp.num_constraints() - N * kNs) / N;  // nodes 1..N
  auto node_of_constraint = [&](int j) {
    return j < N * kNs ? j / kNs + 1 : (j - N * kNs) / ineq_per_node + 1;
  };
  std::vector<int> eq, ineq;
  for (int j = 0; j < nlp.num_constraints(); ++j)
    (g_l[j] == g_u[j] ? eq : ineq).push_back(node_of_constraint(j));
  out.insert(out.end(), ineq.begin(), ineq.end());  // s
  out.insert(out.end(), eq.begin(), eq.end());      // y_c
  out.insert(out.end(), ineq.begin(), ineq.end());  // y_d
}

double wrap(double a) {
  const double two_pi = 2.0 * std::numbers::pi;
  a = std::fmod(a + std::numbers::pi, two_pi);
  if (a < 0.0) a += two_pi;
  return a - std::numbers::pi;
}

// The NLP handed to Ipopt: forwards to the transcription, takes the start
// point from and returns the solution into the controller's buffers.
class Adapter : public Ipopt::TNLP {
 public:
  using Index = Ipopt::Index;
  using Number = Ipopt::Number;

  Adapter(const MpcTranscription& nlp, std::vector<double>& w, std::vector<double>& zl,
          std::vector<double>& zu, std::vector<double>& lam)
      : nlp_(nlp), w_(w), zl_(zl), zu_(zu), lam_(lam) {}

  double objective = 0.0;

  bool get_nlp_info(Index& n, Index& m, Index& nnz_jac_g, Index& nnz_h_lag,
                    IndexStyleEnum& index_style) override {
    n = nlp_.num_variables();
    m = nlp_.num_constraints();
    nnz_jac_g = nlp_.num_jacobian_nonzeros();
    nnz_h_lag = nlp_.num_hessian_nonzeros();
    index_style = C_STYLE;
    return true;
  }
  bool get_bounds_info(Index, Number* x_l, Number* x_u, Index, Number* g_l, Number* g_u) override {
    nlp_.bounds(x_l, x_u, g_l, g_u);
    return true;
  }
  bool get_starting_point(Index n, bool init_x, Number* x, bool init_z, Number* z_L, Number* z_U,
                          Index m, bool init_lambda, Number* lambda) override {
    if (init_x) std::copy(w_.begin(), w_.begin() + n, x);
    if (init_z) {
      std::copy(zl_.begin(), zl_.begin() + n, z_L);
      std::copy(zu_.begin(), zu_.begin() + n, z_U);
    }
    if (init_lambda) std::copy(lam_.begin(), lam_.begin() + m, lambda);
    return true;
  }
  bool eval_f(Index, const Number* x, bool, Number& obj_value) override {
    obj_value = nlp_.objective(x);
    return std::isfinite(obj_value);
  }
  bool eval_grad_f(Index, const Number* x, bool, Number* grad_f) override {
    nlp_.gradient(x, grad_f);
    return true;
  }
  bool eval_g(Index, const Number* x, bool, Index m, Number* g) override {
    nlp_.constraints(x, g);
    for (Index i = 0; i < m; ++i)
      if (!std::isfinite(g[i])) return false;
    return true;
  }
  bool eval_jac_g(Index, const Number* x, bool, Index, Index, Index* i_row, Index* j_col,
                  Number* values) override {
    if (values == nullptr)
      nlp_.jacobian_structure(i_row, j_col);
    else
      nlp_.jacobian_values(x, values);
    return true;
  }
  bool eval_h(Index, const Number* x, bool, Number obj_factor, Index, const Number* lambda, bool,
              Index, Index* i_row, Index* j_col, Number* values) override {
    if (values == nullptr)
      nlp_.hessian_structure(i_row, j_col);
    else
      nlp_.hessian_values(x, obj_factor, lambda, values);
    return true;
  }
  void finalize_solution(Ipopt::SolverReturn, Index n, const Number* x, const Number* z_L,
                         const Number* z_U, Index m, const Number*, const Number* lambda,
                         Number obj_value, const Ipopt::IpoptData*,
                         Ipopt::IpoptCalculatedQuantities*) override {
    std::copy(x, x + n, w_.begin());
    std::copy(z_L, z_L + n, zl_.begin());
    std::copy(z_U, z_U + n, zu_.begin());
    std::copy(lambda, lambda + m, lam_.begin());
    objective = obj_value;
  }

 private:
  const MpcTranscription& nlp_;
  std::vector<double>& w_;
  std::vector<double>& zl_;
  std::vector<double>& zu_;
  std::vector<double>& lam_;
};

MpcStatus map_status(Ipopt::ApplicationReturnStatus s) {
  switch (s) {
    case Ipopt::Solve_Succeeded:
      return MpcStatus::Solved;
    case Ipopt::Solved_To_Acceptable_Level:
      return MpcStatus::Acceptable;
    case Ipopt::Maximum_Iterations_Exceeded:
      return MpcStatus::IterationCap;
    case Ipopt::Maximum_CpuTime_Exceeded:
      return MpcStatus::TimeCap;
    case Ipopt::Infeasible_Problem_Detected:
    case Ipopt::Restoration_Failed:
      return MpcStatus::Infeasible;
    default:
      return MpcStatus::Failed;
  }
}

void validate(const MpcConfig& c) {
  const MpcProblemSettings& p = c.problem;
  auto need = [](bool ok, const char* what) {
    if (!ok) throw std::invalid_argument(std::string("mpc config: ") + what);
  };
  need(p.horizon_steps >= 2 && p.horizon_steps <= 500, "horizon_steps must be in 2..500");
  need(p.step_s > 0.0 && p.step_s <= 1.0, "step_s must be in (0, 1] s");
  need(p.model.mass_kg > 0.0 && p.model.yaw_inertia_kgm2 > 0.0, "mass and inertia must be > 0");
  need(p.model.cg_to_rear_m > 0.0 && p.model.cg_to_rear_m < p.model.wheelbase_m,
       "cg_to_rear_m must be in (0, wheelbase)");
  need(p.model.cornering_stiffness_front_npr > 0.0 && p.model.cornering_stiffness_rear_npr > 0.0,
       "cornering stiffnesses must be > 0");
  need(p.model.mu > 0.0, "mu must be > 0");
  need(p.model.slip_speed_floor_mps > 0.0, "slip_speed_floor_mps must be > 0");
  need(p.model.max_drive_force_n > 0.0 && p.model.max_brake_force_n > 0.0,
       "drive and brake forces must be > 0");
  need(p.max_steer_rad > 0.0, "max_steer_rad must be > 0");
  need(p.min_speed_mps <= p.max_speed_mps, "min_speed_mps must be <= max_speed_mps");
  need(p.min_accel_mps2 < 0.0 && p.max_accel_mps2 > 0.0, "accel bounds must bracket 0");
  need(p.max_steer_rate_radps > 0.0 && p.max_jerk_mps3 > 0.0, "rate bounds must be > 0");
  need(p.alpha_rear_limit_rad > 0.0, "alpha_rear_limit_rad must be > 0");
  need(p.comfort_distance_m >= 0.0, "comfort_distance_m must be >= 0");
  need(p.weight_steer_change >= 0.0 && p.weight_jerk >= 0.0 && p.weight_lateral_error >= 0.0 &&
           p.weight_heading_error >= 0.0 && p.weight_speed >= 0.0 && p.weight_accel >= 0.0 &&
           p.weight_slack_linear >= 0.0 && p.weight_slack_quadratic > 0.0,
       "weights must be >= 0 (weight_slack_quadratic > 0)");
  need(c.curvature_stencil_m > 0.0, "curvature_stencil_m must be > 0");
  need(c.steer_lead_s >= 0.0, "steer_lead_s must be >= 0");
  need(c.start_arc_offset_m >= 0.0 && c.start_arc_span_m >= 0.0,
       "start_arc_offset_m and start_arc_span_m must be >= 0");
  need(c.max_iterations >= 1, "max_iterations must be >= 1");
  need(c.max_cpu_time_s > 0.0, "max_cpu_time_s must be > 0");
  need(c.tolerance > 0.0 && c.acceptable_tolerance >= c.tolerance,
       "tolerance must be > 0 and <= acceptable_tolerance");
  need(c.max_violation > 0.0, "max_violation must be > 0");
  need(c.engage_speed_mps >= 0.0, "engage_speed_mps must be >= 0");
  need(c.min_barrier > 0.0 && c.min_barrier <= c.tolerance,
       "min_barrier must be in (0, tolerance]");
  need(c.reset_warm_start_after >= 1 && c.fallback_after >= 1 &&
           c.emergency_after >= c.fallback_after && c.recover_after >= 1,
       "failure limits must be >= 1 and emergency_after >= fallback_after");
}

}  // namespace

const char* to_string(MpcStatus s) {
  switch (s) {
    case MpcStatus::NotRun:
      return "not run";
    case MpcStatus::Solved:
      return "solved";
    case MpcStatus::Acceptable:
      return "acceptable";
    case MpcStatus::IterationCap:
      return "iteration cap";
    case MpcStatus::TimeCap:
      return "time cap";
    case MpcStatus::Infeasible:
      return "infeasible";
    case MpcStatus::Failed:
      return "failed";
    case MpcStatus::BadInput:
      return "bad input";
  }
  return "?";
}

struct MpcController::Solver {
  Ipopt::SmartPtr<Ipopt::IpoptApplication> app;
  Ipopt::SmartPtr<Adapter> tnlp;
  // ReOptimizeTNLP (MpcConfig::reuse_solver): the last solve succeeded and
  // the algorithm was built for a warm (or a cold) start at that CPU time.
  bool reusable = false, built_warm = false;
  double cpu_at_build_s = 0.0;  // Ipopt::CpuTime() [s]
  // Ipopt's clocks are ipopt_clock.cpp's (one getrusage a millisecond); a
  // link that lost the interposition is still right, only slower.
  bool cheap_clock = false;
  // The KKT rows' node blocks (MpcConfig::kkt_blocks), with the bounds they
  // were worked out from.
  std::vector<int> kkt_blocks;
  std::vector<double> x_l, x_u, g_l, g_u;
};

MpcController::MpcController(const MpcConfig& cfg)
    : cfg_((validate(cfg), cfg)), nlp_(cfg.problem), solver_(new Solver), pp_(cfg.fallback) {
  const int n = nlp_.num_variables(), m = nlp_.num_constraints();
  for (auto* v : {&w_, &zl_, &zu_, &w_prev_, &zl_prev_, &zu_prev_}) v->assign(n, 0.0);
  lam_.assign(m, 0.0);
  lam_prev_.assign(m, 0.0);
  plan_.resize(cfg_.problem.horizon_steps + 1);
  pose_.assign(3 * (cfg_.problem.horizon_steps + 1), 0.0);
  solver_->tnlp = new Adapter(nlp_, w_, zl_, zu_, lam_);
  solver_->app = IpoptApplicationFactory();
  solver_->cheap_clock = ipopt_clock_interposed();
  Ipopt::OptionsList& o = *solver_->app->Options();
  o.SetIntegerValue("print_level", 0);
  o.SetStringValue("sb", "yes");
  if (cfg_.cached_analysis) {
    install_ma27_on_mumps();
    o.SetStringValue("linear_solver", "ma27");
    // MUMPS scales the matrix itself (ICNTL(8)); MA27's usual MC19 is not there.
    o.SetStringValue("linear_system_scaling", "none");
    // MUMPS' pivot tolerances under Ipopt's MUMPS interface.
    o.SetNumericValue("ma27_pivtol", 1e-6);
    o.SetNumericValue("ma27_pivtolmax", 0.1);
    // Ipopt sizes MA27's arrays from what MA27AD asks (ma27_on_mumps.cpp):
    // no overestimate needed.
    o.SetNumericValue("ma27_la_init_factor", 1.0);
    o.SetNumericValue("ma27_liw_init_factor", 1.0);
  } else {
    o.SetStringValue("linear_solver", "mumps");
  }
  o.SetStringValue("hessian_approximation", "exact");
  o.SetNumericValue("tol", cfg_.tolerance);
  o.SetNumericValue("acceptable_tol", cfg_.acceptable_tolerance);
  o.SetIntegerValue("max_iter", cfg_.max_iterations);
  o.SetNumericValue("max_cpu_time", cfg_.max_cpu_time_s);
  o.SetStringValue("mu_strategy", cfg_.adaptive_mu ? "adaptive" : "monotone");
  o.SetStringValue("mu_oracle", cfg_.loqo_mu_oracle ? "loqo" : "quality-function");
  o.SetNumericValue("mu_min", cfg_.min_barrier);
  // Measured on the test field (bench_mpc): no iterative refinement unless
  // the residual asks for it saves ~15 %. MUMPS is ~70 % of a solve (perf,
  // 2026-12-13: per solve one analysis ~0.6 ms, which Ipopt 3.11 redoes on
  // every solve, then ~0.5 ms per factorization and ~0.2 ms per back-solve,
  // mostly fixed per-call cost at this size, n = 782), and in the analysis the
  // ordering: QAMD (6) instead of the automatic choice (AMF here) saved ~15 %
  // of the solve time. The mumps_* options are those of Ipopt's own MUMPS
  // interface (cached_analysis false); ma27_on_mumps.cpp uses the same values.
  o.SetIntegerValue("min_refinement_steps", 0);
  o.SetIntegerValue("mumps_pivot_order", kMumpsPivotOrder);
  // MUMPS' workspace: 50 % over its estimate instead of Ipopt's 1000 %. The
  // bigger block costs its allocation on every analysis and factorization
  // (bench_mpc: -5 % of the MUMPS time, the same calls, the same results
  // bit for bit); should a factorization ever need more, Ipopt doubles it and
  // factorizes again.
  o.SetIntegerValue("mumps_mem_percent", kMumpsMemPercent);
  // A warm start is close to the solution: do not push it far into the interior.
  o.SetNumericValue("warm_start_bound_push", 1e-6);
  o.SetNumericValue("warm_start_bound_frac", 1e-6);
  o.SetNumericValue("warm_start_slack_bound_push", 1e-6);
  o.SetNumericValue("warm_start_slack_bound_frac", 1e-6);
  o.SetNumericValue("warm_start_mult_bound_push", 1e-6);
  // An empty file name: no ipopt.opt is read from the working directory.
  if (solver_->app->Initialize(std::string()) != Ipopt::Solve_Succeeded)
    throw std::runtime_error("mpc: Ipopt failed to initialise");
}

MpcController::~MpcController() = default;

bool MpcController::cheap_ipopt_clock() const { return solver_->cheap_clock; }

void MpcController::reset() {
  solver_->reusable = false;
  have_prev_ = false;
  cold_next_ = true;
  launching_ = true;
  have_plan_ = false;
  plan_age_ = 0;
  consecutive_success_ = 0;
  last_ax_cmd_ = 0.0;
  last_target_speed_mps_ = 0.0;
  pp_.reset();
  diag_ = MpcDiagnostics{};
}

void MpcController::set_solver_caps(int max_iterations, double max_cpu_time_s) {
  if (max_iterations < 1 || !(max_cpu_time_s > 0.0))
    throw std::invalid_argument("mpc: solver caps must be >= 1 iteration and > 0 s");
  cfg_.max_iterations = max_iterations;
  cfg_.max_cpu_time_s = max_cpu_time_s;
  solver_->app->Options()->SetIntegerValue("max_iter", max_iterations);
  solver_->app->Options()->SetNumericValue("max_cpu_time", max_cpu_time_s);
}

bool MpcController::prepare_path(const std::vector<PathPoint>& path,
                                 const std::vector<double>& speeds) {
  const std::size_t n = path.size();
  if (n < 2 || speeds.size() != n) return false;
  for (std::size_t i = 0; i < n; ++i) {
    if (!std::isfinite(path[i].x_m) || !std::isfinite(path[i].y_m) ||
        !std::isfinite(path[i].width_left_m) || !std::isfinite(path[i].width_right_m) ||
        !std::isfinite(speeds[i]))
      return false;
  }
  path_ = &path;
  speeds_ = &speeds;
  ps_.resize(n);
  pheading_.resize(n);
  pkappa_.resize(n);
  ps_[0] = 0.0;
  for (std::size_t i = 1; i < n; ++i)
    ps_[i] = ps_[i - 1] + norm2d(path[i].x_m - path[i - 1].x_m, path[i].y_m - path[i - 1].y_m);
  if (!(ps_[n - 1] > 1e-3)) return false;
  for (std::size_t i = 0; i < n; ++i) {
    const std::size_t a = i > 0 ? i - 1 : 0, b = i + 1 < n ? i + 1 : n - 1;
    pheading_[i] = std::atan2(path[b].y_m - path[a].y_m, path[b].x_m - path[a].x_m);
    std::size_t lo = i, hi = i;
    while (lo > 0 && ps_[i] - ps_[lo] < cfg_.curvature_stencil_m) --lo;
    while (hi + 1 < n && ps_[hi] - ps_[i] < cfg_.curvature_stencil_m) ++hi;
    pkappa_[i] = (lo < i && hi > i) ? circumcircle_curvature(path[lo], path[i], path[hi]) : 0.0;
  }
  // The ends have no stencil: carry the nearest interior curvature.
  std::size_t first = 0, last = n - 1;
  while (first + 1 < n && ps_[first] < cfg_.curvature_stencil_m) ++first;
  while (last > 0 && ps_[n - 1] - ps_[last] < cfg_.curvature_stencil_m) --last;
  if (first <= last) {
    for (std::size_t i = 0; i < first; ++i) pkappa_[i] = pkappa_[first];
    for (std::size_t i = last + 1; i < n; ++i) pkappa_[i] = pkappa_[last];
  }
  fit_start_arc();
  return true;
}

void MpcController::fit_start_arc() {
  // The circle through three path points at s_a, s_a + d, s_a + 2d
  // (s_a = start_arc_offset_m, d = start_arc_span_m, shortened on a short path).
  const std::vector<PathPoint>& p = *path_;
  const std::size_t n = p.size();
  arc_valid_ = false;
  const double len = ps_[n - 1];
  const double s_a = std::min(cfg_.start_arc_offset_m, 0.25 * len);
  const double span = std::min(cfg_.start_arc_span_m, 0.5 * (len - s_a));
  if (!(cfg_.start_arc_span_m > 0.0) || span < 0.25) return;
  auto index_at = [&](double s) {
    const auto it = std::lower_bound(ps_.begin(), ps_.begin() + static_cast<std::ptrdiff_t>(n), s);
    return std::min(n - 1, static_cast<std::size_t>(it - ps_.begin()));
  };
  const std::size_t ia = index_at(s_a), ib = index_at(ps_[ia] + span),
                    ic = index_at(ps_[ia] + 2.0 * span);
  if (!(ia < ib && ib < ic)) return;
  const double ax = p[ia].x_m, ay = p[ia].y_m;
  const double bx = p[ib].x_m - ax, by = p[ib].y_m - ay;
  const double cx = p[ic].x_m - ax, cy = p[ic].y_m - ay;
  const double kappa = circumcircle_curvature(p[ia], p[ib], p[ic]);
  double heading;
  if (std::abs(kappa) < 1e-6) {
    heading = std::atan2(cy, cx);
  } else {
    // Centre of the circle through the origin, b and c, then the tangent at
    // the origin, turned the way the path turns.
    const double d = 2.0 * (bx * cy - by * cx);
    const double b2 = bx * bx + by * by, c2 = cx * cx + cy * cy;
    const double ox = (cy * b2 - by * c2) / d, oy = (bx * c2 - cx * b2) / d;
    heading = kappa > 0.0 ? std::atan2(-ox, oy) : std::atan2(ox, -oy);
  }
  arc_valid_ = std::isfinite(kappa) && std::isfinite(heading);
  arc_s_ = ps_[ia];
  arc_x_ = ax, arc_y_ = ay;
  arc_heading_ = heading;
  arc_kappa_ = kappa;
  if (arc_valid_)
    for (std::size_t i = 0; i <= ia; ++i) pkappa_[i] = kappa;
}

void MpcController::project(double x, double y, double& s, double& ey, double& heading) const {
  const std::vector<PathPoint>& p = *path_;
  const std::size_t n = p.size();
  double best = INFINITY;
  std::size_t seg = 0;
  double seg_t = 0.0;
  for (std::size_t i = 0; i + 1 < n; ++i) {
    const double dx = p[i + 1].x_m - p[i].x_m, dy = p[i + 1].y_m - p[i].y_m;
    const double len2 = dx * dx + dy * dy;
    if (len2 < 1e-12) continue;
    double t = ((x - p[i].x_m) * dx + (y - p[i].y_m) * dy) / len2;
    // Before the first or past the last point: extend the end segments.
    const double lo = i == 0 ? -INFINITY : 0.0, hi = i + 2 == n ? INFINITY : 1.0;
    t = std::clamp(t, lo, hi);
    const double d2 = sq(p[i].x_m + t * dx - x) + sq(p[i].y_m + t * dy - y);
    if (d2 < best) best = d2, seg = i, seg_t = t;
  }
  const double dx = p[seg + 1].x_m - p[seg].x_m, dy = p[seg + 1].y_m - p[seg].y_m;
  const double len = norm2d(dx, dy);
  s = ps_[seg] + seg_t * len;
  ey = (dx * (y - p[seg].y_m) - dy * (x - p[seg].x_m)) / std::max(len, 1e-9);
  if (arc_valid_ && s < arc_s_) {
    // Along the path's first metres and behind its start (a local path
    // starts at the first cone pair ahead, up to a pair spacing away, and
    // its spline's first segment has no tangent to follow): the start arc,
    // which is also what the prediction assumes there (sample()).
    project_on_start_arc(x, y, s, ey, heading);
    return;
  }
  double k, wl, wr, v, sx, sy;
  sample(s, k, wl, wr, v, sx, sy, heading);
}

void MpcController::project_on_start_arc(double x, double y, double& s, double& ey,
                                         double& heading) const {
  // The car in the frame of the arc's anchor (a along the tangent, b to the left).
  const double ddx = x - arc_x_, ddy = y - arc_y_;
  const double ch = std::cos(arc_heading_), sh = std::sin(arc_heading_);
  const double a = ddx * ch + ddy * sh;
  double b = -ddx * sh + ddy * ch;
  if (std::abs(arc_kappa_) < 1e-6) {
    s = arc_s_ + a, ey = b, heading = arc_heading_;
    return;
  }
  // Mirror a right turn into a left one: the centre is at (0, R), R > 0.
  const double sign = arc_kappa_ > 0.0 ? 1.0 : -1.0;
  b *= sign;
  const double radius = 1.0 / std::abs(arc_kappa_);
  const double phi = std::atan2(a, radius - b);  // angle along the arc from the anchor
  s = arc_s_ + radius * phi;
  ey = sign * (radius - norm2d(a, radius - b));
  heading = arc_heading_ + arc_kappa_ * (s - arc_s_);
}

void MpcController::sample(double s, double& kappa, double& wl, double& wr, double& v, double& x,
                           double& y, double& heading) const {
  const std::vector<PathPoint>& p = *path_;
  const std::vector<double>& sp = *speeds_;
  const std::size_t n = p.size();
  if (arc_valid_ && s < arc_s_) {
    // The start arc (see project()); widths and speed as below.
    const double d = s - arc_s_;
    heading = arc_heading_ + arc_kappa_ * d;
    if (std::abs(arc_kappa_) < 1e-6) {
      x = arc_x_ + d * std::cos(arc_heading_);
      y = arc_y_ + d * std::sin(arc_heading_);
    } else {
      x = arc_x_ + (std::sin(heading) - std::sin(arc_heading_)) / arc_kappa_;
      y = arc_y_ - (std::cos(heading) - std::cos(arc_heading_)) / arc_kappa_;
    }
    kappa = arc_kappa_;
    const double sc = std::max(s, 0.0);
    const std::size_t j = std::min<std::size_t>(
        n - 1, static_cast<std::size_t>(
                   std::upper_bound(ps_.begin(), ps_.begin() + static_cast<std::ptrdiff_t>(n), sc) -
                   ps_.begin()));
    const std::size_t i = j - 1;
    const double seg = ps_[j] - ps_[i];
    const double t = seg > 1e-12 ? std::clamp((sc - ps_[i]) / seg, 0.0, 1.0) : 0.0;
    wl = p[i].width_left_m + t * (p[j].width_left_m - p[i].width_left_m);
    wr = p[i].width_right_m + t * (p[j].width_right_m - p[i].width_right_m);
    v = sp[i] + t * (sp[j] - sp[i]);
    return;
  }
  if (s >= ps_[n - 1] || s <= 0.0) {
    // Off the ends: straight continuation with the end's curvature and widths.
    const std::size_t i = s <= 0.0 ? 0 : n - 1;
    const double d = s <= 0.0 ? s : s - ps_[n - 1];
    heading = pheading_[i];
    x = p[i].x_m + d * std::cos(heading);
    y = p[i].y_m + d * std::sin(heading);
    kappa = pkappa_[i];
    wl = p[i].width_left_m;
    wr = p[i].width_right_m;
    v = sp[i];
    return;
  }
  const std::size_t j = static_cast<std::size_t>(
      std::upper_bound(ps_.begin(), ps_.begin() + static_cast<std::ptrdiff_t>(n), s) - ps_.begin());
  const std::size_t i = j - 1;
  const double len = ps_[j] - ps_[i];
  const double t = len > 1e-12 ? (s - ps_[i]) / len : 0.0;
  auto lerp = [t](double a, double b) { return a + t * (b - a); };
  x = lerp(p[i].x_m, p[j].x_m);
  y = lerp(p[i].y_m, p[j].y_m);
  heading = pheading_[i] + t * wrap(pheading_[j] - pheading_[i]);
  kappa = lerp(pkappa_[i], pkappa_[j]);
  wl = lerp(p[i].width_left_m, p[j].width_left_m);
  wr = lerp(p[i].width_right_m, p[j].width_right_m);
  v = lerp(sp[i], sp[j]);
}

void MpcController::build_guess(const VehicleStateEstimate& st, int shift) {
  const MpcProblemSettings& ps = cfg_.problem;
  const int N = ps.horizon_steps;
  const double h = ps.step_s;
  double s0, ey0, th0;
  project(st.x_m, st.y_m, s0, ey0, th0);
  diag_.s_m = s0;
  diag_.ey_m = ey0;
  diag_.epsi_rad = wrap(st.yaw_rad - th0);

  std::array<double, kNx> xi0{};
  xi0[kX] = st.x_m;
  xi0[kY] = st.y_m;
  xi0[kPsi] = st.yaw_rad;
  xi0[kU] = st.vx_mps;
  xi0[kV] = st.vy_mps;
  xi0[kR] = st.yaw_rate_radps;
  xi0[kDelta] = std::clamp(st.steer_rad, -ps.max_steer_rad, ps.max_steer_rad);
  xi0[kAx] = std::clamp(last_ax_cmd_, ps.min_accel_mps2, ps.max_accel_mps2);
  xi0[kEy] = ey0;
  xi0[kEpsi] = diag_.epsi_rad;
  nlp_.set_initial_state(xi0);

  const bool warm = cfg_.warm_start && have_prev_ && !cold_next_;
  const int m_def = N * kNs;
  if (warm) {
    for (int k = 0; k <= N; ++k) {
      const int src = std::min(k + shift, N);
      std::copy_n(w_prev_.begin() + src * kNode, kNode, w_.begin() + k * kNode);
      std::copy_n(zl_prev_.begin() + src * kNode, kNode, zl_.begin() + k * kNode);
      std::copy_n(zu_prev_.begin() + src * kNode, kNode, zu_.begin() + k * kNode);
      if (k < N) {
        const int d = std::min(k + shift, N - 1);
        std::copy_n(lam_prev_.begin() + d * kNs, kNs, lam_.begin() + k * kNs);
      }
      if (k >= 1) {
        const int q = std::min(k + shift, N);
        std::copy_n(lam_prev_.begin() + m_def + (q - 1) * 4, 4, lam_.begin() + m_def + (k - 1) * 4);
      }
    }
  }
  for (int j = 0; j < kNs; ++j) w_[j] = xi0[kNlpToModel[j]];
  w_[nSlackCorridor] = w_[nSlackSideslip] = 0.0;

  // Node progress from the guess's speeds (cold: a ramp towards the profile).
  double s = s0;
  double u_prev = std::max(0.0, xi0[kU]);
  for (int k = 0; k <= N; ++k) {
    double* x = w_.data() + k * kNode;
    if (k > 0) {
      double u_k;
      if (warm) {
        u_k = std::max(0.0, x[nU]);
      } else {
        double kk, wl, wr, v, px, py, hd;
        sample(s, kk, wl, wr, v, px, py, hd);
        u_k = std::clamp(v, u_prev + ps.min_accel_mps2 * h, u_prev + ps.max_accel_mps2 * h);
        u_k = std::max(0.0, u_k);
      }
      s += 0.5 * h * (u_prev + u_k);
      u_prev = u_k;
    }
    double kappa, wl, wr, v, px, py, hd;
    sample(s, kappa, wl, wr, v, px, py, hd);
    // The profile starts at the current speed at the path's first point. A
    // local path starts up to a cone-pair spacing ahead of the car, and read
    // along the path the reference would stay at the current speed until the
    // car reaches that point (which keeps moving on): the car would never
    // speed up. So behind the first point the profile is read from the car,
    // at s - s0. Where it is below preview_below_mps (0 at a standstill) the
    // reference is taken speed_preview_m further on.
    {
      const double s_speed = s0 < 0.0 ? s - s0 : s;
      double k2, wl2, wr2, px2, py2, hd2;
      if (s_speed != s) sample(s_speed, k2, wl2, wr2, v, px2, py2, hd2);
      if (v < cfg_.preview_below_mps) {
        double v2;
        sample(std::max(s_speed, 0.0) + cfg_.speed_preview_m, k2, wl2, wr2, v2, px2, py2, hd2);
        v = std::max(v, v2);
      }
    }
    nlp_.set_node(k, kappa, wl, -wr, v);
    if (warm || k == 0) continue;
    const double frac = 1.0 - static_cast<double>(k) / N;
    const double ey = ey0 * frac;
    for (int j = 0; j < kNode; ++j) x[j] = 0.0;
    x[nU] = u_prev;
    x[nR] = u_prev * kappa;
    x[nDelta] =
        std::clamp(std::atan(ps.model.wheelbase_m * kappa), -ps.max_steer_rad, ps.max_steer_rad);
    x[nEy] = ey;
    x[nEpsi] = diag_.epsi_rad * frac;
    x[nSlackCorridor] =
        std::max({0.0, ey - (wl - ps.comfort_distance_m), (-wr + ps.comfort_distance_m) - ey});
  }
  if (!warm) {
    // Cold: accelerations from the ramp, multipliers left to Ipopt.
    for (int k = 1; k < N; ++k)
      w_[k * kNode + nAx] = std::clamp((w_[(k + 1) * kNode + nU] - w_[k * kNode + nU]) / h,
                                       ps.min_accel_mps2, ps.max_accel_mps2);
  }
}

ControlCommand MpcController::command_from_plan(const VehicleStateEstimate& st,
                                                double t_in_plan) const {
  const MpcProblemSettings& ps = cfg_.problem;
  const double h = ps.step_s;
  const int N = ps.horizon_steps;
  auto at = [&](double t, auto field) {
    const double f = std::clamp(t / h, 0.0, static_cast<double>(N));
    const int i = std::min(static_cast<int>(f), N - 1);
    const double a = f - i;
    return plan_[i].*field + a * (plan_[i + 1].*field - plan_[i].*field);
  };
  ControlCommand cmd;
  cmd.stamp_s = st.stamp_s;
  cmd.steer_rad = std::clamp(at(t_in_plan + cfg_.steer_lead_s, &MpcPlanPoint::steer_rad),
                             -ps.max_steer_rad, ps.max_steer_rad);
  const double a = at(t_in_plan + 0.5 * h, &MpcPlanPoint::ax_mps2);
  const double corner = cfg_.cornering_feedforward
                            ? cornering_resistance_n(ps.model, std::max(0.0, st.vx_mps), st.vy_mps,
                                                     st.yaw_rate_radps, st.steer_rad)
                            : 0.0;
  accel_to_pedals(ps.model, a, st.vx_mps, cmd.throttle, cmd.brake, corner);
  return cmd;
}

ControlCommand MpcController::control(const VehicleStateEstimate& state,
                                      const std::vector<PathPoint>& path,
                                      const std::vector<double>& speeds, double dt_s) {
  const MpcProblemSettings& ps = cfg_.problem;
  const int N = ps.horizon_steps;
  const double h = ps.step_s;
  diag_.used_shifted_plan = false;
  const bool state_ok = std::isfinite(state.x_m) && std::isfinite(state.y_m) &&
                        std::isfinite(state.yaw_rad) && std::isfinite(state.vx_mps) &&
                        std::isfinite(state.vy_mps) && std::isfinite(state.yaw_rate_radps) &&
                        std::isfinite(state.steer_rad);
  if (!state_ok || !prepare_path(path, speeds)) {
    // Nothing sensible to optimise: stop straight (as pure pursuit does).
    ControlCommand cmd;
    cmd.stamp_s = state.stamp_s;
    cmd.brake = 1.0;
    diag_.status = MpcStatus::BadInput;
    last_target_speed_mps_ = 0.0;
    last_ax_cmd_ = 0.0;
    return cmd;
  }
  if (launching_ && state.vx_mps < cfg_.engage_speed_mps) {
    ControlCommand cmd = pp_.control(state, path, speeds, dt_s);
    cmd.stamp_s = state.stamp_s;
    last_target_speed_mps_ = pp_.last_target_speed_mps();
    last_ax_cmd_ = 0.0;
    ++diag_.launch_steps;
    diag_.status = MpcStatus::NotRun;
    return cmd;
  }
  if (launching_) {
    launching_ = false;
    pp_.reset();  // a fallback later starts afresh
  }
  const int shift = std::clamp(static_cast<int>(std::lround(std::max(0.0, dt_s) / h)), 0, N);

  build_guess(state, shift);
  Ipopt::OptionsList& o = *solver_->app->Options();
  const bool warm = cfg_.warm_start && have_prev_ && !cold_next_;
  o.SetStringValue("warm_start_init_point", warm ? "yes" : "no");
  if (cfg_.kkt_blocks && cfg_.cached_analysis) {
    Solver& sv = *solver_;
    sv.x_l.resize(w_.size());
    sv.x_u.resize(w_.size());
    sv.g_l.resize(lam_.size());
    sv.g_u.resize(lam_.size());
    nlp_.bounds(sv.x_l.data(), sv.x_u.data(), sv.g_l.data(), sv.g_u.data());
    kkt_node_blocks(nlp_, sv.x_l, sv.x_u, sv.g_l, sv.g_u, sv.kkt_blocks);
    set_kkt_blocks(&sv.kkt_blocks);
  }
  // The hint is this solve's only (another controller on this thread may not want it).
  struct ClearHint {
    ~ClearHint() { set_kkt_blocks(nullptr); }
  } clear_hint;
  // ReOptimizeTNLP keeps Ipopt's algorithm objects (Ipopt's own MUMPS
  // interface still redoes MUMPS' analysis on every solve; with
  // cached_analysis ma27_on_mumps.cpp keeps it). The iterate initializer is chosen when the
  // algorithm is built, so a change between cold and warm start builds anew (OptimizeTNLP), as does
  // the solve after a failed one. Ipopt 3.11 counts max_cpu_time from the build
  // (IpoptData::Initialize), so the cap is moved on by the CPU time spent since then.
  Ipopt::ApplicationReturnStatus rs;
  if (cfg_.reuse_solver && solver_->reusable && solver_->built_warm == warm) {
    o.SetNumericValue("max_cpu_time",
                      Ipopt::CpuTime() - solver_->cpu_at_build_s + cfg_.max_cpu_time_s);
    rs = solver_->app->ReOptimizeTNLP(solver_->tnlp);
  } else {
    o.SetNumericValue("max_cpu_time", cfg_.max_cpu_time_s);
    solver_->cpu_at_build_s = Ipopt::CpuTime();
    solver_->built_warm = warm;
    rs = solver_->app->OptimizeTNLP(solver_->tnlp);
  }
  MpcStatus status = map_status(rs);
  ++diag_.solves;
  const Ipopt::SmartPtr<Ipopt::SolveStatistics> stats = solver_->app->Statistics();
  diag_.iterations = IsValid(stats) ? stats->IterationCount() : 0;
  diag_.total_iterations += static_cast<std::uint64_t>(std::max(0, diag_.iterations));
  std::size_t bin = 0;
  while (diag_.iterations > kIterationBins[bin].upto) ++bin;
  ++diag_.solves_by_iterations[bin];
  diag_.max_iterations_seen = std::max(diag_.max_iterations_seen, diag_.iterations);
  diag_.objective = solver_->tnlp->objective;
  diag_.violation = nlp_.max_violation(w_.data());
  const bool finite = std::isfinite(diag_.violation);
  if ((status == MpcStatus::Solved || status == MpcStatus::Acceptable) &&
      !(diag_.violation <= cfg_.max_violation))
    status = MpcStatus::Failed;
  diag_.status = status;
  const bool ok = status == MpcStatus::Solved || status == MpcStatus::Acceptable;
  solver_->reusable = ok;
  if (status == MpcStatus::IterationCap || status == MpcStatus::TimeCap) ++diag_.cap_hits;

  // The iterate seeds the next warm start unless it is not even finite.
  if (finite) {
    w_prev_ = w_;
    zl_prev_ = zl_;
    zu_prev_ = zu_;
    lam_prev_ = lam_;
    have_prev_ = true;
  } else {
    have_prev_ = false;
  }

  if (ok) {
    diag_.consecutive_failures = 0;
    ++consecutive_success_;
    cold_next_ = false;
    nlp_.integrate_pose(w_.data(), pose_.data());
    for (int k = 0; k <= N; ++k) {
      const double* x = w_.data() + k * kNode;
      MpcPlanPoint& p = plan_[k];
      p.t_s = k * h;
      p.x_m = pose_[3 * k], p.y_m = pose_[3 * k + 1], p.yaw_rad = pose_[3 * k + 2];
      p.vx_mps = x[nU], p.vy_mps = x[nV], p.yaw_rate_radps = x[nR];
      p.steer_rad = x[nDelta], p.ax_mps2 = x[nAx];
      p.ey_m = x[nEy], p.epsi_rad = x[nEpsi];
      p.steer_rate_radps = x[nSteerRate], p.jerk_mps3 = x[nJerk];
      p.slack_corridor_m = x[nSlackCorridor], p.slack_sideslip_mps = x[nSlackSideslip];
      p.kappa_pm = nlp_.kappa(k);
      p.ey_max_m = nlp_.ey_max(k) - ps.comfort_distance_m;
      p.ey_min_m = nlp_.ey_min(k) + ps.comfort_distance_m;
      p.v_ref_mps = nlp_.v_ref(k);
      p.s_m = k == 0 ? diag_.s_m
                     : plan_[k - 1].s_m +
                           0.5 * h * (std::max(0.0, plan_[k - 1].vx_mps) + std::max(0.0, p.vx_mps));
    }
    have_plan_ = true;
    plan_age_ = 0;
    if (diag_.fallen_back && consecutive_success_ >= cfg_.recover_after) diag_.fallen_back = false;
  } else {
    ++diag_.failures;
    ++diag_.consecutive_failures;
    consecutive_success_ = 0;
    if (diag_.consecutive_failures == cfg_.reset_warm_start_after) ++diag_.warm_resets;
    if (diag_.consecutive_failures >= cfg_.reset_warm_start_after) cold_next_ = true;
    if (have_plan_) plan_age_ += shift;
    if (diag_.consecutive_failures >= cfg_.emergency_after) diag_.request_emergency = true;
  }
  const bool plan_left = have_plan_ && plan_age_ < N;
  if (!ok && (diag_.consecutive_failures >= cfg_.fallback_after || !plan_left)) {
    if (!diag_.fallen_back) pp_.reset();
    diag_.fallen_back = true;
  }

  ControlCommand cmd;
  if (diag_.fallen_back) {
    cmd = pp_.control(state, path, speeds, dt_s);
    last_target_speed_mps_ = pp_.last_target_speed_mps();
    last_ax_cmd_ = 0.0;
    ++diag_.fallback_steps;
  } else {
    const double t0 = plan_age_ * h;
    cmd = command_from_plan(state, t0);
    if (!ok) {
      diag_.used_shifted_plan = true;
      ++diag_.shifted_plan_steps;
    }
    const double f = std::clamp((t0 + 0.5 * h) / h, 0.0, static_cast<double>(N));
    const int i = std::min(static_cast<int>(f), N - 1);
    last_ax_cmd_ = plan_[i].ax_mps2 + (f - i) * (plan_[i + 1].ax_mps2 - plan_[i].ax_mps2);
    last_target_speed_mps_ = plan_[std::min(plan_age_ + 1, N)].v_ref_mps;
    if (last_target_speed_mps_ <= 1e-3 && state.vx_mps < 0.5) {
      // Asked to stop and nearly stopped: hold.
      cmd.throttle = 0.0;
      cmd.brake = 1.0;
      last_ax_cmd_ = 0.0;
    }
  }
  cmd.stamp_s = state.stamp_s;
  return cmd;
}

}  // namespace shark::autonomy
