// Scoring on hand-made tracks and telemetry: gate crossing interpolation, lap
// timing, OC counted once per excursion, DOO penalty, DNF detection, and the
// Table II metrics against values worked out by hand.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "scenarios/runner/scoring.h"

namespace sc = shark::scenarios;
using Eigen::Vector2d;
using shark::tracks::CenterlinePoint;
using shark::tracks::Track;

namespace {

// A circle of radius r (counter-clockwise), 4 m wide, start/finish gate at
// angle 0 (the point (r, 0)), the car starting 3 m before it.
Track circle_track(double r = 15.0) {
  Track t;
  t.name = "circle";
  t.kind = shark::tracks::TrackKind::Loop;
  const int n = 400;
  for (int i = 0; i < n; ++i) {
    const double a = 2.0 * std::numbers::pi * i / n;
    CenterlinePoint p;
    p.s_m = r * a;
    p.x_m = r * std::cos(a);
    p.y_m = r * std::sin(a);
    p.heading_rad = a + std::numbers::pi / 2;
    p.curvature_1pm = 1.0 / r;
    p.width_left_m = 2.0;
    p.width_right_m = 2.0;
    t.centerline.push_back(p);
  }
  t.centerline_closed = true;
  t.start_finish = {Vector2d(r - 3.0, 0.0), Vector2d(r + 3.0, 0.0)};
  const double a0 = -3.0 / r;
  t.start = {r * std::cos(a0), r * std::sin(a0), a0 + std::numbers::pi / 2};
  return t;
}

sc::ScoreSample sample(double t, double x, double y, double yaw, double u,
                       shark::autonomy::AsState as = shark::autonomy::AsState::Driving) {
  sc::ScoreSample s;
  s.t_s = t;
  s.state.x_m = x;
  s.state.y_m = y;
  s.state.yaw_rad = yaw;
  s.state.vx_mps = u;
  // A point car: all wheels at the CoG.
  for (auto& w : s.wheels) w = {x, y};
  s.as_state = as;
  return s;
}

// Drives the scorer around the circle at constant speed, steps of dt.
void drive_circle(sc::Scorer& scorer, double r, double speed, double t_end, double dt = 0.001) {
  double t = 0.0;
  double a = -3.0 / r;
  Vector2d p(r * std::cos(a), r * std::sin(a));
  scorer.on_go(0.0);
  int k = 0;
  while (t < t_end) {
    const double t1 = t + dt;
    a += speed * dt / r;
    const Vector2d p1(r * std::cos(a), r * std::sin(a));
    scorer.on_step(t, p, t1, p1);
    if (++k % 10 == 0)
      scorer.on_sample(sample(t1, p1.x(), p1.y(), a + std::numbers::pi / 2, speed));
    p = p1;
    t = t1;
  }
}

}  // namespace

TEST(GateCrossing, InterpolatesTheCrossingPoint) {
  const shark::tracks::Gate g{Vector2d(0.0, -2.0), Vector2d(0.0, 2.0)};
  const Vector2d fwd(1.0, 0.0);
  // From x=-0.25 to x=0.75: crosses at a quarter of the step.
  auto u = sc::gate_crossing(g, fwd, Vector2d(-0.25, 0.5), Vector2d(0.75, 0.5));
  ASSERT_TRUE(u.has_value());
  EXPECT_NEAR(*u, 0.25, 1e-12);
  // Diagonal motion: the line crossing fraction is still x-based.
  u = sc::gate_crossing(g, fwd, Vector2d(-0.6, -1.0), Vector2d(0.2, 1.0));
  ASSERT_TRUE(u.has_value());
  EXPECT_NEAR(*u, 0.75, 1e-12);
  // Backwards: not a crossing in the driving direction.
  EXPECT_FALSE(sc::gate_crossing(g, fwd, Vector2d(0.75, 0.5), Vector2d(-0.25, 0.5)));
  // Outside the gate's ends.
  EXPECT_FALSE(sc::gate_crossing(g, fwd, Vector2d(-0.5, 2.5), Vector2d(0.5, 2.5)));
  // Not reaching it.
  EXPECT_FALSE(sc::gate_crossing(g, fwd, Vector2d(-1.0, 0.0), Vector2d(-0.1, 0.0)));
  // Landing exactly on the gate counts once, in the step that leaves it.
  EXPECT_FALSE(sc::gate_crossing(g, fwd, Vector2d(-1.0, 0.0), Vector2d(0.0, 0.0)));
  u = sc::gate_crossing(g, fwd, Vector2d(0.0, 0.0), Vector2d(1.0, 0.0));
  ASSERT_TRUE(u.has_value());
  EXPECT_EQ(*u, 0.0);
}

