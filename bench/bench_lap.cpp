// Real-time factor of a ground-truth lap: the default scenario
// (scenarios/fsac_test_field.yaml: two FSAC laps of the paper's test field,
// ground-truth cones, pure pursuit, 1 kHz physics) run through the library
// without writing files or plots. Target: >= 1000x real time.
#include <benchmark/benchmark.h>

#include <string>

#include "scenarios/config_io.h"
#include "scenarios/runner/runner.h"

namespace sc = shark::scenarios;

static void BM_GroundTruthLap(benchmark::State& state) {
  const sc::Scenario s =
      sc::load_scenario(std::string(SHARK_SOURCE_DIR) + "/scenarios/fsac_test_field.yaml");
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
BENCHMARK(BM_GroundTruthLap)->Unit(benchmark::kMillisecond)->MinTime(2.0);

BENCHMARK_MAIN();
