// Stock tracks against their defining geometry.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <set>

#include "tracks/rules.h"
#include "tracks/stock.h"

using namespace shark::tracks;
using Eigen::Vector2d;

namespace {
constexpr double kPi = std::numbers::pi;

bool gate_crosses_centerline_at(const Track& t, double s_expected, double tol) {
  const Vector2d mid = 0.5 * (t.start_finish.a + t.start_finish.b);
  const auto pr = project(t.centerline, t.centerline_closed, mid);
  double ds = std::abs(pr.s_m - s_expected);
  if (t.centerline_closed) ds = std::min(ds, t.length_m() - ds);
  return ds < tol && std::abs(pr.lateral_m) < tol;
}
}  // namespace

TEST(Stock, TestFieldGeometry) {
  const Track t = stock_track("test_field");
  const Vector2d c(0.0, 15.0);
  EXPECT_EQ(t.kind, TrackKind::Loop);
  EXPECT_NEAR(t.length_m(), 2 * kPi * 15, 0.01);
  for (const auto& p : t.centerline) {
    EXPECT_NEAR((Vector2d(p.x_m, p.y_m) - c).norm(), 15.0, 1e-3);
    EXPECT_NEAR(p.width_left_m + p.width_right_m, 4.0, 1e-12);
    EXPECT_NEAR(p.curvature_1pm, 1.0 / 15.0, 1e-4);  // counter-clockwise: + (left)
  }
  const auto L = t.boundary(ConeRole::Left), R = t.boundary(ConeRole::Right);
  ASSERT_EQ(L.size(), 18u);  // 19 pair positions, the one on the line holds big cones
  ASSERT_EQ(R.size(), 18u);
  for (const auto& p : L) EXPECT_NEAR((p - c).norm(), 13.0, 1e-9);  // Left = inner ring
  for (const auto& p : R) EXPECT_NEAR((p - c).norm(), 17.0, 1e-9);
  // Pairs 5 m apart along the centerline (2 pi 15 / 19 = 4.96 m). Projecting a
  // point 2 m off a polygon of 0.5 m chords shifts s by up to 2 * 0.5 / (2 * 15)
  // = 0.033 m, so a difference of two projections is good to 0.067 m.
  for (std::size_t i = 1; i < L.size(); ++i) {
    const double s0 = project(t.centerline, true, L[i - 1]).s_m;
    const double s1 = project(t.centerline, true, L[i]).s_m;
    EXPECT_NEAR(s1 - s0, 2 * kPi * 15 / 19, 0.07);
  }
  int big = 0;
  for (const auto& k : t.cones) big += k.role == ConeRole::BigOrange;
  EXPECT_EQ(big, 4);
  EXPECT_TRUE(gate_crosses_centerline_at(t, 0.0, 0.05));
  const auto st = project(t.centerline, true, Vector2d(t.start.x_m, t.start.y_m));
  EXPECT_NEAR(st.lateral_m, 0.0, 1e-3);
  EXPECT_NEAR(st.s_m, t.length_m() - 3.0, 0.05);  // 3 m before the line
  RulesConfig rc;
  rc.check_lap_length = false;
  rc.max_cone_gap_m = 5.7;  // outer ring: 2 pi 17 / 19 = 5.62 m (the paper's layout, not FS)
  EXPECT_TRUE(check_rules(t, rc).empty());
}

TEST(Stock, AccelerationGeometry) {
  const Track t = stock_track("acceleration");
  EXPECT_EQ(t.kind, TrackKind::Acceleration);
  EXPECT_FALSE(t.centerline_closed);
  EXPECT_DOUBLE_EQ(t.stop_zone_m, 100.0);
  EXPECT_NEAR(t.start_finish.a.x(), 75.0, 1e-12);
  EXPECT_NEAR(t.start_finish.b.x(), 75.0, 1e-12);
  ASSERT_EQ(t.sectors.size(), 1u);  // the start line
  EXPECT_NEAR(t.sectors[0].a.x(), 0.0, 1e-12);
  EXPECT_NEAR(t.centerline.back().x_m, 175.0, 1e-9);
  EXPECT_LT(t.centerline.front().x_m, t.start.x_m);  // covers the start pose
  for (const auto& p : t.centerline) EXPECT_NEAR(p.width_left_m + p.width_right_m, 3.0, 1e-12);
  for (const auto& k : t.cones) {
    if (k.role == ConeRole::Left) {
      EXPECT_NEAR(k.y_m, 1.5, 1e-12);
    } else if (k.role == ConeRole::Right) {
      EXPECT_NEAR(k.y_m, -1.5, 1e-12);
    } else if (k.role == ConeRole::SmallOrange) {
      EXPECT_GT(k.x_m, 75.0);
    }
  }
  EXPECT_TRUE(check_rules(t).empty());
}

