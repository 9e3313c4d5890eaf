#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "autonomy/planning/speed_profile.h"

using namespace shark::autonomy;

namespace {

std::vector<PathPoint> straight(double length, double ds) {
  std::vector<PathPoint> p;
  for (double x = 0.0; x <= length + 1e-9; x += ds) p.push_back({x, 0.0, 1.5, 1.5});
  return p;
}

std::vector<PathPoint> circle(double r, double ds, bool closed_loop, double arc = 0.0) {
  const double len = closed_loop ? 2.0 * std::numbers::pi * r : arc;
  const int n = static_cast<int>(std::round(len / ds));
  std::vector<PathPoint> p;
  for (int i = 0; i < (closed_loop ? n : n + 1); ++i) {
    const double a = len * i / n / r;
    p.push_back({r * std::cos(a), r * std::sin(a), 1.5, 1.5});
  }
  return p;
}

double dist(const PathPoint& a, const PathPoint& b) {
  return std::hypot(b.x_m - a.x_m, b.y_m - a.y_m);
}

}  // namespace

TEST(SpeedProfile, CircumcircleCurvatureIsSignedInverseRadius) {
  const auto ccw = circle(7.0, 0.5, true);
  EXPECT_NEAR(circumcircle_curvature(ccw[0], ccw[1], ccw[2]), 1.0 / 7.0, 1e-9);
  EXPECT_NEAR(circumcircle_curvature(ccw[2], ccw[1], ccw[0]), -1.0 / 7.0, 1e-9);
  EXPECT_DOUBLE_EQ(circumcircle_curvature({0, 0}, {1, 0}, {2, 0}), 0.0);
}

TEST(SpeedProfile, StraightAtMaxSpeedRunsAtMaxSpeed) {
  SpeedProfileConfig cfg;
  const auto path = straight(100.0, 0.5);
  const auto v = speed_profile(path, cfg, cfg.max_speed_mps);
  ASSERT_EQ(v.size(), path.size());
  // Up to the braking ramp for the end speed, everything is at max speed.
  const double ramp =
      (cfg.max_speed_mps * cfg.max_speed_mps - cfg.end_speed_mps * cfg.end_speed_mps) /
      (2.0 * cfg.max_decel_mps2);
  for (std::size_t i = 0; i < path.size(); ++i)
    if (path[i].x_m < 100.0 - ramp - 0.5) {
      EXPECT_DOUBLE_EQ(v[i], cfg.max_speed_mps) << i;
    }
  EXPECT_DOUBLE_EQ(v.back(), cfg.end_speed_mps);
}

TEST(SpeedProfile, ClosedCircleRunsAtFrictionLimit) {
  SpeedProfileConfig cfg;
  cfg.max_speed_mps = 30.0;
  for (double r : {5.0, 10.0, 15.0}) {
    const auto path = circle(r, 0.5, true);
    const auto v = speed_profile(path, cfg, 0.0, true);
    const double expect = std::sqrt(cfg.max_lat_accel_mps2 / (1.0 / r));
    for (double vi : v) EXPECT_NEAR(vi, expect, 1e-3 * expect) << "r=" << r;
  }
}

TEST(SpeedProfile, AccelerationAndBrakingRampsRespectLimits) {
  SpeedProfileConfig cfg;
  cfg.end_speed_mps = 0.0;
  const auto path = straight(80.0, 0.5);
  const auto v = speed_profile(path, cfg, 0.0);
  EXPECT_DOUBLE_EQ(v.front(), 0.0);
  EXPECT_DOUBLE_EQ(v.back(), 0.0);
  double peak = 0.0;
  for (std::size_t i = 1; i < v.size(); ++i) {
    const double ds = dist(path[i - 1], path[i]);
    const double dv2 = v[i] * v[i] - v[i - 1] * v[i - 1];
    EXPECT_LE(dv2, 2.0 * cfg.max_accel_mps2 * ds + 1e-9) << i;
    EXPECT_GE(dv2, -2.0 * cfg.max_decel_mps2 * ds - 1e-9) << i;
    peak = std::max(peak, v[i]);
  }
  EXPECT_DOUBLE_EQ(peak, cfg.max_speed_mps);
  // The ramps are the limits themselves: v^2 = 2 a s from the start, 2 d (L - s) to the end.
  EXPECT_NEAR(v[20] * v[20], 2.0 * cfg.max_accel_mps2 * path[20].x_m, 1e-9);
  const std::size_t j = v.size() - 21;
  EXPECT_NEAR(v[j] * v[j], 2.0 * cfg.max_decel_mps2 * (80.0 - path[j].x_m), 1e-9);
}

