#include "scenarios/runner/scoring.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <sstream>
#include <stdexcept>
#include "common/math.h"

namespace shark::scenarios {

namespace {

double cross(const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
  return a.x() * b.y() - a.y() * b.x();
}

double wrap_pi(double a) {
  a = std::fmod(a + std::numbers::pi, 2.0 * std::numbers::pi);
  if (a < 0.0) a += 2.0 * std::numbers::pi;
  return a - std::numbers::pi;
}

// Segment p0-p1 against gate: u along the segment, v along the gate.
bool intersect(const tracks::Gate& g, const Eigen::Vector2d& p0, const Eigen::Vector2d& p1,
               double* u_out) {
  const Eigen::Vector2d d = p1 - p0;
  const Eigen::Vector2d e = g.b - g.a;
  const double denom = cross(d, e);
  if (std::abs(denom) < 1e-15) return false;
  const Eigen::Vector2d w = g.a - p0;
  const double u = cross(w, e) / denom;
  const double v = cross(w, d) / denom;
  // Half-open in u so a point exactly on the gate counts once, in the step
  // that leaves it.
  if (u < 0.0 || u >= 1.0 || v < 0.0 || v > 1.0) return false;
  *u_out = u;
  return true;
}

Eigen::Vector2d pt(const tracks::CenterlinePoint& c) { return {c.x_m, c.y_m}; }

struct PathCrossings {
  Eigen::Vector2d forward{1.0, 0.0};
  std::vector<double> s;  // arc length of each forward crossing
};

// Where the reference path itself crosses a gate; the first crossing fixes
// the driving direction through it.
PathCrossings path_crossings(const tracks::Track& t, const tracks::Gate& g) {
  PathCrossings out;
  const auto& c = t.centerline;
  const std::size_t n = c.size();
  if (n < 2) return out;
  const std::size_t segs = t.centerline_closed ? n : n - 1;
  bool have_forward = false;
  for (std::size_t i = 0; i < segs; ++i) {
    const auto& a = c[i];
    const auto& b = c[(i + 1) % n];
    const Eigen::Vector2d p0 = pt(a), p1 = pt(b);
    double u = 0.0;
    if (!intersect(g, p0, p1, &u)) continue;
    const Eigen::Vector2d d = p1 - p0;
    if (!have_forward) {
      out.forward = d.normalized();
      have_forward = true;
    }
    if (d.dot(out.forward) > 0.0) out.s.push_back(a.s_m + u * d.norm());
  }
  return out;
}

}  // namespace

std::optional<double> gate_crossing(const tracks::Gate& gate, const Eigen::Vector2d& forward,
                                    const Eigen::Vector2d& p0, const Eigen::Vector2d& p1) {
  double u = 0.0;
  if ((p1 - p0).dot(forward) <= 0.0) return std::nullopt;
  if (!intersect(gate, p0, p1, &u)) return std::nullopt;
  return u;
}

void MetricsAccumulator::add(double e_y, double a_y, double speed, double beta, double alpha_r) {
  ++n_;
  sum_abs_ey_ += std::abs(e_y);
  sum_ey2_ += e_y * e_y;
  max_abs_ey_ = std::max(max_abs_ey_, std::abs(e_y));
  const double delta = a_y - ay_mean_;
  ay_mean_ += delta / static_cast<double>(n_);
  ay_m2_ += delta * (a_y - ay_mean_);
  max_abs_ay_ = std::max(max_abs_ay_, std::abs(a_y));
  sum_speed_ += speed;
  sum_abs_beta_ += std::abs(beta);
  sum_abs_alpha_r_ += std::abs(alpha_r);
}

Metrics MetricsAccumulator::result() const {
  Metrics m;
  m.samples = n_;
  if (n_ == 0) return m;
  const double n = static_cast<double>(n_);
  m.avg_speed_mps = sum_speed_ / n;
  m.lateral_error_mean_m = sum_abs_ey_ / n;
  m.lateral_error_rms_m = std::sqrt(sum_ey2_ / n);
  m.lat_accel_std_mps2 = std::sqrt(ay_m2_ / n);
  m.max_lat_accel_mps2 = max_abs_ay_;
  m.avg_sideslip_rad = sum_abs_beta_ / n;
  m.avg_rear_slip_rad = sum_abs_alpha_r_ / n;
  m.max_lateral_error_m = max_abs_ey_;
  return m;
}

Scorer::Scorer(const tracks::Track& track, const ScoringConfig& cfg, int laps, double wheel_reach_m)
    : track_(track),
      cfg_(cfg),
      closed_(track.centerline_closed),
      length_m_(track.length_m()),
      stop_limit_m_(track.kind == tracks::TrackKind::Acceleration && track.stop_zone_m > 0.0
                        ? track.stop_zone_m
                        : cfg.stop_distance_m),
      wheel_reach_m_(wheel_reach_m) {
  if (track.centerline.size() < 2)
    throw std::runtime_error("track '" + track.name + "' has no centerline to score against");
  const PathCrossings pc = path_crossings(track, track.start_finish);
  if (pc.s.empty())
    throw std::runtime_error("track '" + track.name +
                             "': the centerline never crosses the start/finish gate");
  gate_forward_ = pc.forward;
  for (const auto& g : track.sectors) sector_forward_.push_back(path_crossings(track, g).forward);
  if (closed_) {
    // Behind the line (less than half a lap before it): the first crossing starts the clock.
    const auto start = tracks::project(track.centerline, true, {track.start.x_m, track.start.y_m});
    const double ahead = std::fmod(pc.s.front() - start.s_m + 2.0 * length_m_, length_m_);
    gate_starts_clock_ = ahead < 0.5 * length_m_;
    crossings_needed_ = std::max(1, laps) + (gate_starts_clock_ ? 1 : 0);
  } else {
    crossings_needed_ = static_cast<int>(pc.s.size());
    gate_starts_clock_ = crossings_needed_ > 1;
    // Acceleration: the first timing gate is the start line (FS: the clock
    // starts there, not at RES go).
    start_line_ = track.kind == tracks::TrackKind::Acceleration && !track.sectors.empty();
  }
}

void Scorer::on_go(double t_s) {
  if (!gate_starts_clock_ && !start_line_ && clock_start_s_ < 0.0) {
    clock_start_s_ = t_s;
    last_split_s_ = t_s;
  }
}

void Scorer::crossing(double t_s) {
  if (finished()) return;
  ++crossings_done_;
  if (clock_start_s_ < 0.0) {  // the first crossing starts the clock
    clock_start_s_ = t_s;
    last_split_s_ = t_s;
    next_sector_ = 0;
    current_sectors_.clear();
    return;
  }
  LapTime lap;
  lap.time_s = t_s - clock_start_s_;
  if (!start_line_ && !track_.sectors.empty() && next_sector_ == track_.sectors.size()) {
    lap.sectors_s = current_sectors_;
    lap.sectors_s.push_back(t_s - last_split_s_);
  }
  laps_.push_back(lap);
  clock_start_s_ = t_s;
  last_split_s_ = t_s;
  next_sector_ = 0;
  current_sectors_.clear();
}

void Scorer::on_step(double t0, const Eigen::Vector2d& p0, double t1, const Eigen::Vector2d& p1) {
  const bool was_finished = finished();
  if (!was_finished) {
    if (start_line_) {
      if (clock_start_s_ < 0.0)
        if (const auto u = gate_crossing(track_.sectors[0], sector_forward_[0], p0, p1))
          clock_start_s_ = t0 + *u * (t1 - t0);
    } else if (clock_start_s_ >= 0.0 && next_sector_ < track_.sectors.size()) {
      if (const auto u =
              gate_crossing(track_.sectors[next_sector_], sector_forward_[next_sector_], p0, p1)) {
        const double t = t0 + *u * (t1 - t0);
        current_sectors_.push_back(t - last_split_s_);
        last_split_s_ = t;
        ++next_sector_;
      }
    }
    if (const auto u = gate_crossing(track_.start_finish, gate_forward_, p0, p1)) {
      crossing(t0 + *u * (t1 - t0));
      if (finished()) distance_after_finish_m_ += (1.0 - *u) * (p1 - p0).norm();
    }
  } else {
    distance_after_finish_m_ += (p1 - p0).norm();
  }
}

void Scorer::on_doo(double t_s, double x_m, double y_m) {
  ++doo_;
  penalties_.push_back({"doo", t_s, x_m, y_m});
}

void Scorer::on_sample(const ScoreSample& s) {
  const auto& v = s.state;
  const Eigen::Vector2d p(v.x_m, v.y_m);
  const auto proj = tracks::project_near(track_.centerline, closed_, p, hint_);
  hint_ = proj.segment;
  e_y_ = proj.lateral_m;
  e_psi_ = wrap_pi(v.yaw_rad - proj.heading_rad);
  if (!have_s_) {
    have_s_ = true;
    last_s_ = proj.s_m;
  }
  double ds = proj.s_m - last_s_;
  if (closed_ && length_m_ > 0.0) ds = std::remainder(ds, length_m_);
  last_s_ = proj.s_m;
  progress_m_ += ds;
  max_progress_m_ = std::max(max_progress_m_, progress_m_);

  // OC: all four wheels outside. Skip the wheel projections when the CoG is
  // far enough inside that no wheel can be out.
  bool all_out = false;
  if (!(e_y_ < proj.width_left_m - wheel_reach_m_ && e_y_ > -proj.width_right_m + wheel_reach_m_)) {
    all_out = true;
    for (std::size_t i = 0; i < 4; ++i) {
      const Eigen::Vector2d w(s.wheels[i][0], s.wheels[i][1]);
      const auto wp = tracks::project_near(track_.centerline, closed_, w, wheel_hint_[i]);
      wheel_hint_[i] = wp.segment;
      const bool out = wp.lateral_m > wp.width_left_m || wp.lateral_m < -wp.width_right_m;
      if (!out) all_out = false;
    }
  }
  if (all_out && !in_excursion_) {
    ++oc_;
    penalties_.push_back({"oc", s.t_s, v.x_m, v.y_m});
  }
  in_excursion_ = all_out;

  const double speed = norm2d(v.vx_mps, v.vy_mps);
  const bool driving = s.as_state == autonomy::AsState::Driving;
  if (driving) driving_seen_ = true;
  if (driving && !finished()) {
    acc_.add(e_y_, v.ay_mps2, speed, v.sideslip_rad(), v.alpha_rear_rad);
    if (speed < cfg_.stuck_speed_mps) {
      if (slow_since_s_ < 0.0) slow_since_s_ = s.t_s;
      if (s.t_s - slow_since_s_ > cfg_.stuck_time_s && dnf_.empty()) dnf_ = "stuck";
    } else {
      slow_since_s_ = -1.0;
    }
    if (progress_m_ < max_progress_m_ - cfg_.wrong_direction_m && dnf_.empty())
      dnf_ = "wrong_direction";
  }
  if (finished() && !stopped_after_finish_) {
    if (speed < cfg_.standstill_speed_mps)
      stopped_after_finish_ = true;
    else if (distance_after_finish_m_ > stop_limit_m_)
      overran_stop_ = true;
  }
}

Metrics Scorer::metrics() const {
  Metrics m = acc_.result();
  m.cones_hit = doo_;
  m.off_course = oc_;
  return m;
}

double Scorer::penalty_time_s() const {
  return doo_ * cfg_.doo_penalty_s + oc_ * cfg_.oc_penalty_s;
}

Verdict judge(const Scorer& scorer, const Criteria& c, const std::string& dnf) {
  std::vector<std::string> why;
  auto num = [](double v) {
    std::ostringstream os;
    os.setf(std::ios::fixed);
    os.precision(3);
    os << v;
    return os.str();
  };
  if (!dnf.empty())
    why.push_back(dnf);
  else if (c.must_finish && !scorer.finished())
    why.push_back("not_finished");
  if (scorer.finished() && c.must_stop && scorer.overran_stop())
    why.push_back("no_stop: still moving " + num(scorer.distance_after_finish_m()) +
                  " m after the finish");
  const Metrics m = scorer.metrics();
  if (m.cones_hit > c.max_doo)
    why.push_back("cones_hit " + std::to_string(m.cones_hit) + " > " + std::to_string(c.max_doo));
  if (m.off_course > c.max_oc)
    why.push_back("off_course " + std::to_string(m.off_course) + " > " + std::to_string(c.max_oc));
  if (c.max_lap_time_s > 0.0)
    for (const auto& lap : scorer.laps())
      if (lap.time_s > c.max_lap_time_s) {
        why.push_back("lap_time " + num(lap.time_s) + " s > " + num(c.max_lap_time_s) + " s");
        break;
      }
  if (c.max_lateral_error_m > 0.0 && m.max_lateral_error_m > c.max_lateral_error_m)
    why.push_back("lateral_error " + num(m.max_lateral_error_m) + " m > " +
                  num(c.max_lateral_error_m) + " m");
  Verdict v;
  if (why.empty()) {
    v.result = "pass";
    v.reason = "ok";
    return v;
  }
  v.result = "fail";
  for (std::size_t i = 0; i < why.size(); ++i) v.reason += (i ? "; " : "") + why[i];
  return v;
}

}  // namespace shark::scenarios
