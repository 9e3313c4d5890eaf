// The MPC (autonomy/control/mpc*.h): AD derivatives against central finite
// differences, closed loop on a plant written here (explicit Euler at 1 ms,
// atan slip angles, a steering lag, pedals through the drive/brake forces:
// a different integration and a different actuation than the MPC's model),
// constraints of every plan, and the failure policy.
#include <gtest/gtest.h>
#include <sys/resource.h>
#include <coin/IpUtils.hpp>

#include <algorithm>
#include <cmath>
#include <functional>
#include <memory>
#include <numbers>
#include <vector>

#include "autonomy/control/ipopt_clock.h"
#include "autonomy/control/ma27_on_mumps.h"
#include "autonomy/control/mpc.h"
#include "common/rng.h"

namespace shark::autonomy {
namespace {

using namespace mpc;

MpcProblemSettings small_problem() {
  MpcProblemSettings s;
  s.horizon_steps = 5;
  return s;
}

// A random point with the tyres in and out of saturation, and random stage data.
std::vector<double> random_point(MpcTranscription& nlp, Rng& rng) {
  const int N = nlp.horizon();
  std::array<double, kNx> xi0{};
  for (int k = 0; k <= N; ++k)
    nlp.set_node(k, rng.uniform(-0.1, 0.1), rng.uniform(1.5, 2.5), -rng.uniform(1.5, 2.5),
                 rng.uniform(3.0, 12.0));
  std::vector<double> w(nlp.num_variables());
  for (int k = 0; k <= N; ++k) {
    double* x = w.data() + k * kNode;
    x[nU] = rng.uniform(0.2, 15.0);
    x[nV] = rng.uniform(-1.0, 1.0);
    x[nR] = rng.uniform(-1.0, 1.0);
    x[nDelta] = rng.uniform(-0.4, 0.4);
    x[nAx] = rng.uniform(-5, 5);
    x[nEy] = rng.uniform(-2, 2);
    x[nEpsi] = rng.uniform(-0.5, 0.5);
    x[nSteerRate] = rng.uniform(-2, 2);
    x[nJerk] = rng.uniform(-20, 20);
    x[nSlackCorridor] = rng.uniform(0, 0.5);
    x[nSlackSideslip] = rng.uniform(0, 0.5);
  }
  xi0[kX] = rng.uniform(-50, 50);
  xi0[kY] = rng.uniform(-50, 50);
  xi0[kPsi] = rng.uniform(-3, 3);
  for (int j = 0; j < kNs; ++j) xi0[kNlpToModel[j]] = w[j];
  nlp.set_initial_state(xi0);
  return w;
}

// Dense m x n from the sparse Jacobian.
std::vector<double> dense_jacobian(const MpcTranscription& nlp, const std::vector<double>& w) {
  const int n = nlp.num_variables(), m = nlp.num_constraints(), nnz = nlp.num_jacobian_nonzeros();
  std::vector<int> r(nnz), c(nnz);
  std::vector<double> v(nnz);
  nlp.jacobian_structure(r.data(), c.data());
  nlp.jacobian_values(w.data(), v.data());
  std::vector<double> d(static_cast<std::size_t>(m) * n, 0.0);
  for (int i = 0; i < nnz; ++i) {
    EXPECT_TRUE(r[i] >= 0 && r[i] < m && c[i] >= 0 && c[i] < n);
    d[static_cast<std::size_t>(r[i]) * n + c[i]] += v[i];
  }
  return d;
}

// Gradient of the Lagrangian sigma f + lambda^T g, from the analytic
// gradient and the AD Jacobian (both checked on their own).
std::vector<double> lagrangian_gradient(const MpcTranscription& nlp, const std::vector<double>& w,
                                        double sigma, const std::vector<double>& lambda) {
  const int n = nlp.num_variables(), m = nlp.num_constraints();
  std::vector<double> g(n);
  nlp.gradient(w.data(), g.data());
  for (double& x : g) x *= sigma;
  const std::vector<double> J = dense_jacobian(nlp, w);
  for (int i = 0; i < m; ++i)
    for (int j = 0; j < n; ++j) g[j] += lambda[i] * J[static_cast<std::size_t>(i) * n + j];
  return g;
}

// The window of a counter-clockwise circle of radius R about the origin
// (points `spacing` apart, 4 behind the one at (x, y)'s angle, 100 ahead,
// 2 m either side) and a constant speed v along it.
void circle_window(double R, double spacing, double v, double x, double y,
                   std::vector<PathPoint>& path, std::vector<double>& speeds) {
  const int per_lap = static_cast<int>(std::round(2 * std::numbers::pi * R / spacing));
  path.clear();
  speeds.clear();
  const double a = std::atan2(y, x);
  const int i0 = static_cast<int>(std::floor(a / (2 * std::numbers::pi) * per_lap));
  for (int i = i0 - 4; i < i0 + 100; ++i) {
    const double th = 2 * std::numbers::pi * i / per_lap;
    PathPoint p;
    p.x_m = R * std::cos(th);
    p.y_m = R * std::sin(th);
    p.width_left_m = p.width_right_m = 2.0;
    path.push_back(p);
    speeds.push_back(v);
  }
}

double fd_step(double x) { return 1e-6 * std::max(1.0, std::abs(x)); }

void expect_close(double ad, double fd, double rel, const char* what, int i, int j) {
  EXPECT_LE(std::abs(ad - fd), rel * std::max(1.0, std::abs(fd)))
      << what << " (" << i << ", " << j << "): ad " << ad << " fd " << fd;
}

TEST(MpcDerivatives, ObjectiveGradientMatchesFiniteDifferences) {
  MpcTranscription nlp(small_problem());
  Rng rng(11);
  for (int trial = 0; trial < 3; ++trial) {
    std::vector<double> w = random_point(nlp, rng);
    std::vector<double> g(nlp.num_variables());
    nlp.gradient(w.data(), g.data());
    for (int j = 0; j < nlp.num_variables(); ++j) {
      const double hstep = fd_step(w[j]), x0 = w[j];
      w[j] = x0 + hstep;
      const double fp = nlp.objective(w.data());
      w[j] = x0 - hstep;
      const double fm = nlp.objective(w.data());
      w[j] = x0;
      expect_close(g[j], (fp - fm) / (2 * hstep), 1e-5, "grad", 0, j);
    }
  }
}

TEST(MpcDerivatives, ConstraintJacobianMatchesFiniteDifferences) {
  MpcTranscription nlp(small_problem());
  const int n = nlp.num_variables(), m = nlp.num_constraints();
  Rng rng(12);
  for (int trial = 0; trial < 5; ++trial) {
    std::vector<double> w = random_point(nlp, rng);
    const std::vector<double> J = dense_jacobian(nlp, w);
    std::vector<double> gp(m), gm(m);
    for (int j = 0; j < n; ++j) {
      const double hstep = fd_step(w[j]), x0 = w[j];
      w[j] = x0 + hstep;
      nlp.constraints(w.data(), gp.data());
      w[j] = x0 - hstep;
      nlp.constraints(w.data(), gm.data());
      w[j] = x0;
      // Entries outside the declared sparsity are zero in J: the comparison
      // also checks the pattern.
      for (int i = 0; i < m; ++i)
        expect_close(J[static_cast<std::size_t>(i) * n + j], (gp[i] - gm[i]) / (2 * hstep), 1e-5,
                     "jac", i, j);
    }
  }
}

TEST(MpcDerivatives, DynamicsJacobianMatchesFiniteDifferences) {
  // The node function alone, on a grid of speeds including near standstill.
  const MpcVehicleModel p;
  Rng rng(13);
  for (int trial = 0; trial < 50; ++trial) {
    double w[kNw];
    for (double& x : w) x = rng.uniform(-0.5, 0.5);
    w[kU] = trial < 10 ? rng.uniform(-0.2, 0.5) : rng.uniform(0.5, 20.0);
    w[kPsi] = rng.uniform(-3, 3);
    const double kappa = rng.uniform(-0.2, 0.2);
    using Ad = Eigen::AutoDiffScalar<Eigen::Matrix<double, kNw, 1>>;
    Ad ad[kNw], out[kNf];
    for (int j = 0; j < kNw; ++j) ad[j] = Ad(w[j], kNw, j);
    node_function(p, 0.08, ad, kappa, out);
    for (int j = 0; j < kNw; ++j) {
      double fp[kNf], fm[kNf];
      const double x0 = w[j], hstep = fd_step(x0);
      w[j] = x0 + hstep;
      node_function(p, 0.08, w, kappa, fp);
      w[j] = x0 - hstep;
      node_function(p, 0.08, w, kappa, fm);
      w[j] = x0;
      for (int i = 0; i < kNf; ++i) {
        expect_close(out[i].derivatives()(j), (fp[i] - fm[i]) / (2 * hstep), 1e-5, "f", i, j);
        if (!kDeps[i][j]) {
          EXPECT_EQ(out[i].derivatives()(j), 0.0) << i << " " << j;
        }
      }
    }
  }
}

TEST(MpcDerivatives, LagrangianHessianMatchesFiniteDifferences) {
  MpcTranscription nlp(small_problem());
  const int n = nlp.num_variables(), m = nlp.num_constraints(), nnz = nlp.num_hessian_nonzeros();
  Rng rng(14);
  std::vector<int> r(nnz), c(nnz);
  nlp.hessian_structure(r.data(), c.data());
  for (int i = 0; i < nnz; ++i) ASSERT_GE(r[i], c[i]) << "lower triangle";
  for (int trial = 0; trial < 3; ++trial) {
    std::vector<double> w = random_point(nlp, rng);
    std::vector<double> lambda(m);
    for (double& l : lambda) l = rng.uniform(-10, 10);
    const double sigma = rng.uniform(0.5, 2.0);
    std::vector<double> v(nnz);
    nlp.hessian_values(w.data(), sigma, lambda.data(), v.data());
    std::vector<double> H(static_cast<std::size_t>(n) * n, 0.0);
    for (int i = 0; i < nnz; ++i) {
      H[static_cast<std::size_t>(r[i]) * n + c[i]] += v[i];
      if (r[i] != c[i]) H[static_cast<std::size_t>(c[i]) * n + r[i]] += v[i];
    }
    for (int j = 0; j < n; ++j) {
      const double hstep = fd_step(w[j]), x0 = w[j];
      w[j] = x0 + hstep;
      const std::vector<double> gp = lagrangian_gradient(nlp, w, sigma, lambda);
      w[j] = x0 - hstep;
      const std::vector<double> gm = lagrangian_gradient(nlp, w, sigma, lambda);
      w[j] = x0;
      for (int i = 0; i < n; ++i)
        expect_close(H[static_cast<std::size_t>(i) * n + j], (gp[i] - gm[i]) / (2 * hstep), 1e-5,
                     "hess", i, j);
    }
  }
}

// The NLP leaves x, y, psi out (mpc_transcription.h): with the pose that
// integrate_pose() gives, the whole trajectory meets the trapezoidal defects
// of all 10 states of eq. 18 (node_function), i.e. it is a point of the full
// NLP with the same cost and constraints.
TEST(MpcDerivatives, SecondOrderJetMatchesNestedAutoDiff) {
  // Jet2 (the Hessian's AD) against Eigen's nested first-order AutoDiff on
  // every output of the node function, at random points in and out of tyre
  // saturation: values, gradients and Hessians agree to rounding.
  using Inner = Eigen::AutoDiffScalar<Eigen::Matrix<double, kNl, 1>>;
  using Nested = Eigen::AutoDiffScalar<Eigen::Matrix<Inner, kNl, 1>>;
  using Jet = Jet2<kNl>;
  const MpcProblemSettings s;
  Rng rng(7);
  int saturated = 0;
  for (int trial = 0; trial < 200; ++trial) {
    double w[kNw] = {};
    w[kU] = rng.uniform(0.0, 20.0);
    w[kV] = rng.uniform(-1.5, 1.5);
    w[kR] = rng.uniform(-1.5, 1.5);
    w[kDelta] = rng.uniform(-0.45, 0.45);
    w[kAx] = rng.uniform(-8, 5);
    w[kEy] = rng.uniform(-2, 2);
    w[kEpsi] = rng.uniform(-0.8, 0.8);
    w[kSteerRate] = rng.uniform(-2, 2);
    w[kJerk] = rng.uniform(-40, 40);
    const double kappa = rng.uniform(-0.2, 0.2);
    Nested nin[kNw], nout[kNf];
    Jet jin[kNw], jout[kNf];
    for (int j = 0; j < kNw; ++j) nin[j] = Nested(Inner(w[j])), jin[j] = Jet(w[j]);
    for (int p = 0; p < kNl; ++p) {
      const int j = kNlpToModel[kNonlinear[p]];
      nin[j].value() = Inner(w[j], kNl, p);
      nin[j].derivatives()(p) = Inner(1.0);
      jin[j] = Jet::variable(w[j], p);
    }
    feedback_function(s.model, s.alpha_rear_limit_rad, nin, kappa, nout);
    feedback_function(s.model, s.alpha_rear_limit_rad, jin, kappa, jout);
    double fd_force[kNf] = {};
    feedback_function(s.model, s.alpha_rear_limit_rad, w, kappa, fd_force);
    // A tyre past its peak (|tan alpha| >= 3 F / C): the force is constant.
    const double a_r =
        (w[kV] - s.model.cg_to_rear_m * w[kR]) /
        std::sqrt(w[kU] * w[kU] + s.model.slip_speed_floor_mps * s.model.slip_speed_floor_mps);
    if (std::abs(a_r) > 0.3) ++saturated;
    for (int i : {static_cast<int>(kU), static_cast<int>(kV), static_cast<int>(kR),
                  static_cast<int>(kDelta), static_cast<int>(kAx), static_cast<int>(kEy),
                  static_cast<int>(kEpsi), 10, 11}) {
      const double tol = 1e-10 * std::max(1.0, std::abs(nout[i].value().value()));
      EXPECT_NEAR(jout[i].v, nout[i].value().value(), tol) << trial << " out " << i;
      EXPECT_NEAR(jout[i].v, fd_force[i], tol) << trial << " out " << i;
      for (int p = 0; p < kNl; ++p) {
        const double gref = nout[i].value().derivatives()(p);
        EXPECT_NEAR(jout[i].g[p], gref, 1e-9 * std::max(1.0, std::abs(gref)))
            << trial << " out " << i << " d" << p;
        for (int q = 0; q <= p; ++q) {
          const double href = nout[i].derivatives()(p).derivatives()(q);
          EXPECT_NEAR(jout[i].h[p * (p + 1) / 2 + q], href, 1e-9 * std::max(1.0, std::abs(href)))
              << trial << " out " << i << " d" << p << " d" << q;
        }
      }
    }
  }
  EXPECT_GT(saturated, 10);  // the saturated branch was exercised too
}

TEST(MpcReformulation, PoseFromIntegrationMeetsTheFullModelsDefects) {
  MpcProblemSettings ps;
  ps.horizon_steps = 30;
  MpcTranscription nlp(ps);
  Rng rng(15);
  for (int trial = 0; trial < 5; ++trial) {
    std::vector<double> w = random_point(nlp, rng);
    std::array<double, kNx> xi0{};
    xi0[kX] = rng.uniform(-50, 50);
    xi0[kY] = rng.uniform(-50, 50);
    xi0[kPsi] = rng.uniform(-3, 3);
    for (int j = 0; j < kNs; ++j) xi0[kNlpToModel[j]] = w[j];
    nlp.set_initial_state(xi0);
    const int N = nlp.horizon();
    std::vector<double> pose(3 * (N + 1));
    nlp.integrate_pose(w.data(), pose.data());
    EXPECT_EQ(pose[0], xi0[kX]);
    EXPECT_EQ(pose[1], xi0[kY]);
    EXPECT_EQ(pose[2], xi0[kPsi]);
    std::vector<double> g(nlp.num_constraints());
    nlp.constraints(w.data(), g.data());
    auto full = [&](int k, double* out) {
      double in[kNw];
      in[kX] = pose[3 * k], in[kY] = pose[3 * k + 1], in[kPsi] = pose[3 * k + 2];
      for (int j = 0; j < kNin; ++j) in[kNlpToModel[j]] = w[k * kNode + j];
      node_function(ps.model, ps.alpha_rear_limit_rad, in, nlp.kappa(k), out);
      for (int i = 0; i < kNx; ++i) out[kNf + i] = in[i];  // the states themselves
    };
    for (int k = 0; k < N; ++k) {
      double a[kNf + kNx], b[kNf + kNx];
      full(k, a);
      full(k + 1, b);
      for (int i = 0; i < kNx; ++i) {
        const double defect = b[kNf + i] - a[kNf + i] - 0.5 * ps.step_s * (a[i] + b[i]);
        bool pose_state = i == kX || i == kY || i == kPsi;
        if (pose_state) {
          EXPECT_NEAR(defect, 0.0, 1e-9) << "k " << k << " state " << i;
        } else {
          // The same defect as the NLP's row.
          int row = -1;
          for (int j = 0; j < kNs; ++j)
            if (kNlpToModel[j] == i) row = k * kNs + j;
          EXPECT_NEAR(defect, g[row], 1e-9) << "k " << k << " state " << i;
        }
      }
    }
  }
}

// A local path starts at the first cone pair ahead: the car behind its first
// point is measured against the arc the path starts on, not its tangent.
TEST(MpcController, CarBehindTheStartOfACurvedPathIsMeasuredOnItsArc) {
  const double R = 15.0;
  MpcController mpc{MpcConfig{}};
  std::vector<PathPoint> path;
  std::vector<double> speeds;
  // Counter-clockwise circle about the origin, the path from 0.25 rad (3.75 m
  // of arc ahead of the car) for 20 m.
  for (int i = 0; i <= 40; ++i) {
    const double th = 0.25 + 0.5 * i / R;
    PathPoint p;
    p.x_m = R * std::cos(th);
    p.y_m = R * std::sin(th);
    p.width_left_m = p.width_right_m = 2.0;
    path.push_back(p);
    speeds.push_back(8.0);
  }
  for (double offset : {0.0, 0.3, -0.4}) {
    VehicleStateEstimate st;
    st.x_m = (R - offset) * 1.0;  // at angle 0, offset to the left (inside)
    st.y_m = 0.0;
    st.yaw_rad = std::numbers::pi / 2 + 0.02;
    st.vx_mps = 8.0;
    st.yaw_rate_radps = 8.0 / R;
    mpc.control(st, path, speeds, 0.05);
    const MpcDiagnostics& d = mpc.diagnostics();
    EXPECT_NEAR(d.ey_m, offset, 0.01) << offset;
    EXPECT_NEAR(d.epsi_rad, 0.02, 0.005) << offset;
    EXPECT_NEAR(d.s_m, -3.75, 0.05) << offset;
    EXPECT_NEAR(mpc.plan()[0].kappa_pm, 1.0 / R, 1e-3);
  }
}

// ---- Closed loop ---------------------------------------------------------

// The test's own car: 3-DoF, Fiala tyres with atan slip angles, explicit
// Euler at 1 ms, first-order steering lag, drive/brake forces from the pedals.
struct Plant {
  MpcVehicleModel p;
  double x = 0, y = 0, yaw = 0, u = 0, v = 0, r = 0, steer = 0;
  double steer_cmd = 0, throttle = 0, brake = 0;
  double steer_tau_s = 0.03;

