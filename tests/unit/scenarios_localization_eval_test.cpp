// The localization judge: chi-square quantiles against tabulated values,
// the NEES band of the mean, window checks (RMSE, end error, recovery) and
// health expectations turning into verdict reasons.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "common/rng.h"
#include "scenarios/runner/localization_eval.h"

namespace sc = shark::scenarios;

TEST(LocalizationEval, ChiSquareQuantilesMatchTables) {
  // Tabulated (e.g. NIST/SEMATECH e-Handbook, table 1.3.6.7.4).
  EXPECT_NEAR(sc::chi2_inv(0.95, 1), 3.841, 1e-3);
  EXPECT_NEAR(sc::chi2_inv(0.025, 3), 0.216, 1e-3);
  EXPECT_NEAR(sc::chi2_inv(0.975, 3), 9.348, 1e-3);
  EXPECT_NEAR(sc::chi2_inv(0.975, 100), 129.561, 1e-3);
  EXPECT_NEAR(sc::chi2_inv(0.025, 100), 74.222, 1e-3);
  // CDF of 2 dof is 1 - exp(-x/2) exactly.
  for (const double x : {0.1, 1.0, 3.0, 10.0})
    EXPECT_NEAR(sc::chi2_cdf(x, 2), 1.0 - std::exp(-0.5 * x), 1e-12);
}

TEST(LocalizationEval, NeesOfAConsistentSequenceIsInBand) {
  // Independent chi2(3) draws: sums of three squared standard normals.
  shark::Rng rng(5);
  std::vector<sc::LocSample> s;
  for (int i = 0; i < 20000; ++i) {
    double n = 0.0;
    for (int d = 0; d < 3; ++d) {
      const double z = rng.normal();
      n += z * z;
    }
    s.push_back({0.01 * i, 0.0, 0.0, n, true});
  }
  const sc::NeesStats st = sc::nees_stats(s, 1.0);
  EXPECT_EQ(st.samples, 200u);  // one per second over 200 s
  EXPECT_TRUE(st.in_band) << st.mean << " [" << st.band_lo << ", " << st.band_hi << "]";
  EXPECT_NEAR(st.fraction_in_band, 0.95, 0.01);
  // K = 200, dof 600: band of the mean is about 1 +- 1.96 sqrt(2/600) in units of 3.
  EXPECT_NEAR(st.band_lo, 3.0 * (1.0 - 1.96 * std::sqrt(2.0 / 600.0)), 0.03);
  EXPECT_NEAR(st.band_hi, 3.0 * (1.0 + 1.96 * std::sqrt(2.0 / 600.0)), 0.03);
  // An over-confident filter (errors twice as large as claimed: NEES x4) is out.
  for (auto& x : s) x.nees *= 4.0;
  EXPECT_FALSE(sc::nees_stats(s, 1.0).in_band);
}

TEST(LocalizationEval, WindowCheck) {
  // Error 0.05 m, then 0.4 m growing to 0.6 m in [10, 20], decaying after.
  std::vector<sc::LocSample> s;
  for (int i = 0; i <= 3000; ++i) {
    const double t = 0.01 * i;
    double e = 0.05;
    if (t >= 10.0 && t <= 20.0) e = 0.4 + 0.02 * (t - 10.0);
    if (t > 20.0) e = 0.6 * std::exp(-(t - 20.0) / 0.5);
    s.push_back({t, e, 0.0, 3.0, true});
  }
  sc::LocalizationCheck c;
  c.name = "outage";
  c.from_s = 10.0;
  c.to_s = 20.0;
  c.max_end_error_m = 0.5;
  c.recover_within_s = 2.0;
  c.recover_error_m = 0.1;
  sc::CheckResult r = sc::evaluate_check(s, c);
  EXPECT_NEAR(r.end_error_m, 0.6, 1e-9);
  EXPECT_FALSE(r.passed);
  EXPECT_NE(r.why.find("end error 0.600 m > 0.500 m"), std::string::npos) << r.why;
  // 0.6 exp(-t/0.5) < 0.1 at t = 0.5 ln 6 = 0.896 s.
  EXPECT_NEAR(r.recover_s, 0.9, 0.011);
  c.max_end_error_m = 0.7;
  c.recover_within_s = 0.5;
  r = sc::evaluate_check(s, c);
  EXPECT_NE(r.why.find("recovered after"), std::string::npos) << r.why;
  c.recover_within_s = 1.0;
  c.max_rmse_m = 0.6;
  r = sc::evaluate_check(s, c);
  EXPECT_TRUE(r.passed) << r.why;
  EXPECT_GT(r.rmse_m, 0.4);
  EXPECT_LT(r.rmse_m, 0.6);
}

TEST(LocalizationEval, FailuresNameCriteriaChecksAndExpectations) {
  sc::Scenario scen;
  scen.criteria.max_localization_rmse_m = 0.05;
  scen.expect.gnss_gate_rejections_min = 1;
  scen.expect.imu_frozen_detected = true;
  scen.expect.max_detection_delay_s = 0.2;
  scen.sensors.suite.imu.faults.windows.push_back({shark::sim::FaultKind::Frozen, 12.0, 15.0});
  sc::LocalizationCheck c;
  c.name = "window";
  c.from_s = 0.0;
  c.to_s = 1.0;
  c.max_rmse_m = 0.01;
  scen.localization_checks.push_back(c);
  std::vector<sc::LocSample> samples = {{0.5, 0.1, 0.0, 3.0, true}, {0.9, 0.1, 0.0, 3.0, true}};
  sc::LocalizationSummary sum;
  sum.channels = {{"imu", 10, 0, 0, true, -1.0, 12.5}, {"gnss", 10, 0, 0, true, -1.0, -1.0}};
  sc::summarize(samples, scen, sum);
  const auto why = sc::localization_failures(sum, scen);
  std::string all;
  for (const auto& w : why) all += w + "|";
  EXPECT_NE(all.find("localization_rmse 0.1000 m > 0.0500 m"), std::string::npos) << all;
  EXPECT_NE(all.find("localization_check 'window'"), std::string::npos) << all;
  EXPECT_NE(all.find("gnss_gate_rejections 0 < 1"), std::string::npos) << all;
  EXPECT_NE(all.find("imu_frozen detected 0.500 s after the fault"), std::string::npos) << all;
  // Detected in time and rejections seen: only the error remains.
  sum.channels[0].first_frozen_s = 12.1;
  sum.channels[1].rejected_gate = 3;
  scen.localization_checks.clear();
  sc::summarize(samples, scen, sum);
  EXPECT_EQ(sc::localization_failures(sum, scen).size(), 1u);
}
