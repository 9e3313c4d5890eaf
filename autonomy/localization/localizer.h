// The stack's localization: feeds the sensor messages, in time order, to the
// EKF (autonomy/localization/ekf.h), runs LiDAR odometry on each scan, and
// watches every sensor's health (timeouts, NaN, gate rejections, a frozen IMU).
// Ground truth can be chosen instead, for experiments.
#pragma once

#include <Eigen/Core>
#include <memory>
#include <string>
#include <vector>

#include "autonomy/io.h"
#include "autonomy/localization/ekf.h"
#include "autonomy/localization/lidar_odometry.h"

namespace shark::autonomy {

enum class LocalizationMode : std::uint8_t { Ekf, GroundTruth };

struct LocalizationConfig {
  LocalizationMode mode = LocalizationMode::Ekf;
  EkfConfig ekf;
  LidarOdometryConfig lidar_odometry;
  bool use_gnss = true;
  bool use_gnss_velocity = true;
  bool use_gnss_heading = true;
  bool use_wheels = true;
  bool use_lidar_odometry = true;
  // The map datum: world frame = local ENU tangent plane at this point
  // (GeographicLib LocalCartesian). The scenario sets it from the track.
  double datum_lat_deg = 39.9575;
  double datum_lon_deg = 116.3087;
  double datum_alt_m = 50.0;
  double gnss_antenna_x_m = 0.0;  // calibration: antenna in the body frame
  double gnss_antenna_y_m = 0.0;
  // Initial pose (the car is staged at a known place) and its uncertainty.
  double initial_x_m = 0.0;
  double initial_y_m = 0.0;
  double initial_yaw_rad = 0.0;
  double initial_pos_std_m = 0.5;
  double initial_yaw_std_rad = 0.1;
  // Timeouts: a sensor silent for longer is dropped from the update until it returns.
  double imu_timeout_s = 0.05;
  double gnss_timeout_s = 0.5;
  double wheels_timeout_s = 0.1;
  double lidar_timeout_s = 0.3;
  int imu_frozen_samples = 5;  // this many bit-identical IMU samples in a row: frozen
  double wheel_speed_std_mps = 0.05;
  double gyro_std_radps = 0.005;
};

enum class SensorChannel : std::uint8_t { Imu, Gnss, Wheels, Steering, Lidar, Count };
const char* to_string(SensorChannel c);

struct ChannelHealth {
  bool healthy = false;  // delivering, in time, sane
  bool timed_out = false;
  bool frozen = false;  // IMU only
  double last_stamp_s = -1.0;
  std::uint32_t accepted = 0;
  std::uint32_t rejected_gate = 0;
  std::uint32_t rejected_nan = 0;
};

struct LocalizationHealth {
  ChannelHealth channel[static_cast<int>(SensorChannel::Count)];
  bool ok = false;  // at least one absolute or velocity source healthy
  const ChannelHealth& of(SensorChannel c) const { return channel[static_cast<int>(c)]; }
};

class Localizer {
 public:
  explicit Localizer(const LocalizationConfig& cfg);
  ~Localizer();
  // Consumes the inputs (all lists, in time order) and propagates to t_s.
  void process(double t_s, const SensorInputs& in);
  VehicleStateEstimate estimate() const;
  Ekf::Cov covariance() const;
  const LocalizationHealth& health() const;
  // For plots (paper Fig. 13): the integrated LiDAR odometry pose (x, y, yaw)
  // and the last GNSS position, both in the world frame.
  Eigen::Vector3d lidar_odometry_pose() const;
  bool has_lidar_odometry() const;
  Eigen::Vector2d last_gnss_position() const;
  bool has_gnss() const;
  // The last LiDAR odometry result (for diagnostics and benchmarks).
  const OdometryResult& last_odometry() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace shark::autonomy
