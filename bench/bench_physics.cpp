// Steps per second of sim::World::step: the car driving a circle through a
// field of 300 cones (most asleep, as on a real track), and the car alone.
#include <benchmark/benchmark.h>

#include <cmath>
#include <numbers>

#include "bench/ring_track.h"
#include "sim/world.h"

namespace {

using shark::sim::VehicleParams;
using shark::sim::World;
using shark::sim::WorldConfig;

void drive(benchmark::State& state, int cones) {
  const shark::tracks::Track track = shark::bench::ring_track(cones);
  World w(track, VehicleParams{}, WorldConfig{});
  // Steer for the 15 m circle and hold ~8 m/s; command at 100 Hz like the stack.
  const double steer = VehicleParams{}.wheelbase_m / 15.0;
  std::int64_t steps = 0;
  for (auto _ : state) {
    if (steps % 10 == 0) {
      shark::autonomy::ControlCommand c;
      c.steer_rad = steer;
      c.throttle = w.vehicle().vx_mps < 8.0 ? 0.3 : 0.0;
      w.command(c);
    }
    w.step();
    ++steps;
  }
  benchmark::DoNotOptimize(w.state_hash());
  state.counters["steps_per_s"] =
      benchmark::Counter(static_cast<double>(steps), benchmark::Counter::kIsRate);
  state.counters["sim_s_per_s"] =
      benchmark::Counter(static_cast<double>(steps) * w.config().dt_s, benchmark::Counter::kIsRate);
}

void BM_StepCar300Cones(benchmark::State& state) { drive(state, 300); }
void BM_StepCarOnly(benchmark::State& state) { drive(state, 0); }

BENCHMARK(BM_StepCar300Cones)->MinTime(2.0);
BENCHMARK(BM_StepCarOnly)->MinTime(2.0);

}  // namespace

BENCHMARK_MAIN();
