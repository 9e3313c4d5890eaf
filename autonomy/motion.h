// Sensor mounts and planar rigid-body motion shared by the LiDAR modules
// (odometry, cone detection).
#pragma once

#include <Eigen/Core>
#include <cmath>

#include "autonomy/io.h"

namespace shark::autonomy {

// Pose (dx, dy, dyaw) of a body moving at constant body-frame velocity
// (vx, vy) and yaw rate r after tau, in its frame at the start (exact SE(2)
// integration, with the small-angle limits), and cos and sin of dyaw (each
// computed once: a deskew needs them with the pose, per column of a scan).
inline Eigen::Vector3d integrate_body_motion(double vx, double vy, double r, double tau,
                                             double& cos_th, double& sin_th) {
  const double th = r * tau;
  cos_th = std::cos(th);
  sin_th = std::sin(th);
  double a, b;  // sin(th)/r and (1 - cos(th))/r
  if (std::abs(th) < 1e-6) {
    a = tau;
    b = 0.5 * th * tau;
  } else {
    a = sin_th / r;
    b = (1.0 - cos_th) / r;
  }
  return {a * vx - b * vy, b * vx + a * vy, th};
}

inline Eigen::Vector3d integrate_body_motion(double vx, double vy, double r, double tau) {
  double c, s;
  return integrate_body_motion(vx, vy, r, tau, c, s);
}

// A sensor's attitude in the body frame, R = Rz(yaw) Ry(pitch) Rx(roll), and
// its position: body point = R * sensor point + t.
Eigen::Matrix3f mount_rotation(const SensorMount& m);
Eigen::Vector3f mount_translation(const SensorMount& m);

}  // namespace shark::autonomy
