#include "sim/cone_sensor.h"

#include <cmath>

namespace shark::sim {

autonomy::ObservedColor observed_color(tracks::ConeRole role) {
  switch (role) {
    case tracks::ConeRole::Left:
      return autonomy::ObservedColor::Left;
    case tracks::ConeRole::Right:
      return autonomy::ObservedColor::Right;
    case tracks::ConeRole::SmallOrange:
      return autonomy::ObservedColor::SmallOrange;
    case tracks::ConeRole::BigOrange:
      return autonomy::ObservedColor::BigOrange;
  }
  return autonomy::ObservedColor::Unknown;
}

autonomy::ConeObservations sense_cones(const World& world, const ConeSensorConfig& cfg, Rng& rng) {
  autonomy::ConeObservations out;
  out.stamp_s = world.time_s();
  const VehicleState& s = world.vehicle();
  const double c = std::cos(s.yaw_rad);
  const double sn = std::sin(s.yaw_rad);
  const double range2 = cfg.range_m * cfg.range_m;
  const double half_fov = 0.5 * cfg.fov_rad;
  for (const ConeStatus& cone : world.cones()) {
    // Cones are reported where they are now, knocked ones included.
    const double dx = cone.x_m - s.x_m;
    const double dy = cone.y_m - s.y_m;
    const double bx = c * dx + sn * dy;
    const double by = -sn * dx + c * dy;
    if (bx * bx + by * by > range2) continue;
    if (std::abs(std::atan2(by, bx)) > half_fov) continue;
    if (cfg.miss_probability > 0.0 && rng.bernoulli(cfg.miss_probability)) continue;
    autonomy::ConeObservation o;
    o.x_m = bx;
    o.y_m = by;
    if (cfg.position_noise_m > 0.0) {
      o.x_m += rng.normal(0.0, cfg.position_noise_m);
      o.y_m += rng.normal(0.0, cfg.position_noise_m);
    }
    o.color = cfg.report_color ? observed_color(cone.role) : autonomy::ObservedColor::Unknown;
    o.confidence = 1.0;
    out.cones.push_back(o);
  }
  return out;
}

autonomy::VehicleStateEstimate true_state(const World& world) {
  const VehicleState& s = world.vehicle();
  autonomy::VehicleStateEstimate e;
  e.stamp_s = world.time_s();
  e.x_m = s.x_m;
  e.y_m = s.y_m;
  e.yaw_rad = s.yaw_rad;
  e.vx_mps = s.vx_mps;
  e.vy_mps = s.vy_mps;
  e.yaw_rate_radps = s.yaw_rate_radps;
  e.steer_rad = s.steer_rad;
  return e;
}

}  // namespace shark::sim
