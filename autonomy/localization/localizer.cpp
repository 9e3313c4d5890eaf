#include "autonomy/localization/localizer.h"

#include <GeographicLib/LocalCartesian.hpp>
#include <algorithm>
#include <cmath>
#include <cstring>
#include <deque>
#include <limits>
#include <numbers>
#include <stdexcept>
#include <string>

namespace shark::autonomy {

const char* to_string(SensorChannel c) {
  switch (c) {
    case SensorChannel::Imu:
      return "imu";
    case SensorChannel::Gnss:
      return "gnss";
    case SensorChannel::Wheels:
      return "wheels";
    case SensorChannel::Steering:
      return "steering";
    case SensorChannel::Lidar:
      return "lidar";
    case SensorChannel::Count:
      break;
  }
  return "?";
}

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// Processing order of messages with equal stamps: the IMU first, as it drives
// the prediction.
enum class Kind : std::uint8_t { Imu, Wheels, Gnss, Lidar };

SensorChannel channel_of(Kind k) {
  switch (k) {
    case Kind::Imu:
      return SensorChannel::Imu;
    case Kind::Wheels:
      return SensorChannel::Wheels;
    case Kind::Gnss:
      return SensorChannel::Gnss;
    case Kind::Lidar:
      return SensorChannel::Lidar;
  }
  return SensorChannel::Imu;
}

// One message, already converted to what the filter consumes.
struct Entry {
  double stamp = 0.0;
  Kind kind = Kind::Imu;
  bool counted = false;                 // health counters updated (first application only)
  bool usable = false;                  // IMU: sane and not frozen
  bool zupt = false;                    // IMU: taken at standstill (zero yaw rate)
  bool reacquire = false;               // GNSS: reset the position to this fix first
  double a0 = 0.0, a1 = 0.0, a2 = 0.0;  // IMU: ax, ay, gyro z (bias removed); wheels: vx
  // GNSS (antenna position and velocity, ENU)
  Eigen::Vector2d p{0, 0}, v{0, 0};
  double heading = 0.0, pos_var = 0.0, vel_var = 0.0, head_var = 0.0;
  bool has_vel = false, has_heading = false;
  // LiDAR odometry as body velocity + yaw rate
  Eigen::Vector3d z{0, 0, 0};
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
};

bool before(const Entry& a, const Entry& b) {
  return a.stamp < b.stamp || (a.stamp == b.stamp && a.kind < b.kind);
}

// The specific force held between IMU samples.
struct Hold {
  double ax = 0.0, ay = 0.0;
  double last_imu_s = -std::numeric_limits<double>::infinity();
  bool usable = false;
};

struct Snapshot {
  Ekf ekf;
  Hold hold;
};

struct Node {
  Entry e;
  Snapshot post;  // filter after this message
};

bool finite3(const std::array<double, 3>& a) {
  return std::isfinite(a[0]) && std::isfinite(a[1]) && std::isfinite(a[2]);
}

void require(bool ok, const std::string& what) {
  if (!ok) throw std::invalid_argument("localization config: " + what);
}

}  // namespace

struct Localizer::Impl {
  LocalizationConfig cfg;
  GeographicLib::LocalCartesian geo;
  LidarOdometry odo;
  Snapshot base;  // the filter before the oldest buffered message
  bool initialized = false;
  std::deque<Node> buf;
  std::vector<Entry> fresh, tail;
  LocalizationHealth health;
  bool bad_last[static_cast<int>(SensorChannel::Count)] = {};
  double t_start = kNaN;

  // IMU frozen detection and gyro bias at standstill.
  ImuSample last_raw;
  bool have_raw = false;
  int identical = 0;
  bool standstill = false;
  double bias_sum = 0.0;
  long bias_n = 0;
  double gyro_bias = 0.0;
  double steer = 0.0;

  std::array<double, 4> last_wheels{};
  bool have_wheels = false;
  int wheels_identical = 0;
  double last_lat = 0.0, last_lon = 0.0;
  bool have_fix = false;
  int gnss_identical = 0;
  double gnss_rejected_since = kNaN;
  Eigen::Vector2d last_gnss{0, 0};
  bool has_gnss = false;

  bool have_prev_scan = false;
  double prev_scan_stamp = 0.0;
  Eigen::Vector3d lo_pose{0, 0, 0};
  bool has_lo = false;
  OdometryResult last_odo;

