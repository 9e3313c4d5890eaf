// The detector on real ray-cast scans: the stock test field (paper Fig. 12)
// scanned by the simulated VLP-16 from the resting car, flat and sloped
// ground. Every cone within 15 m must be found (within 0.3 m) and nothing else.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <vector>

#include "autonomy/perception/lidar/lidar_cone_detector.h"
#include "sim/lidar.h"
#include "sim/world.h"
#include "tracks/stock.h"

namespace shark {
namespace {

struct SceneResult {
  int truth = 0, found = 0, false_positives = 0;
  double max_error_m = 0.0;
};

SceneResult run(const sim::SceneConfig& scene, std::uint64_t seed, double advance_yaw = 0.0) {
  tracks::Track track = tracks::stock_track("test_field");
  track.start.yaw_rad += advance_yaw;  // other views of the same field
  sim::World w(track, sim::VehicleParams{}, sim::WorldConfig{});
  const sim::LidarConfig lcfg = sim::lidar_preset("vlp16");
  sim::LidarSim lidar(lcfg, scene);
  Rng rng(seed);
  const autonomy::LidarScan scan = lidar.scan_now(w, rng);

  autonomy::LidarConeDetectorConfig dcfg;
  dcfg.mount = lcfg.mount;
  autonomy::LidarConeDetector det(dcfg);
  autonomy::LidarDetectionDebug dbg;
  const autonomy::ConeObservations obs = det.detect(scan, &dbg);

  const auto& v = w.vehicle();
  const double c = std::cos(v.yaw_rad), s = std::sin(v.yaw_rad);
  // The rings' heights above the ground at a cone: the sensor stands
  // mount.z_m above the ground under the CoG (the body is level).
  std::vector<double> tan_e;
  for (int i = 0; i < lcfg.channels; ++i)
    tan_e.push_back(std::tan(lcfg.elevations_rad.empty()
                                 ? lcfg.min_elevation_rad +
                                       i * (lcfg.max_elevation_rad - lcfg.min_elevation_rad) /
                                           (lcfg.channels - 1)
                                 : lcfg.elevations_rad[i]));
  const double sensor_z = scene.ground.height(v.x_m, v.y_m) + lcfg.mount.z_m;
  std::vector<std::pair<double, double>> truth;  // body frame, within 15 m
  for (const auto& cone : w.cones()) {
    const double dx = cone.x_m - v.x_m, dy = cone.y_m - v.y_m;
    const double bx = c * dx + s * dy, by = -s * dx + c * dy;
    // VLP-16 at 0.75 m on flat ground: the -3 deg ring meets the ground at
    // 14.3 m and the -1 deg ring passes over a small cone (0.325 m) closer
    // than 24 m, so a small cone past ~13 m from the sensor gets at most a
    // few base hits inside the ground threshold: required within 15 m of the
    // CoG and 13 m of the sensor. On a slope the same holds nearer uphill:
    // also required, some ring must cross the cone's near face from 0.07 m
    // above the ground there to its top (else its hits are
    // ground or nothing). The rest are reported.
    const double d = std::hypot(bx - lcfg.mount.x_m, by - lcfg.mount.y_m) - 0.1;
    const double base = scene.ground.height(cone.x_m, cone.y_m);
    const double top = sim::cone_shape(cone.role).height_m;
    bool seen = false;
    for (double t : tan_e) {
      const double above = sensor_z + d * t - base;
      seen |= above >= 0.07 && above <= top;
    }
    if (std::hypot(bx, by) > 15.0 || std::hypot(bx - 1.0, by) > 13.0) continue;
    if (seen)
      truth.emplace_back(bx, by);
    else
      std::printf("not required: no ring on the cone at (%.2f, %.2f)\n", bx, by);
  }
  // Big or small is told only within big_cone_max_range_m (size_known).
  int near_known = 0, far_unknown = 0;
  for (const auto& o : obs.cones) {
    const bool within = std::hypot(o.x_m, o.y_m) <= dcfg.big_cone_max_range_m;
    EXPECT_EQ(o.size_known, within) << "at (" << o.x_m << ", " << o.y_m << ")";
    near_known += within && o.size_known;
    far_unknown += !within && !o.size_known;
  }
  EXPECT_GT(near_known, 0);
  EXPECT_GT(far_unknown, 0);
  SceneResult r;
  r.truth = static_cast<int>(truth.size());
  for (auto [x, y] : truth) {
    double best = 1e9;
    for (const auto& o : obs.cones) best = std::min(best, std::hypot(o.x_m - x, o.y_m - y));
    if (best <= 0.3) {
      ++r.found;
      r.max_error_m = std::max(r.max_error_m, best);
    } else {
      std::printf("missed cone at (%.2f, %.2f), %.2f m\n", x, y, std::hypot(x, y));
    }
  }
  for (const auto& o : obs.cones) {
    if (std::hypot(o.x_m, o.y_m) > 15.0 - 0.3) continue;  // may be a true cone just past 15 m
    bool near = false;
    for (const auto& cone : w.cones()) {
      const double dx = cone.x_m - v.x_m, dy = cone.y_m - v.y_m;
      near |= std::hypot(c * dx + s * dy - o.x_m, -s * dx + c * dy - o.y_m) <= 0.3;
    }
    if (!near) {
      ++r.false_positives;
      std::printf("false positive at (%.2f, %.2f)\n", o.x_m, o.y_m);
    }
  }
  std::printf("cones within 15 m: %d, found %d, false positives %d, max error %.3f m\n", r.truth,
              r.found, r.false_positives, r.max_error_m);
  return r;
}

TEST(LidarDetectorScene, TestFieldFlatGround) {
  for (double yaw : {0.0, 0.7}) {
    const SceneResult r = run(sim::SceneConfig{}, 1, yaw);
    EXPECT_GT(r.truth, 10);
    EXPECT_EQ(r.found, r.truth);
    EXPECT_EQ(r.false_positives, 0);
  }
}

// 4 % / -2 % slopes (the car level on them): the near ground plane fitted
// first lets the sector lines start at the sloped ground near the car.
TEST(LidarDetectorScene, TestFieldSlopedUndulatingGround) {
  sim::SceneConfig scene;
  scene.ground.slope_x = 0.04;
  scene.ground.slope_y = -0.02;
  const SceneResult a = run(scene, 2);
  const SceneResult a2 = run(scene, 4, 0.7);
  EXPECT_GT(a2.truth, 10);
  EXPECT_EQ(a2.found, a2.truth);
  EXPECT_EQ(a2.false_positives, 0);
  EXPECT_GT(a.truth, 10);
  EXPECT_EQ(a.found, a.truth);
  EXPECT_EQ(a.false_positives, 0);
  scene.ground.undulation_amplitude_m = 0.05;
  const SceneResult b = run(scene, 3);
  const SceneResult b2 = run(scene, 5, 2.5);
  EXPECT_GT(b2.truth, 10);
  EXPECT_EQ(b2.found, b2.truth);
  EXPECT_EQ(b2.false_positives, 0);
  EXPECT_GT(b.truth, 10);
  EXPECT_EQ(b.found, b.truth);
  EXPECT_EQ(b.false_positives, 0);
}

// The same views over 40 range-noise draws each, flat and sloped: every cone
// a ring sees is found in every scan, with no false positive. (Before the
// ground lines kept a lone bump off them, a test-field cone 8.6 m away, seen
// only at its foot by one ring, was lost in 25 of the 80 flat scans.)
TEST(LidarDetectorScene, TestFieldOverNoiseDraws) {
  for (const bool sloped : {false, true}) {
    sim::SceneConfig scene;
    if (sloped) {
      scene.ground.slope_x = 0.04;
      scene.ground.slope_y = -0.02;
    }
    int truth = 0, found = 0, false_positives = 0;
    for (std::uint64_t seed = 1; seed <= 40; ++seed)
      for (double yaw : {0.0, 0.7}) {
        const SceneResult r = run(scene, seed, yaw);
        truth += r.truth;
        found += r.found;
        false_positives += r.false_positives;
      }
    EXPECT_GT(truth, 800) << (sloped ? "sloped" : "flat");
    EXPECT_EQ(found, truth) << (sloped ? "sloped" : "flat");
    EXPECT_EQ(false_positives, 0) << (sloped ? "sloped" : "flat");
  }
}
}  // namespace
}  // namespace shark
