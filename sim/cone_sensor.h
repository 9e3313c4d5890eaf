// Ground-truth cone perception: the cones within range and field of view of
// the car, in its body frame, with optional position noise and misses. Stands
// in for LiDAR/camera perception until those issues land.
#pragma once

#include "autonomy/io.h"
#include "common/rng.h"
#include "sim/world.h"

namespace shark::sim {

struct ConeSensorConfig {
  double rate_hz = 20.0;
  double range_m = 20.0;
  double fov_rad = 3.14159265358979;  // full horizontal field of view, centred ahead
  double position_noise_m = 0.0;      // std dev, each axis
  double miss_probability = 0.0;      // per cone per frame
  bool report_color = true;           // false: every cone Unknown
};

// The colour a perfect classifier reports for a cone of this role.
autonomy::ObservedColor observed_color(tracks::ConeRole role);

autonomy::ConeObservations sense_cones(const World& world, const ConeSensorConfig& cfg, Rng& rng);

// Ground-truth state estimate (until the EKF issue lands).
autonomy::VehicleStateEstimate true_state(const World& world);

}  // namespace shark::sim