TEST(SpeedProfile, BrakesBeforeACorner) {
  SpeedProfileConfig cfg;
  cfg.end_speed_mps = 12.0;
  // 30 m straight, then a 5 m radius left arc.
  auto path = straight(30.0, 0.5);
  for (int i = 1; i <= 30; ++i) {
    const double a = 0.5 * i / 5.0;
    path.push_back({30.0 + 5.0 * std::sin(a), 5.0 - 5.0 * std::cos(a), 1.5, 1.5});
  }
  const auto v = speed_profile(path, cfg, cfg.max_speed_mps);
  const double corner = std::sqrt(cfg.max_lat_accel_mps2 * 5.0);
  EXPECT_NEAR(v[75], corner, 0.05 * corner);
  EXPECT_DOUBLE_EQ(v[0], cfg.max_speed_mps);
  for (std::size_t i = 1; i < v.size(); ++i)
    EXPECT_GE(v[i] * v[i] - v[i - 1] * v[i - 1],
              -2.0 * cfg.max_decel_mps2 * dist(path[i - 1], path[i]) - 1e-9);
}

TEST(SpeedProfile, EmptyAndTinyPaths) {
  SpeedProfileConfig cfg;
  EXPECT_TRUE(speed_profile({}, cfg, 3.0).empty());
  const auto v = speed_profile({{0, 0}, {0.5, 0}}, cfg, 3.0);
  ASSERT_EQ(v.size(), 2u);
  EXPECT_DOUBLE_EQ(v[0], 3.0);
}

// The friction ellipse: on an arc the planned acceleration is what the
// lateral load leaves of the grip, a sqrt(1 - (v^2 kappa / g)^2), so the car
// speeds up more slowly in a corner than on a straight, and not at all once
// the corner takes all the grip; off (0) the ramps are the same as straight.
TEST(SpeedProfile, FrictionEllipseShrinksAccelerationInCorners) {
  SpeedProfileConfig cfg;
  cfg.max_speed_mps = 30.0;
  cfg.max_lat_accel_mps2 = 12.0;
  cfg.end_speed_mps = 30.0;
  const double r = 10.0;
  const auto path = circle(r, 0.25, false, 30.0);  // an open 30 m arc of radius 10 m
  const auto off = speed_profile(path, cfg, 2.0);
  cfg.friction_accel_mps2 = 14.0;
  const auto on = speed_profile(path, cfg, 2.0);
  ASSERT_EQ(off.size(), on.size());
  for (std::size_t i = 1; i < on.size(); ++i) {
    const double ds = dist(path[i - 1], path[i]);
    // Off: the straight-line ramp until the lateral cap sqrt(12 * 10).
    EXPECT_NEAR(off[i] * off[i] - off[i - 1] * off[i - 1],
                std::min(2.0 * cfg.max_accel_mps2 * ds,
                         cfg.max_lat_accel_mps2 * r - off[i - 1] * off[i - 1]),
                1e-6)
        << i;
    EXPECT_LE(on[i], off[i] + 1e-12) << i;
    // On: the ellipse's share at the previous point's speed (kappa ~ 1/r).
    const double lat = on[i - 1] * on[i - 1] / r / cfg.friction_accel_mps2;
    const double a = cfg.max_accel_mps2 * std::sqrt(std::max(0.0, 1.0 - lat * lat));
    EXPECT_LE(on[i] * on[i] - on[i - 1] * on[i - 1], 2.0 * a * ds * 1.01 + 1e-9) << i;
  }
  // Halfway along, the car is measurably slower with the ellipse.
  const std::size_t mid = on.size() / 2;
  EXPECT_LT(on[mid], off[mid] - 0.2);
  EXPECT_GT(on[mid], 2.0);
}

TEST(SpeedProfile, SteeringHeadroomSlowsOnlyBendsThatNeedMostOfTheSteering) {
  SpeedProfileConfig cfg;
  cfg.max_speed_mps = 30.0;
  cfg.max_lat_accel_mps2 = 12.0;
  SpeedProfileConfig capped = cfg;
  capped.max_steer_rad = 0.45;
  capped.wheelbase_m = 1.53;
  capped.steer_reserve = 0.6;
  // 15 m radius (the test field): atan(L / R) takes 23 % of the range, 77 %
  // is left, above the 60 % reserve: no change.
  for (const double v : speed_profile(circle(15.0, 0.5, true), capped, 0.0, true))
    EXPECT_NEAR(v, std::sqrt(12.0 * 15.0), 0.05);
  // 4.6 m (FSO20's tightest): 29 % left, so a_lat * 0.29 / 0.6.
  const double R = 4.6;
  const double share = (0.45 - std::atan(1.53 / R)) / (0.6 * 0.45);
  ASSERT_LT(share, 1.0);
  const auto free_v = speed_profile(circle(R, 0.25, true), cfg, 0.0, true);
  const auto cap_v = speed_profile(circle(R, 0.25, true), capped, 0.0, true);
  for (std::size_t i = 0; i < cap_v.size(); ++i) {
    EXPECT_NEAR(free_v[i], std::sqrt(12.0 * R), 0.05);
    EXPECT_NEAR(cap_v[i], std::sqrt(12.0 * share * R), 0.05);
  }
  // Tighter than the steering allows: a crawl, not zero.
  for (const double v : speed_profile(circle(2.5, 0.1, true), capped, 0.0, true)) {
    EXPECT_GT(v, 0.5);
    EXPECT_LT(v, 2.0);
  }
}
