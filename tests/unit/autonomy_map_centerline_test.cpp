// The mapped track's centerline (autonomy/planning/map_centerline.h): a
// closed lap from the Delaunay gates of mapped cones, robust to missing and
// wrongly coloured cones, none before the lap is mapped, and the geodetic
// round trip.
#include "autonomy/planning/map_centerline.h"

#include <gtest/gtest.h>

#include <cmath>

using namespace shark::autonomy;

namespace {

// A circle of radius R driven counter-clockwise: left cones inside, right outside.
std::vector<MappedCone> ring(double R, double half_width, int n, double arc_fraction = 1.0) {
  std::vector<MappedCone> out;
  for (int i = 0; i < n; ++i) {
    const double a = 2.0 * M_PI * i / n;
    if (a > 2.0 * M_PI * arc_fraction) break;
    MappedCone l, r;
    l.x_m = (R - half_width) * std::cos(a);
    l.y_m = (R - half_width) * std::sin(a);
    l.color = ObservedColor::Left;
    r.x_m = (R + half_width) * std::cos(a + 0.3 / R);
    r.y_m = (R + half_width) * std::sin(a + 0.3 / R);
    r.color = ObservedColor::Right;
    out.push_back(l);
    out.push_back(r);
  }
  return out;
}

}  // namespace

TEST(MapCenterline, AMappedRingGivesItsClosedCenterline) {
  const double R = 25.0;
  const auto cones = ring(R, 1.6, 48);
  const auto c = centerline_from_map(cones, R, 0.0, M_PI / 2);
  ASSERT_TRUE(c.has_value());
  EXPECT_NEAR(c->length_m, 2.0 * M_PI * R, 0.02 * 2.0 * M_PI * R);
  EXPECT_GE(c->gates, 48u);
  for (const auto& p : c->points) {
    EXPECT_NEAR(std::hypot(p.x_m, p.y_m), R, 0.15);
    EXPECT_NEAR(p.width_left_m, 1.6, 0.15);
  }
  // Points are spaced as asked, and the last joins the first.
  const auto& a = c->points.front();
  const auto& b = c->points.back();
  EXPECT_NEAR(std::hypot(a.x_m - b.x_m, a.y_m - b.y_m), 0.5, 0.05);
}

// The paper's test field: a 15 m circle, cones 2 m either side, 18 a side
// (4.5 m apart inside, 5.9 m outside). Between two cones a boundary is the
// arc through its neighbours, not their chord, which lies 0.20 m (inside)
// and 0.26 m (outside) into the bend at its middle: re-centred between the
// chords the line ran up to 0.23 m inside the bend, and the MPC with it.
TEST(MapCenterline, SparseConesOfABendGiveItsTrueRadius) {
  const double R = 15.0;
  const auto cones = ring(R, 2.0, 18);
  const auto c = centerline_from_map(cones, R, 0.0, M_PI / 2);
  ASSERT_TRUE(c.has_value());
  double worst = 0.0;
  for (const auto& p : c->points) {
    worst = std::max(worst, std::abs(std::hypot(p.x_m, p.y_m) - R));
    EXPECT_NEAR(p.width_left_m, 2.0, 0.02);
    EXPECT_NEAR(p.width_right_m, 2.0, 0.02);
  }
  EXPECT_LT(worst, 0.01);  // 0.001 m; between the chords 0.16 m
}

TEST(MapCenterline, MissingAndMiscolouredConesStillCloseTheLap) {
  const double R = 25.0;
  auto cones = ring(R, 1.6, 48);
  cones.erase(cones.begin() + 20);  // a missed cone
  cones.erase(cones.begin() + 50);
  cones[70].color = cones[70].color == ObservedColor::Left ? ObservedColor::Right
                                                           : ObservedColor::Left;  // wrong colour
  const auto c = centerline_from_map(cones, R, 0.0, M_PI / 2);
  ASSERT_TRUE(c.has_value());
  EXPECT_NEAR(c->length_m, 2.0 * M_PI * R, 0.03 * 2.0 * M_PI * R);
  for (const auto& p : c->points) EXPECT_NEAR(std::hypot(p.x_m, p.y_m), R, 0.4);
}

