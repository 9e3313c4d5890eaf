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
  double avg_sideslip_rad = 0.0;  // body sideslip |beta|
  // Rear tyre slip angle |alpha_r| (paper eq. 20), the paper's "sideslip
  // angle"; NaN for reports from before it was recorded.
  double avg_rear_slip_rad = 0.0;
  double max_lat_accel_mps2 = 0.0;
  int cones_hit = 0;
  int off_course = 0;
  double total_time_s = 0.0;
  double localization_rmse_m = 0.0;  // 0 for runs before localization existed or in ground truth
  double localization_max_error_m = 0.0;
  double heading_rmse_rad = 0.0;
  // The Table II rows over the last lap only (steady driving, as the paper
  // compares; the whole-run rows above include the launch): from
  // telemetry.csv between the last two forward crossings of the
  // start/finish gate of track.json. has_last_lap false when either file is
  // missing, the track has no gate or the run crossed it fewer than twice.
  bool has_last_lap = false;
  double last_lap_time_s = 0.0;  // between the two crossings (telemetry rate)
  double last_lap_lat_accel_std_mps2 = 0.0;
  double last_lap_lateral_error_rms_m = 0.0;
  double last_lap_avg_speed_mps = 0.0;
  double last_lap_avg_sideslip_rad = 0.0;
  double last_lap_avg_rear_slip_rad = 0.0;  // NaN when telemetry has no rear_slip
};

// One telemetry sample while driving (for the last-lap window).
struct LapSample {
  double t_s = 0.0, x_m = 0.0, y_m = 0.0;
  double speed_mps = 0.0, ay_mps2 = 0.0, ey_m = 0.0, sideslip_rad = 0.0;
  double rear_slip_rad = 0.0;  // NaN when not recorded
};
// The last-lap rows from driving samples and the start/finish gate a-b: the
// samples between the last two crossings of the gate in the direction of the
// first one. Fills the last_lap fields of r; has_last_lap false when there
// are fewer than two crossings.
void last_lap_window(const std::vector<LapSample>& driving, double ax, double ay, double bx,
                     double by, RunSummary& r);
// The same from a run folder's telemetry.csv and track.json (has_last_lap
// false when either is missing or the track has no gate).
void read_last_lap(const std::string& run_dir, RunSummary& r);

// Reads RUN_DIR/report.json (as written by report_json); throws naming the
// file when it is missing or a field is absent.
RunSummary read_report(const std::string& run_dir);
// The table as text, one column per run.
std::string comparison_table(const std::vector<RunSummary>& runs);

}  // namespace shark::scenarios
