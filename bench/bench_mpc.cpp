// MPC solve time per control step, closed loop at 20 Hz on the paper's test
// field (tracks::stock_track("test_field"): 15 m radius circle, 4 m wide) in
// the Box2D world (1 kHz physics, the sim's brush-tyre car with its actuator
// delay and lag), ground-truth state, the known centerline as the path (a 50 m
// window, as the stack follows it after lap 1) and a speed profile capped at
// max speed. From standstill, 60 s of driving per run.
// Counters: median / p99 / max solve time [ms] of MpcController::control()
// (wall clock here, never inside the simulation), Ipopt iterations per solve,
// the fraction of solves that hit the iteration or time cap, failures, and how
// well it drove: lateral error RMS over the last 30 s, mean speed, DOO.
// Also the solves by Ipopt iterations, and BM_MpcPlanAgreement: a candidate
// solver setting against a reference on the same inputs (plans, commands).
// Targets (issue 6): median <= 3 ms, p99 <= 10 ms on one core.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <vector>

#include "autonomy/control/mpc.h"
#include "autonomy/planning/speed_profile.h"
#include "sim/world.h"
#include "tracks/stock.h"

namespace au = shark::autonomy;

namespace {

// CPU time of this thread: what one core spends, without the waits of a
// shared machine.
double thread_cpu_ms() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return 1e3 * static_cast<double>(ts.tv_sec) + 1e-6 * static_cast<double>(ts.tv_nsec);
}

double percentile(std::vector<double> v, double q) {
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<std::size_t>(q * static_cast<double>(v.size())))];
}

struct Figures {
  double cpu_median_ms = 0, cpu_p99_ms = 0;
  double median_ms = 0, p99_ms = 0, max_ms = 0, iters = 0, cap_fraction = 0;
  double ey_rms_m = 0, mean_speed_mps = 0;
  std::uint64_t failures = 0, fallback_steps = 0, solves = 0;
  int doo = 0;
  bool cheap_clock = false;              // Ipopt's clocks through autonomy/control/ipopt_clock.h
  std::vector<int> iteration_histogram;  // solves by Ipopt iterations (last bin: >= size - 1)
};

// The closed loop's fixed parts: the test field, its centerline as the
// known route, the speed profile's settings.
struct Loop {
  shark::tracks::Track track = shark::tracks::stock_track("test_field");
  std::vector<au::PathPoint> route;
  au::SpeedProfileConfig sp;
  double spacing = 0.0;
  explicit Loop(double max_speed_mps) {
    for (const auto& c : track.centerline)
      route.push_back({c.x_m, c.y_m, c.width_left_m, c.width_right_m});
    sp.max_speed_mps = max_speed_mps;
    sp.max_lat_accel_mps2 = 11.0;
    sp.end_speed_mps = max_speed_mps;
    spacing = track.length_m() / static_cast<double>(route.size());
  }
  // The controller's inputs now: the route's window (4 points behind the
  // nearest, 50 m ahead), its speed profile, the true state.
  au::VehicleStateEstimate inputs(const shark::sim::World& world,
                                  std::vector<au::PathPoint>& window,
                                  std::vector<double>& speeds) const {
    const shark::sim::VehicleState& v = world.vehicle();
    const std::size_t n = route.size();
    std::size_t near = 0;
    double best = INFINITY;
    for (std::size_t j = 0; j < n; ++j) {
      const double d = std::hypot(route[j].x_m - v.x_m, route[j].y_m - v.y_m);
      if (d < best) best = d, near = j;
    }
    window.clear();
    const int ahead = static_cast<int>(50.0 / spacing);
    for (int j = -4; j <= ahead; ++j) window.push_back(route[(near + n + j) % n]);
    au::speed_profile(window, sp, v.vx_mps, false, speeds);
    au::VehicleStateEstimate st;
    st.stamp_s = world.time_s();
    st.x_m = v.x_m, st.y_m = v.y_m, st.yaw_rad = v.yaw_rad;
    st.vx_mps = v.vx_mps, st.vy_mps = v.vy_mps, st.yaw_rate_radps = v.yaw_rate_radps;
    st.steer_rad = v.steer_rad;
    return st;
  }
};

