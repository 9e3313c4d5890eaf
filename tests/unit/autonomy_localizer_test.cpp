// The Localizer on synthetic truth: a kinematic car staged at standstill,
// accelerating onto a circle of radius 15 m and lapping it at 8 m/s, with IMU
// (bias, noise), wheel speeds, steering and RTK GNSS (latency, lever arm,
// dual-antenna heading) generated here; faults switched on per test.
#include <gtest/gtest.h>

#include <GeographicLib/LocalCartesian.hpp>
#include <cmath>
#include <cstdio>
#include <functional>
#include <numbers>

#include "autonomy/localization/localizer.h"
#include "common/rng.h"

using namespace shark::autonomy;

namespace {

constexpr double kPi = std::numbers::pi;

struct Truth {
  double x, y, yaw, vx, vy, r, ax, ay, u;
};

// Rear axle on a circle of radius Rr (centre (0, Rr), counter-clockwise from
// the origin heading east), speed u(t): 0 until t0, then +2 m/s^2 to 8 m/s.
// The CoG is lr ahead of the rear axle, so v_y = r lr at the CoG and the
// specific force there is (u' - r^2 lr, u' lr / Rr + r u).
struct CircleCar {
  double Rr = 15.0, lr = 0.73, t0 = 5.0, accel = 2.0, vmax = 8.0;
  Truth at(double t) const {
    const double ta = std::clamp(t - t0, 0.0, vmax / accel);  // time spent accelerating
    const double u = accel * ta;
    const double du = (t > t0 && t < t0 + vmax / accel) ? accel : 0.0;
    const double s = 0.5 * accel * ta * ta + vmax * std::max(0.0, t - t0 - vmax / accel);
    const double th = s / Rr, r = u / Rr;
    Truth k;
    k.yaw = th;
    k.x = Rr * std::sin(th) + lr * std::cos(th);
    k.y = Rr * (1.0 - std::cos(th)) + lr * std::sin(th);
    k.vx = u;
    k.vy = r * lr;
    k.r = r;
    k.ax = du - r * r * lr;
    k.ay = du * lr / Rr + r * u;
    k.u = u;
    return k;
  }
};

struct Faults {
  std::function<bool(double)> gnss_off = [](double) { return false; };
  std::function<bool(double)> gnss_jump = [](double) { return false; };  // +5 m east
  std::function<bool(double)> imu_frozen = [](double) { return false; };
  std::function<bool(double)> imu_nan = [](double) { return false; };
  std::function<bool(double)> wheels_off = [](double) { return false; };
};

constexpr double kAntX = -0.4, kAntY = 0.1;  // GNSS antenna in the body frame
constexpr double kGyroBias = 0.001;

LocalizationConfig config() {
  LocalizationConfig c;
  c.gnss_antenna_x_m = kAntX;
  c.gnss_antenna_y_m = kAntY;
  c.nonholonomic_x_m = -0.73;
  return c;
}

// Generates the sensor messages of a 50 Hz stack step from (t - 20 ms, t].
// Integer milliseconds keep the rates exact.
class Feed {
 public:
  Feed(const CircleCar& car, Faults f, std::uint64_t seed)
      : car_(car), f_(std::move(f)), rng_(seed), geo_(39.9575, 116.3087, 50.0) {
    ba_x_ = 0.02;
    ba_y_ = -0.015;
  }
  SensorInputs step(int t_ms) {
    SensorInputs in;
    for (int ms = last_ms_ + 1; ms <= t_ms; ++ms) {
      const double t = ms * 1e-3;
      if (ms % 5 == 0) imu(t, in);
      if (ms % 10 == 0) wheels(t, in);
      // GNSS measured every 100 ms, delivered 50 ms later.
      if (ms % 100 == 50 && ms >= 50) gnss(t - 0.05, in);
    }
    last_ms_ = t_ms;
    return in;
  }

