// EKF predict+update cycles per second (issue 3 target: >= 100,000), and the
// Localizer's cost per 50 Hz stack step with the runner's message mix.
#include <benchmark/benchmark.h>

#include <cmath>

#include "autonomy/localization/ekf.h"
#include "autonomy/localization/localizer.h"
#include "common/rng.h"

namespace {

using shark::autonomy::Ekf;

Ekf make_ekf() {
  Ekf ekf;
  Ekf::State x0;
  x0 << 0, 0, 0, 8.0, 0, 8.0 / 15.0;
  ekf.initialize(0.0, x0, Ekf::Cov::Identity() * 0.01);
  return ekf;
}

// One IMU-rate prediction (5 ms) followed by a 2-D position update.
void BM_PredictPositionUpdate(benchmark::State& state) {
  Ekf ekf = make_ekf();
  shark::Rng rng(1);
  double t = 0.0;
  const Eigen::Matrix2d R = Eigen::Matrix2d::Identity() * 4e-4;
  for (auto _ : state) {
    t += 0.005;
    ekf.predict(t, 0.0, 64.0 / 15.0);
    const Eigen::Vector2d z(ekf.state()(0) + 0.02 * rng.normal(),
                            ekf.state()(1) + 0.02 * rng.normal());
    benchmark::DoNotOptimize(ekf.update_position(z, R));
  }
  state.counters["cycles_per_s"] =
      benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_PredictPositionUpdate);

// Prediction followed by a body-velocity update (wheels).
void BM_PredictBodyVelocityUpdate(benchmark::State& state) {
  Ekf ekf = make_ekf();
  shark::Rng rng(2);
  double t = 0.0;
  const Eigen::Matrix2d R = Eigen::Matrix2d::Identity() * 2.5e-3;
  for (auto _ : state) {
    t += 0.005;
    ekf.predict(t, 0.0, 64.0 / 15.0);
    benchmark::DoNotOptimize(
        ekf.update_body_velocity({8.0 + 0.05 * rng.normal(), 0.05 * rng.normal()}, R));
  }
  state.counters["cycles_per_s"] =
      benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_PredictBodyVelocityUpdate);

// One stack step of the Localizer: 4 IMU, 2 wheel, 2 steering messages and a
// GNSS fix every 5th step, 50 ms late (so it is fused by rewind and replay).
void BM_LocalizerStep(benchmark::State& state) {
  using namespace shark::autonomy;
  Localizer loc(LocalizationConfig{});
  shark::Rng rng(3);
  int k = 0;
  for (auto _ : state) {
    ++k;
    const double t = k * 0.02;
    SensorInputs in;
    for (int i = 3; i >= 0; --i)
      in.imu.push_back({t - i * 0.005,
                        {0.05 * rng.normal(), 0.05 * rng.normal(), 9.81},
                        {0, 0, 0.002 * rng.normal()}});
    for (int i = 1; i >= 0; --i) {
      const double s = 0.02 * rng.normal();
      in.wheels.push_back({t - i * 0.01, {s, s, s, s}});
      in.steering.push_back({t - i * 0.01, 0.001 * rng.normal()});
    }
    if (k % 5 == 0) {
      GnssFix g;
      g.stamp_s = t - 0.05;
      g.lat_deg = 39.9575 + 1e-7 * rng.normal();
      g.lon_deg = 116.3087 + 1e-7 * rng.normal();
      g.alt_m = 50.0;
      g.has_heading = true;
      in.gnss.push_back(g);
    }
    loc.process(t, in);
    benchmark::DoNotOptimize(loc.estimate());
  }
  state.counters["steps_per_s"] =
      benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_LocalizerStep);

}  // namespace

BENCHMARK_MAIN();
