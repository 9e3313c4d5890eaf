// The EKF of eq. 1-9: quantiles, Jacobians against finite differences, the
// Joseph update against the closed-form Kalman filter, gating, NaN refusal,
// and statistical consistency (NEES) on data drawn from the filter's own model.
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <cmath>
#include <numbers>

#include "autonomy/localization/ekf.h"
#include "common/rng.h"

using namespace shark::autonomy;
using State = Ekf::State;
using Cov = Ekf::Cov;

namespace {

double wrap(double a) {
  a = std::remainder(a, 2.0 * std::numbers::pi);
  return a;
}

State make_state(double x, double y, double th, double vx, double vy, double r) {
  State s;
  s << x, y, th, vx, vy, r;
  return s;
}

bool is_psd(const Cov& P) {
  Eigen::SelfAdjointEigenSolver<Cov> es(P);
  return es.eigenvalues().minCoeff() >= -1e-12 * std::max(1.0, P.norm());
}

}  // namespace

TEST(Quantiles, NormalQuantileMatchesTablesAndRoundTripsThroughErfc) {
  EXPECT_NEAR(normal_quantile(0.5), 0.0, 1e-15);
  EXPECT_NEAR(normal_quantile(0.975), 1.959963984540054, 1e-12);
  EXPECT_NEAR(normal_quantile(0.999), 3.090232306167814, 1e-12);
  EXPECT_NEAR(normal_quantile(0.01), -2.326347874040841, 1e-12);
  EXPECT_NEAR(normal_quantile(1e-10), -6.361340902404056, 1e-9);
  for (double p :
       {1e-12, 1e-6, 0.001, 0.02, 0.02425, 0.1, 0.3, 0.6, 0.9, 0.97575, 0.99, 0.999999}) {
    const double x = normal_quantile(p);
    const double back = 0.5 * std::erfc(-x / std::numbers::sqrt2);
    EXPECT_NEAR(back / p, 1.0, 1e-12) << p;
  }
  EXPECT_THROW(normal_quantile(0.0), std::invalid_argument);
  EXPECT_THROW(normal_quantile(1.0), std::invalid_argument);
}

TEST(Quantiles, ChiSquareQuantileMatchesTables) {
  // Tables (e.g. NIST/SEMATECH e-Handbook 1.3.6.7.4).
  const double q95[] = {3.841, 5.991, 7.815, 9.488, 11.070, 12.592};
  const double q999[] = {10.828, 13.816, 16.266, 18.467, 20.515, 22.458};
  for (int k = 1; k <= 6; ++k) {
    const double tol = k <= 2 ? 1e-3 : 0.006;  // exact for 1-2 dof, Wilson-Hilferty above
    EXPECT_NEAR(chi2_quantile(k, 0.95) / q95[k - 1], 1.0, tol) << k;
    EXPECT_NEAR(chi2_quantile(k, 0.999) / q999[k - 1], 1.0, k <= 2 ? 1e-3 : 0.02) << k;
  }
  // Many dof (the NEES band): 100 dof, 2.5 % and 97.5 %: 74.222 and 129.561.
  EXPECT_NEAR(chi2_quantile(100, 0.025), 74.222, 0.05);
  EXPECT_NEAR(chi2_quantile(100, 0.975), 129.561, 0.05);
  EXPECT_THROW(chi2_quantile(0, 0.5), std::invalid_argument);
  EXPECT_THROW(chi2_quantile(2, 1.5), std::invalid_argument);
}

TEST(EkfModel, ContinuousJacobianMatchesFiniteDifferences) {
  const State x = make_state(3.0, -2.0, 0.7, 7.5, 0.4, 0.55);
  const double ax = 0.3, ay = 4.1;
  const Cov A = Ekf::jacobian(x);
  for (int j = 0; j < 6; ++j) {
    const double h = 1e-6;
    State xp = x, xm = x;
    xp(j) += h;
    xm(j) -= h;
    const State col = (Ekf::derivative(xp, ax, ay) - Ekf::derivative(xm, ax, ay)) / (2 * h);
    for (int i = 0; i < 6; ++i) EXPECT_NEAR(A(i, j), col(i), 1e-7) << i << "," << j;
  }
}

