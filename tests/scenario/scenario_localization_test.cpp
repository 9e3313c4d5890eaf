// Issue 3's scenarios that must pass, each from its file in scenarios/: the
// car drives on its EKF with all sensors; faults per sensor and window. The
// pass criteria are in the files (criteria, localization_checks, expect);
// here each run must pass and a few figures are checked directly so a change
// in the files cannot silently weaken them. Prints the measured figures and
// the wall time of each run.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

#include "scenarios/config_io.h"
#include "scenarios/runner/report.h"
#include "scenarios/runner/runner.h"
#include "tests/scenario/scenario_support.h"

namespace sc = shark::scenarios;
using namespace shark::scenarios::test;

namespace {

sc::RunOutcome run_file(const std::string& name) {
  const sc::Scenario s = library_scenario(name);
  EXPECT_EQ(s.autonomy.localization.mode, shark::autonomy::LocalizationMode::Ekf);
  const sc::RunOutcome o = run_scenario(s);
  const auto& L = o.localization;
  std::printf(
      "  %-28s %s: rmse %.4f m, max %.4f m, heading rmse %.5f rad, NEES mean %.2f (band "
      "%.2f..%.2f, "
      "K %zu, %.0f%% of samples in band); sim %.1f s in %.2f s wall (%.1fx)\n",
      name.c_str(), o.result.c_str(), L.rmse_m, L.max_error_m, L.heading_rmse_rad, L.nees.mean,
      L.nees.band_lo, L.nees.band_hi, L.nees.samples, 100.0 * L.nees.fraction_in_band, o.sim_time_s,
      o.wall_time_s, o.realtime_factor);
  for (const auto& c : L.checks)
    std::printf("    check %s: rmse %.4f m, end error %.4f m, recovered after %.3f s: %s\n",
                c.check.name.c_str(), c.rmse_m, c.end_error_m, c.recover_s,
                c.passed ? "ok" : c.why.c_str());
  for (const auto& c : L.channels)
    std::printf(
        "    %-8s accepted %u, gate %u, nan %u, first timeout %.3f s, first frozen %.3f s\n",
        c.name.c_str(), c.accepted, c.rejected_gate, c.rejected_nan, c.first_timeout_s,
        c.first_frozen_s);
  return o;
}

const sc::ChannelReport& channel(const sc::RunOutcome& o, const std::string& name) {
  for (const auto& c : o.localization.channels)
    if (c.name == name) return c;
  static const sc::ChannelReport none;
  ADD_FAILURE() << "no channel " << name;
  return none;
}

}  // namespace

TEST(LocalizationScenarios, TwoLapsAllSensors) {
  const auto o = run_file("fsac_test_field");
  expect_clean_finish(o, 2);
  EXPECT_LE(o.localization.rmse_m, 0.05);
  EXPECT_LE(o.localization.heading_rmse_rad, 0.008727);  // 0.5 deg
  EXPECT_GT(o.localization.samples, 500u);
  EXPECT_GT(channel(o, "lidar").accepted, 50u);  // LiDAR odometry really took part
  EXPECT_GT(channel(o, "gnss").accepted, 100u);
}

TEST(LocalizationScenarios, LidarFailsMidRunAndStaysOff) {
  const auto o = run_file("lidar_failure_test_field");
  expect_clean_finish(o, 2);
  ASSERT_EQ(o.localization.checks.size(), 1u);
  EXPECT_LE(o.localization.checks[0].rmse_m, 0.15);
  EXPECT_GE(channel(o, "lidar").first_timeout_s, 12.0);
}

TEST(LocalizationScenarios, GnssOutageTenSeconds) {
  const auto o = run_file("gnss_outage_test_field");
  expect_clean_finish(o, 2);
  ASSERT_EQ(o.localization.checks.size(), 1u);
  const auto& c = o.localization.checks[0];
  EXPECT_LE(c.end_error_m, 0.5);
  EXPECT_GE(c.recover_s, 0.0);
  EXPECT_LE(c.recover_s, 2.0);
  EXPECT_GE(channel(o, "gnss").first_timeout_s, 10.0);
}

TEST(LocalizationScenarios, GnssJumpRejectedByTheGate) {
  const auto o = run_file("gnss_jump_test_field");
  expect_clean_finish(o, 2);
  EXPECT_GE(channel(o, "gnss").rejected_gate, 1u);
  EXPECT_LE(o.localization.max_error_m, 0.2);
}

TEST(LocalizationScenarios, FrozenImuDetected) {
  const auto o = run_file("imu_frozen_test_field");
  expect_clean_finish(o, 2);
  const double t = channel(o, "imu").first_frozen_s;
  EXPECT_GE(t, 12.0);
  EXPECT_LE(t, 12.2);
}

// EKF consistency (Bar-Shalom, Li & Kirubarajan 2001, sec. 5.4) by Monte
// Carlo: the ten-lap scenario with N seeds. Within one run the NEES samples
// are strongly correlated (the position error wanders for seconds), so one
// run's time average is no test: its spread over seeds (sd ~0.7) is wider
// than the band that assumes independent samples (+-0.5). The runs are
// independent, so their per-run means m_i give the overall mean and its
// standard error; a consistent filter has E[m] = 3 (the pose's dof), and the
// test is that 3 lies in the 95 % t-interval of the mean. (Measured with the
// default tuning of ekf.h: seeds 11-18 2.78 +- 0.35, seeds 1-8 3.24 +- 0.60;
// an earlier, more conservative tuning gave 1.63 +- 0.12, which it rejects.)
TEST(LocalizationScenarios, EkfConsistencyOverSeeds) {
  sc::Scenario s = library_scenario("ekf_consistency_test_field");
  const shark::tracks::Track track = sc::make_track(s);
  std::vector<double> means;
  for (std::uint64_t seed = 11; seed <= 18; ++seed) {
    s.seed = seed;
    const sc::RunOutcome o = sc::simulate(s, track);
    EXPECT_EQ(o.result, "pass") << "seed " << seed << ": " << o.reason;
    EXPECT_GE(o.localization.nees.samples, 60u);
    means.push_back(o.localization.nees.mean);
    std::printf("  seed %2llu: mean pose NEES %.3f over %zu samples\n",
                static_cast<unsigned long long>(seed), o.localization.nees.mean,
                o.localization.nees.samples);
  }
  const double n = static_cast<double>(means.size());
  double m = 0.0;
  for (double v : means) m += v / n;
  double var = 0.0;
  for (double v : means) var += (v - m) * (v - m) / (n - 1.0);
  const double se = std::sqrt(var / n);
  const double t975_7dof = 2.3646;  // Student t quantile, 7 degrees of freedom
  std::printf("  mean pose NEES over %zu seeds: %.3f +- %.3f (se); 95 %% interval %.3f..%.3f\n",
              means.size(), m, se, m - t975_7dof * se, m + t975_7dof * se);
  ASSERT_EQ(means.size(), 8u);
  EXPECT_LE(std::abs(m - 3.0), t975_7dof * se) << "the EKF is not consistent";
}

TEST(LocalizationScenarios, GroundTruthModeSimulatesNoSensors) {
  sc::Scenario s = library_scenario("fsac_test_field");
  s.autonomy.localization.mode = shark::autonomy::LocalizationMode::GroundTruth;
  s.time_limit_s = 12.0;
  const auto o = run_scenario(s);
  EXPECT_EQ(o.localization.mode, "ground_truth");
  EXPECT_DOUBLE_EQ(o.localization.max_error_m, 0.0);
  for (const auto& c : o.localization.channels) EXPECT_EQ(c.accepted, 0u) << c.name;
}
