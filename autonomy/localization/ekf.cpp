#include "autonomy/localization/ekf.h"

#include <Eigen/Cholesky>
#include <Eigen/LU>
#include <cmath>
#include <limits>
#include <numbers>
#include <stdexcept>
#include <string>

namespace shark::autonomy {

namespace {

double wrap_angle(double a) {
  // (-pi, pi]
  a = std::remainder(a, 2.0 * std::numbers::pi);
  return a <= -std::numbers::pi ? a + 2.0 * std::numbers::pi : a;
}

template <typename Derived>
bool all_finite(const Eigen::MatrixBase<Derived>& m) {
  for (Eigen::Index i = 0; i < m.size(); ++i)
    if (!std::isfinite(m.derived().data()[i])) return false;
  return true;
}

}  // namespace

double normal_quantile(double p) {
  if (!(p > 0.0 && p < 1.0))
    throw std::invalid_argument("normal_quantile: p must be in (0, 1), got " + std::to_string(p));
  // P. J. Acklam, "An algorithm for computing the inverse normal cumulative
  // distribution function" (2003): rational approximations in a central and
  // two tail regions, relative error < 1.15e-9.
  static constexpr double a[] = {-3.969683028665376e+01, 2.209460984245205e+02,
                                 -2.759285104469687e+02, 1.383577518672690e+02,
                                 -3.066479806614716e+01, 2.506628277459239e+00};
  static constexpr double b[] = {-5.447609879822406e+01, 1.615858368580409e+02,
                                 -1.556989798598866e+02, 6.680131188771972e+01,
                                 -1.328068155288572e+01};
  static constexpr double c[] = {-7.784894002430293e-03, -3.223964580411365e-01,
                                 -2.400758277161838e+00, -2.549732539343734e+00,
                                 4.374664141464968e+00,  2.938163982698783e+00};
  static constexpr double d[] = {7.784695709041462e-03, 3.224671290700398e-01,
                                 2.445134137142996e+00, 3.754408661907416e+00};
  constexpr double p_low = 0.02425;
  double x;
  if (p < p_low) {
    const double q = std::sqrt(-2.0 * std::log(p));
    x = (((((c[0] * q + c[1]) * q + c[2]) * q + c[3]) * q + c[4]) * q + c[5]) /
        ((((d[0] * q + d[1]) * q + d[2]) * q + d[3]) * q + 1.0);
  } else if (p <= 1.0 - p_low) {
    const double q = p - 0.5;
    const double r = q * q;
    x = (((((a[0] * r + a[1]) * r + a[2]) * r + a[3]) * r + a[4]) * r + a[5]) * q /
        (((((b[0] * r + b[1]) * r + b[2]) * r + b[3]) * r + b[4]) * r + 1.0);
  } else {
    const double q = std::sqrt(-2.0 * std::log1p(-p));
    x = -(((((c[0] * q + c[1]) * q + c[2]) * q + c[3]) * q + c[4]) * q + c[5]) /
        ((((d[0] * q + d[1]) * q + d[2]) * q + d[3]) * q + 1.0);
  }
  // One Halley step on Phi(x) - p (Acklam's suggested refinement), with the
  // CDF from erfc.
  const double e = 0.5 * std::erfc(-x / std::numbers::sqrt2) - p;
  const double u = e * std::sqrt(2.0 * std::numbers::pi) * std::exp(0.5 * x * x);
  return x - u / (1.0 + 0.5 * x * u);
}

double chi2_quantile(int dof, double p) {
  if (dof < 1) throw std::invalid_argument("chi2_quantile: dof must be >= 1");
  if (!(p > 0.0 && p < 1.0))
    throw std::invalid_argument("chi2_quantile: p must be in (0, 1), got " + std::to_string(p));
  if (dof == 1) {
    const double z = normal_quantile(0.5 + 0.5 * p);
    return z * z;
  }
  if (dof == 2) return -2.0 * std::log1p(-p);
  // Wilson & Hilferty (1931): (X/k)^(1/3) is close to normal with mean
  // 1 - 2/(9k) and variance 2/(9k).
  const double k = dof;
  const double s = 2.0 / (9.0 * k);
  const double w = 1.0 - s + normal_quantile(p) * std::sqrt(s);
  return k * w * w * w;
}

Ekf::Ekf(const EkfConfig& cfg) : cfg_(cfg) {
  if (!(cfg.accel_noise_mps2 >= 0.0) || !std::isfinite(cfg.accel_noise_mps2))
    throw std::invalid_argument("ekf: accel_noise_mps2 must be finite and >= 0");
  if (!(cfg.yaw_accel_noise_radps2 >= 0.0) || !std::isfinite(cfg.yaw_accel_noise_radps2))
    throw std::invalid_argument("ekf: yaw_accel_noise_radps2 must be finite and >= 0");
  if (!(cfg.gate_probability > 0.0 && cfg.gate_probability <= 1.0))
    throw std::invalid_argument("ekf: gate_probability must be in (0, 1]");
  if (!(cfg.max_predict_dt_s > 0.0) || !std::isfinite(cfg.max_predict_dt_s))
    throw std::invalid_argument("ekf: max_predict_dt_s must be > 0");
  for (int m = 1; m <= 6; ++m)
    gate_[m] = cfg.gate_probability >= 1.0 ? std::numeric_limits<double>::infinity()
                                           : chi2_quantile(m, cfg.gate_probability);
}

void Ekf::initialize(double t_s, const State& x0, const Cov& P0) {
  x_ = x0;
  x_(THETA) = wrap_angle(x_(THETA));
  P_ = 0.5 * (P0 + P0.transpose());
  t_ = t_s;
  last_nis_ = 0.0;
  initialized_ = true;
}

Ekf::State Ekf::derivative(const State& x, double ax, double ay) {
  const double c = std::cos(x(THETA)), s = std::sin(x(THETA));
  State f;
  f << c * x(VX) - s * x(VY), s * x(VX) + c * x(VY), x(R), ax + x(VY) * x(R), ay - x(VX) * x(R),
      0.0;
  return f;
}

Ekf::Cov Ekf::jacobian(const State& x) {
  const double c = std::cos(x(THETA)), s = std::sin(x(THETA));
  Cov A = Cov::Zero();
  A(X, THETA) = -s * x(VX) - c * x(VY);
  A(X, VX) = c;
  A(X, VY) = -s;
  A(Y, THETA) = c * x(VX) - s * x(VY);
  A(Y, VX) = s;
  A(Y, VY) = c;
  A(THETA, R) = 1.0;
  A(VX, VY) = x(R);
  A(VX, R) = x(VY);
  A(VY, VX) = -x(R);
  A(VY, R) = -x(VX);
  return A;
}

Eigen::Vector2d Ekf::world_velocity(const State& x) {
  const double c = std::cos(x(THETA)), s = std::sin(x(THETA));
  return {c * x(VX) - s * x(VY), s * x(VX) + c * x(VY)};
}

Eigen::Matrix<double, 2, 6> Ekf::world_velocity_jacobian(const State& x) {
  const double c = std::cos(x(THETA)), s = std::sin(x(THETA));
  Eigen::Matrix<double, 2, 6> H = Eigen::Matrix<double, 2, 6>::Zero();
  H(0, THETA) = -s * x(VX) - c * x(VY);
  H(0, VX) = c;
  H(0, VY) = -s;
  H(1, THETA) = c * x(VX) - s * x(VY);
  H(1, VX) = s;
  H(1, VY) = c;
  return H;
}

void Ekf::predict(double t_s, double ax, double ay, double noise_scale) {
  if (!initialized_ || !(t_s > t_)) return;
  if (!std::isfinite(ax) || !std::isfinite(ay)) ax = ay = 0.0;
  const double total = t_s - t_;
  const int n = static_cast<int>(std::ceil(total / cfg_.max_predict_dt_s - 1e-9));
  // A huge gap (a long silence) is still bounded work.
  const int steps = n < 1 ? 1 : (n > 10000 ? 10000 : n);
  const double h = total / steps;
  const double k2 = noise_scale * noise_scale;
  const double qv = k2 * cfg_.accel_noise_mps2 * cfg_.accel_noise_mps2 * h;
  const double qr = k2 * cfg_.yaw_accel_noise_radps2 * cfg_.yaw_accel_noise_radps2 * h;
  for (int i = 0; i < steps; ++i) {
    // Midpoint rule for the state (eq. 5), F = I + A(x_mid) h for P (eq. 6).
    const State x_mid = x_ + 0.5 * h * derivative(x_, ax, ay);
    const Cov F = Cov::Identity() + h * jacobian(x_mid);
    x_ += h * derivative(x_mid, ax, ay);
    P_(VX, VX) += 0.5 * qv;
    P_(VY, VY) += 0.5 * qv;
    P_(R, R) += 0.5 * qr;
    P_ = (F * P_ * F.transpose()).eval();
    P_(VX, VX) += 0.5 * qv;
    P_(VY, VY) += 0.5 * qv;
    P_(R, R) += 0.5 * qr;
  }
  x_(THETA) = wrap_angle(x_(THETA));
  P_ = (0.5 * (P_ + P_.transpose())).eval();  // eval: no aliasing
  t_ = t_s;
}

template <int M>
UpdateStatus Ekf::update(const Eigen::Matrix<double, M, 1>& z,
                         const Eigen::Matrix<double, M, 1>& hx,
                         const Eigen::Matrix<double, M, 6>& H, const Eigen::Matrix<double, M, M>& R,
                         int angle_row) {
  static_assert(M >= 1 && M <= 6, "measurement dimension 1..6");
  if (!all_finite(z) || !all_finite(hx) || !all_finite(R) || !all_finite(H))
    return UpdateStatus::RejectedNaN;
  Eigen::Matrix<double, M, 1> y = z - hx;
  if (angle_row >= 0 && angle_row < M) y(angle_row) = wrap_angle(y(angle_row));
  const Eigen::Matrix<double, 6, M> PHt = P_ * H.transpose();
  const Eigen::Matrix<double, M, M> S = H * PHt + R;
  const Eigen::LLT<Eigen::Matrix<double, M, M>> llt(S);
  // An innovation covariance that is not positive definite is a bad
  // measurement covariance: refused like a NaN.
  if (llt.info() != Eigen::Success) return UpdateStatus::RejectedNaN;
  const Eigen::Matrix<double, M, 1> w = llt.matrixL().solve(y);
  last_nis_ = w.squaredNorm();
  if (!std::isfinite(last_nis_)) return UpdateStatus::RejectedNaN;
  if (last_nis_ > gate_[M]) return UpdateStatus::RejectedGate;
  // eq. 7: K = P H^T S^-1 (S symmetric, so K^T = S^-1 H P).
  const Eigen::Matrix<double, 6, M> K = llt.solve(PHt.transpose()).transpose();
  x_ += K * y;  // eq. 8
  x_(THETA) = wrap_angle(x_(THETA));
  // eq. 9, Joseph form: P = (I - K H) P (I - K H)^T + K R K^T.
  const Cov IKH = Cov::Identity() - K * H;
  P_ = IKH * P_ * IKH.transpose() + K * R * K.transpose();
  P_ = (0.5 * (P_ + P_.transpose())).eval();  // eval: no aliasing
  return UpdateStatus::Accepted;
}

template UpdateStatus Ekf::update<1>(const Eigen::Matrix<double, 1, 1>&,
                                     const Eigen::Matrix<double, 1, 1>&,
                                     const Eigen::Matrix<double, 1, 6>&,
                                     const Eigen::Matrix<double, 1, 1>&, int);
template UpdateStatus Ekf::update<2>(const Eigen::Matrix<double, 2, 1>&,
                                     const Eigen::Matrix<double, 2, 1>&,
                                     const Eigen::Matrix<double, 2, 6>&,
                                     const Eigen::Matrix<double, 2, 2>&, int);
template UpdateStatus Ekf::update<3>(const Eigen::Matrix<double, 3, 1>&,
                                     const Eigen::Matrix<double, 3, 1>&,
                                     const Eigen::Matrix<double, 3, 6>&,
                                     const Eigen::Matrix<double, 3, 3>&, int);

UpdateStatus Ekf::update_position(const Eigen::Vector2d& p, const Eigen::Matrix2d& R) {
  Eigen::Matrix<double, 2, 6> H = Eigen::Matrix<double, 2, 6>::Zero();
  H(0, X) = 1.0;
  H(1, Y) = 1.0;
  return update<2>(p, x_.head<2>(), H, R);
}

UpdateStatus Ekf::update_heading(double theta_rad, double var) {
  Eigen::Matrix<double, 1, 6> H = Eigen::Matrix<double, 1, 6>::Zero();
  H(0, THETA) = 1.0;
  return update<1>(Eigen::Matrix<double, 1, 1>(theta_rad), Eigen::Matrix<double, 1, 1>(x_(THETA)),
                   H, Eigen::Matrix<double, 1, 1>(var), 0);
}

UpdateStatus Ekf::update_world_velocity(const Eigen::Vector2d& v_enu, const Eigen::Matrix2d& R) {
  return update<2>(v_enu, world_velocity(x_), world_velocity_jacobian(x_), R);
}

UpdateStatus Ekf::update_body_velocity(const Eigen::Vector2d& v_body, const Eigen::Matrix2d& R) {
  Eigen::Matrix<double, 2, 6> H = Eigen::Matrix<double, 2, 6>::Zero();
  H(0, VX) = 1.0;
  H(1, VY) = 1.0;
  return update<2>(v_body, x_.segment<2>(VX), H, R);
}

UpdateStatus Ekf::update_yaw_rate(double r_radps, double var) {
  Eigen::Matrix<double, 1, 6> H = Eigen::Matrix<double, 1, 6>::Zero();
  H(0, R) = 1.0;
  return update<1>(Eigen::Matrix<double, 1, 1>(r_radps), Eigen::Matrix<double, 1, 1>(x_(R)), H,
                   Eigen::Matrix<double, 1, 1>(var));
}

}  // namespace shark::autonomy