TEST(Scorer, LapTimesOnACircleAtConstantSpeed) {
  const double r = 15.0, v = 10.0;
  const Track t = circle_track(r);
  sc::ScoringConfig cfg;
  sc::Scorer scorer(t, cfg, 2, 0.1);
  EXPECT_EQ(scorer.crossings_needed(), 3);  // starts behind the line
  drive_circle(scorer, r, v, 20.0);
  ASSERT_EQ(scorer.laps().size(), 2u);
  // The polyline circle (400 chords) is what the car drives: a chord per step,
  // so a lap takes the arc length / v (the car's path is the true circle).
  const double lap = 2.0 * std::numbers::pi * r / v;
  EXPECT_NEAR(scorer.laps()[0].time_s, lap, 1e-6);
  EXPECT_NEAR(scorer.laps()[1].time_s, lap, 1e-6);
  EXPECT_TRUE(scorer.finished());
  EXPECT_TRUE(scorer.dnf().empty());
  const auto m = scorer.metrics();
  EXPECT_EQ(m.cones_hit, 0);
  EXPECT_EQ(m.off_course, 0);
  EXPECT_NEAR(m.avg_speed_mps, v, 1e-12);
  // The true circle lies outside the 400-chord polyline by at most
  // r (1 - cos(pi/400)) = 0.46 mm.
  EXPECT_LT(m.lateral_error_rms_m, 5e-4);
}

TEST(Scorer, OffCourseCountedOncePerExcursion) {
  const Track t = circle_track();
  sc::ScoringConfig cfg;
  sc::Scorer scorer(t, cfg, 1, 1.0);
  const double yaw = std::numbers::pi / 2;  // at (15, 0) heading +y
  double time = 0.0;
  auto at = [&](double x, double y) { scorer.on_sample(sample(time += 0.01, x, y, yaw, 5.0)); };
  at(15.0, 0.1);  // inside
  at(17.5, 0.2);  // 2.5 m out to the right (outside the circle = right of a CCW path): out
  at(17.6, 0.3);  // still out: same excursion
  at(17.7, 0.4);
  at(15.2, 0.5);  // back in
  at(12.5, 0.6);  // out on the left side: a second excursion
  EXPECT_EQ(scorer.metrics().off_course, 2);
  ASSERT_EQ(scorer.penalties().size(), 2u);
  EXPECT_EQ(scorer.penalties()[0].kind, "oc");
  EXPECT_NEAR(scorer.penalties()[0].x_m, 17.5, 1e-12);
  EXPECT_NEAR(scorer.penalty_time_s(), 20.0, 1e-12);
}

TEST(Scorer, OneWheelInsideIsNotOffCourse) {
  const Track t = circle_track();
  sc::Scorer scorer(t, {}, 1, 1.0);
  auto s = sample(0.01, 17.5, 0.0, std::numbers::pi / 2, 5.0);
  s.wheels[2] = {16.9, 0.0};  // one wheel 1.9 m right of the centerline: inside the 2 m
  scorer.on_sample(s);
  EXPECT_EQ(scorer.metrics().off_course, 0);
}

