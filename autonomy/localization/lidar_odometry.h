// LiDAR odometry in the spirit of LOAM (Zhang & Singh 2014, the paper's [5]):
// the car's motion between consecutive scans from registering their
// non-ground points (PCL registration; the method is configurable), with a
// covariance. PCL stays behind this interface (pimpl).
#pragma once

#include <Eigen/Core>
#include <memory>
#include <string>

#include "autonomy/io.h"

namespace shark::autonomy {

enum class RegistrationMethod : std::uint8_t { Icp, Gicp, Ndt };
const char* to_string(RegistrationMethod m);

struct LidarOdometryConfig {
  RegistrationMethod method = RegistrationMethod::Icp;
  SensorMount mount{1.0, 0.0, 0.75, 0.0, 0.0, 0.0};  // the stack's calibration of the LiDAR
  double min_range_m = 1.0;
  double max_range_m = 40.0;
  double ground_clearance_m = 0.08;  // points less than this above the local ground are ground
  double ground_cell_m = 2.0;        // ground height = lowest point per cell (slopes, undulation)
  double voxel_leaf_m = 0.05;        // downsampling of the non-ground points
  double max_correspondence_m = 0.5;
  int max_iterations = 30;
  double min_points = 30;        // fewer non-ground points: no result
  double max_fitness_m2 = 0.05;  // mean squared residual above this: result invalid
  bool deskew = true;            // undo motion distortion with the velocity guess
  double base_std_xy_m = 0.01;   // covariance floor per scan pair
  double base_std_yaw_rad = 0.002;
};

struct OdometryResult {
  bool valid = false;
  double dt_s = 0.0;  // between the two scans' stamps
  Eigen::Vector3d delta{
      0, 0, 0};  // motion of the car body (dx, dy, dyaw) in the earlier scan's body frame
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Identity();
  double fitness_m2 = 0.0;  // mean squared residual of the match
  int points = 0;           // non-ground points used
  double compute_ms = 0.0;  // filled by callers that measure (not inside the simulation)
};

class LidarOdometry {
 public:
  explicit LidarOdometry(const LidarOdometryConfig& cfg);
  ~LidarOdometry();
  // Registers this scan against the previous one. guess: expected motion
  // (e.g. from the EKF velocity) in the previous body frame; also used to
  // deskew. The first scan gives an invalid result.
  OdometryResult process(const LidarScan& scan, const Eigen::Vector3d& guess,
                         const Eigen::Vector3d& body_velocity /* vx, vy, r */);
  void reset();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace shark::autonomy
