#include "scenarios/runner/localization_eval.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

namespace shark::scenarios {

namespace {

std::string num(double v, int digits = 3) {
  std::ostringstream os;
  os.setf(std::ios::fixed);
  os.precision(digits);
  os << v;
  return os.str();
}

const ChannelReport* channel(const LocalizationSummary& s, const std::string& name) {
  for (const auto& c : s.channels)
    if (c.name == name) return &c;
  return nullptr;
}

// Start of the first window of `sensor` whose kind is one of `kinds`; < 0: none.
double first_fault_start(const std::vector<FaultMark>& marks, const std::string& sensor,
                         std::initializer_list<const char*> kinds) {
  double t = -1.0;
  for (const auto& m : marks) {
    if (m.sensor != sensor) continue;
    for (const char* k : kinds)
      if (m.kind == k && (t < 0.0 || m.start_s < t)) t = m.start_s;
  }
  return t;
}

}  // namespace

double regularized_gamma_p(double a, double x) {
  if (x <= 0.0) return 0.0;
  const double log_pre = a * std::log(x) - x - std::lgamma(a);
  if (x < a + 1.0) {
    // Series (A&S 6.5.29): P = x^a e^-x / Gamma(a+1) * sum x^n / ((a+1)...(a+n)).
    double term = 1.0 / a, sum = term;
    for (int n = 1; n < 100000; ++n) {
      term *= x / (a + n);
      sum += term;
      if (std::abs(term) < std::abs(sum) * 1e-15) break;
    }
    return std::min(1.0, sum * std::exp(log_pre));
  }
  // Continued fraction for Q = 1 - P (A&S 6.5.31), modified Lentz evaluation.
  const double tiny = 1e-300;
  double b = x + 1.0 - a, c = 1.0 / tiny, d = 1.0 / b, h = d;
  for (int i = 1; i < 100000; ++i) {
    const double an = -i * (i - a);
    b += 2.0;
    d = an * d + b;
    if (std::abs(d) < tiny) d = tiny;
    c = b + an / c;
    if (std::abs(c) < tiny) c = tiny;
    d = 1.0 / d;
    const double del = d * c;
    h *= del;
    if (std::abs(del - 1.0) < 1e-15) break;
  }
  return std::max(0.0, 1.0 - std::exp(log_pre) * h);
}

double chi2_cdf(double x, double dof) { return regularized_gamma_p(0.5 * dof, 0.5 * x); }

double chi2_inv(double p, double dof) {
  double lo = 0.0, hi = dof + 50.0 * std::sqrt(2.0 * dof) + 100.0;
  for (int i = 0; i < 200; ++i) {
    const double mid = 0.5 * (lo + hi);
    (chi2_cdf(mid, dof) < p ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

NeesStats nees_stats(const std::vector<LocSample>& samples, double interval_s, int dof) {
  NeesStats st;
  st.sample_lo = chi2_inv(0.025, dof);
  st.sample_hi = chi2_inv(0.975, dof);
  double sum = 0.0;
  double next_t = -std::numeric_limits<double>::infinity();
  std::size_t inside = 0;
  for (const auto& s : samples) {
    if (!s.driving || !std::isfinite(s.nees)) continue;
    ++st.all_samples;
    if (s.nees >= st.sample_lo && s.nees <= st.sample_hi) ++inside;
    if (s.t_s + 1e-9 >= next_t) {
      sum += s.nees;
      ++st.samples;
      next_t = s.t_s + interval_s;
    }
  }
  if (st.all_samples > 0)
    st.fraction_in_band = static_cast<double>(inside) / static_cast<double>(st.all_samples);
  if (st.samples > 0) {
    const double k = static_cast<double>(st.samples);
    st.mean = sum / k;
    st.band_lo = chi2_inv(0.025, dof * k) / k;
    st.band_hi = chi2_inv(0.975, dof * k) / k;
    st.in_band = st.mean >= st.band_lo && st.mean <= st.band_hi;
  }
  return st;
}

CheckResult evaluate_check(const std::vector<LocSample>& samples, const LocalizationCheck& c) {
  CheckResult r;
  r.check = c;
  double sum2 = 0.0;
  for (const auto& s : samples) {
    if (s.t_s < c.from_s || s.t_s > c.to_s) continue;
    ++r.samples;
    sum2 += s.pos_err_m * s.pos_err_m;
    r.end_error_m = s.pos_err_m;  // the last one in the window
  }
  if (r.samples > 0) r.rmse_m = std::sqrt(sum2 / static_cast<double>(r.samples));
  if (std::isfinite(c.to_s))
    for (const auto& s : samples)
      if (s.t_s > c.to_s && s.pos_err_m < c.recover_error_m) {
        r.recover_s = s.t_s - c.to_s;
        break;
      }
  std::vector<std::string> why;
  if (r.samples == 0) why.push_back("no samples in [" + num(c.from_s) + ", " + num(c.to_s) + "] s");
  if (c.max_rmse_m > 0.0 && r.rmse_m > c.max_rmse_m)
    why.push_back("rmse " + num(r.rmse_m) + " m > " + num(c.max_rmse_m) + " m");
  if (c.max_end_error_m > 0.0 && r.end_error_m > c.max_end_error_m)
    why.push_back("end error " + num(r.end_error_m) + " m > " + num(c.max_end_error_m) + " m");
  if (c.recover_within_s > 0.0) {
    if (r.recover_s < 0.0)
      why.push_back("never back below " + num(c.recover_error_m) + " m");
    else if (r.recover_s > c.recover_within_s)
      why.push_back("recovered after " + num(r.recover_s) + " s > " + num(c.recover_within_s) +
                    " s");
  }
  r.passed = why.empty();
  for (std::size_t i = 0; i < why.size(); ++i) r.why += (i ? "; " : "") + why[i];
  return r;
}

void summarize(const std::vector<LocSample>& samples, const Scenario& sc,
               LocalizationSummary& out) {
  double sum2 = 0.0, yaw2 = 0.0;
  out.samples = 0;
  out.max_error_m = 0.0;
  for (const auto& s : samples) {
    if (!s.driving) continue;
    ++out.samples;
    sum2 += s.pos_err_m * s.pos_err_m;
    yaw2 += s.yaw_err_rad * s.yaw_err_rad;
    out.max_error_m = std::max(out.max_error_m, s.pos_err_m);
  }
  if (out.samples > 0) {
    out.rmse_m = std::sqrt(sum2 / static_cast<double>(out.samples));
    out.heading_rmse_rad = std::sqrt(yaw2 / static_cast<double>(out.samples));
  }
  out.nees = nees_stats(samples, sc.scoring.nees_sample_interval_s);
  out.checks.clear();
  for (const auto& c : sc.localization_checks) out.checks.push_back(evaluate_check(samples, c));
  out.faults = fault_marks(sc);
}

std::vector<FaultMark> fault_marks(const Scenario& sc) {
  std::vector<FaultMark> out;
  auto add = [&](const char* sensor, const sim::FaultSchedule& f) {
    for (const auto& w : f.windows)
      out.push_back({sensor, sim::to_string(w.kind), w.start_s, w.end_s});
  };
  add("lidar", sc.sensors.lidar.config.faults);
  add("gnss", sc.sensors.suite.gnss.faults);
  add("imu", sc.sensors.suite.imu.faults);
  add("wheels", sc.sensors.suite.wheels.faults);
  add("steering", sc.sensors.suite.steering.faults);
  return out;
}

std::vector<std::string> localization_failures(const LocalizationSummary& s, const Scenario& sc) {
  std::vector<std::string> why;
  const Criteria& c = sc.criteria;
  if (c.max_localization_rmse_m > 0.0 && s.rmse_m > c.max_localization_rmse_m)
    why.push_back("localization_rmse " + num(s.rmse_m, 4) + " m > " +
                  num(c.max_localization_rmse_m, 4) + " m");
  if (c.max_localization_error_m > 0.0 && s.max_error_m > c.max_localization_error_m)
    why.push_back("localization_max_error " + num(s.max_error_m) + " m > " +
                  num(c.max_localization_error_m) + " m");
  if (c.max_heading_rmse_rad > 0.0 && s.heading_rmse_rad > c.max_heading_rmse_rad)
    why.push_back("heading_rmse " + num(s.heading_rmse_rad, 5) + " rad > " +
                  num(c.max_heading_rmse_rad, 5) + " rad");
  if (c.nees_in_band && !s.nees.in_band)
    why.push_back("nees_mean " + num(s.nees.mean) + " outside the 95 % band [" +
                  num(s.nees.band_lo) + ", " + num(s.nees.band_hi) + "] (" +
                  std::to_string(s.nees.samples) + " samples)");
  for (const auto& r : s.checks)
    if (!r.passed) why.push_back("localization_check '" + r.check.name + "': " + r.why);

  const HealthExpectations& e = sc.expect;
  const ChannelReport none;
  const ChannelReport* g = channel(s, "gnss");
  const ChannelReport& gnss = g ? *g : none;
  if (static_cast<long long>(gnss.rejected_gate) < e.gnss_gate_rejections_min)
    why.push_back("gnss_gate_rejections " + std::to_string(gnss.rejected_gate) + " < " +
                  std::to_string(e.gnss_gate_rejections_min));
  if (e.gnss_gate_rejections_max >= 0 &&
      static_cast<long long>(gnss.rejected_gate) > e.gnss_gate_rejections_max)
    why.push_back("gnss_gate_rejections " + std::to_string(gnss.rejected_gate) + " > " +
                  std::to_string(e.gnss_gate_rejections_max));
  long long nan = 0;
  for (const auto& ch : s.channels) nan += ch.rejected_nan;
  if (nan < e.nan_rejections_min)
    why.push_back("nan_rejections " + std::to_string(nan) + " < " +
                  std::to_string(e.nan_rejections_min));
  auto detected = [&](bool wanted, const char* sensor, bool frozen, const char* label,
                      std::initializer_list<const char*> kinds) {
    if (!wanted) return;
    const ChannelReport* ch = channel(s, sensor);
    const double t = ch ? (frozen ? ch->first_frozen_s : ch->first_timeout_s) : -1.0;
    if (t < 0.0) {
      why.push_back(std::string(label) + " not detected");
      return;
    }
    const double start = first_fault_start(s.faults, sensor, kinds);
    if (e.max_detection_delay_s > 0.0 && start >= 0.0 && t - start > e.max_detection_delay_s)
      why.push_back(std::string(label) + " detected " + num(t - start) + " s after the fault > " +
                    num(e.max_detection_delay_s) + " s");
  };
  detected(e.imu_frozen_detected, "imu", true, "imu_frozen", {"frozen"});
  detected(e.imu_timeout_detected, "imu", false, "imu_timeout", {"off", "delayed", "rate_reduced"});
  detected(e.gnss_timeout_detected, "gnss", false, "gnss_timeout",
           {"off", "delayed", "rate_reduced"});
  detected(e.lidar_timeout_detected, "lidar", false, "lidar_timeout",
           {"off", "delayed", "rate_reduced"});
  detected(e.wheels_timeout_detected, "wheels", false, "wheels_timeout",
           {"off", "delayed", "rate_reduced"});
  return why;
}

}  // namespace shark::scenarios
