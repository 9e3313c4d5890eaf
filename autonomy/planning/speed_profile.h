// Speed profile along a path from its curvature and the friction limit:
// v <= sqrt(a_lat_max / |kappa|), then forward (acceleration) and backward
// (braking) passes of v^2 = v0^2 + 2 a ds.
#pragma once

#include <vector>

#include "autonomy/io.h"

namespace shark::autonomy {

struct SpeedProfileConfig {
  double max_speed_mps = 12.0;
  double max_lat_accel_mps2 = 7.0;   // below the tyres' limit (mu g ~ 14.7) for margin
  double max_accel_mps2 = 4.0;
  double max_decel_mps2 = 6.0;
  double end_speed_mps = 4.0;        // speed assumed at the end of a local path (unknown beyond)
};

// Speeds at each path point (same length as path). closed: the path is a loop.
std::vector<double> speed_profile(const std::vector<PathPoint>& path, const SpeedProfileConfig& cfg,
                                  double current_speed_mps, bool closed = false);

}  // namespace shark::autonomy
