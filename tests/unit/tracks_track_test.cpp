// Projection onto the reference path and centerline resampling.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "tracks/stock.h"
#include "tracks/track.h"

using namespace shark::tracks;
using Eigen::Vector2d;

TEST(Projection, LateralSignAndArcLengthOnTheTestField) {
  const Track t = stock_track("test_field");  // CCW circle, centre (0, 15), s = 0 at the origin
  const double R = 15.0, L = t.length_m();
  // Inside the circle is left of a counter-clockwise path.
  // s is exact on the path; 1 m off a polygon of 0.5 m chords it may shift by
  // up to 1 * 0.5 / (2 R) = 0.017 m.
  auto in = project(t.centerline, true, Vector2d(0.0, 1.0));
  EXPECT_NEAR(in.lateral_m, 1.0, 1e-3);
  EXPECT_NEAR(in.s_m, 0.0, 0.02);
  auto out = project(t.centerline, true, Vector2d(0.0, -1.0));
  EXPECT_NEAR(out.lateral_m, -1.0, 1e-3);
  EXPECT_NEAR(out.width_left_m, 2.0, 1e-12);
  // A quarter turn on: s = R pi / 2; heading +pi/2 (north) at (15, 15).
  auto q = project(t.centerline, true, Vector2d(15.5, 15.0));
  EXPECT_NEAR(q.s_m, R * std::numbers::pi / 2, 0.02);
  EXPECT_NEAR(q.lateral_m, -0.5, 1e-3);
  EXPECT_NEAR(q.heading_rad, std::numbers::pi / 2, 1e-3);
  // Just before the line: s near the lap length (closed path wraps).
  const double phi = -std::numbers::pi / 2 - 0.5 / R;
  auto w = project(t.centerline, true, Vector2d(R * std::cos(phi), R + R * std::sin(phi)));
  EXPECT_NEAR(w.s_m, L - 0.5, 0.02);
}

TEST(Projection, NearMatchesFullScanAndRecovers) {
  const Track t = stock_track("autocross_a");
  std::size_t hint = 0;
  for (std::size_t i = 0; i < t.centerline.size(); i += 7) {
    const auto& p = t.centerline[i];
    const Vector2d q(p.x_m - 0.7 * std::sin(p.heading_rad), p.y_m + 0.7 * std::cos(p.heading_rad));
    const auto full = project(t.centerline, true, q);
    const auto near = project_near(t.centerline, true, q, hint);
    EXPECT_NEAR(near.s_m, full.s_m, 1e-9);
    EXPECT_NEAR(near.lateral_m, 0.7, 1e-2);
    hint = near.segment;
  }
  // A stale hint far away: falls back to the full scan.
  const auto& p = t.centerline[t.centerline.size() / 2];
  const auto r = project_near(t.centerline, true, Vector2d(p.x_m, p.y_m), 0);
  EXPECT_NEAR(r.s_m, p.s_m, 1e-6);
}

TEST(Projection, SkidpadWindowFollowsTheSecondLap) {
  // The skidpad route passes each circle twice; with a hint the projection
  // stays on the lap the car is on.
  const Track t = stock_track("skidpad");
  const double lap = 2 * std::numbers::pi * 9.125;
  const std::size_t i = static_cast<std::size_t>((15.0 + lap + 10.0) / 0.5);  // second right lap
  const auto& p = t.centerline[i];
  const auto r = project_near(t.centerline, false, Vector2d(p.x_m, p.y_m), i);
  EXPECT_NEAR(r.s_m, p.s_m, 1e-6);
}

TEST(Resample, EvenSpacingHeadingAndCurvature) {
  std::vector<CenterlinePoint> raw;
  for (int k = 0; k < 720; ++k) {  // circle of radius 20, clockwise
    const double a = -2 * std::numbers::pi * k / 720;
    CenterlinePoint p;
    p.x_m = 20 * std::cos(a);
    p.y_m = 20 * std::sin(a);
    raw.push_back(p);
  }
  const auto cl = resample_centerline(raw, true, 0.5);
  ASSERT_GT(cl.size(), 200u);
  const double ds = cl[1].s_m - cl[0].s_m;
  EXPECT_NEAR(ds, 0.5, 0.01);
  for (std::size_t i = 1; i < cl.size(); ++i) EXPECT_NEAR(cl[i].s_m - cl[i - 1].s_m, ds, 1e-9);
  for (const auto& p : cl) {
    EXPECT_NEAR(p.curvature_1pm, -1.0 / 20.0, 2e-3);  // clockwise: negative
    // Tangent of a clockwise circle: heading = angle - pi/2.
    const double expect = std::atan2(p.y_m, p.x_m) - std::numbers::pi / 2;
    EXPECT_NEAR(std::remainder(p.heading_rad - expect, 2 * std::numbers::pi), 0.0, 0.05);
  }
  EXPECT_THROW(resample_centerline({}, true, 0.5), std::invalid_argument);
}

TEST(Track, BoundaryAndStrings) {
  const Track t = stock_track("acceleration");
  EXPECT_EQ(t.boundary(ConeRole::Left).size(), 14u);
  EXPECT_STREQ(to_string(ConeRole::BigOrange), "big_orange");
  EXPECT_STREQ(to_string(TrackKind::Skidpad), "skidpad");
  EXPECT_STREQ(to_string(ColorScheme::FSG), "fsg");
  EXPECT_STREQ(to_string(ConeColor::Yellow), "yellow");
}
