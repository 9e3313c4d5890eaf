// shark compare reads what report_json wrote: the table shows each run's
// Table II metrics, laps and localization figures as the run produced them.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>

#include "scenarios/compare.h"
#include "scenarios/config_io.h"
#include "scenarios/runner/report.h"
#include "scenarios/runner/runner.h"

namespace sc = shark::scenarios;
namespace fs = std::filesystem;

namespace {

std::string write_report(const sc::RunOutcome& o, const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / ("shark_compare_test_" + name);
  fs::create_directories(dir);
  std::ofstream(dir / "report.json") << sc::report_json(o);
  return dir.string();
}

std::string fixed(double v, int digits) {
  char b[64];
  std::snprintf(b, sizeof b, "%.*f", digits, v);
  return b;
}

}  // namespace

TEST(Compare, ReadsBackWhatTheRunWrote) {
  sc::Scenario s =
      sc::load_scenario(std::string(SHARK_SOURCE_DIR) + "/scenarios/fsac_test_field.yaml");
  s.autonomy.localization.mode = shark::autonomy::LocalizationMode::GroundTruth;
  const auto track = sc::make_track(s);
  const sc::RunOutcome fast = sc::simulate(s, track);
  s.autonomy.speed.max_speed_mps = 6.0;
  const sc::RunOutcome slow = sc::simulate(s, track);
  ASSERT_EQ(fast.laps.size(), 2u);
  ASSERT_EQ(slow.laps.size(), 2u);

  const sc::RunSummary a = sc::read_report(write_report(fast, "fast"));
  const sc::RunSummary b = sc::read_report(write_report(slow, "slow"));
  EXPECT_EQ(a.result, fast.result);
  ASSERT_EQ(a.laps_s.size(), 2u);
  EXPECT_NEAR(a.laps_s[1], fast.laps[1].time_s, 1e-6);
  EXPECT_NEAR(a.avg_speed_mps, fast.metrics.avg_speed_mps, 1e-6);
  EXPECT_NEAR(b.lateral_error_rms_m, slow.metrics.lateral_error_rms_m, 1e-6);
  EXPECT_GT(a.avg_speed_mps, b.avg_speed_mps + 2.0);  // 6 m/s cap vs ~10 m/s
  EXPECT_NEAR(a.avg_rear_slip_rad, fast.metrics.avg_rear_slip_rad, 1e-6);
  // The rear tyre slips more at the higher lateral acceleration; the body's
  // sideslip falls with speed on the same circle (l_r / R less the rear slip).
  EXPECT_GT(a.avg_rear_slip_rad, b.avg_rear_slip_rad);
  EXPECT_LT(a.avg_sideslip_rad, b.avg_sideslip_rad);

  const std::string table = sc::comparison_table({a, b});
  EXPECT_NE(table.find(fixed(fast.metrics.avg_speed_mps, 3)), std::string::npos) << table;
  EXPECT_NE(table.find(fixed(slow.metrics.avg_speed_mps, 3)), std::string::npos) << table;
  EXPECT_NE(table.find("localization RMSE"), std::string::npos);

  EXPECT_THROW(sc::read_report("/nonexistent/run"), std::runtime_error);
}

// The last-lap window: samples between the last two forward crossings of the
// gate; a backward crossing does not count; fewer than two: no window.
TEST(Compare, LastLapWindowIsBetweenTheLastTwoForwardCrossings) {
  // A car on the unit circle of radius 10 m (counter-clockwise), gate across
  // the track at (10, 0): x from 9 to 11 on y = 0. Three laps at 1 rad/s
  // (6.28 s each), 10 Hz. Lap 3 is driven with a_y = 2 + sin, e_y = 0.3,
  // speed 12 and sideslip -0.05; laps 1-2 with other values.
  std::vector<sc::LapSample> rows;
  const double two_pi = 6.283185307179586;
  for (int i = 0; i <= 200; ++i) {
    const double t = 0.1 * i + 0.05;  // never exactly on the gate
    sc::LapSample q;
    q.t_s = t;
    q.x_m = 10.0 * std::cos(t);
    q.y_m = 10.0 * std::sin(t);
    const bool lap3 = t > 2.0 * two_pi;
    q.speed_mps = lap3 ? 12.0 : 5.0;
    q.ay_mps2 = lap3 ? 2.0 + std::sin(3.0 * t) : 0.0;
    q.ey_m = lap3 ? 0.3 : 1.0;
    q.sideslip_rad = lap3 ? -0.05 : 0.2;
    q.rear_slip_rad = lap3 ? 0.02 : -0.1;
    rows.push_back(q);
  }
  sc::RunSummary r;
  sc::last_lap_window(rows, 9.0, 0.0, 11.0, 0.0, r);
  ASSERT_TRUE(r.has_last_lap);
  EXPECT_NEAR(r.last_lap_time_s, two_pi, 0.11);
  EXPECT_NEAR(r.last_lap_avg_speed_mps, 12.0, 0.3);  // at most one sample of lap 2
  EXPECT_NEAR(r.last_lap_lateral_error_rms_m, 0.3, 0.05);
  EXPECT_NEAR(r.last_lap_avg_sideslip_rad, 0.05, 0.01);
  EXPECT_NEAR(r.last_lap_avg_rear_slip_rad, 0.02, 0.005);
  EXPECT_NEAR(r.last_lap_lat_accel_std_mps2, std::sqrt(0.5), 0.08);  // std of sin

  // Stopped after one crossing: no lap is bounded by two.
  std::vector<sc::LapSample> short_run(rows.begin(), rows.begin() + 70);  // t < 7 s
  sc::RunSummary s1;
  sc::last_lap_window(short_run, 9.0, 0.0, 11.0, 0.0, s1);
  EXPECT_FALSE(s1.has_last_lap);

  // A gate the car never crosses inside its ends: no window.
  sc::RunSummary s2;
  sc::last_lap_window(rows, 20.0, 0.0, 30.0, 0.0, s2);
  EXPECT_FALSE(s2.has_last_lap);
}