  static double fiala(double alpha, double c, double f) {
    const double t = std::tan(alpha), tsl = 3 * f / c;
    if (std::abs(t) >= tsl) return alpha > 0 ? -f : f;
    return -c * t + c * c / (3 * f) * std::abs(t) * t - c * c * c / (27 * f * f) * t * t * t;
  }
  void step(double dt) {
    const double g = 9.81, lf = p.lf(), lr = p.cg_to_rear_m, L = p.wheelbase_m;
    const double ue = std::max(u, 1.0);
    const double af = std::atan((v + lf * r) / ue) - steer;
    const double ar = std::atan((v - lr * r) / ue);
    const double q = 0.5 * p.air_density_kgpm3 * u * u;
    const double fzf = p.mass_kg * g * lr / L + p.aero_balance_front * p.downforce_area_m2 * q;
    const double fzr =
        p.mass_kg * g * lf / L + (1 - p.aero_balance_front) * p.downforce_area_m2 * q;
    const double fyf = fiala(af, p.cornering_stiffness_front_npr, p.mu * fzf);
    const double fyr = fiala(ar, p.cornering_stiffness_rear_npr, p.mu * fzr);
    const double drive =
        throttle *
        std::min(p.max_drive_force_n, p.drivetrain_efficiency * p.max_power_w / std::max(u, 1.0));
    const double moving = std::clamp(u / 0.1, -1.0, 1.0);
    const double fx = drive - brake * p.max_brake_force_n * moving - q * p.drag_area_m2 -
                      p.rolling_resistance * (fzf + fzr) * moving;
    const double du = fx / p.mass_kg + v * r;
    const double dv = (fyf * std::cos(steer) + fyr) / p.mass_kg - u * r;
    const double dr = (lf * fyf * std::cos(steer) - lr * fyr) / p.yaw_inertia_kgm2;
    x += dt * (u * std::cos(yaw) - v * std::sin(yaw));
    y += dt * (u * std::sin(yaw) + v * std::cos(yaw));
    yaw += dt * r;
    u += dt * du;
    v += dt * dv;
    r += dt * dr;
    steer += dt * (steer_cmd - steer) / steer_tau_s;
  }
  VehicleStateEstimate estimate(double t) const {
    VehicleStateEstimate s;
    s.stamp_s = t;
    s.x_m = x, s.y_m = y, s.yaw_rad = yaw;
    s.vx_mps = u, s.vy_mps = v, s.yaw_rate_radps = r, s.steer_rad = steer;
    return s;
  }
};

// Every returned plan meets the bounds of eq. 21-25, the slacks are >= 0 and
// the soft constraints hold with their slack.
void expect_plan_feasible(const MpcController& mpc, double u0) {
  const MpcProblemSettings& s = mpc.config().problem;
  const double tol = 1e-4;
  const auto& plan = mpc.plan();
  for (std::size_t k = 0; k < plan.size(); ++k) {
    const MpcPlanPoint& p = plan[k];
    EXPECT_LE(std::abs(p.steer_rate_radps), s.max_steer_rate_radps + tol) << k;
    EXPECT_LE(std::abs(p.jerk_mps3), s.max_jerk_mps3 + tol) << k;
    EXPECT_GE(p.slack_corridor_m, -tol) << k;
    EXPECT_GE(p.slack_sideslip_mps, -tol) << k;
    if (k == 0) continue;
    EXPECT_LE(std::abs(p.steer_rad), s.max_steer_rad + tol) << k;
    EXPECT_GE(p.vx_mps, std::min(s.min_speed_mps, u0) - tol) << k;
    EXPECT_LE(p.vx_mps, std::max(s.max_speed_mps, u0) + tol) << k;
    EXPECT_GE(p.ax_mps2, s.min_accel_mps2 - tol) << k;
    EXPECT_LE(p.ax_mps2, s.max_accel_mps2 + tol) << k;
    EXPECT_LE(p.ey_m - p.slack_corridor_m, p.ey_max_m + tol) << k;
    EXPECT_GE(p.ey_m + p.slack_corridor_m, p.ey_min_m - tol) << k;
    const double u0 = s.model.slip_speed_floor_mps;
    const double ueff = std::sqrt(p.vx_mps * p.vx_mps + u0 * u0);
    EXPECT_LE(std::abs(p.vy_mps - s.model.cg_to_rear_m * p.yaw_rate_radps),
              s.alpha_rear_limit_rad * ueff + p.slack_sideslip_mps + tol)
        << k;
  }
  EXPECT_LE(mpc.diagnostics().violation, mpc.config().max_violation);
}

struct LoopResult {
  std::vector<double> ey;  // per control step, from the plant
  std::vector<double> speed;
};

// Runs the plant under the MPC at 20 Hz. path_fn(x, y, path, speeds) fills
// the path window the controller sees; ey_fn gives the true lateral error.
template <class PathFn, class EyFn>
LoopResult run_loop(MpcController& mpc, Plant& car, double seconds, PathFn path_fn, EyFn ey_fn) {
  LoopResult out;
  std::vector<PathPoint> path;
  std::vector<double> speeds;
  const double dt_ctrl = 0.05, dt_phys = 0.001;
  const int sub = static_cast<int>(std::lround(dt_ctrl / dt_phys));
  for (int i = 0; i < static_cast<int>(seconds / dt_ctrl); ++i) {
    path_fn(car.x, car.y, path, speeds);
    const ControlCommand cmd = mpc.control(car.estimate(i * dt_ctrl), path, speeds, dt_ctrl);
    const MpcStatus st = mpc.diagnostics().status;
    // Below the engage speed at the launch the controller does not solve.
    const bool launch = st == MpcStatus::NotRun && car.u < mpc.config().engage_speed_mps;
    EXPECT_TRUE(st == MpcStatus::Solved || st == MpcStatus::Acceptable || launch)
        << "step " << i << ": " << to_string(st);
    if (st == MpcStatus::Solved || st == MpcStatus::Acceptable) expect_plan_feasible(mpc, car.u);
    car.steer_cmd = cmd.steer_rad;
    car.throttle = cmd.throttle;
    car.brake = cmd.brake;
    for (int j = 0; j < sub; ++j) car.step(dt_phys);
    out.ey.push_back(ey_fn(car));
    out.speed.push_back(car.u);
  }
  return out;
}

double mean_abs_tail(const std::vector<double>& v, std::size_t tail) {
  double s = 0.0;
  for (std::size_t i = v.size() - tail; i < v.size(); ++i) s += std::abs(v[i]);
  return s / static_cast<double>(tail);
}

TEST(MpcClosedLoop, HoldsStraightLineFromOffset) {
  MpcController mpc{MpcConfig{}};
  Plant car;
  car.y = 0.5;
  car.u = 8.0;
  auto path_fn = [](double x, double, std::vector<PathPoint>& path, std::vector<double>& speeds) {
    path.clear();
    speeds.clear();
    for (int i = -4; i < 100; ++i) {
      PathPoint p;
      p.x_m = std::floor(x / 0.5) * 0.5 + 0.5 * i;
      p.width_left_m = p.width_right_m = 2.0;
      path.push_back(p);
      speeds.push_back(8.0);
    }
  };
  const LoopResult r = run_loop(mpc, car, 8.0, path_fn, [](const Plant& c) { return c.y; });
  // Converges from 0.5 m and stays: the last 2 s within a few centimetres.
  EXPECT_LT(mean_abs_tail(r.ey, 40), 0.02);
  EXPECT_LT(std::abs(r.ey.back()), 0.02);
  double max_overshoot = 0.0;
  for (double e : r.ey) max_overshoot = std::max(max_overshoot, -e);
  EXPECT_LT(max_overshoot, 0.1);  // approaches from the left without swinging far through
  EXPECT_NEAR(r.speed.back(), 8.0, 0.3);
  EXPECT_EQ(mpc.diagnostics().failures, 0u);
  EXPECT_FALSE(mpc.fallen_back());
}

TEST(MpcClosedLoop, HoldsCircleAtSteadyState) {
  const double R = 15.0, v = 8.0, spacing = 0.5;
  MpcController mpc{MpcConfig{}};
  Plant car;
  car.x = R;
  car.yaw = std::numbers::pi / 2;  // counter-clockwise
  car.u = v;
  car.r = v / R;
  car.steer = car.steer_cmd = std::atan(1.53 / R);
  auto path_fn = [&](double x, double y, std::vector<PathPoint>& path,
                     std::vector<double>& speeds) {
    circle_window(R, spacing, v, x, y, path, speeds);
  };
  // + = left of the path = inside the circle.
  auto ey_fn = [&](const Plant& c) { return R - std::hypot(c.x, c.y); };
  const LoopResult r = run_loop(mpc, car, 10.0, path_fn, ey_fn);
  EXPECT_LT(mean_abs_tail(r.ey, 60), 0.05);
  double max_tail = 0.0;
  for (std::size_t i = r.ey.size() - 60; i < r.ey.size(); ++i)
    max_tail = std::max(max_tail, std::abs(r.ey[i]));
  EXPECT_LT(max_tail, 0.08);
  double mean_speed = 0.0;
  for (std::size_t i = r.speed.size() - 60; i < r.speed.size(); ++i) mean_speed += r.speed[i];
  EXPECT_NEAR(mean_speed / 60.0, v, 0.3);
  EXPECT_EQ(mpc.diagnostics().failures, 0u);
}

// From a standstill, with the launch on pure pursuit up to the engage speed
// (default) and with the MPC solving from the first step (engage 0).
TEST(MpcClosedLoop, TracksSpeedProfileFromStandstill) {
  for (const double engage : {MpcConfig{}.engage_speed_mps, 0.0}) {
    MpcConfig cfg;
    cfg.engage_speed_mps = engage;
    MpcController mpc{cfg};
    Plant car;
    // A profile as speed_profile() makes it: accelerate at 4 m/s^2 to 10 m/s,
    // brake at 4 m/s^2 to 5 m/s at x = 60 m, hold 5 m/s.
    auto profile = [](double x) {
      const double up = std::sqrt(1.0 + 2 * 4.0 * std::max(0.0, x));
      const double down = std::sqrt(25.0 + 2 * 4.0 * std::max(0.0, 60.0 - x));
      return std::min({10.0, up, down});
    };
    auto path_fn = [&](double x, double, std::vector<PathPoint>& path,
                       std::vector<double>& speeds) {
      path.clear();
      speeds.clear();
      for (int i = -4; i < 100; ++i) {
        PathPoint p;
        p.x_m = std::floor(x / 0.5) * 0.5 + 0.5 * i;
        path.push_back(p);
        speeds.push_back(profile(p.x_m));
      }
    };
    std::vector<double> xs;
    const LoopResult r = run_loop(mpc, car, 14.0, path_fn, [&](const Plant& c) {
      xs.push_back(c.x);
      return c.y;
    });
    // Once rolling, the speed stays close to the profile, accelerating and braking.
    double worst = 0.0;
    for (std::size_t i = 0; i < xs.size(); ++i)
      if (xs[i] > 5.0) worst = std::max(worst, std::abs(r.speed[i] - profile(xs[i])));
    EXPECT_LT(worst, 0.5) << engage;
    EXPECT_GT(xs.back(), 80.0) << engage;
    EXPECT_LT(mean_abs_tail(r.ey, 40), 0.02) << engage;
    const MpcDiagnostics& d = mpc.diagnostics();
    EXPECT_EQ(d.failures, 0u) << engage;
    EXPECT_EQ(d.fallback_steps, 0u) << engage;
    if (engage > 0.0) {
      EXPECT_GE(d.launch_steps, 1u);
      EXPECT_EQ(d.solves + d.launch_steps, r.speed.size());
    } else {
      EXPECT_EQ(d.launch_steps, 0u);
    }
  }
}

// An S as on stock autocross_c: straight, 8 m of a right arc (R = 10 m), at
// once 8 m of a left arc, straight, driven at 11 m/s (12 m/s^2 in each arc).
// The plant's steering is the car's (sim::VehicleParams): the command acts
// 20 ms late through a 50 ms first-order lag, held for the 50 ms control
// period. The steering the car gets has to be what the plan asked for at the
// same instant, or the car lags the plan through the change of direction.
struct SBendResult {
  double steer_rms_rad = 0.0;  // actual wheel angle - the current plan's, over the S
  double max_abs_ey_m = 0.0;   // over the S and 10 m after it
  double max_abs_epsi_rad = 0.0;
  int failed_solves = 0;  // iteration caps: the car drives on the shifted plan
};

SBendResult drive_s_bend(const MpcConfig& cfg) {
  const double ds = 0.25, v = 11.0;
  auto kappa_at = [](double s) { return s < 20.0 ? 0.0 : s < 28.0 ? -0.1 : s < 36.0 ? 0.1 : 0.0; };
  std::vector<PathPoint> path;
  std::vector<double> speeds;
  double px = 0.0, py = 0.0, th = 0.0;
  for (int i = 0; i <= 320; ++i) {
    PathPoint p;
    p.x_m = px, p.y_m = py;
    p.width_left_m = p.width_right_m = 1.5;
    path.push_back(p);
    speeds.push_back(v);
    const double k = kappa_at((i + 0.5) * ds);  // exact arc per step (chord)
    const double chord = ds * (k == 0.0 ? 1.0 : std::sin(0.5 * k * ds) / (0.5 * k * ds));
    px += chord * std::cos(th + 0.5 * k * ds);
    py += chord * std::sin(th + 0.5 * k * ds);
    th += k * ds;
  }
  // Signed lateral and heading error of the plant against the polyline.
  auto errors = [&](const Plant& c, double& s_out, double& ey, double& epsi) {
    double best = 1e9;
    for (std::size_t i = 0; i + 1 < path.size(); ++i) {
      const double dx = path[i + 1].x_m - path[i].x_m, dy = path[i + 1].y_m - path[i].y_m;
      const double l2 = dx * dx + dy * dy;
      const double a =
          std::clamp(((c.x - path[i].x_m) * dx + (c.y - path[i].y_m) * dy) / l2, 0.0, 1.0);
      const double ex = c.x - (path[i].x_m + a * dx), ey_ = c.y - (path[i].y_m + a * dy);
      const double d = std::hypot(ex, ey_);
      if (d < best) {
        best = d;
        s_out = (i + a) * ds;
        ey = (dx * ey_ - dy * ex) >= 0.0 ? d : -d;
        epsi = std::remainder(c.yaw - std::atan2(dy, dx), 2.0 * std::numbers::pi);
      }
    }
  };
  MpcController mpc{cfg};
  Plant car;
  car.steer_tau_s = 0.05;
  car.x = 5.0;
  car.u = v;
  const double dt_ctrl = 0.05, dt_phys = 0.001, delay_s = 0.02;
  const int sub = static_cast<int>(std::lround(dt_ctrl / dt_phys));
  const int delay_steps = static_cast<int>(std::lround(delay_s / dt_phys));
  SBendResult out;
  double sq = 0.0;
  int n = 0;
  ControlCommand applied;
  for (int i = 0; i < 80; ++i) {
    const ControlCommand cmd = mpc.control(car.estimate(i * dt_ctrl), path, speeds, dt_ctrl);
    const MpcStatus st = mpc.diagnostics().status;
    if (st != MpcStatus::Solved && st != MpcStatus::Acceptable) ++out.failed_solves;
    const std::vector<MpcPlanPoint>& plan = mpc.plan();
    for (int j = 0; j < sub; ++j) {
      if (j == delay_steps) applied = cmd;
      car.steer_cmd = applied.steer_rad;
      car.throttle = applied.throttle;
      car.brake = applied.brake;
      car.step(dt_phys);
      double s = 0.0, ey = 0.0, epsi = 0.0;
      errors(car, s, ey, epsi);
      if (s < 18.0 || s > 46.0) continue;
      // The plan this step made, at the same instant.
      const double t = (j + 1) * dt_phys;
      const std::size_t k = std::min(plan.size() - 2, static_cast<std::size_t>(t / dt_ctrl));
      const double f = (t - plan[k].t_s) / (plan[k + 1].t_s - plan[k].t_s);
      const double planned = plan[k].steer_rad + f * (plan[k + 1].steer_rad - plan[k].steer_rad);
      sq += (car.steer - planned) * (car.steer - planned);
      ++n;
      out.max_abs_ey_m = std::max(out.max_abs_ey_m, std::abs(ey));
      out.max_abs_epsi_rad = std::max(out.max_abs_epsi_rad, std::abs(epsi));
    }
  }
  EXPECT_GT(n, 1000);  // the car got through the S
  out.steer_rms_rad = std::sqrt(sq / std::max(1, n));
  return out;
}

TEST(MpcClosedLoop, SteersThroughAnSBendOnTimeDespiteTheActuatorsDelayAndLag) {
  // The default lead: the wheel angle within a few mrad of the plan, the car
  // within 0.15 m of the line (measured 2.2 mrad, 0.09 m, 0.10 rad).
  const SBendResult r = drive_s_bend(MpcConfig{});
  EXPECT_LT(r.steer_rms_rad, 0.005);
  EXPECT_LT(r.max_abs_ey_m, 0.15);
  EXPECT_LT(r.max_abs_epsi_rad, 0.12);
  EXPECT_EQ(r.failed_solves, 0);
  // A lead covering the steering lag alone (the old 50 ms): the wheel angle
  // trails the plan by the delay and the hold, and the car runs wide of the
  // second bend (measured 18 mrad, 0.54 m).
  MpcConfig lag_only;
  lag_only.steer_lead_s = 0.05;
  const SBendResult late = drive_s_bend(lag_only);
  EXPECT_GT(late.steer_rms_rad, 3.0 * r.steer_rms_rad);
  EXPECT_GT(late.max_abs_ey_m, 2.0 * r.max_abs_ey_m);
}

// ---- Failure policy ------------------------------------------------------

TEST(MpcFailurePolicy, ShiftedPlanThenPurePursuitThenEmergency) {
  MpcConfig cfg;
  cfg.reset_warm_start_after = 2;
  cfg.fallback_after = 4;
  cfg.emergency_after = 8;
  cfg.recover_after = 2;
  MpcController mpc(cfg);
  PurePursuit reference_pp(cfg.fallback);
  std::vector<PathPoint> path;
  std::vector<double> speeds;
  for (int i = 0; i < 120; ++i) {
    PathPoint p;
    p.x_m = 0.5 * i - 2.0;
    path.push_back(p);
    speeds.push_back(8.0);
  }
  VehicleStateEstimate st;
  st.y_m = 0.3;
  st.vx_mps = 8.0;
  auto advance = [&](double t) {
    st.stamp_s = t;
    st.x_m = 8.0 * t;
  };
  advance(0.0);
  mpc.control(st, path, speeds, 0.05);
  ASSERT_EQ(mpc.diagnostics().status, MpcStatus::Solved);
  const std::vector<MpcPlanPoint> good = mpc.plan();

  // One iteration cannot converge: every solve now fails at the cap.
  mpc.set_solver_caps(1, 1.0);
  for (int i = 1; i <= 10; ++i) {
    advance(0.05 * i);
    const ControlCommand cmd = mpc.control(st, path, speeds, 0.05);
    const MpcDiagnostics& d = mpc.diagnostics();
    EXPECT_EQ(d.status, MpcStatus::IterationCap) << i;
    EXPECT_EQ(d.consecutive_failures, i);
    EXPECT_EQ(d.failures, static_cast<std::uint64_t>(i));
    EXPECT_EQ(d.cap_hits, static_cast<std::uint64_t>(i));
    EXPECT_EQ(d.warm_resets, i >= 2 ? 1u : 0u);
    if (i < 4) {
      // Driving on the good plan, shifted by i steps.
      EXPECT_TRUE(d.used_shifted_plan) << i;
      EXPECT_FALSE(d.fallen_back) << i;
      EXPECT_EQ(mpc.plan_age_steps(), i);
      // The good plan's steering at steer_lead_s ahead, between its nodes.
      const double f = (0.05 * i + cfg.steer_lead_s) / 0.05;
      const int k = static_cast<int>(std::floor(f));
      const double expect =
          good[k].steer_rad + (f - k) * (good[k + 1].steer_rad - good[k].steer_rad);
      EXPECT_NEAR(cmd.steer_rad, expect, 1e-9) << i;
    } else {
      EXPECT_TRUE(d.fallen_back) << i;
      EXPECT_FALSE(d.used_shifted_plan) << i;
    }
    EXPECT_EQ(d.request_emergency, i >= 8) << i;
  }
  // Pure pursuit steers: the same angle a pure pursuit of the same config
  // gives (steering has no memory; the speed integrator does).
  {
    advance(0.55);
    const ControlCommand expect = reference_pp.control(st, path, speeds, 0.05);
    const ControlCommand got = mpc.control(st, path, speeds, 0.05);
    EXPECT_TRUE(mpc.fallen_back());
    EXPECT_NEAR(got.steer_rad, expect.steer_rad, 1e-12);
  }
  // Caps back: the MPC takes over after recover_after successes; the
  // emergency request stays latched until reset().
  mpc.set_solver_caps(cfg.max_iterations, cfg.max_cpu_time_s);
  for (int i = 12; i < 16; ++i) {
    advance(0.05 * i);
    mpc.control(st, path, speeds, 0.05);
  }
  EXPECT_FALSE(mpc.fallen_back());
  EXPECT_EQ(mpc.diagnostics().consecutive_failures, 0);
  EXPECT_TRUE(mpc.request_emergency());
  mpc.reset();
  EXPECT_FALSE(mpc.request_emergency());
  EXPECT_EQ(mpc.diagnostics().failures, 0u);
}

TEST(MpcFailurePolicy, FirstSolveFailingFallsBackAtOnce) {
  // No plan to shift yet: pure pursuit from the first failed step.
  MpcConfig cfg;
  cfg.max_iterations = 1;
  MpcController mpc(cfg);
  std::vector<PathPoint> path(50);
  std::vector<double> speeds(50, 5.0);
  for (int i = 0; i < 50; ++i) path[i].x_m = i;
  VehicleStateEstimate st;
  st.vx_mps = 5.0;
  mpc.control(st, path, speeds, 0.05);
  EXPECT_EQ(mpc.diagnostics().status, MpcStatus::IterationCap);
  EXPECT_TRUE(mpc.fallen_back());
  EXPECT_EQ(mpc.diagnostics().fallback_steps, 1u);
}

// A circle from a lateral offset at 8 m/s (path and speeds for path_fn).
void circle_path(double x, double y, std::vector<PathPoint>& path, std::vector<double>& speeds) {
  circle_window(15.0, 0.5, 8.0, x, y, path, speeds);
}

// The process' user CPU time: the clock of Ipopt's max_cpu_time
// (Ipopt::CpuTime, getrusage) [s].
double process_cpu_s() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return static_cast<double>(u.ru_utime.tv_sec) + 1e-6 * static_cast<double>(u.ru_utime.tv_usec);
}

// Burns this much of it in the test itself.
void burn_cpu(double seconds) {
  const double t0 = process_cpu_s();
  volatile double x = 0.0;
  while (process_cpu_s() - t0 < seconds)
    for (int i = 0; i < 100000; ++i) x = x + 1e-9;
}

// Drives controllers on the same inputs round the 15 m circle, from 0.3 m
// outside at 8 m/s, the car following the first one's commands: warm solves,
// a reset of all at step 25, at step 40 a push off the line with the
// iteration cap at 1 for the `capped` ones (one iteration cannot absorb it),
// lifted at step 42. check(i, commands) after every step.
// The car on the 15 m circle's tangent at (x, 0), heading north at 8 m/s.
Plant on_circle(double x) {
  Plant car;
  car.x = x;
  car.yaw = std::numbers::pi / 2;
  car.u = 8.0;
  return car;
}

void scripted_circle(const std::vector<MpcController*>& all,
                     const std::vector<MpcController*>& capped, int steps,
                     const std::function<void(int, const std::vector<ControlCommand>&)>& check) {
  Plant car = on_circle(15.3);
  std::vector<PathPoint> path;
  std::vector<double> speeds;
  std::vector<ControlCommand> cmds(all.size());
  const double dt = 0.05;
  for (int i = 0; i < steps; ++i) {
    if (i == 25)
      for (MpcController* m : all) m->reset();
    if (i == 40) {
      for (MpcController* m : capped) m->set_solver_caps(1, 1.0);
      car.x += 0.4;
    }
    if (i == 42)
      for (MpcController* m : capped)
        m->set_solver_caps(MpcConfig{}.max_iterations, MpcConfig{}.max_cpu_time_s);
    circle_path(car.x, car.y, path, speeds);
    const VehicleStateEstimate st = car.estimate(i * dt);
    for (std::size_t j = 0; j < all.size(); ++j) cmds[j] = all[j]->control(st, path, speeds, dt);
    check(i, cmds);
    car.steer_cmd = cmds[0].steer_rad;
    car.throttle = cmds[0].throttle;
    car.brake = cmds[0].brake;
    for (int j = 0; j < 50; ++j) car.step(0.001);
  }
}

// a and b ran the same iterations to the same status, and their commands and
// plans agree to rounding.
void expect_same_solves(int i, const MpcController& a, const MpcController& b,
                        const ControlCommand& ca, const ControlCommand& cb) {
  ASSERT_EQ(a.diagnostics().status, b.diagnostics().status) << "step " << i;
  ASSERT_EQ(a.diagnostics().iterations, b.diagnostics().iterations) << "step " << i;
  EXPECT_NEAR(ca.steer_rad, cb.steer_rad, 1e-9) << i;
  EXPECT_NEAR(ca.throttle, cb.throttle, 1e-9) << i;
  EXPECT_NEAR(ca.brake, cb.brake, 1e-9) << i;
  for (std::size_t k = 0; k < a.plan().size(); ++k) {
    EXPECT_NEAR(a.plan()[k].steer_rad, b.plan()[k].steer_rad, 1e-9) << i << " " << k;
    EXPECT_NEAR(a.plan()[k].ax_mps2, b.plan()[k].ax_mps2, 1e-9) << i << " " << k;
    EXPECT_NEAR(a.plan()[k].ey_m, b.plan()[k].ey_m, 1e-9) << i << " " << k;
  }
}

// Controllers of two configs, each at its own horizon (a, b) and at 20
// steps (a2, b2): two KKT patterns interleaved.
struct HorizonPairs {
  std::unique_ptr<MpcController> a, b, a2, b2;
  HorizonPairs(const MpcConfig& ca, const MpcConfig& cb) {
    MpcConfig sa = ca, sb = cb;
    sa.problem.horizon_steps = sb.problem.horizon_steps = 20;
    a = std::make_unique<MpcController>(ca);
    b = std::make_unique<MpcController>(cb);
    a2 = std::make_unique<MpcController>(sa);
    b2 = std::make_unique<MpcController>(sb);
  }
  // Through scripted_circle (warm solves, a reset, the long pair capped at
  // steps 40-41): the same statuses and iterations, plans to rounding.
  void expect_same_solves_on_circle() {
    scripted_circle({a.get(), b.get(), a2.get(), b2.get()}, {a.get(), b.get()}, 50,
                    [&](int i, const std::vector<ControlCommand>& c) {
                      expect_same_solves(i, *a, *b, c[0], c[1]);
                      expect_same_solves(i, *a2, *b2, c[2], c[3]);
                      if (i >= 40 && i < 42) {
                        EXPECT_EQ(a->diagnostics().status, MpcStatus::IterationCap) << i;
                      }
                    });
  }
};

TEST(MpcSolverReuse, SameSolutionsAsASolverBuiltPerSolve) {
  // The reused solver (ReOptimizeTNLP) against one built anew for every
  // solve, fed the same states and paths (scripted_circle: warm solves, a
  // reset (cold start, rebuilt), failed solves at an iteration cap (the next
  // one is rebuilt), recovery). Ipopt runs the same iterations either way, so
  // the plans agree to rounding.
  MpcConfig reuse_cfg;
  reuse_cfg.reuse_solver = true;
  MpcConfig fresh_cfg = reuse_cfg;
  fresh_cfg.reuse_solver = false;
  MpcController reused(reuse_cfg), fresh(fresh_cfg);
  int compared = 0;
  scripted_circle({&reused, &fresh}, {&reused, &fresh}, 60,
                  [&](int i, const std::vector<ControlCommand>& c) {
                    expect_same_solves(i, reused, fresh, c[0], c[1]);
                    const MpcStatus st = reused.diagnostics().status;
                    if (i < 40 || i >= 42)
                      EXPECT_TRUE(st == MpcStatus::Solved || st == MpcStatus::Acceptable) << i;
                    else
                      EXPECT_EQ(st, MpcStatus::IterationCap) << i;
                    ++compared;
                  });
  EXPECT_EQ(compared, 60);
  EXPECT_EQ(reused.diagnostics().failures, 2u);
  EXPECT_FALSE(reused.fallen_back());
}

TEST(MpcCachedAnalysis, SamePlansAsIpoptsMumpsInterfaceWithOneAnalysisPerPattern) {
  // MUMPS behind Ipopt's MA27 interface, its analysis kept per pattern
  // (ma27_on_mumps.h), against Ipopt's own MUMPS interface, which analyses
  // on every solve; two horizons (two patterns) interleaved, through
  // scripted_circle (warm solves, a reset, failed solves at an iteration cap
  // for the long horizon). The factorizations are the same, so the
  // iterations are, and the plans agree to rounding.
  MpcConfig cached_cfg;
  cached_cfg.cached_analysis = true;
  cached_cfg.kkt_blocks = false;  // MUMPS (the blocks: MpcKktBlocks below)
  MpcConfig plain_cfg = cached_cfg;
  plain_cfg.cached_analysis = false;
  HorizonPairs c(cached_cfg, plain_cfg);
  const Ma27OnMumpsStats before = ma27_on_mumps_stats();
  c.expect_same_solves_on_circle();
  const Ma27OnMumpsStats after = ma27_on_mumps_stats();
  // Two patterns: at most two analyses (none if an earlier test of this
  // thread analysed them), a factorization and a back-solve per Newton step
  // at least.
  EXPECT_LE(after.analyses - before.analyses, 2);
  const long steps =
      static_cast<long>(c.a->diagnostics().total_iterations + c.a2->diagnostics().total_iterations);
  EXPECT_GE(after.factorizations - before.factorizations, steps);
  EXPECT_GE(after.solves - before.solves, steps);  // (an inertia correction factorizes again)
}

TEST(MpcKktBlocks, SamePlansAsMumpsWithEveryFactorizationOnTheBlocks) {
  // The block-tridiagonal KKT solver (kkt_block_ldl.h) against MUMPS behind
  // the same MA27 interface, through scripted_circle (warm solves, a reset,
  // failed solves at an iteration cap), two horizons interleaved: the same
  // inertia every time, so Ipopt takes the same iterations, and solutions to
  // rounding, so the plans agree.
  MpcConfig blocks_cfg;
  blocks_cfg.kkt_blocks = true;
  MpcConfig mumps_cfg = blocks_cfg;
  mumps_cfg.kkt_blocks = false;
  HorizonPairs c(blocks_cfg, mumps_cfg);
  c.expect_same_solves_on_circle();
  // Each controller on its own: the blocks' factorizations are all on the
  // block solver, MUMPS' none.
  auto count = [](MpcController& m) {
    const Ma27OnMumpsStats a = ma27_on_mumps_stats();
    const Plant car = on_circle(15.4);
    std::vector<PathPoint> path;
    std::vector<double> speeds;
    circle_path(car.x, car.y, path, speeds);
    m.control(car.estimate(10.0), path, speeds, 0.05);
    const Ma27OnMumpsStats b = ma27_on_mumps_stats();
    return std::pair<long, long>{b.factorizations - a.factorizations,
                                 b.block_factorizations - a.block_factorizations};
  };
  const auto [fb, fb_blocks] = count(*c.a);
  EXPECT_GT(fb, 0);
  EXPECT_EQ(fb_blocks, fb);
  const auto [fm, fm_blocks] = count(*c.b);
  EXPECT_GT(fm, 0);
  EXPECT_EQ(fm_blocks, 0);
}

TEST(IpoptClock, ReplacesIpoptsAndKeepsTheProcessCpuTime) {
  // The dynamic linker binds Ipopt's clock to ipopt_clock.cpp's, in this
  // binary as in shark's (both link autonomy the same way).
  EXPECT_TRUE(ipopt_clock_interposed());
  const MpcController mpc{MpcConfig{}};
  EXPECT_TRUE(mpc.cheap_ipopt_clock());
  // It is the process' user CPU time to within the re-read interval (1 ms)
  // and the kernel's tick (process_cpu_s is getrusage, like Ipopt's own),
  // and it never goes back, asked in a tight loop.
  const double c0 = Ipopt::CpuTime(), p0 = process_cpu_s();
  double last = c0;
  bool monotone = true;
  while (process_cpu_s() - p0 < 0.2) {
    const double c = Ipopt::CpuTime();
    monotone = monotone && c >= last;
    last = c;
  }
  const double c1 = Ipopt::CpuTime(), p1 = process_cpu_s();
  EXPECT_TRUE(monotone);
  EXPECT_NEAR(c0, p0, 0.02);
  EXPECT_NEAR(c1, p1, 0.02);
  EXPECT_NEAR(c1 - c0, p1 - p0, 0.02);
  EXPECT_GE(Ipopt::SysTime(), 0.0);
}

TEST(MpcSolverReuse, CpuTimeCapCountsFromEachSolve) {
  // Ipopt 3.11 counts max_cpu_time from when its algorithm was built; a
  // reused solver has to move the cap on, or every solve once the process has
  // spent the cap since the first one would stop at the time cap.
  MpcConfig cfg;
  cfg.max_cpu_time_s = 0.1;
  MpcController mpc(cfg);
  Plant car;
  car.x = 15.0;
  car.yaw = std::numbers::pi / 2;
  car.u = 8.0;
  std::vector<PathPoint> path;
  std::vector<double> speeds;
  for (int i = 0; i < 6; ++i) {
    if (i == 2) burn_cpu(0.15);  // more than the cap since the first solve
    circle_path(car.x, car.y, path, speeds);
    const ControlCommand cmd = mpc.control(car.estimate(i * 0.05), path, speeds, 0.05);
    EXPECT_TRUE(mpc.diagnostics().status == MpcStatus::Solved ||
                mpc.diagnostics().status == MpcStatus::Acceptable)
        << i << ": " << to_string(mpc.diagnostics().status);
    car.steer_cmd = cmd.steer_rad;
    car.throttle = cmd.throttle;
    car.brake = cmd.brake;
    for (int j = 0; j < 50; ++j) car.step(0.001);
  }
  EXPECT_EQ(mpc.diagnostics().cap_hits, 0u);
  // The cap itself still works on a reused solver. Ipopt reads the process'
  // user CPU time (getrusage), which the kernel may advance in steps of a
  // tick: a warm solve of ~1 ms can finish before it moves at all, and then
  // no cap can be seen. So the car is pushed off the line (a solve of several
  // iterations) until a reused solve stops at the cap; a solve that does not
  // stop leaves the solver reusable for the next try.
  mpc.set_solver_caps(cfg.max_iterations, 1e-9);
  bool capped = false;
  for (int k = 0; k < 20 && !capped; ++k) {
    car.x += 0.2;
    circle_path(car.x, car.y, path, speeds);
    mpc.control(car.estimate(0.3 + 0.05 * k), path, speeds, 0.05);
    capped = mpc.diagnostics().status == MpcStatus::TimeCap;
    if (!capped) {
      ASSERT_TRUE(mpc.diagnostics().status == MpcStatus::Solved ||
                  mpc.diagnostics().status == MpcStatus::Acceptable)
          << k << ": " << to_string(mpc.diagnostics().status);
    }
  }
  EXPECT_TRUE(capped);
}

TEST(MpcController, BadInputBrakes) {
  MpcController mpc{MpcConfig{}};
  VehicleStateEstimate st;
  const ControlCommand c = mpc.control(st, {}, {}, 0.05);
  EXPECT_EQ(c.brake, 1.0);
  EXPECT_EQ(mpc.diagnostics().status, MpcStatus::BadInput);
  std::vector<PathPoint> path(10);
  for (int i = 0; i < 10; ++i) path[i].x_m = i;
  st.x_m = NAN;
  EXPECT_EQ(mpc.control(st, path, std::vector<double>(10, 3.0), 0.05).brake, 1.0);
}

TEST(MpcController, RejectsBadConfig) {
  MpcConfig c;
  c.problem.horizon_steps = 1;
  EXPECT_THROW(MpcController{c}, std::invalid_argument);
  c = MpcConfig{};
  c.problem.model.cg_to_rear_m = 2.0;
  EXPECT_THROW(MpcController{c}, std::invalid_argument);
  c = MpcConfig{};
  c.emergency_after = 2;
  EXPECT_THROW(MpcController{c}, std::invalid_argument);
}

TEST(MpcController, PedalMapInvertsForceBalance) {
  const MpcVehicleModel m;
  double th, br;
  accel_to_pedals(m, 2.0, 10.0, th, br);
  const double q = 0.5 * m.air_density_kgpm3 * 100.0;
  const double force = m.mass_kg * 2.0 + q * m.drag_area_m2 +
                       m.rolling_resistance * (m.mass_kg * 9.81 + q * m.downforce_area_m2);
  EXPECT_NEAR(th * m.max_drive_force_n, force, 1e-9);
  EXPECT_EQ(br, 0.0);
  accel_to_pedals(m, -6.0, 10.0, th, br);
  EXPECT_EQ(th, 0.0);
  EXPECT_GT(br, 0.0);
  EXPECT_LT(br, 1.0);
  // The extra force (cornering resistance) adds to the balance.
  double th2, br2;
  accel_to_pedals(m, 2.0, 10.0, th2, br2, 150.0);
  EXPECT_NEAR(th2 * m.max_drive_force_n, force + 150.0, 1e-9);
}

// Cornering resistance F_yf sin delta - M V r: zero straight ahead, the same
// for a left and a mirrored right turn, and in a steady corner (R = 15 m at
// 10.5 m/s, the test field) a few tenths of m/s^2 as the sim's body
// dynamics have it.
TEST(MpcController, CorneringResistanceOfASteadyTurn) {
  const MpcVehicleModel m;
  EXPECT_NEAR(cornering_resistance_n(m, 10.0, 0.0, 0.0, 0.0), 0.0, 1e-12);
  // Steady left turn: r = U / R, a small sideslip, the steer the front
  // needs (kinematic + a little understeer).
  const double u = 10.5, r = u / 15.0, v = 0.2, delta = 0.12;
  const double left = cornering_resistance_n(m, u, v, r, delta);
  const double right = cornering_resistance_n(m, u, -v, -r, -delta);
  EXPECT_NEAR(left, right, 1e-9);
  double fyf = 0.0, fyr = 0.0;
  const double ueff = std::sqrt(u * u + m.slip_speed_floor_mps * m.slip_speed_floor_mps);
  mpc::axle_forces(m, u, ueff, v, r, std::cos(delta), std::sin(delta), fyf, fyr);
  EXPECT_GT(fyf, 0.0);  // a left turn: the front pushes left
  EXPECT_NEAR(left, fyf * std::sin(delta) - m.mass_kg * v * r, 1e-9);
  EXPECT_GT(left / m.mass_kg, 0.05);
  EXPECT_LT(left / m.mass_kg, 1.0);
}

}  // namespace
}  // namespace shark::autonomy
