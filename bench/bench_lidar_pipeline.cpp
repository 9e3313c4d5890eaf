// The LiDAR cone pipeline per VLP-16 scan of a stock track (autocross_a, the
// car at its start, flat ground, 2 cm range noise): ground removal alone and
// ground removal + clustering. The colour CNN is timed by its own benchmark.
#include <benchmark/benchmark.h>

#include "autonomy/perception/lidar/lidar_cone_detector.h"
#include "sim/lidar.h"
#include "sim/world.h"
#include "tracks/stock.h"

namespace {

shark::autonomy::LidarScan stock_scan() {
  const shark::tracks::Track track = shark::tracks::stock_track("autocross_a");
  shark::sim::World w(track, shark::sim::VehicleParams{}, shark::sim::WorldConfig{});
  shark::sim::LidarSim lidar(shark::sim::lidar_preset("vlp16"), shark::sim::SceneConfig{});
  shark::Rng rng(1);
  return lidar.scan_now(w, rng);
}

void BM_Vlp16GroundRemoval(benchmark::State& state) {
  const auto scan = stock_scan();
  shark::autonomy::LidarConeDetector det{shark::autonomy::LidarConeDetectorConfig{}};
  for (auto _ : state) benchmark::DoNotOptimize(det.ground_mask(scan).data());
  state.counters["points"] = static_cast<double>(scan.points.size());
}

void BM_Vlp16GroundRemovalAndClustering(benchmark::State& state) {
  const auto scan = stock_scan();
  shark::autonomy::LidarConeDetector det{shark::autonomy::LidarConeDetectorConfig{}};
  std::size_t cones = 0;
  for (auto _ : state) {
    const auto obs = det.detect(scan);
    cones = obs.cones.size();
    benchmark::DoNotOptimize(obs.cones.data());
  }
  state.counters["cones"] = static_cast<double>(cones);
}

BENCHMARK(BM_Vlp16GroundRemoval)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Vlp16GroundRemovalAndClustering)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
