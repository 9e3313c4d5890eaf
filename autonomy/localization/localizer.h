// The stack's localization: feeds the sensor messages, in time order, to the
// EKF (autonomy/localization/ekf.h), runs LiDAR odometry on each scan, and
// watches every sensor's health (timeouts, NaN, gate rejections, a frozen IMU).
// Ground truth can be chosen instead, for experiments.
// Measurements: IMU specific force drives the prediction (held between
// samples), gyro z -> yaw rate (bias learned at standstill, zero-rate update
// there); GNSS antenna position/velocity (lever arm in h(x)) and dual-antenna
// heading; rear wheel mean -> v_x plus the small-slip pseudo-measurement of
// zero lateral velocity at the rear axle; LiDAR odometry -> body velocity and
// yaw rate at the scan pair's middle. Late messages are fused at their stamp
// by rewinding a short history and replaying (GNSS latency would otherwise
// cost v * latency = 0.4 m at 8 m/s).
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
  double steering_timeout_s = 0.1;
  int imu_frozen_samples =
      5;  // this many bit-identical samples in a row: frozen (IMU, wheels, GNSS)
  double wheel_speed_std_mps = 0.02;
  double gyro_std_radps = 0.003;
  // Small-slip pseudo-measurement with the rear wheels: the lateral velocity
  // of the body point at x = nonholonomic_x_m (the rear axle; the stack's
  // calibration) is ~0. Its std covers the rear slip angle (~1 deg at 8 m/s).
  double nonholonomic_x_m = -0.73;
  double lateral_velocity_std_mps = 0.15;
  double nonholonomic_max_lat_accel_mps2 = 1.0;  // above this |a_y| (IMU) the constraint is off
  // IMU unusable (frozen, NaN, timed out): constant-velocity prediction with
  // the process noise scaled by this (the car's own acceleration is unmeasured).
  double imu_lost_noise_scale = 60.0;  // x accel_noise: ~5 m/s^2 of unmeasured acceleration
  // Standstill (all wheel speeds below this): zero yaw-rate update and the
  // gyro z bias learned as the mean of the standstill samples.
  double standstill_speed_mps = 0.08;
  double zupt_yaw_rate_std_radps = 0.0005;
  bool estimate_gyro_bias = true;
  // Messages that arrive late (GNSS latency, LiDAR odometry at the scan pair's
  // middle) are fused at their own stamp by rewinding to the state then and
  // replaying the later messages; older than this they are dropped.
  double history_s = 0.5;
  // GNSS positions rejected by the gate without a break for this long: the
  // filter's own position is no longer trusted and is re-acquired from GNSS.
  double gnss_reacquire_s = 10.0;
};

enum class SensorChannel : std::uint8_t { Imu, Gnss, Wheels, Steering, Lidar, Count };
const char* to_string(SensorChannel c);

struct ChannelHealth {
  bool healthy = false;  // delivering, in time, sane
  bool timed_out = false;
  bool frozen = false;  // IMU, wheels, GNSS: the same message repeated (its data is not used)
  double last_stamp_s = -1.0;
  std::uint32_t accepted = 0;
  std::uint32_t rejected_gate = 0;
  std::uint32_t rejected_nan = 0;
  std::uint32_t dropped_late = 0;  // arrived older than history_s
};

struct LocalizationHealth {
  ChannelHealth channel[static_cast<int>(SensorChannel::Count)];
  bool ok = false;               // at least one absolute or velocity source healthy
  double gyro_bias_radps = 0.0;  // learned at standstill
  const ChannelHealth& of(SensorChannel c) const { return channel[static_cast<int>(c)]; }
};

class Localizer {
 public:
  explicit Localizer(const LocalizationConfig& cfg);
  ~Localizer();
  // Consumes the inputs (all lists, in time order) and propagates to t_s.
  // Counters in the health count measurement updates (a GNSS fix gives up to
  // three: position, velocity, heading). Never throws.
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
