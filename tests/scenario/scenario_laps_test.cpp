// Every stock track completes its mission with ground-truth cones, the
// ground-truth pose (autonomy.localization.mode forced to ground_truth here:
// this is the planning/control lap of issue 2) and pure pursuit, with no cone
// hit and no off-course. A run with all sensors on (the default scenario,
// EKF localization) is deterministic and its state hash equals the committed
// golden hash.
#include <gtest/gtest.h>

#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>

#include "scenarios/config_io.h"
#include "scenarios/runner/report.h"
#include "scenarios/runner/runner.h"
#include "tests/scenario/scenario_support.h"

namespace sc = shark::scenarios;
using namespace shark::scenarios::test;

namespace {

// The scenario with the ground-truth pose (no sensors simulated).
sc::Scenario library(const std::string& name) {
  sc::Scenario s = library_scenario(name);
  s.autonomy.localization.mode = shark::autonomy::LocalizationMode::GroundTruth;
  s.criteria.max_localization_rmse_m = 0.0;
  s.criteria.max_heading_rmse_rad = 0.0;
  return s;
}

sc::RunOutcome expect_clean_pass(const std::string& name, int laps) {
  SCOPED_TRACE(name);
  const sc::RunOutcome o = run_scenario(library(name));
  EXPECT_EQ(o.result, "pass") << o.reason;
  EXPECT_EQ(o.reason, "ok");
  EXPECT_EQ(static_cast<int>(o.laps.size()), laps);
  EXPECT_EQ(o.metrics.cones_hit, 0);
  EXPECT_EQ(o.metrics.off_course, 0);
  EXPECT_TRUE(o.penalties.empty());
  EXPECT_EQ(o.final_as_state, "finished");
  for (const auto& l : o.laps) EXPECT_GT(l.time_s, 1.0);
  EXPECT_GT(o.metrics.avg_speed_mps, 2.0);
  std::printf(
      "  %-22s laps %zu, total %.3f s, avg speed %.2f m/s, e_y rms %.3f m, max |a_y| %.2f, sim "
      "%.1f s, %.0fx\n",
      name.c_str(), o.laps.size(), o.lap_total_s, o.metrics.avg_speed_mps,
      o.metrics.lateral_error_rms_m, o.metrics.max_lat_accel_mps2, o.sim_time_s, o.realtime_factor);
  return o;
}

}  // namespace

TEST(ScenarioLaps, TestFieldFsac) {
  const sc::RunOutcome o = expect_clean_pass("fsac_test_field", 2);
  // Pure pursuit: no solver record in the outcome (nor a "mpc" section in the report).
  EXPECT_FALSE(o.mpc.has_value());
  EXPECT_EQ(sc::report_json(o).find("\"mpc\""), std::string::npos);
}
TEST(ScenarioLaps, Acceleration) { expect_clean_pass("acceleration", 1); }
TEST(ScenarioLaps, Skidpad) { expect_clean_pass("skidpad", 4); }
TEST(ScenarioLaps, AutocrossA) { expect_clean_pass("autocross_a", 1); }
TEST(ScenarioLaps, AutocrossB) {
  auto s = library("trackdrive_b");
  s.mission = shark::autonomy::MissionKind::Autocross;
  const auto o = run_scenario(s);
  EXPECT_EQ(o.result, "pass") << o.reason;
  EXPECT_EQ(o.laps.size(), 1u);
}
TEST(ScenarioLaps, TrackdriveBTenLaps) { expect_clean_pass("trackdrive_b", 10); }
TEST(ScenarioLaps, AutocrossC) { expect_clean_pass("autocross_c", 1); }
TEST(ScenarioLaps, GeneratedTrack) { expect_clean_pass("autocross_generated", 1); }

TEST(ScenarioLaps, ResStopEndsInEmergencyAndFails) {
  const auto o = run_scenario(library("res_stop_test_field"));
  EXPECT_EQ(o.result, "fail");
  // The first reason is the DNF; a cone the braking car slides into may follow.
  EXPECT_EQ(o.reason.rfind("res_stop", 0), 0u) << o.reason;
  EXPECT_TRUE(o.laps.empty());
  EXPECT_EQ(o.final_as_state, "emergency");
  EXPECT_LT(o.sim_time_s, 20.0);  // stopped soon after the 10 s press
}