  VehicleStateEstimate est;
  Ekf::Cov P_out = Ekf::Cov::Identity();

  explicit Impl(const LocalizationConfig& c)
      : cfg(c),
        geo(c.datum_lat_deg, c.datum_lon_deg, c.datum_alt_m),
        odo(c.lidar_odometry),
        base{Ekf(c.ekf), Hold{}} {
    est.x_m = c.initial_x_m;
    est.y_m = c.initial_y_m;
    est.yaw_rad = c.initial_yaw_rad;
    fresh.reserve(64);
    tail.reserve(256);
  }

  ChannelHealth& ch(SensorChannel c) { return health.channel[static_cast<int>(c)]; }

  void count(SensorChannel c, UpdateStatus s, bool first) {
    if (!first) return;
    ChannelHealth& h = ch(c);
    if (s == UpdateStatus::Accepted) ++h.accepted;
    if (s == UpdateStatus::RejectedGate) ++h.rejected_gate;
    if (s == UpdateStatus::RejectedNaN) ++h.rejected_nan;
  }

  void stamp_seen(SensorChannel c, double stamp) {
    ChannelHealth& h = ch(c);
    if (std::isfinite(stamp)) h.last_stamp_s = std::max(h.last_stamp_s, stamp);
  }

  static void predict(Snapshot& s, double t, const LocalizationConfig& cfg) {
    const Hold& h = s.hold;
    if (h.usable && t - h.last_imu_s <= cfg.imu_timeout_s)
      s.ekf.predict(t, h.ax, h.ay);
    else
      s.ekf.predict(t, 0.0, 0.0, cfg.imu_lost_noise_scale);
  }

  // GNSS antenna position h = p + R(theta) a, with its Jacobian.
  UpdateStatus gnss_position(Ekf& ekf, const Entry& e) const {
    const Ekf::State& x = ekf.state();
    const double c = std::cos(x(Ekf::THETA)), s = std::sin(x(Ekf::THETA));
    const double ax = cfg.gnss_antenna_x_m, ay = cfg.gnss_antenna_y_m;
    Eigen::Matrix<double, 2, 6> H = Eigen::Matrix<double, 2, 6>::Zero();
    H(0, Ekf::X) = 1.0;
    H(1, Ekf::Y) = 1.0;
    H(0, Ekf::THETA) = -s * ax - c * ay;
    H(1, Ekf::THETA) = c * ax - s * ay;
    const Eigen::Vector2d hx(x(Ekf::X) + c * ax - s * ay, x(Ekf::Y) + s * ax + c * ay);
    return ekf.update<2>(e.p, hx, H, Eigen::Matrix2d::Identity() * e.pos_var);
  }

  // GNSS antenna velocity h = R(theta) (v + r x a), with its Jacobian.
  UpdateStatus gnss_velocity(Ekf& ekf, const Entry& e) const {
    const Ekf::State& x = ekf.state();
    const double c = std::cos(x(Ekf::THETA)), s = std::sin(x(Ekf::THETA));
    const double ax = cfg.gnss_antenna_x_m, ay = cfg.gnss_antenna_y_m;
    const double w0 = x(Ekf::VX) - x(Ekf::R) * ay, w1 = x(Ekf::VY) + x(Ekf::R) * ax;
    Eigen::Matrix<double, 2, 6> H = Eigen::Matrix<double, 2, 6>::Zero();
    H(0, Ekf::THETA) = -s * w0 - c * w1;
    H(1, Ekf::THETA) = c * w0 - s * w1;
    H(0, Ekf::VX) = c;
    H(1, Ekf::VX) = s;
    H(0, Ekf::VY) = -s;
    H(1, Ekf::VY) = c;
    H(0, Ekf::R) = -c * ay - s * ax;
    H(1, Ekf::R) = -s * ay + c * ax;
    const Eigen::Vector2d hx(c * w0 - s * w1, s * w0 + c * w1);
    return ekf.update<2>(e.v, hx, H, Eigen::Matrix2d::Identity() * e.vel_var);
  }

