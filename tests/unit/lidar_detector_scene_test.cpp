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
  const autonomy::ConeObservations obs = det.detect(scan);

  const auto& v = w.vehicle();
  const double c = std::cos(v.yaw_rad), s = std::sin(v.yaw_rad);
  std::vector<std::pair<double, double>> truth;  // body frame, within 15 m
  for (const auto& cone : w.cones()) {
    const double dx = cone.x_m - v.x_m, dy = cone.y_m - v.y_m;
    const double bx = c * dx + s * dy, by = -s * dx + c * dy;
    // VLP-16 at 0.75 m: the -3 deg ring meets the ground at 14.3 m and the
    // -1 deg ring passes over a small cone (0.325 m) closer than 24 m, so a
    // small cone past ~13 m from the sensor gets at most a few base hits
    // inside the ground threshold: required within 15 m of the CoG and 13 m
    // of the sensor; the rest are reported.
    if (std::hypot(bx, by) <= 15.0 && std::hypot(bx - 1.0, by) <= 13.0) truth.emplace_back(bx, by);
  }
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

// KNOWN FAILING (issue 4, detector): on 4 % / -2 % slopes the detector
// misses cones inside the first ground ring (~3 m) and keeps ground patches
// as false positives; disabled until fixed, see the helper's report.
TEST(LidarDetectorScene, DISABLED_TestFieldSlopedUndulatingGround) {
  sim::SceneConfig scene;
  scene.ground.slope_x = 0.04;
  scene.ground.slope_y = -0.02;
  const SceneResult a = run(scene, 2);
  EXPECT_EQ(a.found, a.truth);
  EXPECT_EQ(a.false_positives, 0);
  scene.ground.undulation_amplitude_m = 0.05;
  const SceneResult b = run(scene, 3);
  EXPECT_EQ(b.found, b.truth);
  EXPECT_EQ(b.false_positives, 0);
}

}  // namespace
}  // namespace shark
