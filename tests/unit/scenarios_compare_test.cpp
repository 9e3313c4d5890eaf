// shark compare reads what report_json wrote: the table shows each run's
// Table II metrics, laps and localization figures as the run produced them.
#include <gtest/gtest.h>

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

  const std::string table = sc::comparison_table({a, b});
  EXPECT_NE(table.find(fixed(fast.metrics.avg_speed_mps, 3)), std::string::npos) << table;
  EXPECT_NE(table.find(fixed(slow.metrics.avg_speed_mps, 3)), std::string::npos) << table;
  EXPECT_NE(table.find("localization RMSE"), std::string::npos);

  EXPECT_THROW(sc::read_report("/nonexistent/run"), std::runtime_error);
}
