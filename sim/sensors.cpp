#include "sim/sensors.h"

#include <GeographicLib/LocalCartesian.hpp>
#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <sstream>
#include <stdexcept>

namespace shark::sim {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
// Slack for due/delivery times that are sums of doubles (k / rate, stamp + latency).
constexpr double kTimeEps = 1e-9;

double wrap_angle(double a) {
  a = std::remainder(a, 2.0 * std::numbers::pi);
  return a <= -std::numbers::pi ? a + 2.0 * std::numbers::pi : a;
}

void poison(autonomy::GnssFix& m) {
  m.lat_deg = m.lon_deg = m.alt_m = kNaN;
  m.vel_enu_mps = {kNaN, kNaN, kNaN};
  m.heading_rad = kNaN;
  m.pos_std_m = m.vel_std_mps = m.heading_std_rad = kNaN;
}
void poison(autonomy::ImuSample& m) {
  m.accel_mps2 = {kNaN, kNaN, kNaN};
  m.gyro_radps = {kNaN, kNaN, kNaN};
}
void poison(autonomy::WheelSpeeds& m) { m.speed_mps = {kNaN, kNaN, kNaN, kNaN}; }
void poison(autonomy::SteeringAngle& m) { m.angle_rad = kNaN; }

template <class T>
FaultyChannel<T> make_channel(const FaultSchedule& f, double latency_s) {
  return FaultyChannel<T>(f, latency_s, static_cast<void (*)(T&)>(&poison));
}

// Sample k = 1, 2, ... is due at k / rate (a sensor's first message comes one
// period after the start); due() is true on the first step at or after it.
class SampleClock {
 public:
  explicit SampleClock(double rate_hz) : rate_hz_(rate_hz) {}
  bool due(double t) {
    if (t + kTimeEps < static_cast<double>(k_) / rate_hz_) return false;
    // A rate above the physics rate cannot sample more than once per step.
    while (static_cast<double>(k_) / rate_hz_ <= t + kTimeEps) ++k_;
    return true;
  }

 private:
  double rate_hz_;
  std::uint64_t k_ = 1;
};

struct Checker {
  const char* sensor;
  void operator()(bool ok, const char* what) const {
    if (!ok) {
      std::ostringstream msg;
      msg << sensor << " config: " << what;
      throw std::invalid_argument(msg.str());
    }
  }
  void rate(double rate_hz, double latency_s) const {
    (*this)(std::isfinite(rate_hz) && rate_hz > 0.0, "rate_hz must be > 0");
    (*this)(std::isfinite(latency_s) && latency_s >= 0.0, "latency_s must be >= 0");
  }
  void sigma(double v, const char* what) const { (*this)(std::isfinite(v) && v >= 0.0, what); }
};

void check(const GnssConfig& c) {
  const Checker ck{"gnss"};
  ck.rate(c.rate_hz, c.latency_s);
  ck.sigma(c.pos_noise_m, "pos_noise_m must be >= 0");
  ck.sigma(c.alt_noise_m, "alt_noise_m must be >= 0");
  ck.sigma(c.vel_noise_mps, "vel_noise_mps must be >= 0");
  ck.sigma(c.heading_noise_rad, "heading_noise_rad must be >= 0");
  ck(std::isfinite(c.antenna_x_m) && std::isfinite(c.antenna_y_m), "antenna offset must be finite");
  validate(c.faults, "gnss", true);
}
void check(const ImuConfig& c) {
  const Checker ck{"imu"};
  ck.rate(c.rate_hz, c.latency_s);
  ck.sigma(c.accel_noise_mps2, "accel_noise_mps2 must be >= 0");
  ck.sigma(c.gyro_noise_radps, "gyro_noise_radps must be >= 0");
  ck.sigma(c.accel_bias_mps2, "accel_bias_mps2 must be >= 0");
  ck.sigma(c.gyro_bias_radps, "gyro_bias_radps must be >= 0");
  ck.sigma(c.accel_bias_walk_mps2_sqrt_s, "accel_bias_walk_mps2_sqrt_s must be >= 0");
  ck.sigma(c.gyro_bias_walk_radps_sqrt_s, "gyro_bias_walk_radps_sqrt_s must be >= 0");
  ck(std::isfinite(c.gravity_mps2), "gravity_mps2 must be finite");
  validate(c.faults, "imu", false);
}
void check(const WheelSpeedConfig& c) {
  const Checker ck{"wheels"};
  ck.rate(c.rate_hz, c.latency_s);
  ck.sigma(c.noise_mps, "noise_mps must be >= 0");
  validate(c.faults, "wheels", false);
}
void check(const SteeringSensorConfig& c) {
  const Checker ck{"steering"};
  ck.rate(c.rate_hz, c.latency_s);
  ck.sigma(c.noise_rad, "noise_rad must be >= 0");
  validate(c.faults, "steering", false);
}

}  // namespace

