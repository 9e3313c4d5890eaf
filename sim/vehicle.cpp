#include "sim/vehicle.h"

#include <algorithm>
#include <cmath>
#include "common/math.h"

namespace shark::sim {

namespace {

constexpr double kGravity = 9.81;  // m/s^2

// Forward speed below which the slip angle uses this floor instead of the
// wheel's own speed: keeps the brush model a bounded damper at standstill
// (stable at the 1 kHz step) instead of dividing by zero.
constexpr double kSlipSpeedFloor = 1.0;  // m/s

// Resistive forces (brakes, rolling) fade linearly to zero inside this speed
// band, so they oppose motion but can never push the car backwards.
constexpr double kStictionSpeed = 0.1;  // m/s

// Power-limited drive force divides by the speed; below this it is torque limited.
constexpr double kPowerSpeedFloor = 1.0;  // m/s

// Smooth sign of a speed: -1..1, linear inside +-kStictionSpeed.
double opposing_sign(double v) { return std::clamp(v / kStictionSpeed, -1.0, 1.0); }

}  // namespace

double fiala_lateral_force(double alpha_rad, double cornering_stiffness_npr, double fy_max_n,
                           double mu_slide_ratio) {
  if (!(fy_max_n > 0.0)) return 0.0;
  const double c = cornering_stiffness_npr;
  const double f = fy_max_n;
  const double rho = mu_slide_ratio;
  const double t = std::tan(alpha_rad);
  const double t_sl = 3.0 * f / c;  // tan(alpha_sl)
  if (std::abs(t) < t_sl) {
    // Hindiyeh & Gerdes 2014 eq. 4; with rho = 1 the classic Fiala cubic.
    return -c * t + c * c / (3.0 * f) * (2.0 - rho) * std::abs(t) * t -
           c * c * c / (9.0 * f * f) * (1.0 - 2.0 * rho / 3.0) * t * t * t;
  }
  return alpha_rad > 0.0 ? -rho * f : rho * f;
}

double lateral_capacity(double mu_fz_n, double fx_n) {
  return std::sqrt(std::max(0.0, mu_fz_n * mu_fz_n - fx_n * fx_n));
}

double VehicleState::sideslip_rad() const {
  if (norm2d(vx_mps, vy_mps) < 0.1) return 0.0;
  return std::atan2(vy_mps, vx_mps);
}

std::array<std::array<double, 2>, 4> VehicleState::wheel_positions(const VehicleParams& p) const {
  const double c = std::cos(yaw_rad);
  const double s = std::sin(yaw_rad);
  const double lf = p.cg_to_front_m;
  const double lr = p.lr();
  const double hw = 0.5 * p.track_width_m;
  const std::array<std::array<double, 2>, 4> body{{{lf, hw}, {lf, -hw}, {-lr, hw}, {-lr, -hw}}};
  std::array<std::array<double, 2>, 4> out{};
  for (std::size_t i = 0; i < 4; ++i) {
    out[i] = {x_m + c * body[i][0] - s * body[i][1], y_m + s * body[i][0] + c * body[i][1]};
  }
  return out;
}

BodyForces compute_forces(const VehicleParams& p, const VehicleState& s, const VehicleInput& in,
                          VehicleState* diagnostics) {
  const double m = p.mass_kg;
  const double L = p.wheelbase_m;
  const double lf = p.cg_to_front_m;
  const double lr = p.lr();
  const double u = s.vx_mps;
  const double v = s.vy_mps;
  const double r = s.yaw_rate_radps;
  const double delta = s.steer_rad;
  const double cd = std::cos(delta);
  const double sd = std::sin(delta);

  // Slip angles (paper eq. 19-20) from the wheel-frame velocity: for u > 0
  // atan2(vy_w, vx_w) = atan((V + lf r)/U) - delta exactly; the floor on the
  // denominator makes the tyre a bounded damper near standstill.
  const double vyf_body = v + lf * r;
  const double vx_wf = u * cd + vyf_body * sd;
  const double vy_wf = -u * sd + vyf_body * cd;
  const double alpha_f = std::atan(vy_wf / std::max(std::abs(vx_wf), kSlipSpeedFloor));
  const double alpha_r = std::atan((v - lr * r) / std::max(std::abs(u), kSlipSpeedFloor));

  // Normal loads: static split, longitudinal transfer from last step's ax,
  // aero downforce.
  const double q = 0.5 * p.air_density_kgpm3 * u * u;
  const double downforce = q * p.downforce_area_m2;
  const double transfer = m * s.ax_mps2 * p.cg_height_m / L;
  const double fzf =
      std::max(0.0, m * kGravity * lr / L - transfer + p.aero_balance_front * downforce);
  const double fzr =
      std::max(0.0, m * kGravity * lf / L + transfer + (1.0 - p.aero_balance_front) * downforce);

  const double throttle = std::clamp(in.throttle, 0.0, 1.0);
  const double brake = std::clamp(in.brake, 0.0, 1.0);
  const double drive =
      throttle * std::min(p.max_drive_force_n, p.drivetrain_efficiency * p.max_power_w /
                                                   std::max(std::abs(u), kPowerSpeedFloor));
  const double brake_force = brake * p.max_brake_force_n;
  double fxf = -brake_force * p.brake_bias_front * opposing_sign(vx_wf);
  double fxr = drive - brake_force * (1.0 - p.brake_bias_front) * opposing_sign(u);

  // Friction ellipse: longitudinal first, the lateral force gets what is left.
  const double mufzf = p.mu * fzf;
  const double mufzr = p.mu * fzr;
  fxf = std::clamp(fxf, -mufzf, mufzf);
  fxr = std::clamp(fxr, -mufzr, mufzr);
  const double fyf = fiala_lateral_force(alpha_f, p.cornering_stiffness_front_npr,
                                         lateral_capacity(mufzf, fxf), p.mu_slide_ratio);
  const double fyr = fiala_lateral_force(alpha_r, p.cornering_stiffness_rear_npr,
                                         lateral_capacity(mufzr, fxr), p.mu_slide_ratio);

  const double drag = q * p.drag_area_m2 * (u >= 0.0 ? 1.0 : -1.0);
  const double rolling = p.rolling_resistance * (fzf + fzr) * opposing_sign(u);

  const double fxf_body = fxf * cd - fyf * sd;
  const double fyf_body = fxf * sd + fyf * cd;

  BodyForces out;
  out.fx_n = fxf_body + fxr - drag - rolling;
  out.fy_n = fyf_body + fyr;
  out.mz_nm = lf * fyf_body - lr * fyr;

  if (diagnostics != nullptr) {
    diagnostics->alpha_front_rad = alpha_f;
    diagnostics->alpha_rear_rad = alpha_r;
    diagnostics->fx_front_n = fxf;
    diagnostics->fx_rear_n = fxr;
    diagnostics->fy_front_n = fyf;
    diagnostics->fy_rear_n = fyr;
    diagnostics->fz_front_n = fzf;
    diagnostics->fz_rear_n = fzr;
  }
  return out;
}

}  // namespace shark::sim