 private:
  void imu(double t, SensorInputs& in) {
    if (f_.imu_frozen(t) && have_last_) {
      ImuSample s = last_imu_;
      s.stamp_s = t;
      in.imu.push_back(s);
      return;
    }
    const Truth k = car_.at(t);
    ImuSample s;
    s.stamp_s = t;
    s.accel_mps2 = {k.ax + ba_x_ + 0.05 * rng_.normal(), k.ay + ba_y_ + 0.05 * rng_.normal(),
                    9.81 + 0.05 * rng_.normal()};
    s.gyro_radps = {0.002 * rng_.normal(), 0.002 * rng_.normal(),
                    k.r + kGyroBias + 0.002 * rng_.normal()};
    if (f_.imu_nan(t)) s.accel_mps2[1] = std::numeric_limits<double>::quiet_NaN();
    last_imu_ = s;
    have_last_ = true;
    in.imu.push_back(s);
  }
  void wheels(double t, SensorInputs& in) {
    const Truth k = car_.at(t);
    SteeringAngle st;
    st.stamp_s = t;
    st.angle_rad = std::atan(1.53 / car_.Rr) * (k.u > 0 ? 1.0 : 0.0) + 0.001 * rng_.normal();
    in.steering.push_back(st);
    if (f_.wheels_off(t)) return;
    WheelSpeeds w;
    w.stamp_s = t;
    const double half = 0.61;
    w.speed_mps = {k.u - k.r * half + 0.02 * rng_.normal(), k.u + k.r * half + 0.02 * rng_.normal(),
                   k.u - k.r * half + 0.02 * rng_.normal(),
                   k.u + k.r * half + 0.02 * rng_.normal()};
    in.wheels.push_back(w);
  }
  void gnss(double t, SensorInputs& in) {
    if (f_.gnss_off(t)) return;
    const Truth k = car_.at(t);
    const double c = std::cos(k.yaw), s = std::sin(k.yaw);
    double e = k.x + c * kAntX - s * kAntY + 0.02 * rng_.normal();
    const double n = k.y + s * kAntX + c * kAntY + 0.02 * rng_.normal();
    if (f_.gnss_jump(t)) e += 5.0;
    GnssFix g;
    g.stamp_s = t;
    geo_.Reverse(e, n, 0.3 + 0.04 * rng_.normal(), g.lat_deg, g.lon_deg, g.alt_m);
    // Antenna velocity: R(yaw) (v + r x a).
    const double w0 = k.vx - k.r * kAntY, w1 = k.vy + k.r * kAntX;
    g.vel_enu_mps = {c * w0 - s * w1 + 0.03 * rng_.normal(), s * w0 + c * w1 + 0.03 * rng_.normal(),
                     0.0};
    g.has_heading = true;
    g.heading_rad = std::remainder(k.yaw + 0.005 * rng_.normal(), 2 * kPi);
    g.pos_std_m = 0.02;
    g.vel_std_mps = 0.03;
    g.heading_std_rad = 0.005;
    in.gnss.push_back(g);
  }

  CircleCar car_;
  Faults f_;
  shark::Rng rng_;
  GeographicLib::LocalCartesian geo_;
  double ba_x_, ba_y_;
  int last_ms_ = 0;
  ImuSample last_imu_;
  bool have_last_ = false;
};

struct RunLog {
  std::vector<double> t, pos_err, yaw_err;
  std::vector<LocalizationHealth> health;
  double rmse(const std::vector<double>& e, double from, double to = 1e9) const {
    double s = 0.0;
    int n = 0;
    for (std::size_t i = 0; i < t.size(); ++i)
      if (t[i] >= from && t[i] <= to) s += e[i] * e[i], ++n;
    return std::sqrt(s / std::max(1, n));
  }
  double max_err(double from, double to) const {
    double m = 0.0;
    for (std::size_t i = 0; i < t.size(); ++i)
      if (t[i] >= from && t[i] <= to) m = std::max(m, pos_err[i]);
    return m;
  }
  double err_at(double when) const {
    for (std::size_t i = 0; i < t.size(); ++i)
      if (t[i] >= when - 1e-9) return pos_err[i];
    return -1.0;
  }
};

RunLog drive(double seconds, Faults faults, Localizer& loc, std::uint64_t seed = 42,
             const std::function<void(double, const Localizer&)>& each = {}) {
  CircleCar car;
  Feed feed(car, std::move(faults), seed);
  RunLog out;
  for (int ms = 20; ms <= static_cast<int>(seconds * 1000); ms += 20) {
    const double t = ms * 1e-3;
    const SensorInputs in = feed.step(ms);
    loc.process(t, in);
    const Truth k = car.at(t);
    const VehicleStateEstimate e = loc.estimate();
    out.t.push_back(t);
    out.pos_err.push_back(std::hypot(e.x_m - k.x, e.y_m - k.y));
    out.yaw_err.push_back(std::remainder(e.yaw_rad - k.yaw, 2 * kPi));
    out.health.push_back(loc.health());
    if (each) each(t, loc);
  }
  return out;
}

}  // namespace

