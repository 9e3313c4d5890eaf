// The FS autonomous-system state machine (FS Rules DV 2.x: AS Off, Ready,
// Driving, Finished, Emergency) and mission logic (when the mission is done).
#pragma once

#include <cstdint>

#include "autonomy/io.h"

namespace shark::autonomy {

enum class MissionKind : std::uint8_t { FSAC, Autocross, Trackdrive, Acceleration, Skidpad };
const char* to_string(MissionKind m);
int mission_laps(MissionKind m);  // FSAC 2, autocross 1, trackdrive 10, acceleration/skidpad 1 run

struct MissionConfig {
  MissionKind kind = MissionKind::FSAC;
  double ready_wait_s = 5.0;          // rules: go accepted only 5 s after Ready
  double standstill_speed_mps = 0.1;  // below this the car counts as stopped
  double finish_decel_mps2 = 5.0;     // after the mission: the speed target falls at this rate
                                      // while the car keeps steering along its path, so it
                                      // stops on the track without locking wheels in a curve
  double finish_brake = 0.6;          // brake that holds the car once stopped (and in Finished)
  double ebs_brake = 1.0;
  double lap_min_distance_m = 50.0;  // a lap needs at least this much travel before it counts
  double lap_gate_radius_m = 4.0;    // start area radius for the stack's lap counter
  double acceleration_length_m = 75.0;
  double acceleration_run_out_m = 2.0;  // past the finish before braking, so the car crosses it [m]
  double finish_run_out_m = 8.0;  // loops: drive on this far past the start position after the
                                  // last lap so the car crosses the timing line (staged up to
                                  // this far behind it) before braking; +braking < 30 m [m]
  double skidpad_stop_m = 20.0;  // skidpad: the route's last this-many metres are the stop part [m]
};

// Owns AS state transitions: Off -> Ready (on start) -> Driving (RES go after
// ready_wait_s) -> Finished (mission done and standstill); any -> Emergency on
// RES stop (also from Finished, as in the FS rules) or a fault (from Ready or
// Driving). Emergency is terminal; Finished leaves only on RES stop.
class AsStateMachine {
 public:
  explicit AsStateMachine(const MissionConfig& cfg) : cfg_(cfg) {}
  void update(double t_s, const AsSignals& signals, bool mission_done, bool standstill, bool fault);
  AsState state() const { return state_; }
  double ready_since_s() const { return ready_since_s_; }

 private:
  MissionConfig cfg_;
  AsState state_ = AsState::Off;
  double ready_since_s_ = -1.0;
};

}  // namespace shark::autonomy