TEST(Stock, SkidpadGeometry) {
  const Track t = stock_track("skidpad");
  EXPECT_EQ(t.kind, TrackKind::Skidpad);
  const Vector2d cr(0, -9.125), cl(0, 9.125);
  EXPECT_NEAR((cl - cr).norm(), 18.25, 1e-12);
  EXPECT_NEAR(t.length_m(), 15 + 20 + 4 * 2 * kPi * 9.125, 0.05);
  // Every centerline point is on the entry/exit line or on one of the circles.
  for (const auto& p : t.centerline) {
    const Vector2d q(p.x_m, p.y_m);
    const bool on_line = std::abs(p.y_m) < 1e-6 && (p.x_m <= 1e-6 || p.x_m >= -1e-6);
    const bool on_circle =
        std::abs((q - cr).norm() - 9.125) < 1e-3 || std::abs((q - cl).norm() - 9.125) < 1e-3;
    EXPECT_TRUE(on_line || on_circle) << p.x_m << "," << p.y_m;
  }
  // Right circle clockwise first (curvature -), then the left one (+).
  const double c1 = t.centerline[static_cast<std::size_t>((15 + 30) / 0.5)].curvature_1pm;
  const double c2 =
      t.centerline[static_cast<std::size_t>((15 + 2 * 2 * kPi * 9.125 + 30) / 0.5)].curvature_1pm;
  EXPECT_NEAR(c1, -1.0 / 9.125, 1e-3);
  EXPECT_NEAR(c2, 1.0 / 9.125, 1e-3);
  // Ring cones at the inner (15.25 / 2) and outer (+3 m) radii.
  int inner = 0, outer = 0;
  for (const auto& k : t.cones) {
    if (k.role != ConeRole::Left && k.role != ConeRole::Right) continue;
    const Vector2d q(k.x_m, k.y_m);
    const double d = std::min((q - cr).norm(), (q - cl).norm());
    if (std::abs(d - 7.625) < 1e-9)
      ++inner;
    else if (std::abs(d - 10.625) < 1e-9)
      ++outer;
    else
      ADD_FAILURE() << "cone off the rings at " << k.x_m << "," << k.y_m;
  }
  EXPECT_EQ(inner, 32);
  EXPECT_GT(outer, 20);
  EXPECT_NEAR(t.start_finish.a.x(), 0.0, 1e-12);
  EXPECT_NEAR(t.start_finish.a.y(), 1.5, 1e-12);
  EXPECT_NEAR(t.start_finish.b.y(), -1.5, 1e-12);
  EXPECT_TRUE(check_rules(t).empty());
}

TEST(Stock, AutocrossLayoutsValidAndDistinct) {
  std::set<long> lengths;
  for (const char* n : {"autocross_a", "autocross_b", "autocross_c"}) {
    const Track t = stock_track(n);
    EXPECT_EQ(t.kind, TrackKind::Loop);
    EXPECT_GE(t.length_m(), 200.0) << n;
    EXPECT_LE(t.length_m(), 500.0) << n;
    EXPECT_TRUE(check_rules(t).empty()) << n;
    EXPECT_TRUE(gate_crosses_centerline_at(t, 0.0, 0.05)) << n;
    const auto st = project(t.centerline, true, Vector2d(t.start.x_m, t.start.y_m));
    EXPECT_NEAR(st.lateral_m, 0.0, 1e-3) << n;
    EXPECT_NEAR(st.s_m, t.length_m() - 6.0, 0.05) << n;
    for (const auto& p : t.centerline) EXPECT_NEAR(p.width_left_m + p.width_right_m, 3.5, 1e-12);
    lengths.insert(std::lround(t.length_m()));
  }
  EXPECT_EQ(lengths.size(), 3u);
}

TEST(Stock, SchemeAndOriginAndUnknownName) {
  for (const auto& n : stock_track_names()) {
    const Track f = stock_track(n, ColorScheme::FSG);
    EXPECT_EQ(f.scheme, ColorScheme::FSG) << n;
    EXPECT_EQ(stock_track(n).scheme, ColorScheme::FSAC) << n;
    EXPECT_NE(f.origin.lat_deg, 0.0);
    EXPECT_GE(f.centerline.size(), 100u);
  }
  EXPECT_EQ(cone_color(ConeRole::Left, ColorScheme::FSAC), ConeColor::Red);
  EXPECT_EQ(cone_color(ConeRole::Right, ColorScheme::FSAC), ConeColor::Blue);
  EXPECT_EQ(cone_color(ConeRole::Left, ColorScheme::FSG), ConeColor::Blue);
  EXPECT_EQ(cone_color(ConeRole::Right, ColorScheme::FSG), ConeColor::Yellow);
  EXPECT_EQ(cone_color(ConeRole::SmallOrange, ColorScheme::FSAC), ConeColor::Orange);
  EXPECT_EQ(cone_color(ConeRole::BigOrange, ColorScheme::FSG), ConeColor::BigOrange);
  EXPECT_THROW(stock_track("nurburgring"), std::runtime_error);
}