TEST(Scorer, DooPenaltyTwoSecondsEach) {
  const Track t = circle_track();
  sc::Scorer scorer(t, {}, 1, 1.0);
  scorer.on_doo(3.5, 1.0, 2.0);
  scorer.on_doo(4.0, 1.5, 2.5);
  EXPECT_EQ(scorer.metrics().cones_hit, 2);
  EXPECT_NEAR(scorer.penalty_time_s(), 4.0, 1e-12);
  ASSERT_EQ(scorer.penalties().size(), 2u);
  EXPECT_EQ(scorer.penalties()[1].kind, "doo");
  EXPECT_EQ(scorer.penalties()[1].time_s, 4.0);
  const auto v = sc::judge(scorer, sc::Criteria{}, "");
  EXPECT_EQ(v.result, "fail");
  EXPECT_NE(v.reason.find("cones_hit 2 > 0"), std::string::npos) << v.reason;
  sc::Criteria lenient;
  lenient.max_doo = 2;
  lenient.must_finish = false;
  EXPECT_EQ(sc::judge(scorer, lenient, "").result, "pass");
}

TEST(Scorer, StuckAfterTenSecondsStandingWhileDriving) {
  const Track t = circle_track();
  sc::Scorer scorer(t, {}, 1, 1.0);
  for (int i = 1; i <= 1000; ++i) scorer.on_sample(sample(0.01 * i, 15.0, -3.0, 1.4, 0.0));
  EXPECT_TRUE(scorer.dnf().empty());  // exactly 10 s is not "more than 10 s"
  for (int i = 1001; i <= 1020; ++i) scorer.on_sample(sample(0.01 * i, 15.0, -3.0, 1.4, 0.0));
  EXPECT_EQ(scorer.dnf(), "stuck");
}

TEST(Scorer, WrongDirection) {
  const double r = 15.0;
  const Track t = circle_track(r);
  sc::Scorer scorer(t, {}, 1, 0.1);
  // Clockwise: progress along s falls; after 10 m it is DNF.
  double a = 0.0, time = 0.0;
  while (scorer.dnf().empty() && time < 10.0) {
    a -= 0.005;
    scorer.on_sample(sample(time += 0.01, r * std::cos(a), r * std::sin(a), a - 1.57, 5.0));
  }
  EXPECT_EQ(scorer.dnf(), "wrong_direction");
  // Progress counts from the first sample (at 0.075 m); the DNF comes at the
  // first sample more than 10 m back from it.
  const double back = -a * r - 0.075;
  EXPECT_GT(back, 10.0);
  EXPECT_LE(back, 10.0 + 0.075 + 1e-9);
}

TEST(Metrics, TableTwoByHand) {
  sc::MetricsAccumulator acc;
  // e_y: 0.1, -0.3, 0.2, 0.0; a_y: 1, 3, 5, 7; speed 4, 6, 8, 10; beta -0.02, 0.04, 0, 0.02;
  // alpha_r 0.01, -0.03, 0.002, 0
  acc.add(0.1, 1.0, 4.0, -0.02, 0.01);
  acc.add(-0.3, 3.0, 6.0, 0.04, -0.03);
  acc.add(0.2, 5.0, 8.0, 0.0, 0.002);
  acc.add(0.0, 7.0, 10.0, 0.02, 0.0);
  const auto m = acc.result();
  EXPECT_EQ(m.samples, 4u);
  EXPECT_NEAR(m.lateral_error_mean_m, 0.6 / 4, 1e-12);             // (0.1+0.3+0.2+0)/4
  EXPECT_NEAR(m.lateral_error_rms_m, std::sqrt(0.14 / 4), 1e-12);  // (0.01+0.09+0.04)/4
  EXPECT_NEAR(m.max_lateral_error_m, 0.3, 1e-12);
  EXPECT_NEAR(m.lat_accel_std_mps2, std::sqrt(5.0), 1e-12);  // mean 4; (9+1+1+9)/4
  EXPECT_NEAR(m.max_lat_accel_mps2, 7.0, 1e-12);
  EXPECT_NEAR(m.avg_speed_mps, 7.0, 1e-12);
  EXPECT_NEAR(m.avg_sideslip_rad, 0.08 / 4, 1e-12);
  EXPECT_NEAR(m.avg_rear_slip_rad, 0.042 / 4, 1e-12);
}

