// The rules check on good tracks (stock, generated) and hand-made bad ones:
// each defect found by the right rule at the right place.
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <numbers>

#include "tracks/generator.h"
#include "tracks/geometry.h"
#include "tracks/rules.h"
#include "tracks/stock.h"

using namespace shark::tracks;

namespace {

constexpr double kPi = std::numbers::pi;

// Stadium: bottom straight (0,0)->(S,0), left-turning semicircles of radius R.
// half_width(x, y) gives the half width at each point.
Track stadium(double S, double R, std::function<double(double, double)> half_width = nullptr) {
  std::vector<CenterlinePoint> raw;
  auto push = [&](double x, double y) {
    CenterlinePoint p;
    p.x_m = x;
    p.y_m = y;
    p.width_left_m = p.width_right_m = half_width ? half_width(x, y) : 1.75;
    raw.push_back(p);
  };
  const double h = 0.05;
  for (double x = 0; x < S; x += h) push(x, 0);
  for (double a = 0; a < kPi; a += h / R) push(S + R * std::sin(a), R - R * std::cos(a));
  for (double x = S; x > 0; x -= h) push(x, 2 * R);
  for (double a = 0; a < kPi; a += h / R) push(-R * std::sin(a), R + R * std::cos(a));
  return geom::track_from_loop("stadium", resample_centerline(raw, true, 0.5), 4.0,
                               ColorScheme::FSAC, 3.0);
}

std::vector<Violation> of_rule(const std::vector<Violation>& v, const std::string& rule) {
  std::vector<Violation> out;
  for (const auto& x : v)
    if (x.rule == rule) out.push_back(x);
  return out;
}

}  // namespace

TEST(Rules, GoodStadiumPasses) {
  const Track t = stadium(60, 15);
  EXPECT_NEAR(t.length_m(), 120 + 2 * kPi * 15, 0.05);
  EXPECT_TRUE(check_rules(t).empty());
}

TEST(Rules, StockAutocrossAndGeneratedPass) {
  for (const char* n : {"autocross_a", "autocross_b", "autocross_c"}) {
    const auto v = check_rules(stock_track(n));
    EXPECT_TRUE(v.empty()) << n << ": " << (v.empty() ? "" : v[0].message);
  }
  for (std::uint64_t s : {1u, 2u, 3u}) EXPECT_TRUE(check_rules(generate_track(s)).empty());
}

TEST(Rules, TooNarrowFoundAtTheNarrowPart) {
  // 2.4 m wide for 10 m of the bottom straight around x = 30.
  const Track t = stadium(60, 15, [](double x, double y) {
    return (std::abs(y) < 1e-6 && x > 25 && x < 35) ? 1.2 : 1.75;
  });
  const auto v = of_rule(check_rules(t), "min_width");
  ASSERT_EQ(v.size(), 1u);
  EXPECT_NEAR(v[0].value, 2.4, 1e-6);
  EXPECT_DOUBLE_EQ(v[0].limit, 3.0);
  EXPECT_GT(v[0].x_m, 25.0);
  EXPECT_LT(v[0].x_m, 35.0);
  EXPECT_NEAR(v[0].y_m, 0.0, 1e-6);
  EXPECT_NE(v[0].message.find("0.60 m below"), std::string::npos) << v[0].message;
}

TEST(Rules, ConeGapFoundWhereTheConeIsMissing) {
  Track t = stadium(60, 15);
  // Remove the left cone nearest (30, 1.75).
  std::size_t victim = 0;
  double best = 1e9;
  for (std::size_t i = 0; i < t.cones.size(); ++i) {
    if (t.cones[i].role != ConeRole::Left) continue;
    const double d = std::hypot(t.cones[i].x_m - 30.0, t.cones[i].y_m - 1.75);
    if (d < best) best = d, victim = i;
  }
  const double vx = t.cones[victim].x_m;
  t.cones.erase(t.cones.begin() + static_cast<long>(victim));
  const auto all = check_rules(t);
  const auto v = of_rule(all, "max_cone_gap");
  ASSERT_EQ(v.size(), 1u);
  EXPECT_EQ(all.size(), 1u);
  EXPECT_GT(v[0].value, 7.0);  // two spacings of ~4 m
  EXPECT_NEAR(v[0].x_m, vx, 2.5);
  EXPECT_NEAR(v[0].y_m, 1.75, 1e-6);
  EXPECT_NEAR(v[0].s_m, vx, 2.5);
  EXPECT_NE(v[0].message.find("left"), std::string::npos);
}

