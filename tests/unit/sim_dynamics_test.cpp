// The car in the Box2D world against closed-form vehicle dynamics: linear
// bicycle model in steady cornering, traction/torque-limited acceleration,
// power-limited top speed, braking, actuator delay and steering dynamics.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "sim/world.h"

namespace shark::sim {
namespace {

constexpr double kG = 9.81;

tracks::Track empty_track() {
  tracks::Track t;
  t.name = "empty";
  t.start = {0.0, 0.0, 0.0};
  return t;
}

autonomy::ControlCommand cmd(double steer, double throttle, double brake = 0.0) {
  autonomy::ControlCommand c;
  c.steer_rad = steer;
  c.throttle = throttle;
  c.brake = brake;
  return c;
}

void run(World& w, double seconds) {
  const auto n = static_cast<int>(std::lround(seconds / w.config().dt_s));
  for (int i = 0; i < n; ++i) w.step();
}

// Fixed steer, throttle holding a speed: returns (delta - L/R, ay) at steady state.
struct SteadyPoint {
  double excess_steer_rad;
  double ay_mps2;
  double radius_m;
};
SteadyPoint steady_circle(const VehicleParams& p, double steer, double speed) {
  const tracks::Track track = empty_track();
  World w(track, p, WorldConfig{});
  // Speed P controller; every 10 ms like a control loop.
  for (int i = 0; i < 25000; ++i) {
    if (i % 10 == 0) {
      const double u = w.vehicle().vx_mps;
      w.command(cmd(steer, std::clamp(0.5 * (speed - u), 0.0, 1.0)));
    }
    w.step();
  }
  // Average the last second.
  double sum_u = 0.0, sum_r = 0.0;
  const int n = 1000;
  for (int i = 0; i < n; ++i) {
    if (i % 10 == 0) {
      const double u = w.vehicle().vx_mps;
      w.command(cmd(steer, std::clamp(0.5 * (speed - u), 0.0, 1.0)));
    }
    w.step();
    sum_u += w.vehicle().vx_mps;
    sum_r += w.vehicle().yaw_rate_radps;
  }
  const double u = sum_u / n;
  const double r = sum_r / n;
  EXPECT_NEAR(w.vehicle().steer_rad, steer, 1e-9);
  return {steer - p.wheelbase_m * r / u, u * r, u / r};
}

// Steady-state cornering at low lateral acceleration matches the linear
// bicycle model delta = L/R + K ay, K = m/L (lr/Cf - lf/Cr). The tyres are
// made clearly understeering so K is large enough to measure, and mu is raised
// so the brush model's cubic term (relative size ~ ay / (3 mu g)) stays below
// 1%: this checks the implementation in the small-slip limit, where the
// linear model is the brush model's first-order term.
TEST(SteadyCornering, UndersteerGradientMatchesLinearBicycleModel) {
  VehicleParams p;
  p.cornering_stiffness_front_npr = 30000.0;
  p.cornering_stiffness_rear_npr = 60000.0;
  p.mu = 6.0;
  const double L = p.wheelbase_m;
  const double k_theory =
      p.mass_kg / L *
      (p.lr() / p.cornering_stiffness_front_npr - p.cg_to_front_m / p.cornering_stiffness_rear_npr);
  ASSERT_GT(k_theory, 1e-3);
  // R ~ 50 m: the small-angle kinematic term L/R differs from the exact
  // atan((V + lf r)/U) - atan((V - lr r)/U) by ~(L/R)^3/3 = 9 urad, < 1% of K ay.
  double sxy = 0.0, sxx = 0.0;
  for (double speed : {7.0, 8.5, 10.0}) {
    const SteadyPoint pt = steady_circle(p, 0.03, speed);
    EXPECT_GT(pt.radius_m, 45.0);
    EXPECT_LT(pt.radius_m, 60.0);
    // Each point on its own, within 3% of K ay.
    EXPECT_NEAR(pt.excess_steer_rad, k_theory * pt.ay_mps2, 0.03 * k_theory * pt.ay_mps2)
        << "speed " << speed << " ay " << pt.ay_mps2 << " R " << pt.radius_m;
    std::printf("U %.1f m/s: R %.2f m, ay %.3f m/s^2, delta - L/R %.4e rad, K ay %.4e rad\n", speed,
                pt.radius_m, pt.ay_mps2, pt.excess_steer_rad, k_theory * pt.ay_mps2);
    sxy += pt.ay_mps2 * pt.excess_steer_rad;
    sxx += pt.ay_mps2 * pt.ay_mps2;
  }
  const double k_fit = sxy / sxx;
  std::printf("understeer gradient: fit %.6e, theory %.6e rad/(m/s^2)\n", k_fit, k_theory);
  EXPECT_NEAR(k_fit, k_theory, 0.02 * k_theory) << "K fit " << k_fit << " theory " << k_theory;
}

// Default car, where the force model is not idealised: still close to the
// kinematic+linear prediction at ay ~ 1 m/s^2 and the radius grows with speed
// in the direction the sign of K says.
TEST(SteadyCornering, DefaultCarNearNeutralAtLowLateralAcceleration) {
  VehicleParams p;
  const double k_theory =
      p.mass_kg / p.wheelbase_m *
      (p.lr() / p.cornering_stiffness_front_npr - p.cg_to_front_m / p.cornering_stiffness_rear_npr);
  const SteadyPoint slow = steady_circle(p, 0.05, 3.0);
  const SteadyPoint fast = steady_circle(p, 0.05, 6.0);
  // Linear prediction of delta - L/R; the brush curve adds ~ay/(3 mu g) of
  // the slip angles (< 3% of ~3 mrad here), i.e. under 0.1 mrad.
  EXPECT_NEAR(fast.excess_steer_rad, k_theory * fast.ay_mps2, 1e-4);
  EXPECT_NEAR(slow.excess_steer_rad, k_theory * slow.ay_mps2, 1e-4);
  EXPECT_NEAR(slow.radius_m, p.wheelbase_m / 0.05, 0.5);
}

// From standstill at full throttle: default car is traction limited at the
// rear axle (mu Fz_r, with load transfer m ax h / L), a high-grip car is
// torque limited (max_drive_force). Acceleration measured from the speed.
double measured_accel(const VehicleParams& p, double t0, double t1, double* u_mid) {
  const tracks::Track track = empty_track();
  World w(track, p, WorldConfig{});
  w.command(cmd(0.0, 1.0));
  run(w, t0);
  const double u0 = w.vehicle().vx_mps;
  run(w, t1 - t0);
  const double u1 = w.vehicle().vx_mps;
  *u_mid = 0.5 * (u0 + u1);
  return (u1 - u0) / (t1 - t0);
}

TEST(StraightLine, TorqueLimitedAcceleration) {
  VehicleParams p;
  p.mu = 3.0;
  double u = 0.0;
  const double a = measured_accel(p, 0.3, 0.5, &u);
  const double q = 0.5 * p.air_density_kgpm3 * u * u;
  const double resist =
      q * p.drag_area_m2 + p.rolling_resistance * (p.mass_kg * kG + q * p.downforce_area_m2);
  const double expected = (p.max_drive_force_n - resist) / p.mass_kg;
  EXPECT_NEAR(a, expected, 0.01 * expected) << "at U = " << u;
  // Rear traction is really not the limit here.
  EXPECT_GT(p.mu * (p.mass_kg * kG * p.cg_to_front_m / p.wheelbase_m), p.max_drive_force_n);
}

TEST(StraightLine, TractionLimitedAccelerationWithLoadTransfer) {
  VehicleParams p;
  double u = 0.0;
  const double a = measured_accel(p, 0.3, 0.5, &u);
  const double m = p.mass_kg;
  const double L = p.wheelbase_m;
  const double q = 0.5 * p.air_density_kgpm3 * u * u;
  const double down = q * p.downforce_area_m2;
  const double resist = q * p.drag_area_m2 + p.rolling_resistance * (m * kG + down);
  // a = (mu (m g lf/L + m a h/L + (1-ab) D) - R) / m solved for a.
  const double expected =
      (p.mu * (m * kG * p.cg_to_front_m / L + (1.0 - p.aero_balance_front) * down) - resist) /
      (m * (1.0 - p.mu * p.cg_height_m / L));
  ASSERT_LT(expected * m, p.max_drive_force_n);  // the default car is grip-limited
  EXPECT_NEAR(a, expected, 0.01 * expected) << "at U = " << u;
}

TEST(StraightLine, TopSpeedWherePowerMeetsResistance) {
  VehicleParams p;
  const double m = p.mass_kg;
  auto excess = [&](double v) {
    const double q = 0.5 * p.air_density_kgpm3 * v * v;
    return p.drivetrain_efficiency * p.max_power_w / v -
           (q * p.drag_area_m2 + p.rolling_resistance * (m * kG + q * p.downforce_area_m2));
  };
  double lo = 10.0, hi = 100.0;
  for (int i = 0; i < 200; ++i) {
    const double mid = 0.5 * (lo + hi);
    (excess(mid) > 0.0 ? lo : hi) = mid;
  }
  const double v_top = 0.5 * (lo + hi);
  const tracks::Track track = empty_track();
  World w(track, p, WorldConfig{});
  w.command(cmd(0.0, 1.0));
  run(w, 60.0);
  const double v60 = w.vehicle().vx_mps;
  run(w, 20.0);
  EXPECT_NEAR(w.vehicle().vx_mps, v_top, 0.01 * v_top) << "theory " << v_top;
  EXPECT_NEAR(w.vehicle().vx_mps, v60, 0.002 * v_top);  // it has settled
  EXPECT_NEAR(w.vehicle().vy_mps, 0.0, 1e-6);
}

TEST(Braking, StopsAndNeverReverses) {
  VehicleParams p;
  const tracks::Track track = empty_track();
  World w(track, p, WorldConfig{});
  w.command(cmd(0.0, 1.0));
  while (w.vehicle().vx_mps < 15.0) w.step();
  w.command(cmd(0.0, 0.0, 1.0));
  run(w, p.actuation_delay_s);
  double min_u = 1e9;
  double t_12 = -1.0, t_8 = -1.0;
  for (int i = 0; i < 5000; ++i) {
    w.step();
    const double u = w.vehicle().vx_mps;
    min_u = std::min(min_u, u);
    if (t_12 < 0.0 && u < 12.0) t_12 = w.time_s();
    if (t_8 < 0.0 && u < 8.0) t_8 = w.time_s();
  }
  EXPECT_GT(min_u, -1e-6);
  EXPECT_NEAR(w.vehicle().vx_mps, 0.0, 1e-4);
  const double x_stop = w.vehicle().x_m;
  run(w, 2.0);
  EXPECT_NEAR(w.vehicle().x_m, x_stop, 1e-4);
  // Brakes exceed grip on both axles, so the deceleration is the friction
  // limit mu (m g + D) plus drag and rolling, at U ~ 10 m/s.
  const double m = p.mass_kg;
  const double q = 0.5 * p.air_density_kgpm3 * 100.0;
  const double fz = m * kG + q * p.downforce_area_m2;
  const double decel = (p.mu * fz + q * p.drag_area_m2 + p.rolling_resistance * fz) / m;
  EXPECT_NEAR(4.0 / (t_8 - t_12), decel, 0.02 * decel);
}

TEST(Braking, EbsIsFullBrake) {
  VehicleParams p;
  const tracks::Track track = empty_track();
  World w(track, p, WorldConfig{});
  autonomy::ControlCommand c = cmd(0.0, 1.0);
  c.ebs = true;
  w.command(c);
  run(w, 0.1);
  EXPECT_EQ(w.actuator_input().brake, 1.0);
  EXPECT_EQ(w.actuator_input().throttle, 0.0);
  EXPECT_EQ(w.vehicle().vx_mps, 0.0);
}

TEST(Actuators, CommandTakesEffectAfterDelay) {
  VehicleParams p;
  p.actuation_delay_s = 0.02;
  const tracks::Track track = empty_track();
  World w(track, p, WorldConfig{});
  w.command(cmd(0.0, 1.0));
  for (int i = 0; i < 20; ++i) {
    w.step();
    EXPECT_EQ(w.actuator_input().throttle, 0.0) << "step " << i;
    EXPECT_EQ(w.vehicle().vx_mps, 0.0);
  }
  w.step();
  EXPECT_EQ(w.actuator_input().throttle, 1.0);
  EXPECT_GT(w.vehicle().vx_mps, 0.0);
}

TEST(Actuators, SteeringFirstOrderLagThenRateLimitThenEndStop) {
  VehicleParams p;
  p.actuation_delay_s = 0.0;
  const tracks::Track track = empty_track();
  const WorldConfig cfg;
  {
    World w(track, p, cfg);
    w.command(cmd(0.1, 0.0));  // initial rate 0.1 / tau = 2 rad/s, below the limit
    for (int i = 1; i <= 200; ++i) {
      w.step();
      const double expected = 0.1 * (1.0 - std::exp(-i * cfg.dt_s / p.steer_time_constant_s));
      ASSERT_NEAR(w.vehicle().steer_rad, expected, 1e-12) << "step " << i;
    }
  }
  {
    World w(track, p, cfg);
    w.command(cmd(0.4, 0.0));  // 8 rad/s wanted: rate-limited to 2.5 rad/s
    run(w, 0.1);
    EXPECT_NEAR(w.vehicle().steer_rad, 0.1 * p.max_steer_rate_radps, 1e-9);
  }
  {
    World w(track, p, cfg);
    w.command(cmd(2.0, 0.0));
    for (int i = 0; i < 1000; ++i) {
      w.step();
      ASSERT_LE(w.vehicle().steer_rad, p.max_steer_rad);
    }
    EXPECT_DOUBLE_EQ(w.actuator_input().steer_rad, p.max_steer_rad);
    EXPECT_NEAR(w.vehicle().steer_rad, p.max_steer_rad, 1e-6);
  }
}

TEST(WorldConfigCheck, BadInputThrows) {
  const tracks::Track track = empty_track();
  VehicleParams p;
  p.mass_kg = -1.0;
  EXPECT_THROW(World(track, p, WorldConfig{}), std::invalid_argument);
  WorldConfig c;
  c.dt_s = 0.0;
  EXPECT_THROW(World(track, VehicleParams{}, c), std::invalid_argument);
}

}  // namespace
}  // namespace shark::sim
