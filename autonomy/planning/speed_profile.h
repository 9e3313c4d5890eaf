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