  // Position re-acquired from a GNSS fix: the filter's position is dropped.
  void reset_position(Ekf& ekf, const Entry& e) const {
    Ekf::State x = ekf.state();
    Ekf::Cov P = ekf.covariance();
    const double c = std::cos(x(Ekf::THETA)), s = std::sin(x(Ekf::THETA));
    const double dx = e.p.x() - (c * cfg.gnss_antenna_x_m - s * cfg.gnss_antenna_y_m) - x(Ekf::X);
    const double dy = e.p.y() - (s * cfg.gnss_antenna_x_m + c * cfg.gnss_antenna_y_m) - x(Ekf::Y);
    x(Ekf::X) += dx;
    x(Ekf::Y) += dy;
    for (int i = 0; i < 6; ++i) P(Ekf::X, i) = P(i, Ekf::X) = P(Ekf::Y, i) = P(i, Ekf::Y) = 0.0;
    P(Ekf::X, Ekf::X) = P(Ekf::Y, Ekf::Y) = e.pos_var;
    ekf.initialize(ekf.time_s(), x, P);
  }

  void apply(Entry& e, Snapshot& s) {
    const bool first = !e.counted;
    e.counted = true;
    predict(s, e.stamp, cfg);
    Ekf& ekf = s.ekf;
    switch (e.kind) {
      case Kind::Imu:
        if (!e.usable) {
          s.hold.usable = false;
          break;
        }
        s.hold = {e.a0, e.a1, e.stamp, true};
        count(SensorChannel::Imu,
              e.zupt ? ekf.update_yaw_rate(
                           0.0, cfg.zupt_yaw_rate_std_radps * cfg.zupt_yaw_rate_std_radps)
                     : ekf.update_yaw_rate(e.a2, cfg.gyro_std_radps * cfg.gyro_std_radps),
              first);
        break;
      case Kind::Wheels: {
        // Rear-wheel mean -> v_x; lateral velocity at the rear axle ~ 0.
        const Ekf::State& x = ekf.state();
        Eigen::Matrix<double, 2, 6> H = Eigen::Matrix<double, 2, 6>::Zero();
        H(0, Ekf::VX) = 1.0;
        H(1, Ekf::VY) = 1.0;
        H(1, Ekf::R) = cfg.nonholonomic_x_m;
        const Eigen::Vector2d hx(x(Ekf::VX), x(Ekf::VY) + cfg.nonholonomic_x_m * x(Ekf::R));
        Eigen::Matrix2d R = Eigen::Matrix2d::Zero();
        R(0, 0) = 0.5 * cfg.wheel_speed_std_mps * cfg.wheel_speed_std_mps;
        R(1, 1) = cfg.lateral_velocity_std_mps * cfg.lateral_velocity_std_mps;
        // The rear axle slips sideways in a corner (at 7 m/s^2 about 0.2 m/s),
        // a bias, not noise: repeated at the wheel rate it would pull the
        // heading by the slip angle. So the zero-lateral-velocity part is used
        // only while the car corners gently (or the IMU is lost and the
        // constraint is the best there is).
        if (!s.hold.usable || std::abs(s.hold.ay) <= cfg.nonholonomic_max_lat_accel_mps2) {
          count(SensorChannel::Wheels, ekf.update<2>(Eigen::Vector2d(e.a0, 0.0), hx, H, R), first);
        } else {
          count(SensorChannel::Wheels,
                ekf.update<1>(Eigen::Matrix<double, 1, 1>(e.a0), hx.head<1>(), H.topRows<1>(),
                              R.topLeftCorner<1, 1>()),
                first);
        }
        break;
      }
      case Kind::Gnss: {
        if (e.reacquire) reset_position(ekf, e);
        UpdateStatus st = gnss_position(ekf, e);
        if (first) {
          if (st == UpdateStatus::RejectedGate) {
            if (std::isnan(gnss_rejected_since)) gnss_rejected_since = e.stamp;
            if (e.stamp - gnss_rejected_since > cfg.gnss_reacquire_s) {
              e.reacquire = true;
              reset_position(ekf, e);
              st = gnss_position(ekf, e);
              gnss_rejected_since = kNaN;
            }
          } else if (st == UpdateStatus::Accepted) {
            gnss_rejected_since = kNaN;
          }
        }
        count(SensorChannel::Gnss, st, first);
        if (e.has_vel) count(SensorChannel::Gnss, gnss_velocity(ekf, e), first);
        if (e.has_heading)
          count(SensorChannel::Gnss, ekf.update_heading(e.heading, e.head_var), first);
        break;
      }
      case Kind::Lidar: {
        Eigen::Matrix<double, 3, 6> H = Eigen::Matrix<double, 3, 6>::Zero();
        H(0, Ekf::VX) = 1.0;
        H(1, Ekf::VY) = 1.0;
        H(2, Ekf::R) = 1.0;
        const Ekf::State& x = ekf.state();
        const Eigen::Vector3d hx(x(Ekf::VX), x(Ekf::VY), x(Ekf::R));
        count(SensorChannel::Lidar, ekf.update<3>(e.z, hx, H, e.R), first);
        break;
      }
    }
  }