TEST(Localizer, StartsAtTheStagedPoseAtStandstill) {
  LocalizationConfig c = config();
  c.initial_x_m = 3.0;
  c.initial_y_m = -1.0;
  c.initial_yaw_rad = 0.5;
  Localizer loc(c);
  EXPECT_DOUBLE_EQ(loc.estimate().x_m, 3.0);
  SensorInputs in;
  loc.process(0.0, in);
  const VehicleStateEstimate e = loc.estimate();
  EXPECT_DOUBLE_EQ(e.x_m, 3.0);
  EXPECT_DOUBLE_EQ(e.y_m, -1.0);
  EXPECT_DOUBLE_EQ(e.yaw_rad, 0.5);
  EXPECT_DOUBLE_EQ(e.vx_mps, 0.0);
  EXPECT_NEAR(loc.covariance()(0, 0), 0.25, 1e-12);
  EXPECT_FALSE(loc.health().ok);  // nothing heard yet
}

TEST(Localizer, CircleWithGnssImuAndWheelsMeetsTheScenarioFigures) {
  Localizer loc(config());
  const RunLog r = drive(40.0, {}, loc);
  const double pos = r.rmse(r.pos_err, 1.0), yaw = r.rmse(r.yaw_err, 1.0);
  const double pos_moving = r.rmse(r.pos_err, 9.0);
  std::printf("position RMSE %.4f m (moving at 8 m/s: %.4f m), heading RMSE %.4f deg, max %.4f m\n",
              pos, pos_moving, yaw * 180 / kPi, r.max_err(1.0, 40.0));
  EXPECT_LE(pos, 0.05);
  EXPECT_LE(pos_moving, 0.05);
  EXPECT_LE(yaw, 0.5 * kPi / 180);
  const LocalizationHealth& h = loc.health();
  EXPECT_TRUE(h.ok);
  EXPECT_TRUE(h.of(SensorChannel::Imu).healthy);
  EXPECT_TRUE(h.of(SensorChannel::Gnss).healthy);
  EXPECT_TRUE(h.of(SensorChannel::Wheels).healthy);
  EXPECT_TRUE(h.of(SensorChannel::Steering).healthy);
  EXPECT_FALSE(h.of(SensorChannel::Lidar).healthy);  // no LiDAR in this run
  EXPECT_TRUE(h.of(SensorChannel::Lidar).timed_out);
  // 50 ms latency is within the history; only the very first fix (stamp 0.0,
  // delivered at 0.05 s) predates the filter's start at the first message.
  EXPECT_LE(h.of(SensorChannel::Gnss).dropped_late, 1u);
  EXPECT_GT(h.of(SensorChannel::Gnss).accepted, 3u * 390u);
  EXPECT_LT(h.of(SensorChannel::Gnss).rejected_gate, 10u);
  EXPECT_NEAR(h.gyro_bias_radps, kGyroBias, 2e-4);  // learned during the 5 s at standstill
  EXPECT_NEAR(loc.estimate().steer_rad, std::atan(1.53 / 15.0), 0.005);
  EXPECT_NEAR(loc.estimate().vx_mps, 8.0, 0.05);
  EXPECT_NEAR(loc.estimate().vy_mps, 8.0 / 15.0 * 0.73, 0.05);
  EXPECT_NEAR(loc.estimate().yaw_rate_radps, 8.0 / 15.0, 0.01);
  // The reported covariance is of the right size for the error.
  EXPECT_LT(std::sqrt(loc.covariance()(0, 0)), 0.05);
  EXPECT_GT(std::sqrt(loc.covariance()(0, 0)), 0.002);
}

