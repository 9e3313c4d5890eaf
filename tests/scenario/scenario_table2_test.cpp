// Table II (issue 6, paper §III-C) on the test field.
//
// Pair (a): at the same speed profile, same car, same localization and the
// same 20 Hz loop, the MPC against pure pursuit (scenarios/table2_a_mpc.yaml
// and table2_a_pure_pursuit.yaml, which differ only in the controller; pure
// pursuit drives the profile with its feed-forward mode). The issue asks for
// lower lateral error, lower lateral-acceleration spread and lower sideslip
// with the MPC. Seeds 1-3: lateral RMS 0.010-0.012 vs 0.139 m, a_y std
// 1.72-1.75 vs 2.03 m/s^2 (whole run) and 0.18-0.19 vs 0.23 (last lap).
// The sideslip angle is the paper's: the rear tyre's, alpha_r (eq. 20, the
// angle eq. 26 limits), 0.0215-0.0217 vs 0.0231 rad (last lap 0.0235 vs
// 0.0258). Mind why: on a circle the steady alpha_r is fixed by the lateral
// acceleration, and the MPC, reading the profile's braking for the end of
// the visible path over its 1.5 s horizon, drives 0.44 m/s slower in the
// last lap; at equal speeds (both capped at 9.8 m/s) alpha_r is a tie,
// 0.0187 vs 0.0184. The body's sideslip |beta| goes the other way (it falls
// with speed): 0.0265 vs 0.0242. docs/mpc.md.
//
// Pair (b): each controller at the fastest setting found that still gives
// 0 DOO and 0 OC (table2_b_*.yaml); the MPC's two laps are shorter.
#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "scenarios/compare.h"
#include "scenarios/config_io.h"
#include "scenarios/runner/runner.h"
#include "tests/scenario/scenario_support.h"

namespace sc = shark::scenarios;
using namespace shark::scenarios::test;

namespace {

class Table2PairA : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    mpc_ = new sc::RunOutcome(run("table2_a_mpc"));
    pp_ = new sc::RunOutcome(run("table2_a_pure_pursuit"));
  }
  static void TearDownTestSuite() {
    delete mpc_;
    delete pp_;
    mpc_ = pp_ = nullptr;
  }
  static sc::RunOutcome run(const std::string& name) {
    const sc::Scenario s = library_scenario(name);
    const shark::tracks::Track track = sc::make_track(s);
    sc::RunOutcome o = sc::simulate(s, track);
    // The last lap's rows (scenarios/compare.h), as `shark compare` shows them.
    std::vector<sc::LapSample> rows;
    for (const sc::TelemetryRow& t : o.telemetry) {
      if (t.as_state != shark::autonomy::AsState::Driving) continue;
      rows.push_back({t.t_s, t.x_m, t.y_m, std::hypot(t.vx_mps, t.vy_mps), t.ay_mps2, t.e_y_m,
                      t.sideslip_rad, t.rear_slip_rad});
    }
    sc::RunSummary& r = name == "table2_a_mpc" ? mpc_last_ : pp_last_;
    sc::last_lap_window(rows, track.start_finish.a.x(), track.start_finish.a.y(),
                        track.start_finish.b.x(), track.start_finish.b.y(), r);
    return o;
  }
  static sc::RunSummary mpc_last_, pp_last_;
  static sc::RunOutcome* mpc_;
  static sc::RunOutcome* pp_;
};
sc::RunOutcome* Table2PairA::mpc_ = nullptr;
sc::RunOutcome* Table2PairA::pp_ = nullptr;
sc::RunSummary Table2PairA::mpc_last_;
sc::RunSummary Table2PairA::pp_last_;

TEST(Table2PairAFiles, DifferOnlyInTheController) {
  const sc::Scenario m = library_scenario("table2_a_mpc"),
                     p = library_scenario("table2_a_pure_pursuit");
  EXPECT_EQ(m.autonomy.controller, shark::autonomy::ControllerKind::Mpc);
  EXPECT_EQ(p.autonomy.controller, shark::autonomy::ControllerKind::PurePursuit);
  EXPECT_EQ(m.track.stock, p.track.stock);
  EXPECT_EQ(m.seed, p.seed);
  EXPECT_EQ(m.autonomy.rate_hz, p.autonomy.rate_hz);
  EXPECT_EQ(m.autonomy.localization.mode, p.autonomy.localization.mode);
  EXPECT_EQ(m.autonomy.speed.max_speed_mps, p.autonomy.speed.max_speed_mps);
  EXPECT_EQ(m.autonomy.speed.max_lat_accel_mps2, p.autonomy.speed.max_lat_accel_mps2);
  EXPECT_EQ(m.autonomy.speed.max_accel_mps2, p.autonomy.speed.max_accel_mps2);
  EXPECT_EQ(m.vehicle.mass_kg, p.vehicle.mass_kg);
}

