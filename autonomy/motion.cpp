#include "autonomy/motion.h"

#include <Eigen/Geometry>

namespace shark::autonomy {

Eigen::Matrix3f mount_rotation(const SensorMount& m) {
  return (Eigen::AngleAxisd(m.yaw_rad, Eigen::Vector3d::UnitZ()) *
          Eigen::AngleAxisd(m.pitch_rad, Eigen::Vector3d::UnitY()) *
          Eigen::AngleAxisd(m.roll_rad, Eigen::Vector3d::UnitX()))
      .toRotationMatrix()
      .cast<float>();
}

Eigen::Vector3f mount_translation(const SensorMount& m) {
  return Eigen::Vector3d(m.x_m, m.y_m, m.z_m).cast<float>();
}

}  // namespace shark::autonomy