TEST(ScenarioLaps, TimeLimitIsDnfTimeout) {
  auto s = library("fsac_test_field");
  s.time_limit_s = 8.0;
  const auto o = run_scenario(s);
  EXPECT_EQ(o.result, "fail");
  EXPECT_EQ(o.reason, "timeout");
  EXPECT_NEAR(o.sim_time_s, 8.0, 1e-9);
}

TEST(ScenarioLaps, NoGoIsTimeoutNotStuck) {
  auto s = library("fsac_test_field");
  s.res_go_time_s = -1.0;  // RES go never comes: waiting in Ready is not "stuck" (only Driving is)
  s.time_limit_s = 20.0;
  const auto o = run_scenario(s);
  EXPECT_EQ(o.result, "fail");
  EXPECT_EQ(o.reason, "timeout");
  EXPECT_TRUE(o.laps.empty());
}

TEST(ScenarioLaps, CriteriaFailGivesReason) {
  auto s = library("fsac_test_field");
  s.criteria.max_lap_time_s = 1.0;  // no car laps the test field in a second
  const auto o = run_scenario(s);
  EXPECT_EQ(o.result, "fail");
  EXPECT_NE(o.reason.find("lap_time"), std::string::npos) << o.reason;
}

TEST(ScenarioDeterminism, SameScenarioSameHashAndBytes) {
  // All sensors on: LiDAR, GNSS, IMU, wheels, steering, EKF localization.
  const auto s = library_scenario("fsac_test_field");
  ASSERT_EQ(s.autonomy.localization.mode, shark::autonomy::LocalizationMode::Ekf);
  const auto a = run_scenario(s);
  const auto b = run_scenario(s);
  EXPECT_EQ(a.state_hash, b.state_hash);
  EXPECT_EQ(sc::telemetry_csv(a.telemetry), sc::telemetry_csv(b.telemetry));
  // report.json: identical except the wall-clock fields.
  auto strip = [](sc::RunOutcome o) {
    o.wall_time_s = 0.0;
    o.realtime_factor = 0.0;
    o.timing = {};
    return sc::report_json(o);
  };
  EXPECT_EQ(strip(a), strip(b));

  // The golden hash: regenerate with SHARK_UPDATE_GOLDEN=1 (see the file).
  const std::string golden_path = std::string(SHARK_TEST_DATA) + "/golden_hash.txt";
  const std::string hex = sc::hash_hex(a.state_hash);
  if (const char* u = std::getenv("SHARK_UPDATE_GOLDEN"); u && std::string(u) == "1") {
    std::ofstream f(golden_path);
    f << "# State hash (sim::World::state_hash) at the end of scenarios/fsac_test_field.yaml\n"
         "# (all sensors on, EKF localization; changed in issue 3 because the stack now\n"
         "# drives on its estimate, not the true pose).\n"
         "# A change in physics, sensors, autonomy, scoring or the scenario changes it on "
         "purpose;\n"
         "# regenerate with: SHARK_UPDATE_GOLDEN=1 build/bin/scenario_laps_test "
         "--gtest_filter=ScenarioDeterminism.*\n"
      << hex << "\n";
    GTEST_SKIP() << "golden hash written: " << hex;
  }
  std::ifstream f(golden_path);
  ASSERT_TRUE(f) << "missing " << golden_path << " (run with SHARK_UPDATE_GOLDEN=1)";
  std::string line, golden;
  while (std::getline(f, line))
    if (!line.empty() && line[0] != '#') golden = line;
  EXPECT_EQ(hex, golden) << "state hash changed; if intended, regenerate (see " << golden_path
                         << ")";
}

TEST(ScenarioDeterminism, SeedChangesNoisyRun) {
  auto s = library("fsac_test_field");
  s.sensor.position_noise_m = 0.05;
  s.time_limit_s = 10.0;
  const auto a = run_scenario(s);
  s.seed = 2;
  const auto b = run_scenario(s);
  EXPECT_NE(a.state_hash, b.state_hash);
}
