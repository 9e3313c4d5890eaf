// Speed profile along a path from its curvature and the friction limit:
// v <= sqrt(a_lat_max / |kappa|), then forward (acceleration) and backward
// (braking) passes of v^2 = v0^2 + 2 a ds.
#pragma once

#include <vector>

#include "autonomy/io.h"

namespace shark::autonomy {

struct SpeedProfileConfig {
  double max_speed_mps = 12.0;
  double max_lat_accel_mps2 = 7.0;  // below the tyres' limit (mu g ~ 14.7) for margin
  double max_accel_mps2 = 4.0;
  double max_decel_mps2 = 6.0;
  double end_speed_mps = 4.0;        // speed assumed at the end of a local path (unknown beyond)
  double curvature_stencil_m = 1.0;  // circumcircle through points this far either side [m]
  // Friction ellipse (the g-g diagram): where the path's lateral demand
  // v^2 kappa takes part of the tyres' grip, the acceleration and braking the
  // profile plans shrink to a * sqrt(1 - (v^2 kappa / friction_accel)^2), so
  // the car does not drive out of (or brake into) a tight corner at full
  // lateral load. 0 = off (longitudinal and lateral limits independent).
  double friction_accel_mps2 = 0.0;  // [m/s^2] combined grip, e.g. mu g
  // Steering headroom: in a bend whose kinematic steer angle atan(L |kappa|)
  // takes most of the steering's range, the car has little left to correct
  // running wide (FSO20's 4.6 m bend takes 71 % of 0.45 rad; the whole-stack
  // car slid out there with the steering at its stop and touched cones on the
  // way out). There the lateral limit shrinks with the steering left:
  //   a_lat * clamp((delta_max - atan(L |kappa|)) / (steer_reserve delta_max), 0.1, 1)
  // (no change while steer_reserve of the range is left; 0.1: a floor so that
  // a bend tighter than the steering allows still gets a crawl speed).
  double max_steer_rad = 0.0;  // [rad] front-wheel steering limit; 0 = off
  double wheelbase_m = 1.53;   // [m]
  double steer_reserve = 0.6;  // [-] share of max_steer_rad below which a_lat shrinks
};

// Speeds at each path point (same length as path). closed: the path is a loop.
// Open paths start at current_speed_mps and end at cfg.end_speed_mps; closed
// paths are periodic (current_speed_mps unused).
std::vector<double> speed_profile(const std::vector<PathPoint>& path, const SpeedProfileConfig& cfg,
                                  double current_speed_mps, bool closed = false);
// Same, into a caller-owned buffer (no allocation once it has grown).
void speed_profile(const std::vector<PathPoint>& path, const SpeedProfileConfig& cfg,
                   double current_speed_mps, bool closed, std::vector<double>& out);

// Signed curvature [1/m] of the circle through a, b, c (+ = turning left):
// kappa = 2 (b-a) x (c-b) / (|ab| |bc| |ac|).
double circumcircle_curvature(const PathPoint& a, const PathPoint& b, const PathPoint& c);

}  // namespace shark::autonomy