TEST_F(Table2PairA, BothCompleteTheMissionClean) {
  for (const sc::RunOutcome* o : {mpc_, pp_}) {
    EXPECT_EQ(o->result, "pass") << o->reason;
    EXPECT_EQ(o->laps.size(), 2u);
    EXPECT_EQ(o->metrics.cones_hit, 0);
    EXPECT_EQ(o->metrics.off_course, 0);
  }
  // The same speed profile: average speeds within 10 % of each other.
  EXPECT_NEAR(mpc_->metrics.avg_speed_mps, pp_->metrics.avg_speed_mps,
              0.1 * pp_->metrics.avg_speed_mps);
}

// The whole run (launch included).
TEST_F(Table2PairA, MpcHasLowerLateralErrorAndLateralAccelSpread) {
  EXPECT_LT(mpc_->metrics.lateral_error_rms_m, pp_->metrics.lateral_error_rms_m);
  EXPECT_LT(mpc_->metrics.lateral_error_mean_m, pp_->metrics.lateral_error_mean_m);
  EXPECT_LT(mpc_->metrics.lat_accel_std_mps2, pp_->metrics.lat_accel_std_mps2);
}

// The paper's sideslip angle (alpha_r), whole run and last lap; see the
// header for why (the speed), and for the body's sideslip, which is higher.
TEST_F(Table2PairA, MpcHasLowerRearTyreSideslipAtTheSameSpeedProfile) {
  EXPECT_LT(mpc_->metrics.avg_rear_slip_rad, pp_->metrics.avg_rear_slip_rad);
  ASSERT_TRUE(mpc_last_.has_last_lap);
  ASSERT_TRUE(pp_last_.has_last_lap);
  EXPECT_LT(mpc_last_.last_lap_avg_rear_slip_rad, pp_last_.last_lap_avg_rear_slip_rad);
}

// Steady driving (the last lap): lower lateral-acceleration spread and
// lateral error with the MPC.
TEST_F(Table2PairA, MpcHasLowerLateralAccelSpreadAndErrorOverTheLastLap) {
  ASSERT_TRUE(mpc_last_.has_last_lap);
  ASSERT_TRUE(pp_last_.has_last_lap);
  EXPECT_NEAR(mpc_last_.last_lap_time_s, mpc_->laps.back().time_s, 0.05);
  EXPECT_NEAR(pp_last_.last_lap_time_s, pp_->laps.back().time_s, 0.05);
  EXPECT_LT(mpc_last_.last_lap_lat_accel_std_mps2, pp_last_.last_lap_lat_accel_std_mps2);
  EXPECT_LT(mpc_last_.last_lap_lateral_error_rms_m, pp_last_.last_lap_lateral_error_rms_m);
}

// Pair (b): both clean at their fastest settings, and the MPC's two laps
// take less time.
// Seeds 2 and 3 too: the start gate at 14 m/s caught a planner rule for the
// gate's orange cones (lines through any two boundary cones within 12 m) that
// seed 1 passed and they did not.
class Table2PairB : public ::testing::TestWithParam<int> {};

TEST_P(Table2PairB, MpcIsFasterAtEachOnesFastestCleanSetting) {
  double laps[2] = {0.0, 0.0};
  int i = 0;
  for (const char* name : {"table2_b_mpc", "table2_b_pure_pursuit"}) {
    sc::Scenario s = library_scenario(name);
    s.seed = static_cast<std::uint64_t>(GetParam());
    const sc::RunOutcome o = run_scenario(s);
    EXPECT_EQ(o.result, "pass") << name << ": " << o.reason;
    ASSERT_EQ(o.laps.size(), 2u) << name;
    EXPECT_EQ(o.metrics.cones_hit, 0) << name;
    EXPECT_EQ(o.metrics.off_course, 0) << name;
    laps[i++] = o.laps[0].time_s + o.laps[1].time_s;
  }
  EXPECT_LT(laps[0], laps[1]);
}

INSTANTIATE_TEST_SUITE_P(Seeds, Table2PairB, ::testing::Values(1, 2, 3));

}  // namespace