TEST(Localizer, GnssOutageOfTenSecondsAtSpeed) {
  Localizer loc(config());
  Faults f;
  f.gnss_off = [](double t) { return t >= 20.0 && t < 30.0; };
  bool flagged = false;
  const RunLog r = drive(40.0, f, loc, 42, [&](double t, const Localizer& l) {
    if (t > 21.0 && t < 30.0) flagged = flagged || l.health().of(SensorChannel::Gnss).timed_out;
  });
  const double end_err = r.err_at(30.0);
  // Recovered: error back within 0.1 m from 2 s after the first fix returns.
  const double after = r.max_err(32.05, 40.0);
  std::printf("GNSS outage: error at the end %.3f m, max after +2 s %.4f m, RMSE after %.4f m\n",
              end_err, after, r.rmse(r.pos_err, 32.05));
  EXPECT_TRUE(flagged);
  EXPECT_TRUE(loc.health().of(SensorChannel::Gnss).healthy);
  EXPECT_TRUE(loc.health().ok);  // wheels kept it ok during the outage
  EXPECT_LE(end_err, 0.5);
  EXPECT_LE(after, 0.1);
}

TEST(Localizer, GnssJumpIsRejectedByTheGate) {
  Localizer loc(config());
  Faults f;
  f.gnss_jump = [](double t) { return t >= 20.0 && t < 23.0; };
  std::uint32_t rejected_before = 0;
  const RunLog r = drive(30.0, f, loc, 42, [&](double t, const Localizer& l) {
    if (std::abs(t - 19.9) < 1e-6)
      rejected_before = l.health().of(SensorChannel::Gnss).rejected_gate;
  });
  const std::uint32_t rejected =
      loc.health().of(SensorChannel::Gnss).rejected_gate - rejected_before;
  std::printf("jump: %u position updates rejected, max error in the window %.4f m\n", rejected,
              r.max_err(20.0, 24.0));
  EXPECT_GE(rejected, 30u);  // every jumped fix (10 Hz for 3 s)
  EXPECT_LE(r.max_err(20.0, 24.0), 0.1);
}

TEST(Localizer, FrozenImuIsDetectedWithinTheSampleCount) {
  LocalizationConfig c = config();
  Localizer loc(c);
  Faults f;
  f.imu_frozen = [](double t) { return t >= 20.0; };
  double detected = -1.0;
  const RunLog r = drive(26.0, f, loc, 42, [&](double t, const Localizer& l) {
    if (detected < 0 && l.health().of(SensorChannel::Imu).frozen) detected = t;
  });
  // The 5th identical sample is at 20.0 + 4 * 5 ms (the first repeat is at
  // 20.0); it is seen at the next 50 Hz step.
  std::printf("frozen IMU flagged at %.3f s; max error after %.4f m\n", detected,
              r.max_err(20.0, 26.0));
  EXPECT_GE(detected, 20.0);
  EXPECT_LE(detected, 20.02 + 1e-9 + 0.02);
  EXPECT_FALSE(loc.health().of(SensorChannel::Imu).healthy);
  EXPECT_TRUE(loc.health().ok);
  // GNSS and wheels carry the estimate on a constant-velocity model.
  EXPECT_LE(r.max_err(20.0, 26.0), 0.1);
}