  void collect_imu(const SensorInputs& in) {
    const int n_frozen = cfg.imu_frozen_samples;
    for (const ImuSample& m : in.imu) {
      stamp_seen(SensorChannel::Imu, m.stamp_s);
      if (!std::isfinite(m.stamp_s)) continue;
      Entry e;
      e.stamp = m.stamp_s;
      e.kind = Kind::Imu;
      ChannelHealth& h = ch(SensorChannel::Imu);
      if (!finite3(m.accel_mps2) || !finite3(m.gyro_radps)) {
        ++h.rejected_nan;
        bad_last[static_cast<int>(SensorChannel::Imu)] = true;
        e.usable = false;
        fresh.push_back(e);
        continue;
      }
      bad_last[static_cast<int>(SensorChannel::Imu)] = false;
      // A real IMU's noise never repeats a sample bit for bit.
      const bool same =
          have_raw &&
          std::memcmp(m.accel_mps2.data(), last_raw.accel_mps2.data(), sizeof(m.accel_mps2)) == 0 &&
          std::memcmp(m.gyro_radps.data(), last_raw.gyro_radps.data(), sizeof(m.gyro_radps)) == 0;
      identical = same ? identical + 1 : 0;
      last_raw = m;
      have_raw = true;
      h.frozen = identical + 1 >= n_frozen;
      e.usable = !h.frozen;
      // Standstill needs wheel speeds that are current and sane.
      const double wheels_age = m.stamp_s - ch(SensorChannel::Wheels).last_stamp_s;
      const bool still = standstill && wheels_age <= cfg.wheels_timeout_s &&
                         !ch(SensorChannel::Wheels).frozen &&
                         !bad_last[static_cast<int>(SensorChannel::Wheels)];
      if (e.usable && still && cfg.estimate_gyro_bias) {
        bias_sum += m.gyro_radps[2];
        ++bias_n;
        gyro_bias = bias_sum / static_cast<double>(bias_n);
      }
      e.zupt = still;
      e.a0 = m.accel_mps2[0];
      e.a1 = m.accel_mps2[1];
      e.a2 = m.gyro_radps[2] - gyro_bias;
      fresh.push_back(e);
    }
  }

  void collect_wheels(const SensorInputs& in) {
    for (const WheelSpeeds& m : in.wheels) {
      stamp_seen(SensorChannel::Wheels, m.stamp_s);
      const auto& w = m.speed_mps;
      if (!std::isfinite(m.stamp_s) || !std::isfinite(w[0]) || !std::isfinite(w[1]) ||
          !std::isfinite(w[2]) || !std::isfinite(w[3])) {
        ++ch(SensorChannel::Wheels).rejected_nan;
        bad_last[static_cast<int>(SensorChannel::Wheels)] = true;
        continue;
      }
      bad_last[static_cast<int>(SensorChannel::Wheels)] = false;
      // A frozen driver repeats its message; noisy speeds never repeat bit for bit.
      ChannelHealth& h = ch(SensorChannel::Wheels);
      wheels_identical = (have_wheels && std::memcmp(w.data(), last_wheels.data(), sizeof(w)) == 0)
                             ? wheels_identical + 1
                             : 0;
      last_wheels = w;
      have_wheels = true;
      // An encoder at rest honestly reads exactly zero: not a freeze.
      const bool at_rest = w[0] == 0.0 && w[1] == 0.0 && w[2] == 0.0 && w[3] == 0.0;
      h.frozen = !at_rest && wheels_identical + 1 >= cfg.imu_frozen_samples;
      if (h.frozen) continue;
      const double vmax = std::max(std::max(std::abs(w[0]), std::abs(w[1])),
                                   std::max(std::abs(w[2]), std::abs(w[3])));
      standstill = vmax < cfg.standstill_speed_mps;
      if (!cfg.use_wheels) continue;
      Entry e;
      e.stamp = m.stamp_s;
      e.kind = Kind::Wheels;
      e.a0 = 0.5 * (w[2] + w[3]);
      fresh.push_back(e);
    }
  }

