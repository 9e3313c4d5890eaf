// Judging the localization of a run against the simulator's truth.
//
// Samples are taken at every stack step: the estimate the stack drove on at
// time t against sim::true_state at t (CoG position, heading), and the pose
// NEES  e^T P^-1 e  with e = (x, y, theta) estimate - truth and P the
// Localizer's 3x3 pose covariance.
//
// NEES band (Bar-Shalom, Li, Kirubarajan, "Estimation with Applications to
// Tracking and Navigation", 2001, §5.4.2): for a consistent filter each NEES
// is chi2(3). Consecutive samples at the stack rate are strongly correlated,
// so the mean uses samples nees_sample_interval_s apart (treated as
// independent): with K of them, K * mean ~ chi2(3K), and the two-sided 95 %
// band of the mean is [chi2inv(0.025, 3K), chi2inv(0.975, 3K)] / K. The
// chi-square quantiles are computed from the regularised incomplete gamma
// function (series and continued fraction, Abramowitz & Stegun 6.5.29 and
// 6.5.31) by bisection. The fraction of all samples inside the single-sample
// band [chi2inv(0.025, 3), chi2inv(0.975, 3)] = [0.216, 9.348] is reported too
// (about 0.95 for a consistent filter).
#pragma once

#include <cstddef>
#include <string>
#include <vector>

#include "scenarios/scenario.h"

namespace shark::scenarios {

struct LocSample {
  double t_s = 0.0;
  double pos_err_m = 0.0;    // |estimate - truth|, CoG
  double yaw_err_rad = 0.0;  // wrapped to (-pi, pi]
  double nees = 0.0;         // pose NEES (3 dof); NaN when the covariance is not usable
  bool driving = false;      // inside the driving part (AS Driving, laps not yet done)
};

struct CheckResult {
  LocalizationCheck check;
  std::size_t samples = 0;
  double rmse_m = 0.0;
  double end_error_m = 0.0;
  double recover_s = -1.0;  // time after to_s until error < recover_error_m; < 0: never
  bool passed = true;
  std::string why;  // the failed limits, "; "-joined (empty when passed)
};

struct NeesStats {
  std::size_t samples = 0;  // in the mean (nees_sample_interval_s apart)
  double mean = 0.0;
  double band_lo = 0.0, band_hi = 0.0;  // 95 % band of the mean
  bool in_band = false;
  std::size_t all_samples = 0;    // every driving sample
  double fraction_in_band = 0.0;  // share of all samples inside the single-sample band
  double sample_lo = 0.0, sample_hi = 0.0;
};

struct ChannelReport {
  std::string name;  // imu, gnss, wheels, steering, lidar
  std::uint32_t accepted = 0, rejected_gate = 0, rejected_nan = 0;
  bool healthy_at_end = false;
  double first_timeout_s = -1.0;  // first stack step the channel was flagged timed out; < 0: never
  double first_frozen_s = -1.0;   // IMU: first flagged frozen
};

// A fault window for the report and plots.
struct FaultMark {
  std::string sensor;
  std::string kind;
  double start_s = 0.0;
  double end_s = 0.0;  // inf: until the end
};

struct LocalizationSummary {
  std::string mode;         // "ekf" | "ground_truth"
  std::size_t samples = 0;  // driving samples
  double rmse_m = 0.0;
  double max_error_m = 0.0;
  double heading_rmse_rad = 0.0;
  NeesStats nees;
  std::vector<ChannelReport> channels;
  std::vector<CheckResult> checks;
  std::vector<FaultMark> faults;
};

// Regularised lower incomplete gamma P(a, x) and the chi-square CDF/quantile.
double regularized_gamma_p(double a, double x);
double chi2_cdf(double x, double dof);
double chi2_inv(double p, double dof);

NeesStats nees_stats(const std::vector<LocSample>& samples, double interval_s, int dof = 3);
CheckResult evaluate_check(const std::vector<LocSample>& samples, const LocalizationCheck& check);
// RMSE/max/heading RMSE/NEES over the driving samples, and every check.
void summarize(const std::vector<LocSample>& samples, const Scenario& scenario,
               LocalizationSummary& out);
// The failed localization criteria, checks and health expectations, as
// verdict reasons (empty: all good).
std::vector<std::string> localization_failures(const LocalizationSummary& s, const Scenario& sc);
// Every sensor's fault windows in the scenario.
std::vector<FaultMark> fault_marks(const Scenario& sc);

}  // namespace shark::scenarios
