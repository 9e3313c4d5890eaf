// Scoring of a run: lap and sector times from gate crossings, DOO and OC
// penalties, DNF detection and the paper's Table II metrics.
//
// Timing: the car's CoG path between two physics steps is a segment; a lap
// gate is crossed when that segment intersects the gate in the driving
// direction, at the interpolated time t0 + u (t1 - t0). On loops that start
// behind the line the first crossing starts the clock; otherwise at RES go.
// On acceleration the clock starts at the start line (the track's first
// timing gate) and stops at the finish gate. Skidpad's centre gate is crossed
// five times; its four laps are the intervals between crossings.
// Penalties (FS Handbook DV): DOO +2 s per cone, OC +10 s per excursion (all
// four wheels outside the track), an excursion counted once until any wheel
// is back inside.
// Table II metrics over the driving part (AS Driving until the last lap is
// done), sampled at ScoringConfig.sample_rate_hz: population standard
// deviation of a_y, mean |e_y| and RMS e_y against the track centerline,
// mean speed sqrt(U^2+V^2), mean |beta|, max |a_y|.
#pragma once

#include <Eigen/Core>
#include <array>
#include <optional>
#include <string>
#include <vector>

#include "autonomy/io.h"
#include "scenarios/scenario.h"
#include "sim/vehicle.h"
#include "tracks/track.h"

namespace shark::scenarios {

struct Penalty {
  std::string kind;  // "doo" | "oc"
  double time_s = 0.0;
  double x_m = 0.0;
  double y_m = 0.0;
};

struct LapTime {
  double time_s = 0.0;
  std::vector<double> sectors_s;  // split times, when the track has sector gates
};

struct Metrics {
  double avg_speed_mps = 0.0;
  double lateral_error_mean_m = 0.0;  // mean |e_y|
  double lateral_error_rms_m = 0.0;
  double lat_accel_std_mps2 = 0.0;  // population standard deviation
  double max_lat_accel_mps2 = 0.0;
  double avg_sideslip_rad = 0.0;  // mean |beta|, the body's sideslip atan2(V, U)
  // mean |alpha_r|, the rear tyre's slip angle (paper eq. 20): what the paper
  // calls the sideslip angle (eq. 26 limits it; Table II averages it)
  double avg_rear_slip_rad = 0.0;
  double max_lateral_error_m = 0.0;  // max |e_y|
  int cones_hit = 0;
  int off_course = 0;
  std::size_t samples = 0;
};

// The fraction u in [0, 1] along p0->p1 where it crosses gate a-b moving
// along `forward` (dot > 0); nothing when it does not cross or crosses backwards.
std::optional<double> gate_crossing(const tracks::Gate& gate, const Eigen::Vector2d& forward,
                                    const Eigen::Vector2d& p0, const Eigen::Vector2d& p1);

// Running sums for the Table II metrics (Welford for the variance).
class MetricsAccumulator {
 public:
  void add(double e_y_m, double a_y_mps2, double speed_mps, double sideslip_rad,
           double rear_slip_rad);
  Metrics result() const;  // cones_hit/off_course left 0

 private:
  std::size_t n_ = 0;
  double sum_abs_ey_ = 0.0, sum_ey2_ = 0.0, max_abs_ey_ = 0.0;
  double ay_mean_ = 0.0, ay_m2_ = 0.0, max_abs_ay_ = 0.0;
  double sum_speed_ = 0.0, sum_abs_beta_ = 0.0, sum_abs_alpha_r_ = 0.0;
};

// One scoring sample of the car (at the sample rate).
struct ScoreSample {
  double t_s = 0.0;
  sim::VehicleState state;
  std::array<std::array<double, 2>, 4> wheels{};  // FL, FR, RL, RR world positions
  autonomy::AsState as_state = autonomy::AsState::Off;
};

class Scorer {
 public:
  // laps: required laps for loops (ignored for acceleration/skidpad, whose
  // crossings follow from the layout). wheel_reach_m: the farthest wheel from
  // the CoG, to skip wheel projections when the car is clearly inside.
  Scorer(const tracks::Track& track, const ScoringConfig& cfg, int laps, double wheel_reach_m);

  // AS entered Driving (RES go): the clock start where no gate starts it.
  void on_go(double t_s);
  // Every physics step: the CoG moved from p0 at t0 to p1 at t1.
  void on_step(double t0_s, const Eigen::Vector2d& p0, double t1_s, const Eigen::Vector2d& p1);
  void on_doo(double t_s, double x_m, double y_m);
  void on_sample(const ScoreSample& s);
  void on_res_stop() { res_stop_ = true; }

  bool finished() const { return crossings_done_ >= crossings_needed_; }
  int crossings_needed() const { return crossings_needed_; }
  bool stopped_after_finish() const { return stopped_after_finish_; }
  bool overran_stop() const { return overran_stop_; }
  double distance_after_finish_m() const { return distance_after_finish_m_; }
  // DNF detected by the scorer itself ("stuck", "wrong_direction"), or empty.
  const std::string& dnf() const { return dnf_; }
  bool res_stop() const { return res_stop_; }

  const std::vector<LapTime>& laps() const { return laps_; }
  const std::vector<Penalty>& penalties() const { return penalties_; }
  Metrics metrics() const;
  double penalty_time_s() const;

  // Latest projection of the CoG (for telemetry): lateral error, heading
  // error, progress along the centerline (unwrapped on loops).
  double last_e_y() const { return e_y_; }
  double last_e_psi() const { return e_psi_; }
  double last_progress_m() const { return progress_m_; }

 private:
  void crossing(double t_s);

  const tracks::Track& track_;
  ScoringConfig cfg_;
  bool closed_;
  double length_m_;
  double stop_limit_m_;
  double wheel_reach_m_;
  Eigen::Vector2d gate_forward_{1.0, 0.0};
  std::vector<Eigen::Vector2d> sector_forward_;
  int crossings_needed_ = 1;
  bool gate_starts_clock_ = true;
  bool start_line_ = false;  // acceleration: sectors[0] is the start line
  int crossings_done_ = 0;
  double clock_start_s_ = -1.0;
  double last_split_s_ = 0.0;
  std::size_t next_sector_ = 0;
  std::vector<double> current_sectors_;
  std::vector<LapTime> laps_;
  std::vector<Penalty> penalties_;
  MetricsAccumulator acc_;
  int doo_ = 0, oc_ = 0;
  bool in_excursion_ = false;
  std::size_t hint_ = 0;
  std::array<std::size_t, 4> wheel_hint_{};
  bool have_s_ = false;
  double last_s_ = 0.0, progress_m_ = 0.0, max_progress_m_ = 0.0;
  double e_y_ = 0.0, e_psi_ = 0.0;
  double slow_since_s_ = -1.0;
  bool driving_seen_ = false;
  std::string dnf_;
  bool res_stop_ = false;
  Eigen::Vector2d last_pos_{0.0, 0.0};
  bool have_pos_ = false;
  double distance_after_finish_m_ = 0.0;
  bool stopped_after_finish_ = false;
  bool overran_stop_ = false;
};

struct Verdict {
  std::string result;  // "pass" | "fail"
  std::string reason;  // "ok" or the failed criteria / DNF reasons, "; "-joined
};

// dnf: the run's DNF reason ("timeout", "stuck", "res_stop", "ebs",
// "wrong_direction") or empty.
Verdict judge(const Scorer& scorer, const Criteria& criteria, const std::string& dnf);

}  // namespace shark::scenarios