  void collect_steering(const SensorInputs& in) {
    for (const SteeringAngle& m : in.steering) {
      stamp_seen(SensorChannel::Steering, m.stamp_s);
      const bool ok = std::isfinite(m.angle_rad) && std::isfinite(m.stamp_s);
      bad_last[static_cast<int>(SensorChannel::Steering)] = !ok;
      if (!ok) {
        ++ch(SensorChannel::Steering).rejected_nan;
        continue;
      }
      steer = m.angle_rad;
      ++ch(SensorChannel::Steering).accepted;
    }
  }

  void collect_gnss(const SensorInputs& in) {
    const int gi = static_cast<int>(SensorChannel::Gnss);
    for (const GnssFix& m : in.gnss) {
      stamp_seen(SensorChannel::Gnss, m.stamp_s);
      const bool pos_ok = std::isfinite(m.stamp_s) && std::isfinite(m.lat_deg) &&
                          std::isfinite(m.lon_deg) && std::abs(m.lat_deg) <= 90.0 &&
                          std::isfinite(m.pos_std_m) && m.pos_std_m > 0.0;
      bad_last[gi] = !pos_ok;
      if (!pos_ok) {
        ++ch(SensorChannel::Gnss).rejected_nan;
        continue;
      }
      ChannelHealth& h = ch(SensorChannel::Gnss);
      gnss_identical =
          (have_fix && m.lat_deg == last_lat && m.lon_deg == last_lon) ? gnss_identical + 1 : 0;
      last_lat = m.lat_deg;
      last_lon = m.lon_deg;
      have_fix = true;
      h.frozen = gnss_identical + 1 >= cfg.imu_frozen_samples;
      if (h.frozen) continue;
      Entry e;
      e.stamp = m.stamp_s;
      e.kind = Kind::Gnss;
      double east = 0.0, north = 0.0, up = 0.0;
      geo.Forward(m.lat_deg, m.lon_deg, std::isfinite(m.alt_m) ? m.alt_m : cfg.datum_alt_m, east,
                  north, up);
      e.p = {east, north};
      e.pos_var = m.pos_std_m * m.pos_std_m;
      e.has_vel = cfg.use_gnss_velocity && std::isfinite(m.vel_enu_mps[0]) &&
                  std::isfinite(m.vel_enu_mps[1]) && std::isfinite(m.vel_std_mps) &&
                  m.vel_std_mps > 0.0;
      e.v = {m.vel_enu_mps[0], m.vel_enu_mps[1]};
      e.vel_var = m.vel_std_mps * m.vel_std_mps;
      e.has_heading = cfg.use_gnss_heading && m.has_heading && std::isfinite(m.heading_rad) &&
                      std::isfinite(m.heading_std_rad) && m.heading_std_rad > 0.0;
      e.heading = m.heading_rad;
      e.head_var = m.heading_std_rad * m.heading_std_rad;
      // For plots: the car's reference point under this fix.
      const double c = std::cos(est.yaw_rad), s = std::sin(est.yaw_rad);
      last_gnss = {east - (c * cfg.gnss_antenna_x_m - s * cfg.gnss_antenna_y_m),
                   north - (s * cfg.gnss_antenna_x_m + c * cfg.gnss_antenna_y_m)};
      has_gnss = true;
      if (cfg.use_gnss) fresh.push_back(e);
    }
  }

