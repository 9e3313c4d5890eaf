// What the car gives the autonomy stack, and what the stack gives back.
// These are the only types shared between sim/scenarios and autonomy; the
// sensor issues add point clouds, images, IMU, GNSS and wheel speeds here.
#pragma once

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
