#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <numbers>

#include "autonomy/stack.h"
#include "autonomy_test_util.h"
#include "common/rng.h"

using namespace shark::autonomy;
using namespace shark::autonomy::testutil;

namespace {

std::vector<WorldCone> corridor() {
  std::vector<WorldCone> cones;
  for (double x = 0.0; x <= 80.0; x += 5.0) {
    cones.push_back({x, 1.5, ObservedColor::Left});
    cones.push_back({x, -1.5, ObservedColor::Right});
  }
  return cones;
}

// A kinematic bicycle on the rear axle, good enough to close the loop round
// the stack at moderate lateral acceleration (the real car is sim/'s job).
struct KinematicCar {
  double xr = 0.0, yr = 0.0, yaw = 0.0, v = 0.0;
  double lr = 0.73, wheelbase = 1.53, mass = 230.0;
  VehicleStateEstimate state(double t) const {
    return pose(xr + lr * std::cos(yaw), yr + lr * std::sin(yaw), yaw, v, t);
  }
  void step(const ControlCommand& cmd, double dt) {
    const double a = (3200.0 * cmd.throttle - 5500.0 * cmd.brake) / mass;
    const int sub = 10;
    for (int i = 0; i < sub; ++i) {
      const double h = dt / sub;
      xr += v * std::cos(yaw) * h;
      yr += v * std::sin(yaw) * h;
      yaw += v * std::tan(cmd.steer_rad) / wheelbase * h;
      v = std::max(0.0, v + a * h);
    }
  }
  void place_cog(double x, double y, double heading) {
    yaw = heading;
    xr = x - lr * std::cos(yaw);
    yr = y - lr * std::sin(yaw);
  }
};

}  // namespace

TEST(Stack, StartsBrakedWaitsForGoThenDrivesStraight) {
  Stack stack({});
  const auto cones = corridor();
  const auto st = pose(2.0, 0.0, 0.0);
  const auto frame = observe(cones, 2.0, 0.0, 0.0, 0.0);
  auto cmd = stack.step(0.0, st, &frame, {});
  EXPECT_EQ(stack.state(), AsState::Ready);
  EXPECT_DOUBLE_EQ(cmd.brake, 1.0);
  EXPECT_DOUBLE_EQ(cmd.throttle, 0.0);
  cmd = stack.step(2.0, st, &frame, {.res_go = true});
  EXPECT_EQ(stack.state(), AsState::Ready);  // too early
  cmd = stack.step(5.0, st, &frame, {.res_go = true});
  EXPECT_EQ(stack.state(), AsState::Driving);
  EXPECT_GT(cmd.throttle, 0.0);
  EXPECT_DOUBLE_EQ(cmd.brake, 0.0);
  EXPECT_NEAR(cmd.steer_rad, 0.0, 1e-6);
  EXPECT_FALSE(cmd.ebs);
  EXPECT_TRUE(stack.diagnostics().path_valid);
  EXPECT_GT(stack.diagnostics().target_speed_mps, 0.0);
  EXPECT_GT(stack.local_path().size(), 20u);
  // RES stop -> EBS.
  cmd = stack.step(5.02, st, nullptr, {.res_emergency = true});
  EXPECT_EQ(stack.state(), AsState::Emergency);
  EXPECT_TRUE(cmd.ebs);
  EXPECT_DOUBLE_EQ(cmd.brake, 1.0);
}

TEST(Stack, LosingThePathTriggersEmergency) {
  StackConfig cfg;
  Stack stack(cfg);
  const auto cones = corridor();
  const auto frame = observe(cones, 2.0, 0.0, 0.0, 0.0);
  const auto st = pose(2.0, 0.0, 0.0, 3.0);
  stack.step(0.0, st, &frame, {});
  stack.step(5.0, st, &frame, {.res_go = true});
  ASSERT_EQ(stack.state(), AsState::Driving);
  ConeObservations empty;
  double t = 5.0;
  for (; t < 5.0 + cfg.no_path_fault_s + cfg.planner.memory_s + 1.0 &&
         stack.state() == AsState::Driving;
       t += 0.02) {
    empty.stamp_s = t;
    stack.step(t, st, &empty, {});
  }
  EXPECT_EQ(stack.state(), AsState::Emergency);
  EXPECT_GT(t, 5.0 + cfg.no_path_fault_s);
}

