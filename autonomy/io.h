// What the car gives the autonomy stack, and what the stack gives back.
// These are the only types shared between sim/scenarios and autonomy; the
// sensor issues add point clouds, images, IMU, GNSS and wheel speeds here.
#pragma once

#include <array>
#include <cstdint>
#include <vector>

namespace shark::autonomy {

enum class ObservedColor : std::uint8_t { Unknown, Left, Right, SmallOrange, BigOrange };

// One cone seen by perception, in the car's body frame (x forward, y left),
// at the car's reference point (centre of gravity).
struct ConeObservation {
  double x_m = 0.0;
  double y_m = 0.0;
  ObservedColor color = ObservedColor::Unknown;
  double confidence = 1.0;  // 0..1
  // Position uncertainty in the body frame [m^2] (0: not given).
  double var_x_m2 = 0.0;
  double var_y_m2 = 0.0;
  double cov_xy_m2 = 0.0;
  // Colour probabilities from a classifier (0 when not classified).
  double p_left = 0.0;
  double p_right = 0.0;
  // Whether the detector could tell a big cone from a small one here, so that
  // a cone it does not report BigOrange is small (the LiDAR: only within
  // LidarConeDetectorConfig::big_cone_max_range_m; farther its rings may
  // pass over a big cone's top).
  bool size_known = true;
};

struct ConeObservations {
  double stamp_s = 0.0;
  std::vector<ConeObservation> cones;
};

// The car's own state as the stack knows it. Until the localization issue
// lands this is the simulator's ground truth.
struct VehicleStateEstimate {
  double stamp_s = 0.0;
  double x_m = 0.0;  // world (local ENU) position of the CoG
  double y_m = 0.0;
  double yaw_rad = 0.0;
  double vx_mps = 0.0;  // body frame
  double vy_mps = 0.0;
  double yaw_rate_radps = 0.0;
  double steer_rad = 0.0;  // measured front wheel angle
};

// A known path in world coordinates (skidpad/acceleration layouts are known
// from the rules; a mapped track after lap 1).
struct PathPoint {
  double x_m = 0.0;
  double y_m = 0.0;
  double width_left_m = 1.5;
  double width_right_m = 1.5;
};

// ---- Raw sensor messages (what the car's drivers publish) ----------------
// Every message carries the time it was measured (stamp_s, simulation
// clock). A sensor with a fault may deliver late, repeat itself or carry NaN:
// the stack must check.

// Where a sensor sits on the car: position of its origin in the body frame
// (x forward, y left, z up from the ground under the CoG) and its attitude.
struct SensorMount {
  double x_m = 0.0;
  double y_m = 0.0;
  double z_m = 0.0;
  double roll_rad = 0.0;
  double pitch_rad = 0.0;
  double yaw_rad = 0.0;
};

// One LiDAR return in the sensor frame at the moment of its own firing
// (motion distortion is left in, as a real driver delivers it).
struct LidarPoint {
  float x_m = 0.0f;
  float y_m = 0.0f;
  float z_m = 0.0f;
  float intensity = 0.0f;      // 0..255, from the material's reflectivity
  std::uint16_t ring = 0;      // laser channel, 0 = lowest elevation
  float time_offset_s = 0.0f;  // firing time minus the scan's stamp_s (>= 0)
};

// A full revolution. stamp_s is the time of the first firing.
struct LidarScan {
  double stamp_s = 0.0;
  double duration_s = 0.1;  // one revolution
  std::vector<LidarPoint> points;
};

// IMU in the body frame at the CoG: specific force and angular rate.
struct ImuSample {
  double stamp_s = 0.0;
  std::array<double, 3> accel_mps2{};  // x, y, z (z reads +9.81 at rest)
  std::array<double, 3> gyro_radps{};  // roll, pitch, yaw rates
};

// GNSS receiver output: WGS84 position, ENU velocity, optional dual-antenna
// heading, with the receiver's own 1-sigma estimates.
struct GnssFix {
  double stamp_s = 0.0;
  double lat_deg = 0.0;
  double lon_deg = 0.0;
  double alt_m = 0.0;
  std::array<double, 3> vel_enu_mps{};
  bool has_heading = false;
  double heading_rad = 0.0;  // yaw of the car, ENU (counter-clockwise from east)
  double pos_std_m = 0.02;   // horizontal, per axis
  double vel_std_mps = 0.05;
  double heading_std_rad = 0.01;
};

// Wheel speeds at the contact patch (omega * r), m/s: FL, FR, RL, RR.
struct WheelSpeeds {
  double stamp_s = 0.0;
  std::array<double, 4> speed_mps{};
};

struct SteeringAngle {
  double stamp_s = 0.0;
  double angle_rad = 0.0;  // front wheel angle
};

// One camera frame: 8-bit RGB, row-major from the top-left pixel, no padding
// (rgb.size() == width * height * 3). stamp_s is the exposure time.
struct CameraImage {
  double stamp_s = 0.0;
  int width = 0;
  int height = 0;
  std::vector<std::uint8_t> rgb;
};

// Everything that arrived for the stack since its last step, oldest first
// within each list. Pointers/empty lists where nothing arrived.
struct SensorInputs {
  const VehicleStateEstimate* ground_truth = nullptr;  // only for ground-truth localization
  const ConeObservations* cones = nullptr;
  const LidarScan* lidar = nullptr;
  const CameraImage* camera = nullptr;
  std::vector<ImuSample> imu;
  std::vector<GnssFix> gnss;
  std::vector<WheelSpeeds> wheels;
  std::vector<SteeringAngle> steering;
};

// Remote emergency system and mission signals from the car's side.
struct AsSignals {
  bool res_go = false;         // RES "go" pressed (after the 5 s Ready wait, per rules)
  bool res_emergency = false;  // RES stop pressed
};

// The stack's command to the actuators.
struct ControlCommand {
  double stamp_s = 0.0;
  double steer_rad = 0.0;  // front wheel angle request
  double throttle = 0.0;   // 0..1 drive torque request fraction
  double brake = 0.0;      // 0..1 brake pressure fraction
  bool ebs = false;        // emergency brake system triggered
};

enum class AsState : std::uint8_t { Off, Ready, Driving, Finished, Emergency };
inline const char* to_string(AsState s) {
  switch (s) {
    case AsState::Off:
      return "off";
    case AsState::Ready:
      return "ready";
    case AsState::Driving:
      return "driving";
    case AsState::Finished:
      return "finished";
    case AsState::Emergency:
      return "emergency";
  }
  return "?";
}

}  // namespace shark::autonomy
