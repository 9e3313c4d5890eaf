// Issue 4's closed loop: the stack drives the test field on its own LiDAR
// cones + colour CNN + EKF (scenarios/lidar_cones_test_field.yaml), with no
// ground-truth cones, over several seeds (noise, dropouts and so the
// detections differ per seed).
#include <gtest/gtest.h>

#include <string>

#include "scenarios/config_io.h"
#include "scenarios/runner/report.h"
#include "scenarios/runner/runner.h"
#include "tests/scenario/scenario_support.h"

namespace sc = shark::scenarios;
using namespace shark::scenarios::test;

class LidarConesTestField : public ::testing::TestWithParam<int> {};

TEST_P(LidarConesTestField, CompletesFsacWithoutPenalties) {
  sc::Scenario s = library_scenario("lidar_cones_test_field");
  s.seed = static_cast<std::uint64_t>(GetParam());
  const sc::RunOutcome o = run_scenario(s);
  expect_clean_finish(o);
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
  const sc::Scenario s = library_scenario("fsac_test_field");
  EXPECT_EQ(s.autonomy.perception.cones, shark::autonomy::ConeSource::GroundTruth);
  sc::Scenario shortened = s;
  shortened.time_limit_s = 8.0;
  const sc::RunOutcome o = run_scenario(shortened);
  EXPECT_EQ(o.perception.cones, "ground_truth");
  EXPECT_EQ(o.perception.frames, 0u);
}

// The MPC drives the same mission in the loop (issue 6's controller wired
// into the stack): both laps, no penalties, a lateral error of the right size.
TEST(MpcTestField, CompletesFsacWithoutPenalties) {
  const sc::Scenario s = library_scenario("mpc_test_field");
  EXPECT_EQ(s.autonomy.controller, shark::autonomy::ControllerKind::Mpc);
  const sc::RunOutcome o = run_scenario(s);
  expect_clean_finish(o);
  EXPECT_LT(o.metrics.lateral_error_rms_m, 0.3);
  // The solver's record reaches the report: a solve per stack step while
  // driving, each in one histogram bin, and none left on pure pursuit.
  ASSERT_TRUE(o.mpc.has_value());
  const auto& d = *o.mpc;
  EXPECT_GT(d.solves, 200u);  // 2 laps of ~8 s at 20 Hz
  std::uint64_t binned = 0;
  for (const std::uint64_t b : d.solves_by_iterations) binned += b;
  EXPECT_EQ(binned, d.solves);
  EXPECT_GE(d.total_iterations, d.solves);
  EXPECT_LE(d.max_iterations_seen, s.autonomy.mpc.max_iterations);
  EXPECT_FALSE(d.request_emergency);
  const std::string json = sc::report_json(o);
  EXPECT_NE(json.find("\"mpc\": {\"solves\": " + std::to_string(d.solves)), std::string::npos);
}