GnssConfig gnss_preset(const std::string& name) {
  GnssConfig c;  // the defaults are the RTK receiver
  if (name == "rtk") return c;
  if (name == "standard") {
    c.pos_noise_m = 1.5;
    c.alt_noise_m = 3.0;  // vertical is typically about twice the horizontal error
    c.vel_noise_mps = 0.1;
    c.dual_antenna_heading = false;
    return c;
  }
  throw std::invalid_argument("unknown GNSS preset '" + name + "' (expected rtk or standard)");
}

struct SensorSuite::Impl {
  SensorsConfig cfg;
  GeographicLib::LocalCartesian enu;
  Rng gnss_rng, imu_rng, wheel_rng, steer_rng;
  SampleClock gnss_clock, imu_clock, wheel_clock, steer_clock;
  FaultyChannel<autonomy::GnssFix> gnss;
  FaultyChannel<autonomy::ImuSample> imu;
  FaultyChannel<autonomy::WheelSpeeds> wheels;
  FaultyChannel<autonomy::SteeringAngle> steering;
  ImuBias bias;
  double imu_last_s = 0.0;
  double now_s = 0.0;

  Impl(const SensorsConfig& c, const tracks::GeoOrigin& o, Rng& rng)
      : cfg(c),
        enu(o.lat_deg, o.lon_deg, o.alt_m),
        gnss_rng(rng.fork()),
        imu_rng(rng.fork()),
        wheel_rng(rng.fork()),
        steer_rng(rng.fork()),
        gnss_clock(c.gnss.rate_hz),
        imu_clock(c.imu.rate_hz),
        wheel_clock(c.wheels.rate_hz),
        steer_clock(c.steering.rate_hz),
        gnss(make_channel<autonomy::GnssFix>(c.gnss.faults, c.gnss.latency_s)),
        imu(make_channel<autonomy::ImuSample>(c.imu.faults, c.imu.latency_s)),
        wheels(make_channel<autonomy::WheelSpeeds>(c.wheels.faults, c.wheels.latency_s)),
        steering(make_channel<autonomy::SteeringAngle>(c.steering.faults, c.steering.latency_s)) {
    for (auto& b : bias.accel_mps2) b = imu_rng.normal() * cfg.imu.accel_bias_mps2;
    for (auto& b : bias.gyro_radps) b = imu_rng.normal() * cfg.imu.gyro_bias_radps;
  }

  void sample_gnss(double t, const VehicleState& s) {
    const GnssConfig& g = cfg.gnss;
    const double scale = g.faults.noise_scale(t);
    const double c = std::cos(s.yaw_rad), sn = std::sin(s.yaw_rad);
    double e = s.x_m + c * g.antenna_x_m - sn * g.antenna_y_m;
    double n = s.y_m + sn * g.antenna_x_m + c * g.antenna_y_m;
    e += gnss_rng.normal() * g.pos_noise_m * scale;
    n += gnss_rng.normal() * g.pos_noise_m * scale;
    const double u = gnss_rng.normal() * g.alt_noise_m * scale;
    if (const FaultWindow* j = g.faults.active(t, FaultKind::Jump)) {
      e += j->jump_east_m;
      n += j->jump_north_m;
    }
    autonomy::GnssFix m;
    m.stamp_s = t;
    enu.Reverse(e, n, u, m.lat_deg, m.lon_deg, m.alt_m);
    // Antenna velocity: CoG velocity plus r x offset, rotated to ENU.
    const double bx = s.vx_mps - s.yaw_rate_radps * g.antenna_y_m;
    const double by = s.vy_mps + s.yaw_rate_radps * g.antenna_x_m;
    m.vel_enu_mps[0] = c * bx - sn * by + gnss_rng.normal() * g.vel_noise_mps * scale;
    m.vel_enu_mps[1] = sn * bx + c * by + gnss_rng.normal() * g.vel_noise_mps * scale;
    m.vel_enu_mps[2] = gnss_rng.normal() * g.vel_noise_mps * scale;
    const double heading_noise = gnss_rng.normal() * g.heading_noise_rad * scale;
    m.has_heading = g.dual_antenna_heading;
    m.heading_rad = g.dual_antenna_heading ? wrap_angle(s.yaw_rad + heading_noise) : 0.0;
    m.pos_std_m = g.pos_noise_m * scale;
    m.vel_std_mps = g.vel_noise_mps * scale;
    m.heading_std_rad = g.heading_noise_rad * scale;
    gnss.push(m);
  }