TEST(EkfModel, DiscreteCovariancePropagationUsesTheStepJacobian) {
  // With no process noise, P1 = F P0 F^T. Compare F (seen through P1 with
  // P0 = I) with the finite-difference Jacobian of the discrete step: they
  // agree to O(h^2); a wrong entry would show at O(h).
  EkfConfig cfg;
  cfg.accel_noise_mps2 = 0.0;
  cfg.yaw_accel_noise_radps2 = 0.0;
  const double h = 0.01, ax = 0.3, ay = 4.1;
  const State x = make_state(3.0, -2.0, 0.7, 7.5, 0.4, 0.55);
  Eigen::Matrix<double, 6, 6> J;
  for (int j = 0; j < 6; ++j) {
    const double e = 1e-6;
    State xp = x, xm = x;
    xp(j) += e;
    xm(j) -= e;
    Ekf a(cfg), b(cfg);
    a.initialize(0.0, xp, Cov::Identity());
    b.initialize(0.0, xm, Cov::Identity());
    a.predict(h, ax, ay);
    b.predict(h, ax, ay);
    State d = a.state() - b.state();
    d(Ekf::THETA) = wrap(d(Ekf::THETA));
    J.col(j) = d / (2 * e);
  }
  Ekf f(cfg);
  f.initialize(0.0, x, Cov::Identity());
  f.predict(h, ax, ay);
  const Cov expected = J * J.transpose();
  const double scale = (Ekf::jacobian(x) * h).squaredNorm() + h * h * 10.0;
  EXPECT_LT((f.covariance() - expected).norm(), scale) << f.covariance() << "\n\n" << expected;
  // And the discrete step's Jacobian is I + A h to first order.
  EXPECT_LT((J - (Cov::Identity() + Ekf::jacobian(x) * h)).norm(), 5.0 * scale);
}

TEST(EkfModel, DeadReckoningOnTheCircleFollowsTheTruth) {
  // Exact specific force of a circle of radius 15 m at 8 m/s: (0, v^2/R).
  const double R = 15.0, v = 8.0, w = v / R;
  EkfConfig cfg;
  Ekf ekf(cfg);
  ekf.initialize(0.0, make_state(0, 0, 0, v, 0, w), Cov::Identity() * 1e-6);
  const double dt = 0.005;
  for (int i = 1; i <= 400; ++i) ekf.predict(i * dt, 0.0, v * v / R);
  const double t = 2.0;
  EXPECT_NEAR(ekf.state()(Ekf::X), R * std::sin(w * t), 1e-4);
  EXPECT_NEAR(ekf.state()(Ekf::Y), R * (1.0 - std::cos(w * t)), 1e-4);
  EXPECT_NEAR(ekf.state()(Ekf::THETA), w * t, 1e-9);
  EXPECT_NEAR(ekf.state()(Ekf::VX), v, 1e-6);
  EXPECT_NEAR(ekf.state()(Ekf::VY), 0.0, 1e-6);
  // A long gap is split into steps of max_predict_dt_s: same result within the
  // discretisation error.
  Ekf one(cfg);
  one.initialize(0.0, make_state(0, 0, 0, v, 0, w), Cov::Identity() * 1e-6);
  one.predict(2.0, 0.0, v * v / R);
  EXPECT_NEAR(one.state()(Ekf::X), R * std::sin(w * t), 0.02);
  EXPECT_NEAR(one.state()(Ekf::Y), R * (1.0 - std::cos(w * t)), 0.02);
}

TEST(EkfMeasurement, WorldVelocityJacobianMatchesFiniteDifferences) {
  const State x = make_state(1.0, 2.0, -2.4, 6.0, -0.7, 0.3);
  const auto H = Ekf::world_velocity_jacobian(x);
  for (int j = 0; j < 6; ++j) {
    const double e = 1e-6;
    State xp = x, xm = x;
    xp(j) += e;
    xm(j) -= e;
    const Eigen::Vector2d col = (Ekf::world_velocity(xp) - Ekf::world_velocity(xm)) / (2 * e);
    EXPECT_NEAR(H(0, j), col(0), 1e-8);
    EXPECT_NEAR(H(1, j), col(1), 1e-8);
  }
  const Eigen::Vector2d v = Ekf::world_velocity(x);
  EXPECT_NEAR(v.norm(), std::hypot(6.0, 0.7), 1e-12);
}

