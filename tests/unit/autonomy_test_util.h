// Synthetic tracks and cone frames for the autonomy tests (no tracks/ or sim/
// dependency: autonomy stays testable on its own).
#pragma once

#include <cmath>
#include <numbers>
#include <vector>

#include "autonomy/io.h"

namespace shark::autonomy::testutil {

struct WorldCone {
  double x, y;
  ObservedColor color;
};

// The paper's test field: centerline radius 15 m, 4 m wide, 19 pairs,
// counter-clockwise (Left = inner ring).
inline std::vector<WorldCone> test_field(double radius = 15.0, double width = 4.0, int pairs = 19) {
  std::vector<WorldCone> cones;
  for (int i = 0; i < pairs; ++i) {
    const double a = 2.0 * std::numbers::pi * i / pairs;
    cones.push_back({(radius - width / 2) * std::cos(a), (radius - width / 2) * std::sin(a),
                     ObservedColor::Left});
    cones.push_back({(radius + width / 2) * std::cos(a), (radius + width / 2) * std::sin(a),
                     ObservedColor::Right});
  }
  return cones;
}

// What a ground-truth sensor sees: cones within range and ahead (180 deg fov),
// in the body frame of a car at (x, y, yaw).
inline ConeObservations observe(const std::vector<WorldCone>& cones, double x, double y, double yaw,
                                double stamp, double range = 20.0) {
  ConeObservations obs;
  obs.stamp_s = stamp;
  const double c = std::cos(yaw), s = std::sin(yaw);
  for (const WorldCone& k : cones) {
    const double bx = c * (k.x - x) + s * (k.y - y);
    const double by = -s * (k.x - x) + c * (k.y - y);
    if (bx <= 0.0 || std::hypot(bx, by) > range) continue;
    obs.cones.push_back({bx, by, k.color, 1.0});
  }
  return obs;
}

inline VehicleStateEstimate pose(double x, double y, double yaw, double v = 0.0, double t = 0.0) {
  VehicleStateEstimate st;
  st.stamp_s = t;
  st.x_m = x;
  st.y_m = y;
  st.yaw_rad = yaw;
  st.vx_mps = v;
  return st;
}

}  // namespace shark::autonomy::testutil