// Closed loop on the paper's test field: two laps, then a stop.
TEST(Stack, FsacTwoLapsOnTheTestFieldThenStandstill) {
  const auto cones = test_field();
  StackConfig cfg;
  Stack stack(cfg);
  KinematicCar car;
  // Staged on the centerline, 3 m before angle 0, heading counter-clockwise.
  const double a0 = -3.0 / 15.0;
  car.place_cog(15.0 * std::cos(a0), 15.0 * std::sin(a0), a0 + std::numbers::pi / 2);
  const double dt = 1.0 / cfg.rate_hz;
  double max_err = 0.0, unwrapped = 0.0, prev_angle = a0;
  double dist_after_finish = 0.0;
  int last_frame = -1;
  bool crossed_finish = false;
  double t = 0.0;
  for (int k = 0; k < 60 * 50 && stack.state() != AsState::Finished; ++k) {
    t = k * dt;
    const auto st = car.state(t);
    ConeObservations frame;
    const ConeObservations* fp = nullptr;
    if (static_cast<int>(t * 20.0) != last_frame) {
      last_frame = static_cast<int>(t * 20.0);
      frame = observe(cones, st.x_m, st.y_m, st.yaw_rad, t);
      fp = &frame;
    }
    const auto cmd = stack.step(t, st, fp, {.res_go = t >= 5.0});
    EXPECT_FALSE(cmd.ebs);
    const double px = car.xr, py = car.yr;
    car.step(cmd, dt);
    if (stack.state() == AsState::Driving)
      max_err = std::max(max_err, std::abs(std::hypot(st.x_m, st.y_m) - 15.0));
    const double ang = std::atan2(st.y_m, st.x_m);
    double d = ang - prev_angle;
    while (d > std::numbers::pi) d -= 2 * std::numbers::pi;
    while (d < -std::numbers::pi) d += 2 * std::numbers::pi;
    unwrapped += d;
    prev_angle = ang;
    // The timing line is at angle 0; two laps are done when it is crossed the third time.
    if (!crossed_finish && unwrapped > 4.0 * std::numbers::pi) crossed_finish = true;
    if (crossed_finish) dist_after_finish += std::hypot(car.xr - px, car.yr - py);
  }
  EXPECT_EQ(stack.state(), AsState::Finished);
  EXPECT_EQ(stack.diagnostics().laps_counted, 2);
  EXPECT_TRUE(crossed_finish);
  EXPECT_LT(dist_after_finish, 30.0);
  EXPECT_LT(max_err, 0.5);
  EXPECT_LT(car.v, cfg.mission.standstill_speed_mps);
  std::printf("test field: finished at t=%.2f s, max |e_y|=%.3f m, stop %.1f m after the line\n", t,
              max_err, dist_after_finish);
}

// Acceleration along a known route: stops after 75 m, within the stop zone.
TEST(Stack, AccelerationFollowsTheKnownRouteAndStops) {
  std::vector<PathPoint> route;
  for (double x = 0.0; x <= 175.0; x += 1.0) route.push_back({x, 0.0, 1.5, 1.5});
  StackConfig cfg;
  cfg.mission.kind = MissionKind::Acceleration;
  Stack stack(cfg, route);
  KinematicCar car;
  car.place_cog(-0.3, 0.4, 0.05);  // a little off and askew
  const double dt = 1.0 / cfg.rate_hz;
  double max_err_after_20 = 0.0, t = 0.0;
  for (int k = 0; k < 60 * 50 && stack.state() != AsState::Finished; ++k) {
    t = k * dt;
    const auto st = car.state(t);
    const auto cmd = stack.step(t, st, nullptr, {.res_go = t >= 5.0});
    car.step(cmd, dt);
    if (st.x_m > 20.0) max_err_after_20 = std::max(max_err_after_20, std::abs(st.y_m));
  }
  EXPECT_EQ(stack.state(), AsState::Finished);
  const double x_stop = car.state(t).x_m;
  EXPECT_GT(x_stop, 75.0);
  EXPECT_LT(x_stop, 75.0 + 30.0);
  EXPECT_LT(max_err_after_20, 0.1);
  std::printf("acceleration: finished at t=%.2f s, stopped at x=%.1f m\n", t, x_stop);
}