  void sample_imu(double t, const VehicleState& s) {
    const ImuConfig& c = cfg.imu;
    const double root_dt = std::sqrt(std::max(t - imu_last_s, 0.0));
    imu_last_s = t;
    for (auto& b : bias.accel_mps2) b += c.accel_bias_walk_mps2_sqrt_s * root_dt * imu_rng.normal();
    for (auto& b : bias.gyro_radps) b += c.gyro_bias_walk_radps_sqrt_s * root_dt * imu_rng.normal();
    const double scale = c.faults.noise_scale(t);
    const std::array<double, 3> f{s.ax_mps2, s.ay_mps2, c.gravity_mps2};
    const std::array<double, 3> w{0.0, 0.0, s.yaw_rate_radps};
    autonomy::ImuSample m;
    m.stamp_s = t;
    for (std::size_t i = 0; i < 3; ++i)
      m.accel_mps2[i] = f[i] + bias.accel_mps2[i] + imu_rng.normal() * c.accel_noise_mps2 * scale;
    for (std::size_t i = 0; i < 3; ++i)
      m.gyro_radps[i] = w[i] + bias.gyro_radps[i] + imu_rng.normal() * c.gyro_noise_radps * scale;
    imu.push(m);
  }

  void sample_wheels(double t, const VehicleState& s, const VehicleParams& p) {
    const double scale = cfg.wheels.faults.noise_scale(t);
    const double hw = 0.5 * p.track_width_m;
    // FL, FR, RL, RR as in VehicleState::wheel_positions.
    const std::array<std::array<double, 2>, 4> pos{
        {{p.cg_to_front_m, hw}, {p.cg_to_front_m, -hw}, {-p.lr(), hw}, {-p.lr(), -hw}}};
    const double cd = std::cos(s.steer_rad), sd = std::sin(s.steer_rad);
    autonomy::WheelSpeeds m;
    m.stamp_s = t;
    for (std::size_t i = 0; i < 4; ++i) {
      const double vx = s.vx_mps - s.yaw_rate_radps * pos[i][1];
      const double vy = s.vy_mps + s.yaw_rate_radps * pos[i][0];
      const double along = i < 2 ? vx * cd + vy * sd : vx;
      m.speed_mps[i] = along + wheel_rng.normal() * cfg.wheels.noise_mps * scale;
    }
    wheels.push(m);
  }

  void sample_steering(double t, const VehicleState& s) {
    const double scale = cfg.steering.faults.noise_scale(t);
    autonomy::SteeringAngle m;
    m.stamp_s = t;
    m.angle_rad = s.steer_rad + steer_rng.normal() * cfg.steering.noise_rad * scale;
    steering.push(m);
  }
};

SensorSuite::SensorSuite(const SensorsConfig& cfg, const tracks::GeoOrigin& origin, Rng& rng) {
  if (!(origin.lat_deg >= -90.0 && origin.lat_deg <= 90.0) || !std::isfinite(origin.lon_deg) ||
      !std::isfinite(origin.alt_m))
    throw std::invalid_argument("sensors: the track's geodetic origin is not a valid position");
  if (cfg.gnss.enabled) check(cfg.gnss);
  if (cfg.imu.enabled) check(cfg.imu);
  if (cfg.wheels.enabled) check(cfg.wheels);
  if (cfg.steering.enabled) check(cfg.steering);
  impl_ = std::make_unique<Impl>(cfg, origin, rng);
}

SensorSuite::~SensorSuite() = default;

void SensorSuite::step(const World& world) {
  Impl& m = *impl_;
  const double t = world.time_s();
  const VehicleState& s = world.vehicle();
  m.now_s = t;
  if (m.cfg.gnss.enabled && m.gnss_clock.due(t)) m.sample_gnss(t, s);
  if (m.cfg.imu.enabled && m.imu_clock.due(t)) m.sample_imu(t, s);
  if (m.cfg.wheels.enabled && m.wheel_clock.due(t)) m.sample_wheels(t, s, world.params());
  if (m.cfg.steering.enabled && m.steer_clock.due(t)) m.sample_steering(t, s);
}

void SensorSuite::take(autonomy::SensorInputs& in) {
  Impl& m = *impl_;
  m.imu.deliver(m.now_s, in.imu);
  m.gnss.deliver(m.now_s, in.gnss);
  m.wheels.deliver(m.now_s, in.wheels);
  m.steering.deliver(m.now_s, in.steering);
}

SensorSuite::ImuBias SensorSuite::imu_bias() const { return impl_->bias; }

}  // namespace shark::sim
