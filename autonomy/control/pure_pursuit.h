// Pure pursuit steering (Coulter 1992) on the rear-axle point, lookahead
// growing with speed, plus a PI speed controller to throttle/brake.
//   l_d   = clamp(lookahead_min + lookahead_gain * v, lookahead_min, lookahead_max)
//   alpha = bearing of the path point at distance l_d from the rear axle
//   delta = atan(2 L sin(alpha) / l_d)       (Snider 2009, eq. 2)
// so on a circle of radius R through the rear axle delta = atan(L / R).
// Speed, two modes:
// - PI (default): e = v_target - v; throttle = kp e + ki int(e) (conditional
//   integration as anti-windup); brake = brake_kp (-e) beyond a small deadband.
// - speed_feedforward: the speed profile's own acceleration as feed-forward,
//   a = a_profile + accel_kp (v_profile - v), with a_profile from the profile
//   between the nearest point and the preview point,
//   a_profile = (v_p^2 - v_n^2) / (2 d), v_profile the nearest point's speed;
//   a goes to the pedals through the force balance of the stack's vehicle
//   model (accel_to_pedals, plus the cornering resistance), as the MPC's
//   planned a_x does. The car then drives the profile itself (the PI loop
//   launches at full throttle and cruises a few tenths of m/s above it),
//   so pure pursuit and the MPC can be compared at the same speed profile
//   (Table II pair (a)).
#pragma once

#include <vector>

#include "autonomy/control/mpc_model.h"
#include "autonomy/io.h"

namespace shark::autonomy {

struct PurePursuitConfig {
  double lookahead_min_m = 3.0;
  double lookahead_gain_s = 0.25;  // lookahead = min + gain * speed
  double lookahead_max_m = 10.0;
  double wheelbase_m = 1.53;  // the stack's own vehicle model
  double cg_to_rear_m = 0.73;
  double max_steer_rad = 0.45;
  double speed_kp = 0.35;  // throttle per m/s of speed error
  double speed_ki = 0.05;
  double brake_kp = 0.25;           // brake per m/s of over-speed
  double brake_deadband_mps = 0.3;  // over-speed tolerated before braking [m/s]
  double speed_preview_m = 1.0;     // target speed taken this far past the nearest point [m],
                                    // so a profile starting at the current speed still accelerates
  bool speed_feedforward = false;   // the feed-forward mode above instead of the PI loop
  double accel_kp_ps = 2.0;         // feed-forward mode: m/s^2 per m/s of speed error [1/s]
  // The stack's vehicle model for the feed-forward mode's force balance; the
  // stack sets it to autonomy.mpc.problem.model (one model of the car).
  MpcVehicleModel model;
};

class PurePursuit {
 public:
  explicit PurePursuit(const PurePursuitConfig& cfg) : cfg_(cfg) {}
  // path in world frame, speeds per point; dt since last call for the integrator.
  ControlCommand control(const VehicleStateEstimate& state, const std::vector<PathPoint>& path,
                         const std::vector<double>& speeds, double dt_s);
  double last_lookahead_m() const { return last_lookahead_m_; }
  double last_target_speed_mps() const { return last_target_speed_mps_; }
  void reset() { integral_ = 0.0; }

 private:
  PurePursuitConfig cfg_;
  double integral_ = 0.0;
  double last_lookahead_m_ = 0.0;
  double last_target_speed_mps_ = 0.0;
};

}  // namespace shark::autonomy
