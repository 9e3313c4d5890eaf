// `shark compare`: reads the report.json of several runs and lays their
// Table II metrics side by side (paper Table II: std dev of lateral
// acceleration, lateral error, average speed, average sideslip; plus lap
// time, DOO and OC).
#pragma once

#include <string>
#include <vector>

namespace shark::scenarios {

struct RunSummary {
  std::string dir;
  std::string scenario;
  std::string result;
  std::vector<double> laps_s;
  double lat_accel_std_mps2 = 0.0;
  double lateral_error_mean_m = 0.0;
  double lateral_error_rms_m = 0.0;
  double avg_speed_mps = 0.0;
  double avg_sideslip_rad = 0.0;
  double max_lat_accel_mps2 = 0.0;
  int cones_hit = 0;
  int off_course = 0;
  double total_time_s = 0.0;
  double localization_rmse_m = 0.0;  // 0 for runs before localization existed or in ground truth
  double localization_max_error_m = 0.0;
  double heading_rmse_rad = 0.0;
};

// Reads RUN_DIR/report.json (as written by report_json); throws naming the
// file when it is missing or a field is absent.
RunSummary read_report(const std::string& run_dir);
// The table as text, one column per run.
std::string comparison_table(const std::vector<RunSummary>& runs);

}  // namespace shark::scenarios