TEST(Metrics, EmptyIsZero) {
  const auto m = sc::MetricsAccumulator{}.result();
  EXPECT_EQ(m.samples, 0u);
  EXPECT_EQ(m.avg_speed_mps, 0.0);
  EXPECT_EQ(m.lat_accel_std_mps2, 0.0);
}

TEST(Judge, DnfReasonComesFirstAndNotFinishedIsImplied) {
  const Track t = circle_track();
  sc::Scorer scorer(t, {}, 2, 0.1);
  EXPECT_EQ(sc::judge(scorer, {}, "res_stop").reason, "res_stop");
  EXPECT_EQ(sc::judge(scorer, {}, "").reason, "not_finished");
  sc::Criteria c;
  c.must_finish = false;
  EXPECT_EQ(sc::judge(scorer, c, "").result, "pass");
}

TEST(Scorer, AccelerationTimedFromStartLineToFinish) {
  Track t;
  t.name = "straight";
  t.kind = shark::tracks::TrackKind::Acceleration;
  t.centerline_closed = false;
  for (int i = 0; i <= 210; ++i) {
    CenterlinePoint p;
    p.s_m = 0.5 * i;
    p.x_m = -5.0 + 0.5 * i;
    p.width_left_m = p.width_right_m = 2.5;
    t.centerline.push_back(p);
  }
  t.start = {-2.0, 0.0, 0.0};
  t.start_finish = {Vector2d(75.0, 3.5), Vector2d(75.0, -3.5)};
  t.sectors.push_back({Vector2d(0.0, 3.5), Vector2d(0.0, -3.5)});
  t.stop_zone_m = 25.0;
  sc::Scorer scorer(t, {}, 1, 1.0);
  EXPECT_EQ(scorer.crossings_needed(), 1);
  scorer.on_go(0.0);
  // 10 m/s from x = -2 in 3 ms steps (not a divisor of the crossing times).
  const double dt = 0.003, v = 10.0;
  for (int k = 0; k < 3000 && !scorer.finished(); ++k) {
    const double t0 = k * dt;
    scorer.on_step(t0, Vector2d(-2.0 + v * t0, 0.0), t0 + dt, Vector2d(-2.0 + v * (t0 + dt), 0.0));
  }
  ASSERT_TRUE(scorer.finished());
  ASSERT_EQ(scorer.laps().size(), 1u);
  // Start line at t = 0.2 s, finish at 7.7 s.
  EXPECT_NEAR(scorer.laps()[0].time_s, 7.5, 1e-9);
  EXPECT_TRUE(scorer.laps()[0].sectors_s.empty());
}

TEST(Scorer, SectorSplitsSumToTheLap) {
  const double r = 15.0, v = 10.0;
  Track t = circle_track(r);
  // Sector gates at a quarter and at half of the lap.
  t.sectors.push_back({Vector2d(0.0, r - 3.0), Vector2d(0.0, r + 3.0)});
  t.sectors.push_back({Vector2d(-r - 3.0, 0.0), Vector2d(-r + 3.0, 0.0)});
  sc::Scorer scorer(t, {}, 1, 0.1);
  drive_circle(scorer, r, v, 15.0);
  ASSERT_EQ(scorer.laps().size(), 1u);
  const auto& lap = scorer.laps()[0];
  ASSERT_EQ(lap.sectors_s.size(), 3u);
  const double quarter = 0.5 * std::numbers::pi * r / v;
  EXPECT_NEAR(lap.sectors_s[0], quarter, 1e-6);
  EXPECT_NEAR(lap.sectors_s[1], quarter, 1e-6);
  EXPECT_NEAR(lap.sectors_s[2], 2.0 * quarter, 1e-6);
  EXPECT_NEAR(lap.sectors_s[0] + lap.sectors_s[1] + lap.sectors_s[2], lap.time_s, 1e-9);
}
