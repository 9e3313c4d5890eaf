// Golden hashes of the LiDAR pipeline as `shark dataset colour` runs it: the
// scans, the detector (ground mask, clusters, cones) and the samples. Speed work on any of them
// must leave these bit for bit unchanged (issue 4); a deliberate change of the model regenerates
// them with
//   SHARK_PRINT_GOLDEN=1 build/bin/lidar_pipeline_golden_test
// Last regenerated in session 32: the scans' range noise is drawn otherwise
// (sim_lidar_golden_test says how), and a lone bin let into a ground line by
// the gap's allowance alone stays out of it when the next bin is back on the
// line's prediction (a cone's foot).
#include <gtest/gtest.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <optional>

#include "scenarios/dataset.h"

namespace shark::scenarios {
namespace {

struct Fnv {
  std::uint64_t h = 0xcbf29ce484222325ull;
  template <class T>
  void add(const T& v) {
    const auto* b = reinterpret_cast<const unsigned char*>(&v);
    for (std::size_t i = 0; i < sizeof(T); ++i) {
      h ^= b[i];
      h *= 0x100000001b3ull;
    }
  }
};

void print(const char* name, std::uint64_t h) {
  if (std::getenv("SHARK_PRINT_GOLDEN"))
    std::printf("%s: 0x%016llxull\n", name, static_cast<unsigned long long>(h));
}

// 3 s on generated track 5 under a fixed command (not the stack: a change
// of the planner must not move these hashes), the LiDAR stepped with the
// physics, every revolution through the detector, deskewed with the true
// velocity as the dataset does, and turned into a colour sample by the
// dataset's labelling.
TEST(LidarPipelineGolden, ScansGroundMasksDetectionsAndSamplesOfADrive) {
  const tracks::Track track = tracks::generate_track(5);
  sim::World w(track, sim::VehicleParams{}, sim::WorldConfig{});
  const sim::LidarConfig lc = sim::lidar_preset("vlp16");
  sim::LidarSim lidar(lc, sim::SceneConfig{});
  ColourDatasetConfig cfg;
  cfg.detector.mount = lc.mount;
  autonomy::LidarConeDetector detector(cfg.detector);
  Rng rng(3);
  Fnv scans, ground, cones, samples;
  int n = 0, made = 0;
  std::size_t detections = 0, ground_points = 0;
  autonomy::ControlCommand c;
  c.steer_rad = 0.04;
  c.throttle = 0.5;
  w.command(c);
  const int steps = static_cast<int>(3.0 / w.config().dt_s);
  for (int k = 0; k < steps; ++k) {
    w.step();
    const std::optional<autonomy::LidarScan> s = lidar.step(w, rng);
    if (!s) continue;
    scans.add(s->stamp_s);
    for (const auto& p : s->points) {
      scans.add(p.x_m);
      scans.add(p.y_m);
      scans.add(p.z_m);
      scans.add(p.intensity);
      scans.add(p.ring);
      scans.add(p.time_offset_s);
    }
    const sim::VehicleState& v = w.vehicle();
    autonomy::LidarDetectionDebug dbg;
    const autonomy::ConeObservations obs =
        detector.detect(*s, Eigen::Vector3d(v.vx_mps, v.vy_mps, v.yaw_rate_radps), &dbg);
    for (const std::uint8_t g : dbg.is_ground) ground.add(g);
    ground.add(dbg.clusters);
    ground_points += dbg.ground_points;
    cones.add(obs.stamp_s);
    for (const auto& o : obs.cones) {
      cones.add(o.x_m);
      cones.add(o.y_m);
      cones.add(o.color);
      cones.add(o.confidence);
      cones.add(o.var_x_m2);
      cones.add(o.var_y_m2);
    }
    detections += obs.cones.size();
    // The pose at the stamp is not kept here: the current one labels (the
    // hash only needs the same inputs each run).
    const PoseAt pose{v.x_m, v.y_m, v.yaw_rad};
    autonomy::ColourSample smp;
    if (make_colour_sample(obs.cones, pose, track, w.cones(), cfg, smp)) {
      samples.add(smp.xy);
      samples.add(smp.label);
      samples.add(smp.range_m);
      ++made;
    }
    ++n;
  }
  print("scans", scans.h);
  print("ground", ground.h);
  print("cones", cones.h);
  print("samples", samples.h);
  EXPECT_EQ(n, 30);
  EXPECT_GT(made, 20);
  EXPECT_GT(detections, 100u);
  EXPECT_GT(ground_points, 100000u);
  EXPECT_EQ(scans.h, 0xdcc7c7ecd72fd47bull);
  EXPECT_EQ(ground.h, 0x845b1daa6e4cbfbeull);
  EXPECT_EQ(cones.h, 0x7fad5dc10e63ea43ull);
  EXPECT_EQ(samples.h, 0x03f114ef2db6210full);
}

}  // namespace
}  // namespace shark::scenarios