TEST(Rules, TightHairpinFoundInBothTurns) {
  // Radius 2.5 m, 3.5 m wide: outer diameter 2 (2.5 + 1.75) = 8.5 m < 9 m.
  const Track t = stadium(40, 2.5);
  const auto v = of_rule(check_rules(t), "hairpin");
  ASSERT_EQ(v.size(), 2u);
  for (const auto& x : v) {
    EXPECT_NEAR(x.value, 8.5, 0.1);
    EXPECT_DOUBLE_EQ(x.limit, 9.0);
    EXPECT_TRUE(x.x_m > 40.0 || x.x_m < 0.0) << x.x_m;  // in a turn, not on a straight
  }
  EXPECT_TRUE(of_rule(check_rules(stadium(40, 3.0)), "hairpin").empty());  // 9.5 m passes
}

TEST(Rules, LongStraightFound) {
  const Track t = stadium(100, 15);
  const auto v = of_rule(check_rules(t), "max_straight");
  ASSERT_EQ(v.size(), 2u);
  for (const auto& x : v) {
    EXPECT_NEAR(x.value, 100.0, 2.0);
    EXPECT_DOUBLE_EQ(x.limit, 80.0);
  }
  // One on each straight (y = 0 and y = 30), reported at the start of the run.
  EXPECT_NEAR(std::min(v[0].y_m, v[1].y_m), 0.0, 1e-6);
  EXPECT_NEAR(std::max(v[0].y_m, v[1].y_m), 30.0, 1e-6);
}

TEST(Rules, LapLengthTooShortAndTooLong) {
  const auto short_v = of_rule(check_rules(stadium(20, 10)), "lap_length");
  ASSERT_EQ(short_v.size(), 1u);
  EXPECT_NEAR(short_v[0].value, 40 + 2 * kPi * 10, 0.05);
  EXPECT_DOUBLE_EQ(short_v[0].limit, 200.0);
  RulesConfig no_len;
  no_len.check_lap_length = false;
  EXPECT_TRUE(check_rules(stadium(20, 10), no_len).empty());
  RulesConfig long_straights;
  long_straights.max_straight_m = 1000;
  const auto long_v = of_rule(check_rules(stadium(240, 10), long_straights), "lap_length");
  ASSERT_EQ(long_v.size(), 1u);
  EXPECT_GT(long_v[0].value, 500.0);
  EXPECT_DOUBLE_EQ(long_v[0].limit, 500.0);
}

TEST(Rules, FigureEightSelfIntersects) {
  // Lemniscate of Gerono scaled: crosses itself at the origin.
  std::vector<CenterlinePoint> raw;
  for (int k = 0; k < 4000; ++k) {
    const double t = 2 * kPi * k / 4000;
    CenterlinePoint p;
    p.x_m = 60 * std::sin(t);
    p.y_m = 60 * std::sin(t) * std::cos(t);
    p.width_left_m = p.width_right_m = 1.75;
    raw.push_back(p);
  }
  const Track t = geom::track_from_loop("eight", resample_centerline(raw, true, 0.5), 4.0,
                                        ColorScheme::FSAC, 3.0);
  const auto v = of_rule(check_rules(t), "self_intersection");
  ASSERT_GE(v.size(), 1u);
  bool at_centre = false;
  for (const auto& x : v) at_centre = at_centre || std::hypot(x.x_m, x.y_m) < 5.0;
  EXPECT_TRUE(at_centre);
  EXPECT_TRUE(of_rule(check_rules(stadium(60, 15)), "self_intersection").empty());
}