  void collect_lidar(const SensorInputs& in) {
    if (in.lidar == nullptr) return;
    const LidarScan& scan = *in.lidar;
    stamp_seen(SensorChannel::Lidar, scan.stamp_s);
    if (!cfg.use_lidar_odometry || !std::isfinite(scan.stamp_s)) return;
    const double dt = have_prev_scan ? scan.stamp_s - prev_scan_stamp : scan.duration_s;
    const Eigen::Vector3d vel(est.vx_mps, est.vy_mps, est.yaw_rate_radps);
    OdometryResult res;
    try {
      res = odo.process(scan, vel * dt, vel);
    } catch (...) {
      // A registration library failing on odd data is a bad scan, not a crash.
      res = OdometryResult{};
    }
    const int li = static_cast<int>(SensorChannel::Lidar);
    if (!has_lo) {
      lo_pose = {est.x_m, est.y_m, est.yaw_rad};
      has_lo = true;
    }
    const bool valid =
        res.valid && res.dt_s > 1e-4 && res.delta.allFinite() && res.covariance.allFinite();
    if (have_prev_scan) bad_last[li] = !valid;
    have_prev_scan = true;
    prev_scan_stamp = scan.stamp_s;
    last_odo = res;
    if (!valid) return;
    const double c0 = std::cos(lo_pose.z()), s0 = std::sin(lo_pose.z());
    lo_pose.x() += c0 * res.delta.x() - s0 * res.delta.y();
    lo_pose.y() += s0 * res.delta.x() + c0 * res.delta.y();
    lo_pose.z() = std::remainder(lo_pose.z() + res.delta.z(), 2.0 * std::numbers::pi);
    // The chord of the motion, seen from the middle of the interval, is the
    // mean body velocity there (to second order in the yaw change).
    const double h = -0.5 * res.delta.z();
    Eigen::Matrix3d J = Eigen::Matrix3d::Zero();
    J(0, 0) = std::cos(h) / res.dt_s;
    J(0, 1) = -std::sin(h) / res.dt_s;
    J(1, 0) = std::sin(h) / res.dt_s;
    J(1, 1) = std::cos(h) / res.dt_s;
    J(2, 2) = 1.0 / res.dt_s;
    Entry e;
    e.stamp = scan.stamp_s - 0.5 * res.dt_s;
    e.kind = Kind::Lidar;
    e.z = J * res.delta;
    e.R = J * res.covariance * J.transpose();
    e.R = (0.5 * (e.R + e.R.transpose())).eval();
    fresh.push_back(e);
  }

  void merge() {
    std::stable_sort(fresh.begin(), fresh.end(), before);
    // Older than the oldest state we still have: dropped.
    const double t_min = base.ekf.time_s();
    std::size_t keep = 0;
    for (Entry& e : fresh) {
      if (e.stamp < t_min) {
        ++ch(channel_of(e.kind)).dropped_late;
        continue;
      }
      fresh[keep++] = e;
    }
    fresh.resize(keep);
    if (fresh.empty()) return;
    const double earliest = fresh.front().stamp;
    std::size_t i = buf.size();
    while (i > 0 && buf[i - 1].e.stamp > earliest) --i;
    Snapshot cur = i == 0 ? base : buf[i - 1].post;
    tail.clear();
    for (std::size_t k = i; k < buf.size(); ++k) tail.push_back(buf[k].e);
    buf.erase(buf.begin() + static_cast<std::ptrdiff_t>(i), buf.end());
    std::size_t a = 0, b = 0;
    while (a < tail.size() || b < fresh.size()) {
      const bool take_tail = b == fresh.size() || (a < tail.size() && !before(fresh[b], tail[a]));
      Entry& e = take_tail ? tail[a++] : fresh[b++];
      apply(e, cur);
      buf.push_back({e, cur});
    }
  }

  void update_health(double t) {
    const double timeouts[] = {cfg.imu_timeout_s, cfg.gnss_timeout_s, cfg.wheels_timeout_s,
                               cfg.steering_timeout_s, cfg.lidar_timeout_s};
    for (int c = 0; c < static_cast<int>(SensorChannel::Count); ++c) {
      ChannelHealth& h = health.channel[c];
      const bool heard = h.last_stamp_s >= 0.0;
      h.timed_out = heard ? t - h.last_stamp_s > timeouts[c] : t - t_start > timeouts[c];
      h.healthy = heard && !h.timed_out && !bad_last[c] && !h.frozen;
    }
    health.ok = (cfg.use_gnss && health.of(SensorChannel::Gnss).healthy) ||
                (cfg.use_wheels && health.of(SensorChannel::Wheels).healthy) ||
                (cfg.use_lidar_odometry && health.of(SensorChannel::Lidar).healthy);
    health.gyro_bias_radps = gyro_bias;
  }

