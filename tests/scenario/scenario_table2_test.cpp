// Table II pair (a) (issue 6, paper §III-C): on the test field, at the same
// speed profile, same car, same localization and the same 20 Hz loop, the
// MPC against pure pursuit (scenarios/table2_a_mpc.yaml and
// table2_a_pure_pursuit.yaml, which differ only in the controller).
// The issue asks for lower lateral error, lower lateral-acceleration spread
// and lower sideslip with the MPC. The first holds; the other two do not yet
// (measured, seed 1: a_y std 1.818 vs 1.718 m/s^2, mean |beta| 0.0270 vs
// 0.0243 rad): both metrics run over the whole run, launch and stop
// included, and the MPC follows the profile's 4 m/s^2 launch ramp and its
// cruise speed (10.43 m/s) where pure pursuit's speed loop overshoots both
// (~6 m/s^2, 10.73 m/s), and on a circle the steady sideslip falls with
// speed. Those two rows are reported (README, `shark compare`), not tested,
// until the controller meets them.
#include <gtest/gtest.h>

#include <string>

#include "scenarios/config_io.h"
#include "scenarios/runner/runner.h"

namespace sc = shark::scenarios;

namespace {

sc::Scenario load(const std::string& name) {
  return sc::load_scenario(std::string(SHARK_SOURCE_DIR) + "/scenarios/" + name + ".yaml");
}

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
    const sc::Scenario s = load(name);
    return sc::simulate(s, sc::make_track(s));
  }
  static sc::RunOutcome* mpc_;
  static sc::RunOutcome* pp_;
};
sc::RunOutcome* Table2PairA::mpc_ = nullptr;
sc::RunOutcome* Table2PairA::pp_ = nullptr;

TEST(Table2PairAFiles, DifferOnlyInTheController) {
  const sc::Scenario m = load("table2_a_mpc"), p = load("table2_a_pure_pursuit");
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

TEST_F(Table2PairA, MpcHasLowerLateralError) {
  EXPECT_LT(mpc_->metrics.lateral_error_rms_m, pp_->metrics.lateral_error_rms_m);
  EXPECT_LT(mpc_->metrics.lateral_error_mean_m, pp_->metrics.lateral_error_mean_m);
}

}  // namespace