TEST(Localizer, NanInputsAreRefusedAndCounted) {
  Localizer loc(config());
  Faults f;
  f.imu_nan = [](double t) { return t >= 15.0 && t < 16.0; };
  const RunLog r = drive(20.0, f, loc);
  EXPECT_EQ(loc.health().of(SensorChannel::Imu).rejected_nan, 200u);  // 1 s at 200 Hz
  EXPECT_TRUE(loc.health().of(SensorChannel::Imu).healthy);           // back after the window
  EXPECT_LE(r.max_err(15.0, 20.0), 0.1);
  // A NaN GNSS fix is refused too.
  SensorInputs in;
  GnssFix g;
  g.stamp_s = 20.01;
  g.lat_deg = std::numeric_limits<double>::quiet_NaN();
  in.gnss.push_back(g);
  const auto before = loc.health().of(SensorChannel::Gnss).rejected_nan;
  loc.process(20.02, in);
  EXPECT_EQ(loc.health().of(SensorChannel::Gnss).rejected_nan, before + 1);
  EXPECT_TRUE(std::isfinite(loc.estimate().x_m));
}

TEST(Localizer, TimedOutSensorIsFlaggedAndBackWhenItReturns) {
  Localizer loc(config());
  Faults f;
  f.wheels_off = [](double t) { return t >= 15.0 && t < 17.0; };
  std::vector<std::pair<double, bool>> timed_out;
  drive(20.0, f, loc, 42, [&](double t, const Localizer& l) {
    timed_out.emplace_back(t, l.health().of(SensorChannel::Wheels).timed_out);
  });
  for (const auto& [t, out] : timed_out) {
    if (t > 15.2 && t < 16.99) {
      EXPECT_TRUE(out) << t;
    }
    if ((t > 6.0 && t < 14.99) || t > 17.1) {
      EXPECT_FALSE(out) << t;
    }
  }
  EXPECT_TRUE(loc.health().of(SensorChannel::Wheels).healthy);
}

TEST(Localizer, GroundTruthModeReturnsTheGroundTruth) {
  LocalizationConfig c = config();
  c.mode = LocalizationMode::GroundTruth;
  Localizer loc(c);
  VehicleStateEstimate gt;
  gt.x_m = 12.0;
  gt.y_m = -3.0;
  gt.yaw_rad = 1.0;
  gt.vx_mps = 4.0;
  SensorInputs in;
  in.ground_truth = &gt;
  loc.process(1.0, in);
  EXPECT_DOUBLE_EQ(loc.estimate().x_m, 12.0);
  EXPECT_DOUBLE_EQ(loc.estimate().vx_mps, 4.0);
  EXPECT_TRUE(loc.health().ok);
}

TEST(Localizer, BadConfigThrows) {
  LocalizationConfig c;
  c.imu_timeout_s = 0.0;
  EXPECT_THROW(Localizer{c}, std::invalid_argument);
  c = {};
  c.datum_lat_deg = 120.0;
  EXPECT_THROW(Localizer{c}, std::invalid_argument);
}

TEST(Localizer, FrozenWheelsAreDetectedAndNotUsed) {
  Localizer loc(config());
  SensorInputs in;
  for (int i = 1; i <= 8; ++i) in.wheels.push_back({i * 0.01, {3.0, 3.1, 3.0, 3.1}});
  loc.process(0.08, in);
  EXPECT_TRUE(loc.health().of(SensorChannel::Wheels).frozen);
  EXPECT_FALSE(loc.health().of(SensorChannel::Wheels).healthy);
  // Only the first four (before the freeze was certain) reached the filter.
  const ChannelHealth& w = loc.health().of(SensorChannel::Wheels);
  EXPECT_EQ(w.accepted + w.rejected_gate, 4u);
  // Zeros at rest are an honest reading.
  Localizer rest(config());
  SensorInputs z;
  for (int i = 1; i <= 8; ++i) z.wheels.push_back({i * 0.01, {0.0, 0.0, 0.0, 0.0}});
  rest.process(0.08, z);
  EXPECT_FALSE(rest.health().of(SensorChannel::Wheels).frozen);
  EXPECT_TRUE(rest.health().of(SensorChannel::Wheels).healthy);
}