// Skidpad: the known figure-of-eight route crosses itself at the centre; the
// route index only moves forwards, so the car does right x2, left x2, exits.
TEST(Stack, SkidpadFollowsTheFigureOfEight) {
  const double r = 15.25 / 2.0 + 1.5;  // lane centre radius (FS: 15.25 m inner diameter, 3 m lane)
  std::vector<PathPoint> route;
  for (double x = -15.0; x < 0.0; x += 0.5) route.push_back({x, 0.0, 1.5, 1.5});
  const int n = 120;
  for (int lap = 0; lap < 2; ++lap)  // right circle, clockwise round (0, -r)
    for (int i = 0; i < n; ++i) {
      const double a = std::numbers::pi / 2 - 2.0 * std::numbers::pi * i / n;
      route.push_back({r * std::cos(a), -r + r * std::sin(a), 1.5, 1.5});
    }
  for (int lap = 0; lap < 2; ++lap)  // left circle, counter-clockwise round (0, r)
    for (int i = 0; i < n; ++i) {
      const double a = -std::numbers::pi / 2 + 2.0 * std::numbers::pi * i / n;
      route.push_back({r * std::cos(a), r + r * std::sin(a), 1.5, 1.5});
    }
  for (double x = 0.0; x <= 25.0; x += 0.5) route.push_back({x, 0.0, 1.5, 1.5});

  StackConfig cfg;
  cfg.mission.kind = MissionKind::Skidpad;
  Stack stack(cfg, route);
  KinematicCar car;
  car.place_cog(-14.0, 0.0, 0.0);
  const double dt = 1.0 / cfg.rate_hz;
  double t = 0.0, yaw_min = 0.0, max_err = 0.0, max_x = 0.0, max_y = 0.0, max_t = 0.0;
  for (int k = 0; k < 120 * 50 && stack.state() != AsState::Finished; ++k) {
    t = k * dt;
    const auto st = car.state(t);
    const auto cmd = stack.step(t, st, nullptr, {.res_go = t >= 5.0});
    car.step(cmd, dt);
    yaw_min = std::min(yaw_min, car.yaw);
    double d = 1e9;
    for (const auto& p : route) d = std::min(d, std::hypot(p.x_m - st.x_m, p.y_m - st.y_m));
    if (d > max_err) max_x = st.x_m, max_y = st.y_m, max_t = t;
    max_err = std::max(max_err, d);
  }
  std::printf("skidpad: max error at (%.2f, %.2f), t=%.2f\n", max_x, max_y, max_t);
  EXPECT_EQ(stack.state(), AsState::Finished);
  EXPECT_LT(yaw_min, -4.0 * std::numbers::pi + 0.3);  // two full right-hand circles
  EXPECT_NEAR(car.yaw, 0.0, 0.3);                     // and two left ones back
  EXPECT_GT(car.state(t).x_m, 0.0);
  // Pure pursuit cuts the curvature reversal at the centre (measured 0.61 m
  // with the defaults); the car (~1.4 m wide) must stay inside the 3 m lane.
  EXPECT_LT(max_err, 1.5 - 0.7);
  std::printf("skidpad: finished at t=%.2f s, max distance from route %.3f m, stop at x=%.1f m\n",
              t, max_err, car.state(t).x_m);
}