  void process(double t, const SensorInputs& in) {
    if (cfg.mode == LocalizationMode::GroundTruth) {
      if (in.ground_truth != nullptr) est = *in.ground_truth;
      health.ok = in.ground_truth != nullptr;
      return;
    }
    if (std::isnan(t_start)) t_start = t;
    fresh.clear();
    collect_imu(in);
    collect_wheels(in);
    collect_steering(in);
    collect_gnss(in);
    collect_lidar(in);
    if (!initialized) {
      double t0 = t;
      for (const Entry& e : fresh) t0 = std::min(t0, e.stamp);
      Ekf::State x0;
      x0 << cfg.initial_x_m, cfg.initial_y_m, cfg.initial_yaw_rad, 0.0, 0.0, 0.0;
      Ekf::Cov P0 = Ekf::Cov::Zero();
      const double sp = cfg.initial_pos_std_m, sy = cfg.initial_yaw_std_rad;
      // Staged at standstill: the velocities are known to be small.
      P0.diagonal() << sp * sp, sp * sp, sy * sy, 1e-4, 1e-4, 1e-4;
      base.ekf.initialize(t0, x0, P0);
      initialized = true;
    }
    merge();
    while (!buf.empty() && buf.front().e.stamp < t - cfg.history_s) {
      base = buf.front().post;
      buf.pop_front();
    }
    Snapshot out = buf.empty() ? base : buf.back().post;
    predict(out, t, cfg);
    const Ekf::State& x = out.ekf.state();
    est.stamp_s = t;
    est.x_m = x(Ekf::X);
    est.y_m = x(Ekf::Y);
    est.yaw_rad = x(Ekf::THETA);
    est.vx_mps = x(Ekf::VX);
    est.vy_mps = x(Ekf::VY);
    est.yaw_rate_radps = x(Ekf::R);
    est.steer_rad = steer;
    P_out = out.ekf.covariance();
    update_health(t);
  }
};

Localizer::Localizer(const LocalizationConfig& cfg) {
  require(cfg.imu_timeout_s > 0 && cfg.gnss_timeout_s > 0 && cfg.wheels_timeout_s > 0 &&
              cfg.steering_timeout_s > 0 && cfg.lidar_timeout_s > 0,
          "sensor timeouts must be > 0 s");
  require(cfg.imu_frozen_samples >= 2, "imu_frozen_samples must be >= 2");
  require(cfg.wheel_speed_std_mps > 0 && cfg.gyro_std_radps > 0 &&
              cfg.lateral_velocity_std_mps > 0 && cfg.zupt_yaw_rate_std_radps > 0,
          "measurement standard deviations must be > 0");
  require(cfg.initial_pos_std_m > 0 && cfg.initial_yaw_std_rad > 0,
          "initial_pos_std_m and initial_yaw_std_rad must be > 0");
  require(cfg.history_s >= 0 && std::isfinite(cfg.history_s), "history_s must be >= 0");
  require(cfg.imu_lost_noise_scale >= 1.0, "imu_lost_noise_scale must be >= 1");
  require(cfg.gnss_reacquire_s > 0, "gnss_reacquire_s must be > 0");
  require(std::abs(cfg.datum_lat_deg) <= 90.0 && std::abs(cfg.datum_lon_deg) <= 540.0,
          "datum latitude must be in [-90, 90] deg");
  impl_ = std::make_unique<Impl>(cfg);
}
Localizer::~Localizer() = default;

void Localizer::process(double t_s, const SensorInputs& in) { impl_->process(t_s, in); }
VehicleStateEstimate Localizer::estimate() const { return impl_->est; }
Ekf::Cov Localizer::covariance() const { return impl_->P_out; }
const LocalizationHealth& Localizer::health() const { return impl_->health; }
Eigen::Vector3d Localizer::lidar_odometry_pose() const { return impl_->lo_pose; }
bool Localizer::has_lidar_odometry() const { return impl_->has_lo; }
Eigen::Vector2d Localizer::last_gnss_position() const { return impl_->last_gnss; }
bool Localizer::has_gnss() const { return impl_->has_gnss; }
const OdometryResult& Localizer::last_odometry() const { return impl_->last_odo; }

}  // namespace shark::autonomy
