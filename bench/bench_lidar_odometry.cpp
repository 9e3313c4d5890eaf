// LiDAR odometry per scan pair on realistic scans: a VLP-16 (sim::LidarSim,
// motion distortion on) on the car driving autocross_a at ~10 m/s, so the car
// moves ~1 m between scans. Each iteration registers one scan against its
// predecessor (the predecessor's preprocessing is untimed, as in steady
// operation every scan is preprocessed once and registered once). Counters:
// mean and max translation error of the delta against the ground truth, mean
// yaw error, the predicted 1-sigma (sqrt of the covariance's xy trace), and
// the share of valid results.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <vector>

#include "autonomy/localization/lidar_odometry.h"
#include "common/rng.h"
#include "sim/lidar.h"
#include "sim/world.h"
#include "tracks/stock.h"
#include "tracks/track.h"

namespace {

using namespace shark;
constexpr double kPi = std::numbers::pi;

struct Recorded {
  autonomy::LidarScan scan;
  double x, y, yaw;  // true pose at the scan's stamp
  double vx, vy, r;  // true body velocity at the stamp
};

// Pose at time t, linearly interpolated from the per-step history.
struct Sample {
  double t, x, y, yaw, vx, vy, r;
};

Recorded at(const std::vector<Sample>& h, const autonomy::LidarScan& scan) {
  std::size_t i = 0;
  while (i + 1 < h.size() && h[i + 1].t < scan.stamp_s) ++i;
  const Sample& a = h[i];
  const Sample& b = h[std::min(i + 1, h.size() - 1)];
  const double w = b.t > a.t ? std::clamp((scan.stamp_s - a.t) / (b.t - a.t), 0.0, 1.0) : 0.0;
  auto lerp = [w](double p, double q) { return p + w * (q - p); };
  return {scan,
          lerp(a.x, b.x),
          lerp(a.y, b.y),
          a.yaw + w * std::remainder(b.yaw - a.yaw, 2.0 * kPi),
          lerp(a.vx, b.vx),
          lerp(a.vy, b.vy),
          lerp(a.r, b.r)};
}

// Drives the start of autocross_a along its centreline at ~10 m/s and records the scans (once the
// car is above 8 m/s) with their true poses.
const std::vector<Recorded>& scans() {
  static const std::vector<Recorded> out = [] {
    const tracks::Track track = tracks::stock_track("autocross_a");
    sim::World world(track, sim::VehicleParams{}, sim::WorldConfig{});
    sim::LidarSim lidar(sim::lidar_preset("vlp16"), sim::SceneConfig{});
    Rng rng(42);
    std::vector<Sample> hist;
    std::vector<autonomy::LidarScan> raw;
    for (int step = 0; step < 6000 && raw.size() < 61; ++step) {
      if (step % 10 == 0) {
        // Pure pursuit on the centreline, 6 m look-ahead, so no cone is hit.
        const auto& v = world.vehicle();
        const auto& path = track.centerline;
        const auto proj = tracks::project(path, track.centerline_closed, {v.x_m, v.y_m});
        std::size_t k = proj.segment;
        for (int n = 0; n < static_cast<int>(path.size()); ++n) {
          if (std::hypot(path[k].x_m - v.x_m, path[k].y_m - v.y_m) > 6.0) break;
          k = (k + 1) % path.size();
        }
        const double dx = path[k].x_m - v.x_m, dy = path[k].y_m - v.y_m;
        const double alpha = std::atan2(dy, dx) - v.yaw_rad;
        const double ld = std::hypot(dx, dy);
        autonomy::ControlCommand c;
        c.throttle = v.vx_mps < 10.0 ? 0.6 : 0.0;
        c.steer_rad = std::atan(2.0 * world.params().wheelbase_m * std::sin(alpha) / ld);
        world.command(c);
      }
      world.step();
      const auto& v = world.vehicle();
      hist.push_back(
          {world.time_s(), v.x_m, v.y_m, v.yaw_rad, v.vx_mps, v.vy_mps, v.yaw_rate_radps});
      if (auto s = lidar.step(world, rng)) {
        if (world.vehicle().vx_mps > 8.0) raw.push_back(std::move(*s));
      }
    }
    std::vector<Recorded> rec;
    for (const auto& s : raw) rec.push_back(at(hist, s));
    return rec;
  }();
  return out;
}

Eigen::Vector3d relative(const Recorded& a, const Recorded& b) {
  const double c = std::cos(a.yaw), s = std::sin(a.yaw);
  const double dx = b.x - a.x, dy = b.y - a.y;
  return {c * dx + s * dy, -s * dx + c * dy, std::remainder(b.yaw - a.yaw, 2.0 * kPi)};
}

void run(benchmark::State& state, autonomy::RegistrationMethod method, bool deskew) {
  const auto& rec = scans();
  if (rec.size() < 3) {
    state.SkipWithError("no scans recorded");
    return;
  }
  autonomy::LidarOdometryConfig cfg;
  cfg.method = method;
  cfg.deskew = deskew;
  autonomy::LidarOdometry odo(cfg);
  std::size_t i = 0;
  double sum_err = 0.0, max_err = 0.0, sum_yaw = 0.0, points = 0.0, sum_std = 0.0;
  std::int64_t n = 0, valid = 0;
  for (auto _ : state) {
    const Recorded& a = rec[i];
    const Recorded& b = rec[i + 1];
    // Guess as an EKF would give it: the earlier scan's velocity over dt.
    const double dt = b.scan.stamp_s - a.scan.stamp_s;
    const Eigen::Vector3d guess(a.vx * dt, a.vy * dt, a.r * dt);
    state.PauseTiming();
    odo.reset();
    odo.process(a.scan, guess, {a.vx, a.vy, a.r});
    state.ResumeTiming();
    const auto res = odo.process(b.scan, guess, {b.vx, b.vy, b.r});
    benchmark::DoNotOptimize(res.delta);
    const Eigen::Vector3d truth = relative(a, b);
    const double e = std::hypot(res.delta.x() - truth.x(), res.delta.y() - truth.y());
    if (res.valid) {
      ++valid;
      sum_err += e;
      max_err = std::max(max_err, e);
      sum_std += std::sqrt(res.covariance(0, 0) + res.covariance(1, 1));
      sum_yaw += std::abs(std::remainder(res.delta.z() - truth.z(), 2.0 * kPi));
    }
    points += res.points;
    ++n;
    i = (i + 1) % (rec.size() - 1);
  }
  const double nv = std::max<std::int64_t>(valid, 1);
  state.counters["valid"] = static_cast<double>(valid) / static_cast<double>(n);
  state.counters["err_mean_m"] = sum_err / nv;
  state.counters["err_max_m"] = max_err;
  state.counters["yaw_err_mean_deg"] = sum_yaw / nv * 180.0 / kPi;
  state.counters["std_xy_mean_m"] = sum_std / nv;  // predicted, to compare with err_mean_m
  state.counters["points"] = points / static_cast<double>(n);
  state.counters["raw_points"] = static_cast<double>(rec[0].scan.points.size());
}

void BM_OdometryIcp(benchmark::State& s) { run(s, autonomy::RegistrationMethod::Icp, true); }
void BM_OdometryGicp(benchmark::State& s) { run(s, autonomy::RegistrationMethod::Gicp, true); }
void BM_OdometryNdt(benchmark::State& s) { run(s, autonomy::RegistrationMethod::Ndt, true); }
void BM_OdometryIcpNoDeskew(benchmark::State& s) {
  run(s, autonomy::RegistrationMethod::Icp, false);
}

BENCHMARK(BM_OdometryIcp)->Unit(benchmark::kMillisecond)->Iterations(60);
BENCHMARK(BM_OdometryGicp)->Unit(benchmark::kMillisecond)->Iterations(60);
BENCHMARK(BM_OdometryNdt)->Unit(benchmark::kMillisecond)->Iterations(60);
BENCHMARK(BM_OdometryIcpNoDeskew)->Unit(benchmark::kMillisecond)->Iterations(60);

}  // namespace

BENCHMARK_MAIN();