// The sensor path in ground-truth mode gives the same commands as the
// ground-truth shortcut.
TEST(Stack, SensorStepInGroundTruthModeEqualsTheShortcut) {
  StackConfig cfg;
  cfg.localization.mode = LocalizationMode::GroundTruth;
  Stack a(cfg), b(cfg);
  const auto cones = corridor();
  KinematicCar car;
  car.place_cog(2.0, 0.0, 0.0);
  for (int k = 0; k < 500; ++k) {
    const double t = k * 0.02;
    const auto st = car.state(t);
    const auto frame = observe(cones, st.x_m, st.y_m, st.yaw_rad, t);
    SensorInputs in;
    in.ground_truth = &st;
    in.cones = &frame;
    const AsSignals sig{.res_go = t >= 5.0};
    const auto ca = a.step(t, in, sig);
    const auto cb = b.step(t, st, &frame, sig);
    ASSERT_EQ(ca.steer_rad, cb.steer_rad) << t;
    ASSERT_EQ(ca.throttle, cb.throttle) << t;
    ASSERT_EQ(ca.brake, cb.brake) << t;
    EXPECT_EQ(a.estimate().x_m, st.x_m);
    car.step(ca, 0.02);
  }
  EXPECT_EQ(a.state(), AsState::Driving);
  EXPECT_EQ(a.diagnostics().localization, "ground truth");
}

// On the EKF: the stack drives on the estimate; when every velocity/position
// source goes silent while Driving, localization is lost and the stack
// brakes with the EBS after localization_fault_s.
TEST(Stack, LosingLocalizationWhileDrivingTriggersEmergency) {
  StackConfig cfg;
  cfg.localization.initial_x_m = 2.0;
  Stack stack(cfg);
  const auto cones = corridor();
  const auto frame = observe(cones, 2.0, 0.0, 0.0, 0.0);
  shark::Rng rng(5);
  int ms = 0;
  double lost_at = -1.0;
  double emergency_at = -1.0;
  for (int k = 1; k <= 500 && emergency_at < 0.0; ++k) {
    const double t = k * 0.02;
    const bool sensors = t < 7.0;
    SensorInputs in;
    in.cones = &frame;
    for (; ms < k * 20; ms += 5) {  // IMU 200 Hz, wheels 100 Hz, car held at standstill
      const double ts = (ms + 5) * 1e-3;
      if (!sensors) continue;
      in.imu.push_back(
          {ts, {0.01 * rng.normal(), 0.01 * rng.normal(), 9.81}, {0, 0, 1e-3 * rng.normal()}});
      if ((ms + 5) % 10 == 0)
        in.wheels.push_back(
            {ts,
             {0.01 * rng.normal(), 0.01 * rng.normal(), 0.01 * rng.normal(), 0.01 * rng.normal()}});
    }
    const auto cmd = stack.step(t, in, {.res_go = t >= 5.0});
    if (t > 5.5 && t < 7.0) {
      ASSERT_EQ(stack.state(), AsState::Driving) << t;
      EXPECT_NEAR(stack.estimate().x_m, 2.0, 0.01);
      EXPECT_TRUE(stack.localizer().health().ok);
      EXPECT_EQ(stack.diagnostics().localization.rfind("degraded", 0), 0u)  // no GNSS, no LiDAR
          << stack.diagnostics().localization;
    }
    if (lost_at < 0.0 && !stack.localizer().health().ok && t > 5.0) lost_at = t;
    if (stack.state() == AsState::Emergency) {
      emergency_at = t;
      EXPECT_TRUE(cmd.ebs);
      EXPECT_EQ(stack.diagnostics().status, "emergency: localization");
    }
  }
  ASSERT_GT(lost_at, 7.0);
  EXPECT_LT(lost_at, 7.0 + cfg.localization.wheels_timeout_s + 0.05);
  EXPECT_GT(emergency_at, lost_at + cfg.localization_fault_s - 1e-9);
  EXPECT_LT(emergency_at, lost_at + cfg.localization_fault_s + 0.05);
}
