#include "autonomy/control/pure_pursuit.h"

#include <algorithm>
#include <cmath>
#include "common/math.h"

namespace shark::autonomy {

ControlCommand PurePursuit::control(const VehicleStateEstimate& state,
                                    const std::vector<PathPoint>& path,
                                    const std::vector<double>& speeds, double dt_s) {
  ControlCommand cmd;
  cmd.stamp_s = state.stamp_s;
  const std::size_t n = path.size();
  if (n == 0 || speeds.size() != n) {
    // No path to follow: stop straight.
    cmd.brake = 1.0;
    last_target_speed_mps_ = 0.0;
    integral_ = 0.0;
    return cmd;
  }
  const double c = std::cos(state.yaw_rad), s = std::sin(state.yaw_rad);
  const double rx = state.x_m - cfg_.cg_to_rear_m * c;
  const double ry = state.y_m - cfg_.cg_to_rear_m * s;
  auto dist2 = [&](const PathPoint& p) {
    const double dx = p.x_m - rx, dy = p.y_m - ry;
    return dx * dx + dy * dy;
  };

  std::size_t nearest = 0;
  double best = dist2(path[0]);
  for (std::size_t i = 1; i < n; ++i) {
    const double d = dist2(path[i]);
    if (d < best) best = d, nearest = i;
  }

  const double v = state.vx_mps;
  const double ld = std::clamp(cfg_.lookahead_min_m + cfg_.lookahead_gain_s * std::max(0.0, v),
                               cfg_.lookahead_min_m, cfg_.lookahead_max_m);
  last_lookahead_m_ = ld;

  // Target: where the circle of radius ld round the rear axle leaves the path
  // (first crossing after the nearest point); the path end if it is shorter.
  double tx = path[n - 1].x_m, ty = path[n - 1].y_m;
  if (best < ld * ld) {
    for (std::size_t i = nearest; i + 1 < n; ++i) {
      if (dist2(path[i + 1]) < ld * ld) continue;
      const double ax = path[i].x_m - rx, ay = path[i].y_m - ry;
      const double dx = path[i + 1].x_m - path[i].x_m, dy = path[i + 1].y_m - path[i].y_m;
      const double qa = dx * dx + dy * dy, qb = 2.0 * (ax * dx + ay * dy),
                   qc = ax * ax + ay * ay - ld * ld;
      const double disc = std::max(0.0, qb * qb - 4.0 * qa * qc);
      const double t =
          qa > 1e-12 ? std::clamp((-qb + std::sqrt(disc)) / (2.0 * qa), 0.0, 1.0) : 1.0;
      tx = path[i].x_m + t * dx;
      ty = path[i].y_m + t * dy;
      break;
    }
  } else {
    // The car is off (or before) the path by more than ld: head for the nearest point.
    tx = path[nearest].x_m;
    ty = path[nearest].y_m;
  }
  const double bx = c * (tx - rx) + s * (ty - ry);
  const double by = -s * (tx - rx) + c * (ty - ry);
  const double ld_eff = norm2d(bx, by);
  if (ld_eff > 1e-3) {
    const double alpha = std::atan2(by, bx);
    cmd.steer_rad = std::atan(2.0 * cfg_.wheelbase_m * std::sin(alpha) / ld_eff);
  }
  cmd.steer_rad = std::clamp(cmd.steer_rad, -cfg_.max_steer_rad, cfg_.max_steer_rad);

  // Speed target a short preview past the nearest point.
  std::size_t ip = nearest;
  double span = 0.0;  // path length from the nearest point to ip
  for (; ip + 1 < n && span < cfg_.speed_preview_m; ++ip)
    span += norm2d(path[ip + 1].x_m - path[ip].x_m, path[ip + 1].y_m - path[ip].y_m);
  const double target = speeds[ip];
  last_target_speed_mps_ = target;
  if (cfg_.speed_feedforward) {
    const double vn = speeds[nearest];
    const double a_profile = span > 1e-3 ? (target * target - vn * vn) / (2.0 * span) : 0.0;
    const double a = a_profile + cfg_.accel_kp_ps * (vn - v);
    const double corner = mpc::cornering_resistance_n(cfg_.model, std::max(0.0, v), state.vy_mps,
                                                      state.yaw_rate_radps, state.steer_rad);
    mpc::accel_to_pedals(cfg_.model, a, v, cmd.throttle, cmd.brake, corner);
    integral_ = 0.0;
    if (target <= 1e-3 && vn <= 1e-3 && v < 0.5) {
      cmd.throttle = 0.0;
      cmd.brake = 1.0;
    }
    return cmd;
  }

  const double err = target - v;
  const double dt = std::clamp(dt_s, 0.0, 0.1);
  const double u = cfg_.speed_kp * err + cfg_.speed_ki * integral_;
  // Conditional integration: do not wind up further into saturation.
  if ((u < 1.0 || err < 0.0) && (u > 0.0 || err > 0.0)) integral_ += err * dt;
  // The integrator only supplies the throttle that holds speed against drag.
  if (cfg_.speed_ki > 0.0) integral_ = std::clamp(integral_, 0.0, 1.0 / cfg_.speed_ki);
  cmd.throttle = std::clamp(cfg_.speed_kp * err + cfg_.speed_ki * integral_, 0.0, 1.0);
  if (err < -cfg_.brake_deadband_mps) {
    cmd.throttle = 0.0;
    cmd.brake = std::clamp(cfg_.brake_kp * (-err - cfg_.brake_deadband_mps), 0.0, 1.0);
    integral_ = 0.0;
  }
  if (target <= 1e-3 && v < 0.5) {
    // Asked to stop and nearly stopped: hold.
    cmd.throttle = 0.0;
    cmd.brake = 1.0;
  }
  return cmd;
}

}  // namespace shark::autonomy
