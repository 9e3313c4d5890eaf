// EKF localization of the paper (§II-A, eq. 1-9). State (eq. 2)
//   x = [p_x, p_y, theta, v_x, v_y, r]  (world position, heading, body-frame
//   velocity, yaw rate). Process model (eq. 3), driven by the IMU's specific
//   force a:  p' = R(theta) v,  theta' = r,  v' = a + [v_y r, -v_x r] + n_v,
//   r' = n_r. Prediction eq. 5-6 with the Jacobian F; update eq. 7-8 with
//   the Joseph form (eq. 9) so P stays symmetric positive semi-definite.
// Every update is gated on the Mahalanobis distance; NaN inputs are refused.
#pragma once

#include <Eigen/Core>
#include <cstdint>

namespace shark::autonomy {

struct EkfConfig {
  double accel_noise_mps2 = 0.5;        // n_v spectral density^0.5 [m/s^2 / sqrt(Hz)]
  double yaw_accel_noise_radps2 = 2.0;  // n_r [rad/s^2 / sqrt(Hz)]
  double gate_probability = 0.999;      // chi-square gate for every update
  double max_predict_dt_s = 0.1;        // longer gaps are split
};

enum class UpdateStatus : std::uint8_t { Accepted, RejectedGate, RejectedNaN };

class Ekf {
 public:
  using State = Eigen::Matrix<double, 6, 1>;
  using Cov = Eigen::Matrix<double, 6, 6>;
  enum Index { X = 0, Y = 1, THETA = 2, VX = 3, VY = 4, R = 5 };

  explicit Ekf(const EkfConfig& cfg = {});
  void initialize(double t_s, const State& x0, const Cov& P0);
  bool initialized() const { return initialized_; }

  // Propagates to t_s with body-frame specific force (ax, ay); eq. 5-6.
  void predict(double t_s, double ax_mps2, double ay_mps2);

  // Linear(ised) measurement z = h(x) + v; eq. 7-9 with gating. Dim M <= 6.
  template <int M>
  UpdateStatus update(const Eigen::Matrix<double, M, 1>& z, const Eigen::Matrix<double, M, 1>& hx,
                      const Eigen::Matrix<double, M, 6>& H, const Eigen::Matrix<double, M, M>& R,
                      int angle_row = -1);  // row whose innovation is wrapped to (-pi, pi]

  // The usual measurements of the car.
  UpdateStatus update_position(const Eigen::Vector2d& p, const Eigen::Matrix2d& R);
  UpdateStatus update_heading(double theta_rad, double var);
  UpdateStatus update_world_velocity(const Eigen::Vector2d& v_enu, const Eigen::Matrix2d& R);
  UpdateStatus update_body_velocity(const Eigen::Vector2d& v_body, const Eigen::Matrix2d& R);
  UpdateStatus update_yaw_rate(double r_radps, double var);

  const State& state() const { return x_; }
  const Cov& covariance() const { return P_; }
  double time_s() const { return t_; }
  double last_nis() const { return last_nis_; }  // normalised innovation squared of the last update

 private:
  EkfConfig cfg_;
  State x_ = State::Zero();
  Cov P_ = Cov::Identity();
  double t_ = 0.0;
  double last_nis_ = 0.0;
  bool initialized_ = false;
};

// Chi-square quantile for `dof` degrees of freedom (1..6) at probability p
// (Wilson-Hilferty approximation; exact enough for a gate).
double chi2_quantile(int dof, double p);

}  // namespace shark::autonomy
