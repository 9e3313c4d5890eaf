// Issue 4's closed loop: the stack drives the test field on its own LiDAR
// cones + colour CNN + EKF (scenarios/lidar_cones_test_field.yaml), with no
// ground-truth cones, over several seeds (noise, dropouts and so the
// detections differ per seed).
#include <gtest/gtest.h>

#include <string>

#include "scenarios/config_io.h"
#include "scenarios/runner/runner.h"

namespace sc = shark::scenarios;

namespace {

sc::Scenario load(const std::string& name) {
  return sc::load_scenario(std::string(SHARK_SOURCE_DIR) + "/scenarios/" + name + ".yaml");
}

// Both FSAC laps, no cone hit, no off-course, stopped and Finished.
void expect_clean_fsac(const sc::RunOutcome& o) {
  EXPECT_EQ(o.result, "pass") << o.reason;
  EXPECT_EQ(o.laps.size(), 2u);
  EXPECT_EQ(o.metrics.cones_hit, 0);
  EXPECT_EQ(o.metrics.off_course, 0);
  EXPECT_EQ(o.final_as_state, "finished");
}

}  // namespace

class LidarConesTestField : public ::testing::TestWithParam<int> {};

TEST_P(LidarConesTestField, CompletesFsacWithoutPenalties) {
  sc::Scenario s = load("lidar_cones_test_field");
  s.seed = static_cast<std::uint64_t>(GetParam());
  const sc::RunOutcome o = sc::simulate(s, sc::make_track(s));
  expect_clean_fsac(o);
  // The cones came from the LiDAR pipeline: ~13 per frame at 10 Hz.
  const sc::PerceptionSummary& p = o.perception;
  EXPECT_EQ(p.cones, "lidar");
  EXPECT_GT(p.frames, 200u);
  EXPECT_GT(p.mean_detections, 8.0);
  EXPECT_LT(p.position_rmse_m, 0.08);
  // The colour target (>= 97 % within 10 m) holds in the loop too.
  EXPECT_GE(p.colour_accuracy_10m(), 0.97);
  EXPECT_GT(p.coloured_10m, 1000u);
}

INSTANTIATE_TEST_SUITE_P(Seeds, LidarConesTestField, ::testing::Values(1, 2, 3));

TEST(LidarConesTestField, GroundTruthRunReportsNoLidarFrames) {
  const sc::Scenario s = load("fsac_test_field");
  EXPECT_EQ(s.autonomy.perception.cones, shark::autonomy::ConeSource::GroundTruth);
  sc::Scenario shortened = s;
  shortened.time_limit_s = 8.0;
  const sc::RunOutcome o = sc::simulate(shortened, sc::make_track(shortened));
  EXPECT_EQ(o.perception.cones, "ground_truth");
  EXPECT_EQ(o.perception.frames, 0u);
}

// The MPC drives the same mission in the loop (issue 6's controller wired
// into the stack): both laps, no penalties, a lateral error of the right size.
TEST(MpcTestField, CompletesFsacWithoutPenalties) {
  const sc::Scenario s = load("mpc_test_field");
  EXPECT_EQ(s.autonomy.controller, shark::autonomy::ControllerKind::Mpc);
  const sc::RunOutcome o = sc::simulate(s, sc::make_track(s));
  expect_clean_fsac(o);
  EXPECT_LT(o.metrics.lateral_error_rms_m, 0.3);
}
