// The stack's mapper (autonomy/mapping/cone_mapper.h): body-frame frames in,
// mapped cones back in the body frame of another pose, and the lap closing
// into the track's centerline once the car has come round.
#include "autonomy/mapping/cone_mapper.h"

#include <gtest/gtest.h>

#include <cmath>

#include "common/rng.h"

using namespace shark::autonomy;

namespace {

struct Ring {
  double R = 25.0, hw = 1.6;
  std::vector<std::pair<double, double>> left, right;
  Ring() {
    for (int i = 0; i < 48; ++i) {
      const double a = 2.0 * M_PI * i / 48;
      left.push_back({(R - hw) * std::cos(a), (R - hw) * std::sin(a)});
      right.push_back({(R + hw) * std::cos(a), (R + hw) * std::sin(a)});
    }
  }
  VehicleStateEstimate pose(double a) const {
    VehicleStateEstimate p;
    p.x_m = R * std::cos(a);
    p.y_m = R * std::sin(a);
    p.yaw_rad = a + M_PI / 2;
    return p;
  }
  // What a LiDAR-like sensor at `p` reports: cones within `range` (12 m) and
  // `half_fov` of the heading (all round), body frame, noisy.
  ConeObservations frame(const VehicleStateEstimate& p, shark::Rng& rng, double range = 12.0,
                         double half_fov = M_PI) const {
    ConeObservations f;
    const double c = std::cos(p.yaw_rad), s = std::sin(p.yaw_rad);
    auto add = [&](const std::vector<std::pair<double, double>>& side, ObservedColor col) {
      for (const auto& [x, y] : side) {
        const double dx = x - p.x_m, dy = y - p.y_m;
        if (std::hypot(dx, dy) > range) continue;
        if (std::abs(std::remainder(std::atan2(dy, dx) - p.yaw_rad, 2.0 * M_PI)) > half_fov)
          continue;
        ConeObservation o;
        o.x_m = c * dx + s * dy + 0.03 * rng.normal();
        o.y_m = -s * dx + c * dy + 0.03 * rng.normal();
        o.var_x_m2 = 0.01;
        o.var_y_m2 = 0.0025;
        o.color = col;
        o.p_left = col == ObservedColor::Left ? 0.9 : 0.1;
        o.p_right = 1.0 - o.p_left;
        f.cones.push_back(o);
      }
    };
    add(left, ObservedColor::Left);
    add(right, ObservedColor::Right);
    return f;
  }
};

}  // namespace

TEST(ConeMapper, MapsFramesAndClosesTheLap) {
  const Ring ring;
  MappingConfig cfg;
  cfg.enabled = true;
  ConeMapper mapper(cfg);
  shark::Rng rng(11);
  bool closed_early = false;
  const int steps = 400;  // one lap at 0.39 m per step
  for (int k = 0; k <= steps + 20; ++k) {
    const double a = 2.0 * M_PI * k / steps;
    const auto p = ring.pose(a);
    mapper.update(p);
    if (k < steps / 2 && mapper.lap_closed()) closed_early = true;
    mapper.add(ring.frame(p, rng), p, MapSensor::Lidar);
  }
  EXPECT_FALSE(closed_early);
  ASSERT_TRUE(mapper.lap_closed());
  EXPECT_NEAR(mapper.centerline()->length_m, 2.0 * M_PI * ring.R, 0.02 * 2.0 * M_PI * ring.R);
  EXPECT_NEAR(mapper.driven_m(), 2.0 * M_PI * ring.R * (steps + 20) / steps, 1.0);

  // From a pose a quarter lap on, the mapped cones in its body frame are the
  // true cones within range, with their colours.
  const auto p = ring.pose(M_PI / 2);
  const auto& cones = mapper.planner_cones(p);
  std::size_t expected = 0;
  for (const auto* side : {&ring.left, &ring.right})
    for (const auto& [x, y] : *side) expected += std::hypot(x - p.x_m, y - p.y_m) <= 25.0;
  EXPECT_EQ(cones.cones.size(), expected);
  const double c = std::cos(p.yaw_rad), s = std::sin(p.yaw_rad);
  for (const auto& o : cones.cones) {
    const double wx = p.x_m + c * o.x_m - s * o.y_m, wy = p.y_m + s * o.x_m + c * o.y_m;
    const double r = std::hypot(wx, wy);
    const bool left = std::abs(r - (ring.R - ring.hw)) < 0.1;
    const bool right = std::abs(r - (ring.R + ring.hw)) < 0.1;
    EXPECT_TRUE(left || right) << r;
    EXPECT_EQ(o.color, left ? ObservedColor::Left : ObservedColor::Right);
    EXPECT_GT(o.confidence, 0.9);
    EXPECT_GT(o.var_x_m2, 0.0);
  }
}

