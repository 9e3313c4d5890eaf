// The LiDAR cone pipeline per VLP-16 scan of a stock track (autocross_a, the
// car at its start, flat ground, 2 cm range noise), on one core: ground
// removal alone, ground removal + clustering, and the whole pipeline the
// stack runs (LidarConePerception::process: detector + the shipped colour
// CNN, libtorch on one thread), without and with deskew (body velocity
// 10 m/s forward, 0.3 rad/s yaw rate). Targets (issue 4): whole pipeline
// <= 5 ms, ground removal <= 2 ms. And `shark dataset colour`'s loop on one
// core (target >= 1,000 samples/s): the first 100 samples of generated track
// 1 (drive, cast, deskew + detect, label).
#include <benchmark/benchmark.h>

#include "autonomy/perception/lidar/lidar_cone_detector.h"
#include "autonomy/perception/lidar/lidar_cone_perception.h"
#include "scenarios/dataset.h"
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
  shark::autonomy::LidarDetectionDebug dbg;
  det.detect(scan, &dbg);
  state.counters["cones"] = static_cast<double>(cones);
  state.counters["clusters"] = static_cast<double>(dbg.clusters);
  state.counters["non_ground"] = static_cast<double>(dbg.input_points - dbg.ground_points);
}

// Arg 0: no deskew (zero velocity); 1: deskew at (10 m/s, 0, 0.3 rad/s).
void BM_Vlp16WholePipeline(benchmark::State& state) {
  const auto scan = stock_scan();
  shark::autonomy::LidarPerceptionConfig cfg;
  cfg.colour_model = SHARK_SOURCE_DIR "/autonomy/models/colour_fsac.pt";
  shark::autonomy::LidarConePerception perception(cfg);
  const Eigen::Vector3d vel =
      state.range(0) ? Eigen::Vector3d(10.0, 0.0, 0.3) : Eigen::Vector3d::Zero();
  std::size_t cones = 0, coloured = 0;
  for (auto _ : state) {
    const auto obs = perception.process(scan, vel);
    cones = obs.cones.size();
    benchmark::DoNotOptimize(obs.cones.data());
  }
  for (const auto& c : perception.process(scan, vel).cones)
    coloured += c.color != shark::autonomy::ObservedColor::Unknown;
  state.counters["cones"] = static_cast<double>(cones);
  state.counters["coloured"] = static_cast<double>(coloured);
  state.SetLabel(state.range(0) ? "deskew" : "no deskew");
}

void BM_ColourDatasetSamples(benchmark::State& state) {
  shark::scenarios::ColourDatasetConfig cfg;
  cfg.tracks = 1;
  cfg.seed = 1;
  cfg.samples_per_track = 100;
  std::int64_t samples = 0;
  for (auto _ : state) {
    const auto out = shark::scenarios::generate_colour_dataset(cfg);
    samples += static_cast<std::int64_t>(out.size());
    benchmark::DoNotOptimize(out.data());
  }
  state.counters["samples_per_s"] =
      benchmark::Counter(static_cast<double>(samples), benchmark::Counter::kIsRate);
}

BENCHMARK(BM_Vlp16GroundRemoval)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Vlp16GroundRemovalAndClustering)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Vlp16WholePipeline)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_ColourDatasetSamples)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
