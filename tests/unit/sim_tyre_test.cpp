// Brush tyre, friction ellipse and the force model of sim/vehicle.h.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "common/rng.h"
#include "sim/vehicle.h"

namespace shark::sim {
namespace {

constexpr double kG = 9.81;

// Reference values: computed separately with /usr/bin/python3 from Pacejka's
// brush-model form (Tire and Vehicle Dynamics, 3rd ed., sec. 3.2.2):
//   theta = C / (3 mu Fz), sigma = tan(alpha),
//   Fy = -3 mu Fz theta sigma (1 - theta |sigma| + theta^2 sigma^2 / 3),
//   Fy = -mu Fz sign(alpha) beyond tan(alpha_sl) = 1 / theta,
// with C = 40000 N/rad and mu Fz = 1650 N (alpha_sl = 0.1231240365594845 rad).
TEST(FialaTyre, MatchesIndependentBrushModelValues) {
  const double c = 40000.0;
  const double f = 1650.0;
  struct Ref {
    double alpha, fy;
  };
  const Ref refs[] = {{0.005, -192.0295590734082}, {0.02, -677.7473310918931},
                      {0.05, -1301.3438278902734}, {-0.03, 932.8053805460509},
                      {0.1, -1638.8223873924942},  {0.2, -1650.0}};
  for (const Ref& r : refs) {
    EXPECT_NEAR(fiala_lateral_force(r.alpha, c, f), r.fy, 1e-9) << "alpha " << r.alpha;
  }
}

// Hindiyeh & Gerdes 2014 eq. 4 with mu_s/mu = 0.8 evaluated in python with the
// same C and mu Fz as above.
TEST(FialaTyre, SlidingFrictionRatioMatchesHindiyehGerdes) {
  const double c = 40000.0;
  const double f = 1650.0;
  EXPECT_NEAR(fiala_lateral_force(0.02, c, f, 0.8), -654.6690730790266, 1e-9);
  EXPECT_NEAR(fiala_lateral_force(0.05, c, f, 0.8), -1183.099929014649, 1e-9);
  EXPECT_NEAR(fiala_lateral_force(0.1, c, f, 0.8), -1339.7955496284183, 1e-9);
  EXPECT_NEAR(fiala_lateral_force(0.2, c, f, 0.8), -1320.0, 1e-9);
  // Continuous at alpha_sl: the cubic meets the sliding force mu_s Fz.
  const double a_sl = std::atan(3.0 * f / c);
  EXPECT_NEAR(fiala_lateral_force(a_sl * (1.0 - 1e-9), c, f, 0.8), -0.8 * f, 1e-3);
  EXPECT_NEAR(fiala_lateral_force(a_sl * (1.0 + 1e-9), c, f, 0.8), -0.8 * f, 1e-3);
}

TEST(FialaTyre, LinearSlopeIsCorneringStiffness) {
  for (double c : {20000.0, 40000.0, 90000.0}) {
    // The |tan a| tan a term bends the curve by C^2 h / (3 Fy_max) over a
    // central difference of width h: keep h small so that stays below 1e-6 C.
    const double h = 1e-8;
    const double slope =
        (fiala_lateral_force(h, c, 2000.0) - fiala_lateral_force(-h, c, 2000.0)) / (2.0 * h);
    EXPECT_NEAR(slope, -c, c * 1e-6);
  }
}

TEST(FialaTyre, SaturatesAtSlidingAngleWithZeroSlope) {
  const double c = 45000.0;
  const double f = 1800.0;
  const double a_sl = std::atan(3.0 * f / c);
  EXPECT_NEAR(fiala_lateral_force(a_sl, c, f), -f, 1e-6);
  // The classic Fiala curve reaches its peak with zero slope at alpha_sl.
  const double h = 1e-5;
  EXPECT_NEAR((fiala_lateral_force(a_sl, c, f) - fiala_lateral_force(a_sl - h, c, f)) / h, 0.0,
              1.0);
  for (double a : {a_sl * 1.01, 0.3, 0.8, 1.5}) {
    EXPECT_DOUBLE_EQ(fiala_lateral_force(a, c, f), -f);
    EXPECT_DOUBLE_EQ(fiala_lateral_force(-a, c, f), f);
  }
  // Never more than the available friction, monotone up to the peak.
  double prev = 0.0;
  for (int i = 1; i <= 200; ++i) {
    const double a = a_sl * i / 200.0;
    const double fy = fiala_lateral_force(a, c, f);
    EXPECT_LE(std::abs(fy), f + 1e-9);
    EXPECT_LT(fy, prev);
    prev = fy;
  }
}

TEST(FialaTyre, OddSymmetryAndNoFrictionNoForce) {
  for (double a : {0.001, 0.01, 0.04, 0.09, 0.2, 0.6}) {
    EXPECT_DOUBLE_EQ(fiala_lateral_force(-a, 40000.0, 1500.0),
                     -fiala_lateral_force(a, 40000.0, 1500.0));
  }
  EXPECT_DOUBLE_EQ(fiala_lateral_force(0.0, 40000.0, 1500.0), 0.0);
  EXPECT_DOUBLE_EQ(fiala_lateral_force(0.1, 40000.0, 0.0), 0.0);
}

TEST(FrictionEllipse, Capacity) {
  EXPECT_DOUBLE_EQ(lateral_capacity(2000.0, 0.0), 2000.0);
  EXPECT_DOUBLE_EQ(lateral_capacity(2000.0, 2000.0), 0.0);
  EXPECT_DOUBLE_EQ(lateral_capacity(2000.0, -2500.0), 0.0);
  EXPECT_NEAR(lateral_capacity(2000.0, 1200.0), 1600.0, 1e-9);
}

TEST(ForceModel, CombinedForcesStayInsideFrictionEllipse) {
  VehicleParams p;
  Rng rng(7);
  for (int i = 0; i < 5000; ++i) {
    VehicleState s;
    s.vx_mps = rng.uniform(0.0, 30.0);
    s.vy_mps = rng.uniform(-3.0, 3.0);
    s.yaw_rate_radps = rng.uniform(-2.0, 2.0);
    s.steer_rad = rng.uniform(-p.max_steer_rad, p.max_steer_rad);
    s.ax_mps2 = rng.uniform(-15.0, 12.0);
    VehicleInput in;
    in.throttle = rng.uniform() < 0.5 ? rng.uniform() : 0.0;
    in.brake = in.throttle > 0.0 ? 0.0 : rng.uniform();
    VehicleState d;
    compute_forces(p, s, in, &d);
    EXPECT_LE(std::hypot(d.fx_front_n, d.fy_front_n), p.mu * d.fz_front_n * (1.0 + 1e-12));
    EXPECT_LE(std::hypot(d.fx_rear_n, d.fy_rear_n), p.mu * d.fz_rear_n * (1.0 + 1e-12));
  }
}

TEST(ForceModel, SlipAnglesAreEquations19And20) {
  VehicleParams p;
  VehicleState s;
  s.vx_mps = 12.0;
  s.vy_mps = 0.3;
  s.yaw_rate_radps = 0.4;
  s.steer_rad = 0.07;
  VehicleState d;
  compute_forces(p, s, {}, &d);
  EXPECT_NEAR(d.alpha_front_rad, std::atan((0.3 + p.cg_to_front_m * 0.4) / 12.0) - 0.07, 1e-12);
  EXPECT_NEAR(d.alpha_rear_rad, std::atan((0.3 - p.lr() * 0.4) / 12.0), 1e-12);
}

TEST(ForceModel, NormalLoadsStaticTransferAndDownforce) {
  VehicleParams p;
  const double m = p.mass_kg;
  const double L = p.wheelbase_m;
  VehicleState s;
  VehicleState d;
  compute_forces(p, s, {}, &d);
  EXPECT_NEAR(d.fz_front_n, m * kG * p.lr() / L, 1e-9);
  EXPECT_NEAR(d.fz_rear_n, m * kG * p.cg_to_front_m / L, 1e-9);

  s.ax_mps2 = 6.0;
  s.vx_mps = 20.0;
  compute_forces(p, s, {}, &d);
  const double down = 0.5 * p.air_density_kgpm3 * 400.0 * p.downforce_area_m2;
  const double transfer = m * 6.0 * p.cg_height_m / L;
  EXPECT_NEAR(d.fz_front_n + d.fz_rear_n, m * kG + down, 1e-9);
  EXPECT_NEAR(d.fz_front_n, m * kG * p.lr() / L - transfer + p.aero_balance_front * down, 1e-9);
}

TEST(ForceModel, StandstillGivesNoForceEvenWhenSteered) {
  VehicleParams p;
  VehicleState s;
  s.steer_rad = 0.4;
  VehicleInput in;
  in.steer_rad = 0.4;
  in.brake = 1.0;
  const BodyForces f = compute_forces(p, s, in);
  EXPECT_EQ(f.fx_n, 0.0);
  EXPECT_EQ(f.fy_n, 0.0);
  EXPECT_EQ(f.mz_nm, 0.0);
}

TEST(ForceModel, YawMomentAndBodyFrameRotation) {
  VehicleParams p;
  VehicleState s;
  s.vx_mps = 10.0;
  s.steer_rad = 0.05;  // left steer, car still going straight
  VehicleState d;
  const BodyForces f = compute_forces(p, s, {}, &d);
  // Front slip angle -delta -> leftward front force -> positive (left) yaw moment.
  EXPECT_GT(d.fy_front_n, 0.0);
  EXPECT_NEAR(d.fy_rear_n, 0.0, 1e-12);
  const double fyf_body = d.fx_front_n * std::sin(0.05) + d.fy_front_n * std::cos(0.05);
  EXPECT_NEAR(f.fy_n, fyf_body, 1e-9);
  EXPECT_NEAR(f.mz_nm, p.cg_to_front_m * fyf_body, 1e-9);
  // The front force's component against the motion (cornering drag) plus drag and rolling.
  const double q = 0.5 * p.air_density_kgpm3 * 100.0;
  const double expected_fx = -d.fy_front_n * std::sin(0.05) - q * p.drag_area_m2 -
                             p.rolling_resistance * (d.fz_front_n + d.fz_rear_n);
  EXPECT_NEAR(f.fx_n, expected_fx, 1e-9);
}

TEST(ForceModel, DriveIsTorqueThenPowerLimited) {
  VehicleParams p;
  p.mu = 10.0;  // keep traction out of the way
  VehicleInput in;
  in.throttle = 1.0;
  VehicleState s;
  VehicleState d;
  s.vx_mps = 5.0;
  compute_forces(p, s, in, &d);
  EXPECT_NEAR(d.fx_rear_n, p.max_drive_force_n, 1e-9);
  s.vx_mps = 40.0;
  compute_forces(p, s, in, &d);
  EXPECT_NEAR(d.fx_rear_n, p.drivetrain_efficiency * p.max_power_w / 40.0, 1e-9);
  in.throttle = 0.5;
  compute_forces(p, s, in, &d);
  EXPECT_NEAR(d.fx_rear_n, 0.5 * p.drivetrain_efficiency * p.max_power_w / 40.0, 1e-9);
}

TEST(ForceModel, BrakeSplitByBias) {
  VehicleParams p;
  p.mu = 10.0;
  VehicleInput in;
  in.brake = 0.5;
  VehicleState s;
  s.vx_mps = 10.0;
  VehicleState d;
  compute_forces(p, s, in, &d);
  EXPECT_NEAR(d.fx_front_n, -0.5 * p.max_brake_force_n * p.brake_bias_front, 1e-9);
  EXPECT_NEAR(d.fx_rear_n, -0.5 * p.max_brake_force_n * (1.0 - p.brake_bias_front), 1e-9);
}

TEST(VehicleStateGeometry, SideslipAndWheelPositions) {
  VehicleParams p;
  VehicleState s;
  EXPECT_EQ(s.sideslip_rad(), 0.0);
  s.vx_mps = 10.0;
  s.vy_mps = -1.0;
  EXPECT_NEAR(s.sideslip_rad(), std::atan2(-1.0, 10.0), 1e-15);
  s.x_m = 3.0;
  s.y_m = -2.0;
  s.yaw_rad = std::numbers::pi / 2;  // facing +y: front-left wheel is at -x
  const auto w = s.wheel_positions(p);
  EXPECT_NEAR(w[0][0], 3.0 - 0.5 * p.track_width_m, 1e-12);
  EXPECT_NEAR(w[0][1], -2.0 + p.cg_to_front_m, 1e-12);
  EXPECT_NEAR(w[3][0], 3.0 + 0.5 * p.track_width_m, 1e-12);
  EXPECT_NEAR(w[3][1], -2.0 - p.lr(), 1e-12);
}

}  // namespace
}  // namespace shark::sim
