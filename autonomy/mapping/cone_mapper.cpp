#include "autonomy/mapping/cone_mapper.h"

#include <cmath>

#include "common/math.h"

namespace shark::autonomy {

ConeMapper::ConeMapper(const MappingConfig& cfg) : cfg_(cfg), grid_(cfg.grid) {}

void ConeMapper::add(const ConeObservations& frame, const VehicleStateEstimate& pose,
                     MapSensor sensor) {
  if (sensor == MapSensor::Camera) {
    if (have_camera_pose_ &&
        std::hypot(pose.x_m - camera_x_, pose.y_m - camera_y_) < cfg_.camera_keyframe_m &&
        std::abs(wrap_angle(pose.yaw_rad - camera_yaw_)) < cfg_.camera_keyframe_rad)
      return;
    have_camera_pose_ = true;
    camera_x_ = pose.x_m;
    camera_y_ = pose.y_m;
    camera_yaw_ = pose.yaw_rad;
  }
  const double c = std::cos(pose.yaw_rad), s = std::sin(pose.yaw_rad);
  world_.clear();
  for (const ConeObservation& o : frame.cones) {
    ConeObservation w = o;
    if (sensor == MapSensor::Camera) w.confidence *= cfg_.camera_weight;
    w.x_m = pose.x_m + c * o.x_m - s * o.y_m;
    w.y_m = pose.y_m + s * o.x_m + c * o.y_m;
    // P_world = R P R^T.
    const double vxx = o.var_x_m2, vyy = o.var_y_m2, vxy = o.cov_xy_m2;
    w.var_x_m2 = c * c * vxx - 2.0 * c * s * vxy + s * s * vyy;
    w.var_y_m2 = s * s * vxx + 2.0 * c * s * vxy + c * c * vyy;
    w.cov_xy_m2 = (c * c - s * s) * vxy + c * s * (vxx - vyy);
    world_.push_back(w);
  }
  MapView v;
  v.x_m = pose.x_m;
  v.y_m = pose.y_m;
  v.yaw_rad = pose.yaw_rad;
  if (sensor == MapSensor::Lidar) {
    v.min_range_m = cfg_.lidar_min_range_m;
    v.max_range_m = cfg_.lidar_max_range_m;
    v.half_fov_rad = 3.14159265358979323846;
    v.side_from_layout = true;
  } else if (sensor == MapSensor::GroundTruth) {
    v.min_range_m = cfg_.truth_min_range_m;
    v.max_range_m = cfg_.truth_max_range_m;
    v.half_fov_rad = cfg_.truth_half_fov_rad;
  } else {
    v.min_range_m = cfg_.camera_min_range_m;
    v.max_range_m = cfg_.camera_max_range_m;
    v.half_fov_rad = cfg_.camera_half_fov_rad;
  }
  grid_.integrate(world_, v);
  ++frames_;
}

const ConeObservations& ConeMapper::planner_cones(const VehicleStateEstimate& pose) {
  out_.stamp_s = pose.stamp_s;
  out_.cones.clear();
  const double c = std::cos(pose.yaw_rad), s = std::sin(pose.yaw_rad);
  for (const MappedCone& m : grid_.cones(pose.x_m, pose.y_m, cfg_.planner_range_m)) {
    ConeObservation o;
    const double dx = m.x_m - pose.x_m, dy = m.y_m - pose.y_m;
    o.x_m = c * dx + s * dy;
    o.y_m = -s * dx + c * dy;
    o.color = m.color;
    o.p_left = m.p_left;
    o.p_right = m.p_right;
    o.confidence = 1.0 - std::exp(-m.peak_log_odds);
    o.var_x_m2 = c * c * m.var_x_m2 + 2.0 * c * s * m.cov_xy_m2 + s * s * m.var_y_m2;
    o.var_y_m2 = s * s * m.var_x_m2 - 2.0 * c * s * m.cov_xy_m2 + c * c * m.var_y_m2;
    o.cov_xy_m2 = (c * c - s * s) * m.cov_xy_m2 + c * s * (m.var_y_m2 - m.var_x_m2);
    out_.cones.push_back(o);
  }
  return out_;
}

void ConeMapper::update(const VehicleStateEstimate& pose) {
  if (!have_start_) {
    have_start_ = true;
    start_x_ = last_x_ = pose.x_m;
    start_y_ = last_y_ = pose.y_m;
    start_yaw_ = pose.yaw_rad;
    next_try_m_ = cfg_.centerline.min_lap_m;
    return;
  }
  driven_m_ += std::hypot(pose.x_m - last_x_, pose.y_m - last_y_);
  last_x_ = pose.x_m;
  last_y_ = pose.y_m;
  if (centerline_ || driven_m_ < next_try_m_) return;
  next_try_m_ = driven_m_ + cfg_.closure_every_m;
  // Only near the start: a lap has come round.
  if (std::hypot(pose.x_m - start_x_, pose.y_m - start_y_) > 3.0 * cfg_.centerline.max_step_m)
    return;
  centerline_ = centerline_from_map(grid_.cones(), start_x_, start_y_, start_yaw_, cfg_.centerline);
}

}  // namespace shark::autonomy