TEST(EkfUpdate, ScalarStaticStateMatchesTheClosedFormKalmanFilter) {
  EkfConfig cfg;
  cfg.gate_probability = 1.0;
  Ekf ekf(cfg);
  const double p0 = 0.25, r = 0.04;
  Cov P0 = Cov::Identity() * 0.01;
  P0(Ekf::X, Ekf::X) = p0;
  P0(Ekf::Y, Ekf::Y) = p0;
  ekf.initialize(0.0, State::Zero(), P0);
  shark::Rng rng(7);
  double x = 0.0, p = p0;
  for (int n = 0; n < 20; ++n) {
    const double z = 1.0 + 0.2 * rng.normal();
    const double K = p / (p + r);
    x += K * (z - x);
    p = (1.0 - K) * p;
    ASSERT_EQ(ekf.update_position({z, 0.0}, Eigen::Matrix2d::Identity() * r),
              UpdateStatus::Accepted);
    EXPECT_NEAR(ekf.state()(Ekf::X), x, 1e-12);
    EXPECT_NEAR(ekf.covariance()(Ekf::X, Ekf::X), p, 1e-14);
    EXPECT_NEAR(ekf.covariance()(Ekf::X, Ekf::X), 1.0 / (1.0 / p0 + (n + 1) / r), 1e-14);
  }
  // The other states are untouched (no correlation).
  EXPECT_DOUBLE_EQ(ekf.state()(Ekf::THETA), 0.0);
  EXPECT_DOUBLE_EQ(ekf.covariance()(Ekf::VX, Ekf::VX), 0.01);
}

TEST(EkfUpdate, JosephFormKeepsCovarianceSymmetricPositiveSemidefinite) {
  EkfConfig cfg;
  cfg.gate_probability = 1.0;
  Ekf ekf(cfg);
  ekf.initialize(0.0, make_state(0, 0, 0.1, 5, 0, 0.2), Cov::Identity() * 100.0);
  shark::Rng rng(3);
  for (int i = 1; i <= 2000; ++i) {
    ekf.predict(i * 0.01, rng.normal(), rng.normal());
    // Very precise measurements against a large prior: the naive (I-KH)P
    // form loses symmetry and definiteness here.
    const double r = i % 2 ? 1e-12 : 1e-4;
    ekf.update_position({rng.normal(), rng.normal()}, Eigen::Matrix2d::Identity() * r);
    ekf.update_heading(rng.normal(), r);
    ekf.update_world_velocity({5.0 + rng.normal(), rng.normal()}, Eigen::Matrix2d::Identity() * r);
    ekf.update_yaw_rate(rng.normal(), r);
    const Cov& P = ekf.covariance();
    ASSERT_TRUE(P.isApprox(P.transpose(), 0.0)) << i;
    ASSERT_TRUE(is_psd(P)) << i << "\n" << P;
  }
}

TEST(EkfUpdate, GateRejectsAFiveMetreJumpAndAcceptsNormalFixes) {
  EkfConfig cfg;  // gate 0.999
  Ekf ekf(cfg);
  Cov P0 = Cov::Identity() * 1e-4;
  P0(Ekf::X, Ekf::X) = P0(Ekf::Y, Ekf::Y) = 0.02 * 0.02;
  ekf.initialize(0.0, make_state(10, 5, 0, 0, 0, 0), P0);
  const Eigen::Matrix2d R = Eigen::Matrix2d::Identity() * 0.02 * 0.02;  // RTK
  shark::Rng rng(11);
  int accepted = 0;
  for (int i = 0; i < 200; ++i) {
    const Eigen::Vector2d z(10 + 0.02 * rng.normal(), 5 + 0.02 * rng.normal());
    if (ekf.update_position(z, R) == UpdateStatus::Accepted) ++accepted;
  }
  EXPECT_GE(accepted, 198);  // 0.1 % false rejections expected
  const State before = ekf.state();
  const Cov Pb = ekf.covariance();
  EXPECT_EQ(ekf.update_position({15.0, 5.0}, R), UpdateStatus::RejectedGate);
  EXPECT_GT(ekf.last_nis(), ekf.gate_threshold(2));
  EXPECT_EQ(ekf.state(), before);
  EXPECT_EQ(ekf.covariance(), Pb);
  // Just inside and just outside the gate along x.
  const double sx = std::sqrt(ekf.covariance()(0, 0) + R(0, 0));
  const double g = std::sqrt(ekf.gate_threshold(2));
  EXPECT_EQ(ekf.update_position({before(0) + 1.01 * g * sx, before(1)}, R),
            UpdateStatus::RejectedGate);
  EXPECT_EQ(ekf.update_position({before(0) + 0.99 * g * sx, before(1)}, R), UpdateStatus::Accepted);
}

