// Real-time factor of the default scenario (scenarios/fsac_test_field.yaml:
// two FSAC laps of the paper's test field, ground-truth cones, pure pursuit,
// 1 kHz physics) run through the library without writing files or plots:
//   BM_GroundTruthLap  the ground-truth pose (no sensors simulated). Target >= 1000x.
//   BM_FullSensorLap   the file as it is: VLP-16 LiDAR ray casting, GNSS, IMU,
//                      wheels, steering, EKF with LiDAR odometry.
#include <benchmark/benchmark.h>

#include <string>

#include "scenarios/config_io.h"
#include "scenarios/runner/runner.h"

namespace sc = shark::scenarios;

namespace {

void run_lap(benchmark::State& state, const sc::Scenario& s) {
  const shark::tracks::Track track = sc::make_track(s);
  double sim_s = 0.0;
  std::uint64_t steps = 0;
  for (auto _ : state) {
    const sc::RunOutcome o = sc::simulate(s, track);
    benchmark::DoNotOptimize(o.state_hash);
    sim_s += o.sim_time_s;
    steps += o.physics_steps;
    if (o.result != "pass") state.SkipWithError(("run did not pass: " + o.reason).c_str());
  }
  // Simulated seconds per wall second over all iterations.
  state.counters["realtime_factor"] = benchmark::Counter(sim_s, benchmark::Counter::kIsRate);
  state.counters["physics_steps_per_s"] =
      benchmark::Counter(static_cast<double>(steps), benchmark::Counter::kIsRate);
}

sc::Scenario default_scenario() {
  return sc::load_scenario(std::string(SHARK_SOURCE_DIR) + "/scenarios/fsac_test_field.yaml");
}

}  // namespace

static void BM_GroundTruthLap(benchmark::State& state) {
  sc::Scenario s = default_scenario();
  s.autonomy.localization.mode = shark::autonomy::LocalizationMode::GroundTruth;
  s.criteria.max_localization_rmse_m = 0.0;
  s.criteria.max_heading_rmse_rad = 0.0;
  run_lap(state, s);
}
BENCHMARK(BM_GroundTruthLap)->Unit(benchmark::kMillisecond)->MinTime(2.0);

static void BM_FullSensorLap(benchmark::State& state) {
  // Speed only: the localization figures are judged by the scenario tests,
  // the run must still finish both laps cleanly.
  sc::Scenario s = default_scenario();
  s.criteria.max_localization_rmse_m = 0.0;
  s.criteria.max_heading_rmse_rad = 0.0;
  run_lap(state, s);
}
BENCHMARK(BM_FullSensorLap)->Unit(benchmark::kMillisecond)->MinTime(2.0);

BENCHMARK_MAIN();
