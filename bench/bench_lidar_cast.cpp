// Rays per second of the LiDAR ray caster: full revolutions over a 300-cone
// scene (two rings of 150 cones around a 15 m circle, the car on the
// centreline; flat ground), and the same in the lockstep loop.
#include <benchmark/benchmark.h>

#include <cmath>
#include <numbers>

#include "bench/ring_track.h"
#include "sim/lidar.h"
#include "sim/world.h"

namespace {

using shark::sim::LidarConfig;
using shark::sim::LidarSim;
using shark::sim::SceneConfig;
using shark::sim::World;

// One revolution from the resting car per iteration (LidarSim::scan_now).
void revolution(benchmark::State& state, const char* preset, double noise_m,
                const SceneConfig& scene = SceneConfig{}) {
  const shark::tracks::Track track = shark::bench::ring_track(300, 10);
  World w(track, shark::sim::VehicleParams{}, shark::sim::WorldConfig{});
  LidarConfig cfg = shark::sim::lidar_preset(preset);
  cfg.range_noise_m = noise_m;
  LidarSim lidar(cfg, scene);
  shark::Rng rng(1);
  std::int64_t rays = 0, points = 0;
  for (auto _ : state) {
    const auto scan = lidar.scan_now(w, rng);
    points += static_cast<std::int64_t>(scan.points.size());
    rays += static_cast<std::int64_t>(cfg.channels) * lidar.columns();
    benchmark::DoNotOptimize(scan.points.data());
  }
  state.counters["rays_per_s"] =
      benchmark::Counter(static_cast<double>(rays), benchmark::Counter::kIsRate);
  state.counters["points_per_scan"] =
      static_cast<double>(points) / static_cast<double>(state.iterations());
}

void BM_Vlp16Revolution300Cones(benchmark::State& s) { revolution(s, "vlp16", 0.0); }
void BM_Vlp16Revolution300ConesNoise(benchmark::State& s) { revolution(s, "vlp16", 0.015); }
void BM_Os64Revolution300Cones(benchmark::State& s) { revolution(s, "os64", 0.0); }
// Sloped, undulating ground (the iterative ground intersection).
void BM_Vlp16Revolution300ConesWavyGround(benchmark::State& s) {
  SceneConfig scene;
  scene.ground = {0.01, 0.005, 0.05, 25.0, 0.15};
  revolution(s, "vlp16", 0.0, scene);
}

// The LiDAR stepped with the physics (1 kHz) while the car drives the
// circle: 100 world steps and one VLP-16 revolution per iteration. The
// rays/s here include the physics step.
void BM_Vlp16InLoop300Cones(benchmark::State& state) {
  const shark::tracks::Track track = shark::bench::ring_track(300, 10);
  World w(track, shark::sim::VehicleParams{}, shark::sim::WorldConfig{});
  LidarSim lidar(shark::sim::lidar_preset("vlp16"), SceneConfig{});
  shark::Rng rng(1);
  const double steer = shark::sim::VehicleParams{}.wheelbase_m / 15.0;
  std::int64_t rays = 0;
  for (auto _ : state) {
    for (int i = 0; i < 100; ++i) {
      if (w.steps() % 10 == 0) {
        shark::autonomy::ControlCommand c;
        c.steer_rad = steer;
        c.throttle = w.vehicle().vx_mps < 8.0 ? 0.3 : 0.0;
        w.command(c);
      }
      w.step();
      auto scan = lidar.step(w, rng);
      benchmark::DoNotOptimize(scan);
    }
    rays += 16 * 1800;
  }
  state.counters["rays_per_s"] =
      benchmark::Counter(static_cast<double>(rays), benchmark::Counter::kIsRate);
}

BENCHMARK(BM_Vlp16Revolution300Cones)->Unit(benchmark::kMillisecond)->MinTime(1.0);
BENCHMARK(BM_Vlp16Revolution300ConesNoise)->Unit(benchmark::kMillisecond)->MinTime(1.0);
BENCHMARK(BM_Os64Revolution300Cones)->Unit(benchmark::kMillisecond)->MinTime(1.0);
BENCHMARK(BM_Vlp16Revolution300ConesWavyGround)->Unit(benchmark::kMillisecond)->MinTime(1.0);
BENCHMARK(BM_Vlp16InLoop300Cones)->Unit(benchmark::kMillisecond)->MinTime(1.0);

}  // namespace

BENCHMARK_MAIN();