TEST(EkfUpdate, NanInputsAreRefusedWithoutChange) {
  Ekf ekf;
  ekf.initialize(0.0, make_state(1, 2, 0.3, 4, 0, 0.1), Cov::Identity() * 0.1);
  const State x = ekf.state();
  const Cov P = ekf.covariance();
  const double nan = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(ekf.update_position({nan, 2.0}, Eigen::Matrix2d::Identity()),
            UpdateStatus::RejectedNaN);
  EXPECT_EQ(ekf.update_position({1.0, 2.0}, Eigen::Matrix2d::Identity() * nan),
            UpdateStatus::RejectedNaN);
  EXPECT_EQ(ekf.update_heading(nan, 0.01), UpdateStatus::RejectedNaN);
  EXPECT_EQ(ekf.update_yaw_rate(0.1, nan), UpdateStatus::RejectedNaN);
  EXPECT_EQ(ekf.update_body_velocity({4.0, std::numeric_limits<double>::infinity()},
                                     Eigen::Matrix2d::Identity()),
            UpdateStatus::RejectedNaN);
  // A covariance that makes S indefinite is refused as well.
  EXPECT_EQ(ekf.update_yaw_rate(0.1, -10.0), UpdateStatus::RejectedNaN);
  EXPECT_EQ(ekf.state(), x);
  EXPECT_EQ(ekf.covariance(), P);
  // NaN specific force: the prediction falls back to zero force, stays finite.
  ekf.predict(0.1, nan, nan);
  EXPECT_TRUE(ekf.state().allFinite());
}

TEST(EkfUpdate, HeadingInnovationIsWrapped) {
  EkfConfig cfg;
  Ekf ekf(cfg);
  Cov P0 = Cov::Identity() * 0.01;
  ekf.initialize(0.0, make_state(0, 0, -std::numbers::pi + 0.01, 0, 0, 0), P0);
  ASSERT_EQ(ekf.update_heading(std::numbers::pi - 0.01, 0.01), UpdateStatus::Accepted);
  // Halfway between the two (equal variances), across the +-pi seam.
  EXPECT_NEAR(std::abs(ekf.state()(Ekf::THETA)), std::numbers::pi, 1e-9);
  EXPECT_LT(ekf.last_nis(), 0.1);
}

