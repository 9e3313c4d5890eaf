// The car's proprioceptive and navigation sensors: GNSS (WGS84 from the
// track's geodetic origin via GeographicLib), IMU with bias, bias drift and
// noise, four wheel speeds, and the steering angle sensor. Each has a rate,
// noise, latency and a fault schedule. Stepped with the physics; messages are
// collected until the stack takes them.
//
// Timing: sample k = 1, 2, ... of a sensor is due at k / rate_hz; it is measured on the
// first physics step at or after that time (t = world.time_s()) and delivered
// latency_s later (plus any Delayed fault), on the first step at or after the
// delivery time. stamp_s is always the measurement time.
// Models (s = world.vehicle(), R = R(yaw), n ~ N(0, sigma * noise_scale)):
//   GNSS  p_ant = (x, y) + R (ax, ay); ENU = (p_ant + n [+ jump], n_alt) ->
//         WGS84 by GeographicLib::LocalCartesian(origin).Reverse;
//         v_enu = R (vx - r ay, vy + r ax) + n, v_up = n; heading = yaw + n.
//   IMU   f = (s.ax, s.ay, g) + b_a + n, w = (0, 0, r) + b_g + n; b_a, b_g drawn
//         N(0, bias sigma) at start and random-walking b += walk sqrt(dt) N(0,1)
//         per sample (dt = time since the previous sample).
//   Wheel contact-patch velocity in the body frame (x_w, y_w the wheel's
//         position from the CoG): v = (vx - r y_w, vy + r x_w), projected on
//         the wheel's heading (front: (cos steer, sin steer); rear: (1, 0)) + n.
//   Steering  s.steer + n.
// Every sample draws the same number of normals whatever the faults and
// options, and each sensor has its own child Rng (forked in the order GNSS,
// IMU, wheels, steering), so a fault or a disabled sensor does not change the
// numbers of anything else.
#pragma once

#include <array>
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
  double gravity_mps2 = 9.81;  // what z reads at rest on level ground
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
  // Forks the sensors' child generators from rng. Throws std::invalid_argument
  // on a bad config (rate <= 0, negative noise or latency, a bad fault window).
  SensorSuite(const SensorsConfig& cfg, const tracks::GeoOrigin& origin, Rng& rng);
  ~SensorSuite();
  void step(const World& world);
  // Appends the messages delivered up to now to in.imu/gnss/wheels/steering.
  void take(autonomy::SensorInputs& in);

  // The IMU's true biases now (for logging and consistency checks; the stack
  // never sees them).
  struct ImuBias {
    std::array<double, 3> accel_mps2{};
    std::array<double, 3> gyro_radps{};
  };
  ImuBias imu_bias() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace shark::sim
