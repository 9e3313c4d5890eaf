// The car's proprioceptive and navigation sensors: GNSS (WGS84 from the
// track's geodetic origin via GeographicLib), IMU with bias, bias drift and
// noise, four wheel speeds, and the steering angle sensor. Each has a rate,
// noise, latency and a fault schedule. Stepped with the physics; messages are
// collected until the stack takes them.
#pragma once

#include <deque>
#include <memory>
#include <string>

#include "autonomy/io.h"
#include "common/rng.h"
#include "sim/faults.h"
#include "sim/world.h"
#include "tracks/track.h"

namespace shark::sim {

struct GnssConfig {
  bool enabled = true;
  double rate_hz = 10.0;
  double latency_s = 0.05;    // measurement -> delivery
  double pos_noise_m = 0.02;  // 1-sigma horizontal per axis (RTK preset)
  double alt_noise_m = 0.04;
  double vel_noise_mps = 0.03;  // per axis
  bool dual_antenna_heading = true;
  double heading_noise_rad = 0.005;
  double antenna_x_m = 0.0;  // antenna (or the antennas' midpoint) in body frame
  double antenna_y_m = 0.0;
  FaultSchedule faults;
};
// "rtk" (2 cm, dual antenna) or "standard" (1.5 m, no heading). Throws on an unknown name.
GnssConfig gnss_preset(const std::string& name);

struct ImuConfig {
  bool enabled = true;
  double rate_hz = 200.0;
  double latency_s = 0.0;
  double accel_noise_mps2 = 0.05;  // white noise 1-sigma per sample
  double gyro_noise_radps = 0.002;
  double accel_bias_mps2 = 0.02;  // initial bias 1-sigma per axis (drawn at start)
  double gyro_bias_radps = 0.001;
  double accel_bias_walk_mps2_sqrt_s = 0.002;  // bias random walk
  double gyro_bias_walk_radps_sqrt_s = 0.0001;
  FaultSchedule faults;
};

struct WheelSpeedConfig {
  bool enabled = true;
  double rate_hz = 100.0;
  double latency_s = 0.0;
  double noise_mps = 0.02;
  FaultSchedule faults;
};

struct SteeringSensorConfig {
  bool enabled = true;
  double rate_hz = 100.0;
  double latency_s = 0.0;
  double noise_rad = 0.001;
  FaultSchedule faults;
};

struct SensorsConfig {
  GnssConfig gnss;
  ImuConfig imu;
  WheelSpeedConfig wheels;
  SteeringSensorConfig steering;
};

// Simulates all four sensors. step() after every physics step; take() moves
// what has been delivered so far into the stack's inputs.
class SensorSuite {
 public:
  SensorSuite(const SensorsConfig& cfg, const tracks::GeoOrigin& origin, Rng& rng);
  ~SensorSuite();
  void step(const World& world);
  // Appends the messages delivered up to now to in.imu/gnss/wheels/steering.
  void take(autonomy::SensorInputs& in);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace shark::sim