// The simulator's ground-truth cone sensor reports the cones ahead only
// (within 20 m and 90 deg of the heading, its defaults): its frames clear the
// map only there. Taken as LiDAR frames (cleared all round within 12 m) the
// cones beside and behind the car were cleared as it passed them (the test
// field kept 9 of 40).
TEST(ConeMapper, GroundTruthFramesClearOnlyWhereTheSensorLooks) {
  const Ring ring;
  MappingConfig cfg;
  cfg.enabled = true;
  std::size_t mapped[2] = {0, 0};
  for (const MapSensor sensor : {MapSensor::GroundTruth, MapSensor::Lidar}) {
    ConeMapper mapper(cfg);
    shark::Rng rng(12);
    const int steps = 400;
    for (int k = 0; k <= steps; ++k) {
      const auto p = ring.pose(2.0 * M_PI * k / steps);
      mapper.update(p);
      mapper.add(ring.frame(p, rng, 20.0, M_PI / 2), p, sensor);
    }
    mapped[sensor == MapSensor::Lidar] = mapper.grid().cones().size();
    if (sensor == MapSensor::GroundTruth) {
      EXPECT_TRUE(mapper.lap_closed());
    }
  }
  EXPECT_EQ(mapped[0], ring.left.size() + ring.right.size());
  EXPECT_LT(mapped[1], (ring.left.size() + ring.right.size()) / 2);
}

// Camera frames from one viewpoint repeat one box's pixel error (generated
// track 16, autocross: the car crawling to its stop 14 m short of a cone put
// five frames of a box two pixels low 0.74 m short of it, a ghost): the map
// takes a camera frame only once the car has moved camera_keyframe_m or
// turned camera_keyframe_rad since the last one it took. LiDAR frames all count.
TEST(ConeMapper, CameraFramesFromOneViewpointCountOnce) {
  MappingConfig cfg;
  cfg.enabled = true;
  ConeObservations f;
  ConeObservation o;
  o.x_m = 13.95;  // body frame; the pose below is the origin: a cell centre
  o.y_m = -1.85;
  o.var_x_m2 = 0.46 * 0.46;
  o.var_y_m2 = 0.09 * 0.09;
  o.confidence = 0.75;
  f.cones.push_back(o);
  VehicleStateEstimate stopped;
  ConeMapper still(cfg);
  for (int i = 0; i < 5; ++i) still.add(f, stopped, MapSensor::Camera);
  ConeMapper once(cfg);
  once.add(f, stopped, MapSensor::Camera);
  EXPECT_EQ(still.frames(), 1u);
  EXPECT_GT(once.grid().log_odds(13.95, -1.85), 0.0);
  EXPECT_DOUBLE_EQ(still.grid().log_odds(13.95, -1.85), once.grid().log_odds(13.95, -1.85));
  EXPECT_TRUE(still.grid().cones().empty());
  // Moved far enough, or turned, the next frame counts.
  VehicleStateEstimate moved = stopped, turned = stopped;
  moved.x_m = cfg.camera_keyframe_m;
  turned.yaw_rad = cfg.camera_keyframe_rad;
  still.add(f, moved, MapSensor::Camera);
  still.add(f, turned, MapSensor::Camera);
  EXPECT_EQ(still.frames(), 3u);
  // LiDAR frames from one place each count.
  ConeMapper lidar(cfg);
  for (int i = 0; i < 3; ++i) lidar.add(f, stopped, MapSensor::Lidar);
  EXPECT_EQ(lidar.frames(), 3u);
}