TEST(MapCenterline, TheStartLinesGapIsBridged) {
  // The start line a few metres ahead of the start pose: two boundary pairs
  // replaced by big orange cones, which make no gates, so the gates either
  // side stand ~9.8 m apart (FSO20: 7.8 m; the stock and generated layouts
  // alike). Such a gap stopped the walk after its first gates: no lap closed.
  const double R = 25.0;
  auto cones = ring(R, 1.6, 48);
  for (int k = 4; k < 8; ++k) cones[static_cast<std::size_t>(k)].color = ObservedColor::BigOrange;
  const auto c = centerline_from_map(cones, R, 0.0, M_PI / 2);
  ASSERT_TRUE(c.has_value());
  EXPECT_NEAR(c->length_m, 2.0 * M_PI * R, 0.03 * 2.0 * M_PI * R);
  for (const auto& p : c->points) EXPECT_NEAR(std::hypot(p.x_m, p.y_m), R, 0.4);
  // Without the second, longer look the walk stops at the gap.
  MapCenterlineConfig no_bridge;
  no_bridge.bridge_step_m = no_bridge.max_step_m;
  EXPECT_FALSE(centerline_from_map(cones, R, 0.0, M_PI / 2, no_bridge).has_value());
}

// The test field's start line: a big orange pair 0.6 m apart on each
// boundary, 4.4 m from the boundary cones either side. Each orange cone is
// the other's nearest: the chord between them ended short of a point 2 m on,
// which read 2.6 m wide there and bent the line at the start (the speed
// profile dipped from 10.5 to 7.7 m/s over the line on every lap). A
// boundary's chord now passes the point, and an arc's cones stand 1.5 m
// apart at least.
TEST(MapCenterline, TheStartLinesOrangePairsKeepTheWidths) {
  const double R = 15.0;
  std::vector<MappedCone> cones;
  for (int i = 0; i < 18; ++i) {
    if (i == 0) continue;  // the start line's place on each ring
    const double a = 2.0 * M_PI * i / 18;
    MappedCone l, r;
    l.x_m = 13.0 * std::cos(a), l.y_m = 13.0 * std::sin(a), l.color = ObservedColor::Left;
    r.x_m = 17.0 * std::cos(a), r.y_m = 17.0 * std::sin(a), r.color = ObservedColor::Right;
    cones.push_back(l);
    cones.push_back(r);
  }
  for (const double radius : {13.0, 17.0})
    for (const double side : {-1.0, 1.0}) {
      MappedCone o;
      o.x_m = radius * std::cos(side * 0.3 / radius);
      o.y_m = radius * std::sin(side * 0.3 / radius);
      o.color = ObservedColor::BigOrange;
      cones.push_back(o);
    }
  const auto c = centerline_from_map(cones, R, -3.0, M_PI / 2);
  ASSERT_TRUE(c.has_value());
  for (const auto& p : c->points) {
    EXPECT_NEAR(std::hypot(p.x_m, p.y_m), R, 0.02) << p.x_m << " " << p.y_m;
    EXPECT_NEAR(p.width_left_m, 2.0, 0.05) << p.x_m << " " << p.y_m;
    EXPECT_NEAR(p.width_right_m, 2.0, 0.05) << p.x_m << " " << p.y_m;
  }
}

TEST(MapCenterline, NoLapBeforeTheMapCloses) {
  const auto half = ring(25.0, 1.6, 48, 0.6);
  EXPECT_FALSE(centerline_from_map(half, 25.0, 0.0, M_PI / 2).has_value());
  EXPECT_FALSE(centerline_from_map({}, 0.0, 0.0, 0.0).has_value());
}

TEST(MapCenterline, GeodeticRoundTripKeepsThePath) {
  const auto c = centerline_from_map(ring(25.0, 1.6, 48), 25.0, 0.0, M_PI / 2);
  ASSERT_TRUE(c.has_value());
  const double lat0 = 31.0, lon0 = 121.4;  // near Shanghai, where FSAC is held
  const auto geo = to_geodetic(c->points, lat0, lon0);
  ASSERT_EQ(geo.size(), c->points.size());
  EXPECT_NEAR(geo[0].lat_deg, lat0, 0.001);
  const auto back = from_geodetic(geo, c->points, lat0, lon0);
  for (std::size_t i = 0; i < back.size(); ++i) {
    EXPECT_NEAR(back[i].x_m, c->points[i].x_m, 1e-6);
    EXPECT_NEAR(back[i].y_m, c->points[i].y_m, 1e-6);
    EXPECT_EQ(back[i].width_left_m, c->points[i].width_left_m);
  }
}
