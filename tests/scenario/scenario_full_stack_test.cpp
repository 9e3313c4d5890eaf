// The mission's closed loop on sensor frames alone (issue 7): the default
// scenario (LiDAR + camera + EKF + cone map + MPC on the test field, no
// ground truth in the stack) completes FSAC clean with the map's figures;
// the redundancy the paper claims — the LiDAR, the camera or the GNSS
// failing mid-run, the car finishes — and, with both cone sensors lost
// before the map has closed, a controlled stop in AS Emergency; and one
// lap of the real competition layout FSO20 (issue 7's track sweep).
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "scenarios/config_io.h"
#include "scenarios/runner/runner.h"
#include "tests/scenario/scenario_support.h"

namespace sc = shark::scenarios;
using namespace shark::scenarios::test;

TEST(FullStack, DefaultScenarioDrivesFsacOnSensorFramesAlone) {
  const sc::RunOutcome o = run_library("full_stack_test_field");
  expect_clean_finish(o);
  EXPECT_EQ(o.perception.cones, "lidar_camera");
  EXPECT_GT(o.perception.frames, 400u);  // LiDAR and camera frames at 10 Hz each
  // The map (targets of issue 7: RMSE <= 0.10 m, <= 1 % missed, <= 0.5 %
  // ghosts, colour >= 99.5 %; measured, seed 1: 0.035 m, 0, 0, 100 %).
  ASSERT_TRUE(o.map.enabled);
  EXPECT_LE(o.map.score.position_rmse_m, 0.10);
  EXPECT_LE(o.map.score.missed_fraction(), 0.01);
  EXPECT_LE(o.map.score.ghost_fraction(), 0.005);
  EXPECT_GE(o.map.score.colour_accuracy(), 0.995);
  // The first lap closed the map; the second followed its centerline.
  EXPECT_TRUE(o.map.lap_closed);
  EXPECT_GT(o.map.lap_closed_at_s, 5.5);
  EXPECT_NEAR(o.map.centerline_m, 94.25, 1.0);  // the test field's lap
  EXPECT_LE(o.metrics.lateral_error_rms_m, 0.15);
  // From the second lap (on the map's centerline) at >= 12 m/s: the 94.25 m
  // lap in <= 7.85 s (measured, seeds 1-3: 7.75 s).
  ASSERT_EQ(o.laps.size(), 2u);
  EXPECT_LE(o.laps[1].time_s, 94.25 / 12.0);
  // Where the stack's time went: every module of this configuration was
  // timed, and the parts add up to no more than the stack's own total.
  const shark::autonomy::StackTiming& p = o.timing.stack_parts;
  for (const double part :
       {p.localization_s, p.lidar_perception_s, p.camera_perception_s, p.mapping_s, p.control_s})
    EXPECT_GT(part, 0.0);
  EXPECT_GE(p.planning_s, 0.0);
  const double sum = p.localization_s + p.lidar_perception_s + p.camera_perception_s + p.mapping_s +
                     p.planning_s + p.control_s;
  EXPECT_LE(sum, o.timing.stack_s * (1.0 + 1e-9));
}

TEST(FullStack, LidarFailureFinishesOnCameraAndMap) {
  const sc::RunOutcome o = run_library("full_stack_lidar_failure");
  expect_clean_finish(o);
  double lidar_timeout_s = -1.0;  // the stack noticed the LiDAR had gone
  for (const auto& c : o.localization.channels)
    if (c.name == "lidar") lidar_timeout_s = c.first_timeout_s;
  EXPECT_GT(lidar_timeout_s, 12.0);
  EXPECT_LT(lidar_timeout_s, 13.0);
}

TEST(FullStack, CameraFailureFinishesOnLidarAndMap) {
  expect_clean_finish(run_library("full_stack_camera_failure"));
}

TEST(FullStack, GnssOutageFinishes) { expect_clean_finish(run_library("full_stack_gnss_outage")); }

TEST(FullStack, BothConeSensorsLostStopsInEmergency) {
  const sc::RunOutcome o = run_library("full_stack_sensors_lost");
  EXPECT_EQ(o.result, "fail");
  EXPECT_NE(o.reason.find("ebs"), std::string::npos) << o.reason;
  EXPECT_EQ(o.final_as_state, "emergency");
  EXPECT_EQ(o.metrics.cones_hit, 0);
  EXPECT_EQ(o.metrics.off_course, 0);
}

// FSO20 (the competition layout, 380 m): after the back straight the track
// turns through ~90 deg at a 3.5 m centerline radius, first seen ~11 m
// ahead. With braking planned at the car's 6 m/s^2 the MPC, which tracks the
// profile's speed softly, braked ~0.5 s late, came in at 10 m/s, hit the
// outside cone and then five more on the narrow straight after it (the
// knocked cones in the map), and the map's lap never closed. Planned at
// 4 m/s^2 (the scenario's max_decel_mps2) the lap is clean.
TEST(FullStack, AutocrossOnTheCompetitionLayoutFso20IsClean) {
  const sc::RunOutcome o =
      run_library("full_stack_autocross",
                  {"track.file=" + std::string(SHARK_SHARED_DIR) + "/tracks/pacsim/FSO20.yaml"});
  EXPECT_EQ(o.result, "pass") << o.reason;
  ASSERT_EQ(o.laps.size(), 1u);
  EXPECT_EQ(o.metrics.cones_hit, 0);
  EXPECT_EQ(o.metrics.off_course, 0);
  EXPECT_EQ(o.final_as_state, "finished");
  // The map, after the one lap, by the targets.
  ASSERT_TRUE(o.map.enabled);
  EXPECT_LE(o.map.score.position_rmse_m, 0.10);
  EXPECT_LE(o.map.score.missed_fraction(), 0.01);
  EXPECT_LE(o.map.score.ghost_fraction(), 0.005);
}