// NEES on data drawn from the filter's own stochastic model (Bar-Shalom, Li,
// Kirubarajan, "Estimation with Applications to Tracking and Navigation",
// §5.4): truth integrated finely with white acceleration noise of the
// configured densities, every measurement with its stated noise. For K
// samples of the 6-dof NEES, K * mean ~ chi2(6 K) when the samples are
// independent; we take N runs with one sample per second (the estimation
// error decorrelates well within a second at these update rates) and test the
// two-sided 95 % band of the mean, plus the per-time N-run means.
TEST(EkfConsistency, NeesOfTheFullStateIsInTheChiSquareBand) {
  EkfConfig cfg;
  cfg.accel_noise_mps2 = 0.1;
  cfg.yaw_accel_noise_radps2 = 0.05;
  cfg.gate_probability = 1.0;  // no gate: a gate would truncate the statistic
  const double sig_pos = 0.05, sig_head = 0.01, sig_gyro = 0.005, sig_vel = 0.05;
  const int runs = 40, seconds = 20, imu_hz = 100, sub = 10;
  const double dt = 1.0 / imu_hz, h = dt / sub;
  const double ax_cmd = 0.0, ay_cmd = 64.0 / 15.0;  // the circle's specific force
  shark::Rng rng(20240611);
  double sum = 0.0;
  int samples = 0;
  std::vector<double> per_time(seconds, 0.0);
  double comp[6] = {};
  for (int run = 0; run < runs; ++run) {
    State truth = make_state(0, 0, 0, 8.0, 0, 8.0 / 15.0);
    Cov P0 = Cov::Zero();
    const double s0[6] = {0.1, 0.1, 0.02, 0.1, 0.1, 0.01};
    State x0 = truth;
    for (int i = 0; i < 6; ++i) {
      P0(i, i) = s0[i] * s0[i];
      x0(i) += s0[i] * rng.normal();
    }
    Ekf ekf(cfg);
    ekf.initialize(0.0, x0, P0);
    for (int k = 1; k <= seconds * imu_hz; ++k) {
      for (int j = 0; j < sub; ++j) {
        truth += h * Ekf::derivative(truth, ax_cmd, ay_cmd);
        truth(Ekf::VX) += cfg.accel_noise_mps2 * std::sqrt(h) * rng.normal();
        truth(Ekf::VY) += cfg.accel_noise_mps2 * std::sqrt(h) * rng.normal();
        truth(Ekf::R) += cfg.yaw_accel_noise_radps2 * std::sqrt(h) * rng.normal();
      }
      const double t = k * dt;
      ekf.predict(t, ax_cmd, ay_cmd);
      ekf.update_yaw_rate(truth(Ekf::R) + sig_gyro * rng.normal(), sig_gyro * sig_gyro);
      if (k % 2 == 0)
        ekf.update_body_velocity(
            {truth(Ekf::VX) + sig_vel * rng.normal(), truth(Ekf::VY) + sig_vel * rng.normal()},
            Eigen::Matrix2d::Identity() * sig_vel * sig_vel);
      if (k % 10 == 0) {
        ekf.update_position(
            {truth(Ekf::X) + sig_pos * rng.normal(), truth(Ekf::Y) + sig_pos * rng.normal()},
            Eigen::Matrix2d::Identity() * sig_pos * sig_pos);
        ekf.update_heading(truth(Ekf::THETA) + sig_head * rng.normal(), sig_head * sig_head);
      }
      if (k % imu_hz == 0) {
        State e = truth - ekf.state();
        e(Ekf::THETA) = wrap(e(Ekf::THETA));
        const double nees = e.dot(ekf.covariance().inverse() * e);
        sum += nees;
        for (int c = 0; c < 6; ++c) comp[c] += e(c) * e(c) / ekf.covariance()(c, c);
        per_time[k / imu_hz - 1] += nees / runs;
        ++samples;
      }
    }
  }
  const double mean = sum / samples;
  const int dof = 6 * samples;
  const double lo = chi2_quantile(dof, 0.025) / samples;
  const double hi = chi2_quantile(dof, 0.975) / samples;
  std::printf("per-component mean e_i^2 / P_ii:");
  for (int c = 0; c < 6; ++c) std::printf(" %.3f", comp[c] / samples);
  std::printf("\n");
  std::printf("NEES mean %.3f over %d samples, 95%% band [%.3f, %.3f]\n", mean, samples, lo, hi);
  EXPECT_GT(mean, lo);
  EXPECT_LT(mean, hi);
  // Per time step: the N-run mean in its own band at (nearly) every time.
  const double lo_t = chi2_quantile(6 * runs, 0.025) / runs;
  const double hi_t = chi2_quantile(6 * runs, 0.975) / runs;
  int inside = 0;
  for (double m : per_time) inside += (m > lo_t && m < hi_t) ? 1 : 0;
  // Binomial(20, 0.95): fewer than 16 inside has probability ~0.3 %.
  EXPECT_GE(inside, 16) << "per-time band [" << lo_t << ", " << hi_t << "]";
}

TEST(EkfConfigCheck, BadConfigThrows) {
  EkfConfig c;
  c.gate_probability = 0.0;
  EXPECT_THROW(Ekf{c}, std::invalid_argument);
  c = {};
  c.max_predict_dt_s = 0.0;
  EXPECT_THROW(Ekf{c}, std::invalid_argument);
  c = {};
  c.accel_noise_mps2 = -1.0;
  EXPECT_THROW(Ekf{c}, std::invalid_argument);
}
