#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "autonomy/control/pure_pursuit.h"

using namespace shark::autonomy;

namespace {

// Circle of radius r round the origin; ccw or cw.
std::vector<PathPoint> circle(double r, bool ccw, double ds = 0.5) {
  const int n = static_cast<int>(std::round(2.0 * std::numbers::pi * r / ds));
  std::vector<PathPoint> p;
  for (int i = 0; i <= n; ++i) {
    const double a = (ccw ? 1.0 : -1.0) * 2.0 * std::numbers::pi * i / n;
    p.push_back({r * std::cos(a), r * std::sin(a), 1.5, 1.5});
  }
  return p;
}

// CoG state whose rear axle sits at angle a on the circle, heading along it.
VehicleStateEstimate on_circle(double r, double a, bool ccw, const PurePursuitConfig& cfg,
                               double v) {
  const double yaw = a + (ccw ? 1.0 : -1.0) * std::numbers::pi / 2.0;
  VehicleStateEstimate st;
  st.x_m = r * std::cos(a) + cfg.cg_to_rear_m * std::cos(yaw);
  st.y_m = r * std::sin(a) + cfg.cg_to_rear_m * std::sin(yaw);
  st.yaw_rad = yaw;
  st.vx_mps = v;
  return st;
}

}  // namespace

TEST(PurePursuit, SteersAtanLOverROnACircle) {
  PurePursuitConfig cfg;
  for (double r : {6.0, 10.0, 15.0, 30.0})
    for (bool ccw : {true, false})
      for (double v : {0.0, 5.0, 12.0}) {
        PurePursuit pp(cfg);
        const auto path = circle(r, ccw);
        const std::vector<double> speeds(path.size(), 5.0);
        const auto cmd =
            pp.control(on_circle(r, ccw ? 0.3 : -0.3, ccw, cfg, v), path, speeds, 0.02);
        const double expect = (ccw ? 1.0 : -1.0) * std::atan(cfg.wheelbase_m / r);
        // The target lies on a chord of a 0.5 m polygon: sagitta 0.25^2/(2r) at most.
        EXPECT_NEAR(cmd.steer_rad, expect, 0.01 * std::abs(expect)) << r << " " << ccw << " " << v;
        EXPECT_NEAR(pp.last_lookahead_m(),
                    std::clamp(cfg.lookahead_min_m + cfg.lookahead_gain_s * v, cfg.lookahead_min_m,
                               cfg.lookahead_max_m),
                    1e-12);
      }
}

TEST(PurePursuit, SteersBackTowardsAStraightPath) {
  PurePursuitConfig cfg;
  std::vector<PathPoint> path;
  for (double x = -5.0; x <= 40.0; x += 0.5) path.push_back({x, 0.0, 1.5, 1.5});
  const std::vector<double> speeds(path.size(), 8.0);
  for (double y : {-1.0, -0.3, 0.3, 1.0}) {
    PurePursuit pp(cfg);
    VehicleStateEstimate st;
    st.y_m = y;
    st.vx_mps = 5.0;
    const auto cmd = pp.control(st, path, speeds, 0.02);
    // Left of the path (y > 0) -> steer right (negative), and vice versa.
    EXPECT_LT(cmd.steer_rad * y, 0.0) << y;
    EXPECT_LE(std::abs(cmd.steer_rad), cfg.max_steer_rad);
  }
  PurePursuit pp(cfg);
  VehicleStateEstimate on;
  on.vx_mps = 5.0;
  EXPECT_NEAR(pp.control(on, path, speeds, 0.02).steer_rad, 0.0, 1e-12);
  // Far off (alpha ~ -57 deg at 4 m): clamped to the actuator limit.
  VehicleStateEstimate far = on;
  far.y_m = 4.0;
  EXPECT_DOUBLE_EQ(pp.control(far, path, speeds, 0.02).steer_rad, -cfg.max_steer_rad);
}