Figures run(const au::MpcConfig& cfg, double max_speed_mps, double seconds) {
  const Loop loop(max_speed_mps);
  const shark::tracks::Track& track = loop.track;
  shark::sim::World world(track, shark::sim::VehicleParams{}, shark::sim::WorldConfig{});
  au::MpcController mpc(cfg);
  std::vector<au::PathPoint> window;
  std::vector<double> speeds;
  std::vector<double> times_ms, cpu_ms;
  Figures f;
  f.iteration_histogram.assign(8, 0);
  const double dt = 0.05;
  const int steps = static_cast<int>(seconds / dt);
  const int sub = static_cast<int>(std::lround(dt / world.config().dt_s));
  double ey2 = 0.0, speed_sum = 0.0;
  int tail = 0;
  for (int i = 0; i < steps; ++i) {
    const au::VehicleStateEstimate st = loop.inputs(world, window, speeds);
    const auto t0 = std::chrono::steady_clock::now();
    const double c0 = thread_cpu_ms();
    const au::ControlCommand cmd = mpc.control(st, window, speeds, dt);
    cpu_ms.push_back(thread_cpu_ms() - c0);
    ++f.iteration_histogram[std::clamp(mpc.diagnostics().iterations, 0,
                                       static_cast<int>(f.iteration_histogram.size()) - 1)];
    const auto t1 = std::chrono::steady_clock::now();
    times_ms.push_back(std::chrono::duration<double, std::milli>(t1 - t0).count());
    world.command(cmd);
    for (int k = 0; k < sub; ++k) world.step();
    if (i >= steps / 2) {
      const auto pr =
          shark::tracks::project(track.centerline, track.centerline_closed,
                                 Eigen::Vector2d(world.vehicle().x_m, world.vehicle().y_m));
      const double ey = pr.lateral_m;
      ey2 += ey * ey;
      speed_sum += world.vehicle().vx_mps;
      ++tail;
    }
  }
  f.median_ms = percentile(times_ms, 0.5);
  f.p99_ms = percentile(times_ms, 0.99);
  f.max_ms = percentile(times_ms, 1.0);
  f.cpu_median_ms = percentile(cpu_ms, 0.5);
  f.cpu_p99_ms = percentile(cpu_ms, 0.99);
  const au::MpcDiagnostics& d = mpc.diagnostics();
  f.cheap_clock = mpc.cheap_ipopt_clock();
  f.solves = d.solves;
  f.iters = static_cast<double>(d.total_iterations) / static_cast<double>(d.solves);
  f.cap_fraction = static_cast<double>(d.cap_hits) / static_cast<double>(d.solves);
  f.failures = d.failures;
  f.fallback_steps = d.fallback_steps;
  f.ey_rms_m = std::sqrt(ey2 / tail);
  f.mean_speed_mps = speed_sum / tail;
  for (const auto& c : world.cones()) f.doo += c.down_or_out ? 1 : 0;
  return f;
}

// The same closed loop driven by a reference controller, with a candidate
// fed the same inputs every step (its warm start is its own): how far the
// candidate's plans and commands are from the reference's. Used to check
// that a faster solver setting gives the same plans (to solver tolerance).
struct Agreement {
  double max_steer_plan_rad = 0, max_ax_plan_mps2 = 0, max_vx_plan_mps = 0;
  double max_steer_cmd_rad = 0, max_pedal_cmd = 0;
  int status_mismatches = 0;
  double ref_iters = 0, new_iters = 0, ref_cpu_median_ms = 0, new_cpu_median_ms = 0;
};

