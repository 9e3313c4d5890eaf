// Cost of the proprioceptive sensors per physics step. SensorSuite::step needs
// a World that advances, so the pair (World::step alone, World::step +
// SensorSuite::step + take) is measured; the difference is the sensors' cost.
// Default rates: GNSS 10 Hz, IMU 200 Hz, wheels and steering 100 Hz on the
// 1 kHz physics step; the car drives a gentle curve on an empty field.
#include <benchmark/benchmark.h>

#include "sim/sensors.h"
#include "sim/world.h"

namespace {

shark::autonomy::ControlCommand curve() {
  shark::autonomy::ControlCommand c;
  c.steer_rad = 0.05;
  c.throttle = 0.1;
  return c;
}

void BM_WorldStepOnly(benchmark::State& state) {
  shark::tracks::Track track;
  track.name = "bench";
  shark::sim::World world(track, shark::sim::VehicleParams{}, shark::sim::WorldConfig{});
  world.command(curve());
  for (auto _ : state) {
    world.step();
    benchmark::DoNotOptimize(world.vehicle().x_m);
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_WorldStepOnly);

// Arg 1: a NoiseScaled fault on every sensor for the whole run (the schedule is
// walked on each sample).
void BM_WorldStepWithSensors(benchmark::State& state) {
  shark::tracks::Track track;
  track.name = "bench";
  shark::sim::World world(track, shark::sim::VehicleParams{}, shark::sim::WorldConfig{});
  world.command(curve());
  shark::sim::SensorsConfig cfg;
  if (state.range(0) != 0) {
    shark::sim::FaultWindow w;
    w.kind = shark::sim::FaultKind::NoiseScaled;
    w.factor = 2.0;
    for (auto* f : {&cfg.gnss.faults, &cfg.imu.faults, &cfg.wheels.faults, &cfg.steering.faults})
      f->windows.push_back(w);
  }
  shark::Rng rng(1);
  shark::sim::SensorSuite suite(cfg, track.origin, rng);
  shark::autonomy::SensorInputs in;
  for (auto _ : state) {
    world.step();
    suite.step(world);
    suite.take(in);
    in.imu.clear();
    in.gnss.clear();
    in.wheels.clear();
    in.steering.clear();
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_WorldStepWithSensors)->Arg(0)->Arg(1);

}  // namespace

BENCHMARK_MAIN();