TEST(PurePursuit, SpeedControlThrottlesBrakesAndDoesNotWindUp) {
  PurePursuitConfig cfg;
  std::vector<PathPoint> path;
  for (double x = 0.0; x <= 60.0; x += 0.5) path.push_back({x, 0.0, 1.5, 1.5});
  const std::vector<double> speeds(path.size(), 10.0);
  PurePursuit pp(cfg);
  VehicleStateEstimate st;
  st.x_m = 5.0;
  st.vx_mps = 8.0;
  auto cmd = pp.control(st, path, speeds, 0.02);
  EXPECT_NEAR(cmd.throttle, cfg.speed_kp * 2.0 + cfg.speed_ki * 2.0 * 0.02, 1e-12);
  EXPECT_EQ(cmd.brake, 0.0);
  EXPECT_DOUBLE_EQ(pp.last_target_speed_mps(), 10.0);
  // A small steady error is integrated away: throttle grows over time.
  for (int i = 0; i < 250; ++i) cmd = pp.control(st, path, speeds, 0.02);
  EXPECT_GT(cmd.throttle, cfg.speed_kp * 2.0 + 0.5 * cfg.speed_ki * 2.0 * 5.0);

  // Long saturation (standstill, 10 m/s asked) must not wind the integrator up.
  PurePursuit sat(cfg);
  st.vx_mps = 0.0;
  for (int i = 0; i < 5000; ++i)
    EXPECT_DOUBLE_EQ(sat.control(st, path, speeds, 0.02).throttle, 1.0);
  st.vx_mps = 10.2;  // slightly over: no throttle, no brake (deadband)
  cmd = sat.control(st, path, speeds, 0.02);
  EXPECT_DOUBLE_EQ(cmd.throttle, 0.0);
  EXPECT_DOUBLE_EQ(cmd.brake, 0.0);
  st.vx_mps = 13.0;  // clearly over: brake
  cmd = sat.control(st, path, speeds, 0.02);
  EXPECT_DOUBLE_EQ(cmd.throttle, 0.0);
  EXPECT_NEAR(cmd.brake, cfg.brake_kp * (3.0 - cfg.brake_deadband_mps), 1e-9);
}

TEST(PurePursuit, EmptyPathBrakes) {
  PurePursuit pp({});
  const auto cmd = pp.control({}, {}, {}, 0.02);
  EXPECT_DOUBLE_EQ(cmd.brake, 1.0);
  EXPECT_DOUBLE_EQ(cmd.throttle, 0.0);
}

// Feed-forward mode: a profile ramping at 4 m/s^2 from the car's own speed
// asks the force balance for 4 m/s^2 (not the PI loop's full throttle), a
// flat profile at the car's speed for just the resistances, and a speed
// error adds accel_kp_ps per m/s.
TEST(PurePursuit, FeedForwardDrivesTheProfilesAcceleration) {
  PurePursuitConfig cfg;
  cfg.speed_feedforward = true;
  std::vector<PathPoint> path;
  for (double x = 0.0; x <= 60.0; x += 0.5) path.push_back({x, 0.0, 1.5, 1.5});
  VehicleStateEstimate st;
  st.x_m = 5.0 + cfg.cg_to_rear_m;  // rear axle on a path point (index 10)
  st.vx_mps = 5.0;
  std::vector<double> ramp(path.size());
  for (std::size_t i = 0; i < path.size(); ++i) {
    const double s = std::max(0.0, path[i].x_m - 5.0);
    ramp[i] = std::sqrt(25.0 + 2.0 * 4.0 * s);
  }
  PurePursuit pp(cfg);
  auto cmd = pp.control(st, path, ramp, 0.02);
  double th = 0.0, br = 0.0;
  mpc::accel_to_pedals(cfg.model, 4.0, 5.0, th, br);
  EXPECT_NEAR(cmd.throttle, th, 1e-9);
  EXPECT_EQ(cmd.brake, 0.0);
  // At standstill with the profile ramping from 0, 4 m/s^2 again, where
  // the PI loop asks for nearly full throttle (the hard launch).
  VehicleStateEstimate rest = st;
  rest.vx_mps = 0.0;
  std::vector<double> launch(path.size());
  for (std::size_t i = 0; i < path.size(); ++i)
    launch[i] = std::sqrt(2.0 * 4.0 * std::max(0.0, path[i].x_m - 5.0));
  mpc::accel_to_pedals(cfg.model, 4.0, 0.0, th, br);
  EXPECT_NEAR(pp.control(rest, path, launch, 0.02).throttle, th, 1e-9);
  PurePursuitConfig pi = cfg;
  pi.speed_feedforward = false;
  EXPECT_GT(PurePursuit(pi).control(rest, path, launch, 0.02).throttle, 2.0 * th);

  const std::vector<double> flat(path.size(), 5.0);
  cmd = pp.control(st, path, flat, 0.02);
  mpc::accel_to_pedals(cfg.model, 0.0, 5.0, th, br);
  EXPECT_NEAR(cmd.throttle, th, 1e-9);
  const std::vector<double> faster(path.size(), 6.0);
  cmd = pp.control(st, path, faster, 0.02);
  mpc::accel_to_pedals(cfg.model, cfg.accel_kp_ps * 1.0, 5.0, th, br);
  EXPECT_NEAR(cmd.throttle, th, 1e-9);
  // Over speed brakes through the same balance (no deadband).
  const std::vector<double> slower(path.size(), 2.0);
  cmd = pp.control(st, path, slower, 0.02);
  mpc::accel_to_pedals(cfg.model, -3.0 * cfg.accel_kp_ps, 5.0, th, br);
  EXPECT_EQ(cmd.throttle, 0.0);
  EXPECT_NEAR(cmd.brake, br, 1e-9);
  EXPECT_GT(cmd.brake, 0.0);
}