Agreement agreement(const au::MpcConfig& ref_cfg, const au::MpcConfig& new_cfg,
                    double max_speed_mps, double seconds) {
  const Loop loop(max_speed_mps);
  shark::sim::World world(loop.track, shark::sim::VehicleParams{}, shark::sim::WorldConfig{});
  au::MpcController ref(ref_cfg), cand(new_cfg);
  std::vector<au::PathPoint> window;
  std::vector<double> speeds, ref_ms, new_ms;
  const double dt = 0.05;
  const int steps = static_cast<int>(seconds / dt);
  const int sub = static_cast<int>(std::lround(dt / world.config().dt_s));
  Agreement a;
  for (int i = 0; i < steps; ++i) {
    const au::VehicleStateEstimate st = loop.inputs(world, window, speeds);
    double c0 = thread_cpu_ms();
    const au::ControlCommand cmd = ref.control(st, window, speeds, dt);
    ref_ms.push_back(thread_cpu_ms() - c0);
    c0 = thread_cpu_ms();
    const au::ControlCommand cmd2 = cand.control(st, window, speeds, dt);
    new_ms.push_back(thread_cpu_ms() - c0);
    auto good = [](au::MpcStatus s) {
      return s == au::MpcStatus::Solved || s == au::MpcStatus::Acceptable;
    };
    if (good(ref.diagnostics().status) != good(cand.diagnostics().status)) ++a.status_mismatches;
    const auto& p = ref.plan();
    const auto& q = cand.plan();
    for (std::size_t k = 0; k < p.size(); ++k) {
      a.max_steer_plan_rad =
          std::max(a.max_steer_plan_rad, std::abs(p[k].steer_rad - q[k].steer_rad));
      a.max_ax_plan_mps2 = std::max(a.max_ax_plan_mps2, std::abs(p[k].ax_mps2 - q[k].ax_mps2));
      a.max_vx_plan_mps = std::max(a.max_vx_plan_mps, std::abs(p[k].vx_mps - q[k].vx_mps));
    }
    a.max_steer_cmd_rad = std::max(a.max_steer_cmd_rad, std::abs(cmd.steer_rad - cmd2.steer_rad));
    a.max_pedal_cmd = std::max({a.max_pedal_cmd, std::abs(cmd.throttle - cmd2.throttle),
                                std::abs(cmd.brake - cmd2.brake)});
    world.command(cmd);
    for (int k = 0; k < sub; ++k) world.step();
  }
  a.ref_iters = static_cast<double>(ref.diagnostics().total_iterations) /
                static_cast<double>(ref.diagnostics().solves);
  a.new_iters = static_cast<double>(cand.diagnostics().total_iterations) /
                static_cast<double>(cand.diagnostics().solves);
  a.ref_cpu_median_ms = percentile(ref_ms, 0.5);
  a.new_cpu_median_ms = percentile(new_ms, 0.5);
  return a;
}

void report(benchmark::State& state, const char* name, const Figures& f) {
  state.counters["median_ms"] = f.median_ms;
  state.counters["p99_ms"] = f.p99_ms;
  state.counters["max_ms"] = f.max_ms;
  state.counters["cpu_median_ms"] = f.cpu_median_ms;
  state.counters["cpu_p99_ms"] = f.cpu_p99_ms;
  state.counters["iters_per_solve"] = f.iters;
  state.counters["cap_fraction"] = f.cap_fraction;
  state.counters["failures"] = static_cast<double>(f.failures);
  state.counters["fallback_steps"] = static_cast<double>(f.fallback_steps);
  state.counters["ey_rms_m"] = f.ey_rms_m;
  state.counters["mean_speed_mps"] = f.mean_speed_mps;
  state.counters["doo"] = f.doo;
  std::printf(
      "%s: solves %llu wall median %.2f ms p99 %.2f ms max %.2f ms (thread cpu median %.2f ms "
      "p99 %.2f ms), %.2f iterations/solve, cap %.4f, "
      "failures %llu, fallback steps %llu; e_y RMS %.3f m, mean speed %.2f m/s, DOO %d; "
      "Ipopt's clocks %s\n",
      name, static_cast<unsigned long long>(f.solves), f.median_ms, f.p99_ms, f.max_ms,
      f.cpu_median_ms, f.cpu_p99_ms, f.iters, f.cap_fraction,
      static_cast<unsigned long long>(f.failures),
      static_cast<unsigned long long>(f.fallback_steps), f.ey_rms_m, f.mean_speed_mps, f.doo,
      f.cheap_clock ? "ipopt_clock.cpp's (a getrusage a ms)" : "Ipopt's own (a getrusage a call)");
  std::printf("%s: solves by iterations", name);
  for (std::size_t i = 0; i < f.iteration_histogram.size(); ++i)
    std::printf(" %zu%s: %d", i, i + 1 == f.iteration_histogram.size() ? "+" : "",
                f.iteration_histogram[i]);
  std::printf("\n");
}

}  // namespace

// One solver variant on the test field at arg 0 m/s.
static void run_variant(benchmark::State& state, const au::MpcConfig& cfg, const char* label) {
  Figures f;
  for (auto _ : state) f = run(cfg, static_cast<double>(state.range(0)), 60.0);
  report(state, label, f);
}

