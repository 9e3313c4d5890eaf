// LiDAR odometry in the spirit of LOAM (Zhang & Singh 2014, the paper's [5]):
// the car's motion between consecutive scans from registering their
// non-ground points (PCL registration; the method is configurable), with a
// covariance. PCL stays behind this interface (pimpl).
//
// Per scan:
//  1. sensor -> body: p_b = R(mount) p_s + t(mount), R = Rz(yaw) Ry(pitch) Rx(roll)
//     (REP-103 roll-pitch-yaw); NaN/inf and points outside [min, max]_range dropped.
//  2. deskew (constant body velocity v = (vx, vy), r over the revolution): a
//     point fired at tau after the stamp moves to the scan-start body frame by
//     the body's pose at tau, yaw = r tau,
//     t = [sin(r tau)/r, (cos(r tau)-1)/r; (1-cos(r tau))/r, sin(r tau)/r] v.
//  3. ground: a robust plane z = a + b x + c y through the lowest point of
//     every ground_cell_m cell (cells whose minimum lies above the plane, i.e.
//     only cone tops were seen there, rejected and refitted); per cell the
//     lowest residual to the plane is the local ground (undulation), cells
//     without a trusted minimum take their neighbours' mean or the plane.
//     Points more than ground_clearance_m above the local ground are kept.
//  4. voxel grid (pcl::VoxelGrid), then registration current -> previous:
//     ICP with pcl::registration::TransformationEstimation2D (only x, y, yaw
//     are estimated), or GICP / NDT whose 6-DoF result is projected to SE(2).
//  5. covariance from the Gauss-Newton Hessian of the 2-D point-to-point cost
//     at the solution: e_i = R(th) p_i + t - q_i, J_i = [I2, R'(th) p_i],
//     Sigma = covariance_inflation * sigma^2 (sum J^T J)^-1 + diag(base^2),
//     sigma^2 = sum |e_i|^2 / (2 n - 3). The inflation accounts for residuals
//     on one cone being correlated (n points, but only ~20-60 cones).
//  Measured (bench_lidar_odometry: VLP-16 through sim::LidarSim, autocross_a
//  at ~10 m/s, ~1 m between scans, ~14k returns -> ~130 non-ground points
//  after the 5 cm voxel grid, 2.6 GHz core, Release):
//    ICP-2D  1.0 ms/pair, error mean 7 mm, max 25 mm, yaw 0.017 deg  <- default
//    GICP    1.6 ms/pair, error mean 19 mm, max 119 mm, yaw 0.13 deg
//    NDT     1.1 ms/pair, error mean 13 mm, max 30 mm, yaw 0.068 deg (1 m cells)
//    ICP without deskew: mean 11 mm, max 43 mm, yaw 0.042 deg
//  Invalid: first scan, non-increasing stamp, fewer than min_points kept in
//  either cloud, not converged, fitness above max_fitness_m2, fewer than
//  min_inlier_fraction of the points matched, or a singular Hessian.
#pragma once

#include <Eigen/Core>
#include <memory>
#include <string>
#include <vector>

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
  double ground_tolerance_m = 0.12;    // a cell minimum this far above the plane is not ground [m]
  double min_inlier_fraction = 0.5;    // matched share of the current points, below: invalid
  double covariance_inflation = 10.0;  // Hessian covariance x this (correlated residuals) [-]
  double ndt_resolution_m = 1.0;       // NDT voxel size [m]
  double ndt_step_m = 0.1;             // NDT line-search step [m]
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
  // The non-ground, deskewed, downsampled points of the last processed scan
  // in its scan-start body frame (x, y, z); for tests and plots.
  std::vector<Eigen::Vector3f> last_cloud() const;
  // Points of the last scan after range filtering, and how many were ground.
  int last_input_points() const;
  int last_ground_points() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace shark::autonomy