// arg 0: max speed [m/s]
static void BM_MpcTestField(benchmark::State& state) {
  run_variant(state, au::MpcConfig{}, "test_field");
}
BENCHMARK(BM_MpcTestField)->Arg(10)->Arg(12)->Iterations(1)->Unit(benchmark::kSecond);

static void BM_MpcTestFieldMonotoneMu(benchmark::State& state) {
  au::MpcConfig cfg;
  cfg.adaptive_mu = false;
  run_variant(state, cfg, "test_field monotone mu");
}
BENCHMARK(BM_MpcTestFieldMonotoneMu)->Arg(12)->Iterations(1)->Unit(benchmark::kSecond);

static void BM_MpcTestFieldQualityFunctionMu(benchmark::State& state) {
  au::MpcConfig cfg;
  cfg.loqo_mu_oracle = false;
  run_variant(state, cfg, "test_field quality-function mu oracle");
}
BENCHMARK(BM_MpcTestFieldQualityFunctionMu)->Arg(12)->Iterations(1)->Unit(benchmark::kSecond);

static void BM_MpcTestFieldCold(benchmark::State& state) {
  au::MpcConfig cfg;
  cfg.warm_start = false;
  run_variant(state, cfg, "test_field cold start");
}
BENCHMARK(BM_MpcTestFieldCold)->Arg(12)->Iterations(1)->Unit(benchmark::kSecond);

static void report_agreement(benchmark::State& state, const char* name, const Agreement& a) {
  state.counters["max_steer_plan_rad"] = a.max_steer_plan_rad;
  state.counters["max_ax_plan_mps2"] = a.max_ax_plan_mps2;
  state.counters["max_steer_cmd_rad"] = a.max_steer_cmd_rad;
  state.counters["status_mismatches"] = a.status_mismatches;
  state.counters["ref_cpu_median_ms"] = a.ref_cpu_median_ms;
  state.counters["new_cpu_median_ms"] = a.new_cpu_median_ms;
  std::printf(
      "%s: max |d steer| %.2e rad, |d a_x| %.2e m/s^2, |d U| %.2e m/s over the plans; "
      "commands: |d steer| %.2e rad, |d pedal| %.2e; ok/failed mismatches %d; iterations/solve "
      "%.2f -> %.2f, thread cpu median %.2f -> %.2f ms\n",
      name, a.max_steer_plan_rad, a.max_ax_plan_mps2, a.max_vx_plan_mps, a.max_steer_cmd_rad,
      a.max_pedal_cmd, a.status_mismatches, a.ref_iters, a.new_iters, a.ref_cpu_median_ms,
      a.new_cpu_median_ms);
}

// ref against cand on the same inputs at arg 0 m/s for 60 s.
static void run_agreement(benchmark::State& state, const au::MpcConfig& ref,
                          const au::MpcConfig& cand, const char* name) {
  Agreement a;
  for (auto _ : state) a = agreement(ref, cand, static_cast<double>(state.range(0)), 60.0);
  report_agreement(state, name, a);
}

// The defaults against Ipopt's own mu_min (1e-11), a solver built anew per
// solve (OptimizeTNLP) and Ipopt's own MUMPS interface, i.e. the solver
// settings before 2026-12-13's speed-ups (the derivative code is the same in
// both).
// arg 0: max speed [m/s]
static void BM_MpcPlanAgreement(benchmark::State& state) {
  au::MpcConfig ref;
  ref.min_barrier = 1e-11;
  ref.reuse_solver = false;
  ref.cached_analysis = false;
  run_agreement(state, ref, au::MpcConfig{}, "plan agreement");
}
BENCHMARK(BM_MpcPlanAgreement)->Arg(12)->Iterations(1)->Unit(benchmark::kSecond);

// MUMPS through Ipopt's MA27 interface with the analysis kept
// (ma27_on_mumps.h) against Ipopt's own MUMPS interface, which analyses the
// pattern on every solve; the rest as the defaults. Same inputs each step.
// arg 0: max speed [m/s]
static void BM_MpcCachedAnalysis(benchmark::State& state) {
  au::MpcConfig ref;
  ref.cached_analysis = false;
  run_agreement(state, ref, au::MpcConfig{}, "cached analysis vs Ipopt's MUMPS interface");
}
BENCHMARK(BM_MpcCachedAnalysis)->Arg(12)->Iterations(1)->Unit(benchmark::kSecond);

BENCHMARK_MAIN();
