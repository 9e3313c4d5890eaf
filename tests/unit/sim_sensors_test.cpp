// GNSS, IMU, wheel speed and steering sensors against independently computed
// values: geodesy from the WGS84 radii of curvature, velocities from finite
// differences of the simulated motion, noise and drift statistics, rates,
// latency, determinism.
#include <gtest/gtest.h>

#include <GeographicLib/LocalCartesian.hpp>
#include <algorithm>
#include <cmath>
#include <functional>
#include <numbers>
#include <stdexcept>
#include <vector>

#include "sim/sensors.h"
#include "sim/world.h"

namespace shark::sim {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;
// WGS84 (NIMA TR8350.2): semi-major axis and flattening.
constexpr double kA = 6378137.0;
constexpr double kF = 1.0 / 298.257223563;
constexpr double kE2 = kF * (2.0 - kF);

double meridian_radius(double lat_rad) {
  const double s = std::sin(lat_rad);
  return kA * (1.0 - kE2) / std::pow(1.0 - kE2 * s * s, 1.5);
}
double prime_vertical_radius(double lat_rad) {
  const double s = std::sin(lat_rad);
  return kA / std::sqrt(1.0 - kE2 * s * s);
}

autonomy::ControlCommand cmd(double steer, double throttle) {
  autonomy::ControlCommand c;
  c.steer_rad = steer;
  c.throttle = throttle;
  return c;
}

SensorsConfig noiseless() {
  SensorsConfig c;
  c.gnss.pos_noise_m = c.gnss.alt_noise_m = c.gnss.vel_noise_mps = c.gnss.heading_noise_rad = 0.0;
  c.imu.accel_noise_mps2 = c.imu.gyro_noise_radps = c.imu.accel_bias_mps2 = c.imu.gyro_bias_radps =
      0.0;
  c.imu.accel_bias_walk_mps2_sqrt_s = c.imu.gyro_bias_walk_radps_sqrt_s = 0.0;
  c.wheels.noise_mps = 0.0;
  c.steering.noise_rad = 0.0;
  return c;
}

template <class T>
struct Delivered {
  double at_s;  // world time when take() returned it
  T msg;
};

tracks::Track make_track(tracks::Pose2 start, tracks::GeoOrigin origin) {
  tracks::Track t;
  t.name = "sensor-test";
  t.start = start;
  t.origin = origin;
  return t;
}

// A world with no cones, a sensor suite on it, and everything recorded.
struct Rig {
  tracks::Track track;
  VehicleParams params;
  World world;
  Rng rng;
  SensorSuite suite;
  autonomy::SensorInputs in;
  std::vector<VehicleState> states;  // states[i]: after step i + 1, at (i + 1) dt
  std::vector<Delivered<autonomy::GnssFix>> gnss;
  std::vector<Delivered<autonomy::ImuSample>> imu;
  std::vector<Delivered<autonomy::WheelSpeeds>> wheels;
  std::vector<Delivered<autonomy::SteeringAngle>> steering;

  explicit Rig(const SensorsConfig& cfg, tracks::Pose2 start = {}, tracks::GeoOrigin origin = {},
               std::uint64_t seed = 7)
      : track(make_track(start, origin)),
        world(track, params, WorldConfig{}),
        rng(seed),
        suite(cfg, track.origin, rng) {}

  // control(world) is called every 10 ms before the step, like a control loop.
  void run(double seconds, const std::function<void(World&)>& control = {}) {
    const double dt = world.config().dt_s;
    const auto n = static_cast<long>(std::llround(seconds / dt));
    for (long i = 0; i < n; ++i) {
      if (control && world.steps() % 10 == 0) control(world);
      world.step();
      states.push_back(world.vehicle());
      suite.step(world);
      suite.take(in);
      const double t = world.time_s();
      for (const auto& m : in.gnss) gnss.push_back({t, m});
      for (const auto& m : in.imu) imu.push_back({t, m});
      for (const auto& m : in.wheels) wheels.push_back({t, m});
      for (const auto& m : in.steering) steering.push_back({t, m});
      in.gnss.clear();
      in.imu.clear();
      in.wheels.clear();
      in.steering.clear();
    }
  }
  // The true state at a measurement time (which is a step time).
  const VehicleState& state_at(double stamp_s) const {
    const auto i = std::llround(stamp_s / world.config().dt_s) - 1;
    return states.at(static_cast<std::size_t>(i));
  }
};

// Speed P controller at a fixed steering angle.
std::function<void(World&)> hold(double steer, double speed_mps) {
  return [=](World& w) {
    w.command(cmd(steer, std::clamp(0.5 * (speed_mps - w.vehicle().vx_mps), 0.0, 1.0)));
  };
}

struct Stats {
  double mean = 0.0, std = 0.0;
  std::size_t n = 0;
};
Stats stats(const std::vector<double>& v) {
  Stats s;
  s.n = v.size();
  for (double x : v) s.mean += x;
  s.mean /= static_cast<double>(s.n);
  double ss = 0.0;
  for (double x : v) ss += (x - s.mean) * (x - s.mean);
  s.std = std::sqrt(ss / static_cast<double>(s.n - 1));
  return s;
}
// Mean within 4 standard errors of 0 and the sample std within 4 of its
// standard errors (sigma / sqrt(2n) for a normal sample) of sigma.
void expect_normal(const std::vector<double>& residuals, double sigma, const char* what) {
  const Stats s = stats(residuals);
  ASSERT_GT(s.n, 500u) << what;
  const double n = static_cast<double>(s.n);
  EXPECT_LT(std::abs(s.mean), 4.0 * sigma / std::sqrt(n)) << what << " mean " << s.mean;
  EXPECT_LT(std::abs(s.std - sigma), 4.0 * sigma / std::sqrt(2.0 * n))
      << what << " std " << s.std << " expected " << sigma;
}

std::array<double, 2> antenna(const VehicleState& s, const GnssConfig& g) {
  const double c = std::cos(s.yaw_rad), sn = std::sin(s.yaw_rad);
  return {s.x_m + c * g.antenna_x_m - sn * g.antenna_y_m,
          s.y_m + sn * g.antenna_x_m + c * g.antenna_y_m};
}

// ---- GNSS -----------------------------------------------------------------

TEST(Gnss, FixAtRestMapsBackToTheAntennaPosition) {
  SensorsConfig cfg = noiseless();
  cfg.gnss.antenna_x_m = 0.6;
  cfg.gnss.antenna_y_m = 0.25;
  const tracks::GeoOrigin origin;  // 39.9575 N 116.3087 E, 50 m
  Rig rig(cfg, {30.0, 40.0, 0.7}, origin);
  rig.run(1.06);  // 10 Hz, 50 ms latency: stamps 0.1 ... 1.0
  ASSERT_EQ(rig.gnss.size(), 10u);
  const GeographicLib::LocalCartesian enu(origin.lat_deg, origin.lon_deg, origin.alt_m);
  const double lat0 = origin.lat_deg * kDeg;
  const double m_radius = meridian_radius(lat0);
  const double n_radius = prime_vertical_radius(lat0);
  for (const auto& d : rig.gnss) {
    const VehicleState& s = rig.state_at(d.msg.stamp_s);
    const auto p = antenna(s, cfg.gnss);
    double x = 0.0, y = 0.0, z = 0.0;
    enu.Forward(d.msg.lat_deg, d.msg.lon_deg, d.msg.alt_m, x, y, z);
    EXPECT_NEAR(x, p[0], 1e-6);
    EXPECT_NEAR(y, p[1], 1e-6);
    EXPECT_NEAR(z, 0.0, 1e-6);
    // Independently: small offsets over the local radii of curvature.
    // Second-order terms at 40 m are below 0.2 mm.
    const double north_m = (d.msg.lat_deg - origin.lat_deg) * kDeg * m_radius;
    const double east_m = (d.msg.lon_deg - origin.lon_deg) * kDeg * n_radius * std::cos(lat0);
    EXPECT_NEAR(north_m, p[1], 1e-3);
    EXPECT_NEAR(east_m, p[0], 1e-3);
    // The tangent plane rises above the ellipsoid by d^2 / 2R.
    const double d2 = p[0] * p[0] + p[1] * p[1];
    EXPECT_NEAR(d.msg.alt_m, origin.alt_m + d2 / (2.0 * std::sqrt(m_radius * n_radius)), 1e-4);
    EXPECT_TRUE(d.msg.has_heading);
    EXPECT_DOUBLE_EQ(d.msg.heading_rad, s.yaw_rad);
    EXPECT_EQ(d.msg.vel_enu_mps[0], 0.0);
  }
}

TEST(Gnss, OneMetreAtTheEquator) {
  // At the equator the meridian radius is a (1 - e^2) (110,574 m per degree of
  // latitude) and the parallel's radius is a (111,319 m per degree of longitude).
  const tracks::GeoOrigin origin{0.0, 0.0, 0.0};
  for (const auto& [east, north] : {std::array<double, 2>{0.0, 100.0}, {100.0, 0.0}}) {
    Rig rig(noiseless(), {east, north, 0.0}, origin);
    rig.run(0.2);
    ASSERT_FALSE(rig.gnss.empty());
    const autonomy::GnssFix& f = rig.gnss.front().msg;
    EXPECT_NEAR(f.lat_deg, north / (kA * (1.0 - kE2) * kDeg), 1e-9);
    EXPECT_NEAR(f.lon_deg, east / (kA * kDeg), 1e-9);
    EXPECT_NEAR(f.lat_deg * 110574.27, north, 2e-3);
    EXPECT_NEAR(f.lon_deg * 111319.49, east, 2e-3);
  }
}

TEST(Gnss, AntennaVelocityMatchesFiniteDifferenceInATurn) {
  SensorsConfig cfg = noiseless();
  cfg.gnss.antenna_x_m = -0.5;  // behind the CoG: the lever arm matters
  cfg.gnss.antenna_y_m = 0.3;
  cfg.gnss.rate_hz = 20.0;
  Rig rig(cfg, {0.0, 0.0, 0.3});
  rig.run(8.0, hold(0.15, 8.0));
  int checked = 0;
  for (const auto& d : rig.gnss) {
    if (d.msg.stamp_s < 4.0) continue;
    const double t = d.msg.stamp_s;
    const double h = 0.005;  // central difference over +-5 steps
    const auto a = antenna(rig.state_at(t - h), cfg.gnss);
    const auto b = antenna(rig.state_at(t + h), cfg.gnss);
    const VehicleState& s = rig.state_at(t);
    ASSERT_GT(s.yaw_rate_radps, 0.3);
    EXPECT_NEAR(d.msg.vel_enu_mps[0], (b[0] - a[0]) / (2.0 * h), 0.02);
    EXPECT_NEAR(d.msg.vel_enu_mps[1], (b[1] - a[1]) / (2.0 * h), 0.02);
    // Without the r x offset term the error would be r * 0.58 m > 0.17 m/s.
    const double c = std::cos(s.yaw_rad), sn = std::sin(s.yaw_rad);
    const double cog_east = c * s.vx_mps - sn * s.vy_mps;
    EXPECT_GT(std::abs(d.msg.vel_enu_mps[0] - cog_east) +
                  std::abs(d.msg.vel_enu_mps[1] - (sn * s.vx_mps + c * s.vy_mps)),
              0.1);
    ++checked;
  }
  EXPECT_GE(checked, 70);
}

TEST(Gnss, NoiseStatisticsOfTheStandardPreset) {
  SensorsConfig cfg = noiseless();
  cfg.gnss = gnss_preset("standard");
  cfg.gnss.rate_hz = 50.0;
  const tracks::GeoOrigin origin;
  Rig rig(cfg, {10.0, -5.0, 1.0}, origin);
  rig.run(50.0);
  ASSERT_GE(rig.gnss.size(), 2400u);
  const GeographicLib::LocalCartesian enu(origin.lat_deg, origin.lon_deg, origin.alt_m);
  std::vector<double> ex, ey, ez, ve, vn, vu;
  for (const auto& d : rig.gnss) {
    double x, y, z;
    enu.Forward(d.msg.lat_deg, d.msg.lon_deg, d.msg.alt_m, x, y, z);
    const auto p = antenna(rig.state_at(d.msg.stamp_s), cfg.gnss);
    ex.push_back(x - p[0]);
    ey.push_back(y - p[1]);
    ez.push_back(z);
    ve.push_back(d.msg.vel_enu_mps[0]);
    vn.push_back(d.msg.vel_enu_mps[1]);
    vu.push_back(d.msg.vel_enu_mps[2]);
    EXPECT_FALSE(d.msg.has_heading);
    EXPECT_EQ(d.msg.pos_std_m, 1.5);
    EXPECT_EQ(d.msg.vel_std_mps, 0.1);
  }
  expect_normal(ex, 1.5, "east");
  expect_normal(ey, 1.5, "north");
  expect_normal(ez, cfg.gnss.alt_noise_m, "up");
  expect_normal(ve, 0.1, "v east");
  expect_normal(vn, 0.1, "v north");
  expect_normal(vu, 0.1, "v up");
}

TEST(Gnss, HeadingNoiseAndRtkPreset) {
  SensorsConfig cfg = noiseless();
  cfg.gnss = gnss_preset("rtk");
  cfg.gnss.rate_hz = 100.0;
  Rig rig(cfg, {0.0, 0.0, 3.1});  // near +-pi: the heading must wrap
  rig.run(20.0);
  std::vector<double> eh;
  for (const auto& d : rig.gnss) {
    ASSERT_TRUE(d.msg.has_heading);
    EXPECT_LE(std::abs(d.msg.heading_rad), std::numbers::pi);
    EXPECT_EQ(d.msg.pos_std_m, 0.02);
    eh.push_back(std::remainder(d.msg.heading_rad - rig.state_at(d.msg.stamp_s).yaw_rad,
                                2.0 * std::numbers::pi));
  }
  expect_normal(eh, cfg.gnss.heading_noise_rad, "heading");
  EXPECT_THROW(gnss_preset("galileo-ppp"), std::invalid_argument);
}

// ---- Rates and latency ------------------------------------------------------

TEST(Timing, RatesOverTenSeconds) {
  for (const auto& [g, i, w, s] : {std::array<double, 4>{10.0, 100.0, 50.0, 100.0},
                                   std::array<double, 4>{30.0, 200.0, 100.0, 20.0},
                                   std::array<double, 4>{1.0, 150.0, 333.0, 1000.0}}) {
    SensorsConfig cfg = noiseless();
    cfg.gnss.rate_hz = g;
    cfg.imu.rate_hz = i;
    cfg.wheels.rate_hz = w;
    cfg.steering.rate_hz = s;
    Rig rig(cfg);
    rig.run(10.5);
    auto check = [](const auto& list, double rate, const char* name) {
      std::size_t n = 0;
      for (const auto& d : list) n += d.msg.stamp_s <= 10.0 + 1e-9 ? 1 : 0;
      EXPECT_EQ(n, static_cast<std::size_t>(std::llround(10.0 * rate))) << name << " " << rate;
      for (std::size_t k = 1; k < list.size(); ++k) {
        const double gap = list[k].msg.stamp_s - list[k - 1].msg.stamp_s;
        EXPECT_NEAR(gap, 1.0 / rate, 0.001 + 1e-9) << name << " " << rate;
      }
    };
    check(rig.gnss, g, "gnss");
    check(rig.imu, i, "imu");
    check(rig.wheels, w, "wheels");
    check(rig.steering, s, "steering");
  }
}

TEST(Timing, DeliveredLatencyAfterTheStamp) {
  SensorsConfig cfg = noiseless();
  cfg.gnss.latency_s = 0.05;
  cfg.imu.latency_s = 0.003;
  cfg.wheels.latency_s = 0.0125;  // not a multiple of the step: next step after
  cfg.steering.latency_s = 0.0;
  Rig rig(cfg);
  rig.run(3.0);
  auto check = [](const auto& list, double latency, const char* name) {
    ASSERT_GT(list.size(), 10u) << name;
    for (std::size_t k = 0; k < list.size(); ++k) {
      const double lag = list[k].at_s - list[k].msg.stamp_s;
      EXPECT_GE(lag, latency - 1e-9) << name;
      EXPECT_LT(lag, latency + 0.001 - 1e-9) << name;
      if (k > 0) {
        EXPECT_GT(list[k].msg.stamp_s, list[k - 1].msg.stamp_s) << name;
      }
    }
  };
  check(rig.gnss, 0.05, "gnss");
  check(rig.imu, 0.003, "imu");
  check(rig.wheels, 0.0125, "wheels");
  check(rig.steering, 0.0, "steering");
}

// ---- IMU --------------------------------------------------------------------

TEST(Imu, AtRestReadsGravityPlusBias) {
  SensorsConfig cfg = noiseless();
  cfg.imu.accel_noise_mps2 = 0.05;
  cfg.imu.gyro_noise_radps = 0.002;
  cfg.imu.accel_bias_mps2 = 0.1;  // large against the 4-sigma bound of the mean (0.003)
  cfg.imu.gyro_bias_radps = 0.01;
  Rig rig(cfg);
  rig.run(20.0);
  const auto bias = rig.suite.imu_bias();
  ASSERT_EQ(rig.imu.size(), 4000u);
  const std::array<double, 3> g{0.0, 0.0, 9.81};
  for (std::size_t ax = 0; ax < 3; ++ax) {
    std::vector<double> fa, fw;
    for (const auto& d : rig.imu) {
      fa.push_back(d.msg.accel_mps2[ax] - g[ax] - bias.accel_mps2[ax]);
      fw.push_back(d.msg.gyro_radps[ax] - bias.gyro_radps[ax]);
    }
    expect_normal(fa, 0.05, "accel");
    expect_normal(fw, 0.002, "gyro");
    // The bias is really there: the raw mean is off (0,0,9.81) by far more
    // than the noise allows.
    EXPECT_GT(std::abs(stats(fa).mean + bias.accel_mps2[ax]), 10.0 * 0.05 / std::sqrt(4000.0));
  }
  // Biases are N(0, sigma): 6 draws within 4.5 sigma.
  for (std::size_t ax = 0; ax < 3; ++ax) {
    EXPECT_LT(std::abs(bias.accel_mps2[ax]), 4.5 * 0.1);
    EXPECT_LT(std::abs(bias.gyro_radps[ax]), 4.5 * 0.01);
  }
}

TEST(Imu, AccelerometerReadsTheBodyFrameSpecificForceWhileDriving) {
  Rig rig(noiseless(), {0.0, 0.0, 0.5});
  rig.run(6.0, hold(0.12, 9.0));
  for (const auto& d : rig.imu) {
    const VehicleState& s = rig.state_at(d.msg.stamp_s);
    EXPECT_EQ(d.msg.accel_mps2[0], s.ax_mps2);
    EXPECT_EQ(d.msg.accel_mps2[1], s.ay_mps2);
    EXPECT_EQ(d.msg.gyro_radps[2], s.yaw_rate_radps);
  }
  // In the steady turn the lateral specific force is the centripetal U r.
  const VehicleState& s = rig.states.back();
  ASSERT_GT(s.yaw_rate_radps, 0.3);
  EXPECT_NEAR(rig.imu.back().msg.accel_mps2[1], s.vx_mps * s.yaw_rate_radps, 0.05);
}

TEST(Imu, BiasRandomWalkGrowsLikeSqrtT) {
  // Many independent IMUs on one car at rest, no white noise, zero initial
  // bias: the reading minus gravity is the bias, N(0, walk^2 t).
  SensorsConfig cfg = noiseless();
  cfg.imu.accel_bias_walk_mps2_sqrt_s = 0.01;
  cfg.imu.gyro_bias_walk_radps_sqrt_s = 0.001;
  const tracks::Track track = make_track({}, {});
  World world(track, VehicleParams{}, WorldConfig{});
  constexpr int kImus = 200;
  std::vector<Rng> rngs;
  std::vector<std::unique_ptr<SensorSuite>> suites;
  for (int i = 0; i < kImus; ++i) {
    rngs.emplace_back(1000 + i);
    suites.push_back(std::make_unique<SensorSuite>(cfg, track.origin, rngs.back()));
  }
  std::array<std::vector<double>, 2> normalized;  // at t = 1 s and 4 s
  autonomy::SensorInputs in;
  for (int k = 0; k < 4000; ++k) {
    world.step();
    const double t = world.time_s();
    for (auto& s : suites) {
      s->step(world);
      s->take(in);
      for (const auto& m : in.imu) {
        for (int slot = 0; slot < 2; ++slot) {
          const double at = slot == 0 ? 1.0 : 4.0;
          if (std::abs(m.stamp_s - at) > 1e-9) continue;
          for (std::size_t ax = 0; ax < 3; ++ax) {
            const double g = ax == 2 ? 9.81 : 0.0;
            normalized[slot].push_back((m.accel_mps2[ax] - g) / (0.01 * std::sqrt(at)));
            normalized[slot].push_back(m.gyro_radps[ax] / (0.001 * std::sqrt(at)));
          }
        }
      }
      in.imu.clear();
      in.gnss.clear();
      in.wheels.clear();
      in.steering.clear();
    }
    (void)t;
  }
  for (int slot = 0; slot < 2; ++slot) {
    ASSERT_EQ(normalized[slot].size(), 6u * kImus);
    double var = 0.0;
    for (double x : normalized[slot]) var += x * x;
    var /= static_cast<double>(normalized[slot].size());
    // chi^2 with 1200 dof: std of var / sigma^2 is sqrt(2/1200) = 0.041.
    EXPECT_NEAR(var, 1.0, 0.2) << "slot " << slot;
  }
}

// ---- Wheel speeds and steering ---------------------------------------------

TEST(Wheels, StraightLineAllFourReadVx) {
  Rig rig(noiseless());
  rig.run(4.0, hold(0.0, 12.0));
  ASSERT_GT(rig.states.back().vx_mps, 8.0);
  for (const auto& d : rig.wheels) {
    const VehicleState& s = rig.state_at(d.msg.stamp_s);
    for (double v : d.msg.speed_mps) EXPECT_NEAR(v, s.vx_mps, 1e-9);
  }
}

TEST(Wheels, SteadyTurnOuterWheelsFasterMatchesContactPatchMotion) {
  Rig rig(noiseless(), {0.0, 0.0, -1.0});
  rig.run(8.0, hold(0.15, 8.0));
  const VehicleParams& p = rig.params;
  const double hw = 0.5 * p.track_width_m;
  int checked = 0;
  for (const auto& d : rig.wheels) {
    const double t = d.msg.stamp_s;
    if (t < 4.0 || t > 7.9) continue;
    const VehicleState& s = rig.state_at(t);
    ASSERT_GT(s.yaw_rate_radps, 0.3);  // left turn: the right wheels are outside
    const auto& v = d.msg.speed_mps;   // FL, FR, RL, RR
    EXPECT_NEAR(v[3] - s.vx_mps, s.yaw_rate_radps * hw, 1e-9);
    EXPECT_NEAR(s.vx_mps - v[2], s.yaw_rate_radps * hw, 1e-9);
    EXPECT_GT(v[1], v[0]);
    // Independently: contact patch velocity from the wheels' world positions
    // (central difference over +-5 steps), projected on each wheel's heading.
    const double h = 0.005;
    const auto a = rig.state_at(t - h).wheel_positions(p);
    const auto b = rig.state_at(t + h).wheel_positions(p);
    for (std::size_t i = 0; i < 4; ++i) {
      const double heading = s.yaw_rad + (i < 2 ? s.steer_rad : 0.0);
      const double ve = (b[i][0] - a[i][0]) / (2.0 * h);
      const double vn = (b[i][1] - a[i][1]) / (2.0 * h);
      EXPECT_NEAR(v[i], ve * std::cos(heading) + vn * std::sin(heading), 0.02) << "wheel " << i;
    }
    ++checked;
  }
  EXPECT_GT(checked, 300);
}

TEST(Wheels, NoiseStatistics) {
  SensorsConfig cfg = noiseless();
  cfg.wheels.noise_mps = 0.05;
  cfg.steering.noise_rad = 0.002;
  Rig rig(cfg);
  rig.run(10.0);
  std::vector<double> e, st;
  for (const auto& d : rig.wheels)
    for (double v : d.msg.speed_mps) e.push_back(v);
  for (const auto& d : rig.steering) st.push_back(d.msg.angle_rad);
  expect_normal(e, 0.05, "wheel speed");
  expect_normal(st, 0.002, "steering");
}

TEST(Steering, ReadsTheActualWheelAngle) {
  Rig rig(noiseless());
  rig.run(2.0, [](World& w) { w.command(cmd(w.time_s() < 1.0 ? 0.3 : -0.2, 0.1)); });
  for (const auto& d : rig.steering)
    EXPECT_EQ(d.msg.angle_rad, rig.state_at(d.msg.stamp_s).steer_rad);
  EXPECT_NEAR(rig.steering.back().msg.angle_rad, -0.2, 0.01);
}

// ---- Determinism and config -------------------------------------------------

// Field-wise equality (messages have padding, so no memcmp).
bool same(const autonomy::GnssFix& a, const autonomy::GnssFix& b) {
  return a.stamp_s == b.stamp_s && a.lat_deg == b.lat_deg && a.lon_deg == b.lon_deg &&
         a.alt_m == b.alt_m && a.vel_enu_mps == b.vel_enu_mps && a.has_heading == b.has_heading &&
         a.heading_rad == b.heading_rad && a.pos_std_m == b.pos_std_m &&
         a.vel_std_mps == b.vel_std_mps && a.heading_std_rad == b.heading_std_rad;
}
bool same(const autonomy::ImuSample& a, const autonomy::ImuSample& b) {
  return a.stamp_s == b.stamp_s && a.accel_mps2 == b.accel_mps2 && a.gyro_radps == b.gyro_radps;
}
bool same(const autonomy::WheelSpeeds& a, const autonomy::WheelSpeeds& b) {
  return a.stamp_s == b.stamp_s && a.speed_mps == b.speed_mps;
}
bool same(const autonomy::SteeringAngle& a, const autonomy::SteeringAngle& b) {
  return a.stamp_s == b.stamp_s && a.angle_rad == b.angle_rad;
}
template <class T>
bool same_bits(const std::vector<Delivered<T>>& a, const std::vector<Delivered<T>>& b) {
  if (a.size() != b.size()) return false;
  for (std::size_t i = 0; i < a.size(); ++i)
    if (a[i].at_s != b[i].at_s || !same(a[i].msg, b[i].msg)) return false;
  return true;
}

TEST(Determinism, SameSeedSameBytesAndSensorsIndependent) {
  SensorsConfig cfg;
  cfg.gnss = gnss_preset("standard");
  auto drive = hold(0.1, 7.0);
  Rig a(cfg, {}, {}, 42), b(cfg, {}, {}, 42), c(cfg, {}, {}, 43);
  SensorsConfig no_gnss = cfg;
  no_gnss.gnss.enabled = false;
  Rig d(no_gnss, {}, {}, 42);
  for (Rig* r : {&a, &b, &c, &d}) r->run(3.0, drive);
  EXPECT_TRUE(same_bits(a.gnss, b.gnss));
  EXPECT_TRUE(same_bits(a.imu, b.imu));
  EXPECT_TRUE(same_bits(a.wheels, b.wheels));
  EXPECT_TRUE(same_bits(a.steering, b.steering));
  EXPECT_FALSE(same_bits(a.gnss, c.gnss));
  EXPECT_FALSE(same_bits(a.imu, c.imu));
  // Switching the GNSS off changes nothing in the other sensors.
  EXPECT_TRUE(d.gnss.empty());
  EXPECT_TRUE(same_bits(a.imu, d.imu));
  EXPECT_TRUE(same_bits(a.wheels, d.wheels));
  EXPECT_TRUE(same_bits(a.steering, d.steering));
}

TEST(Config, BadValuesThrow) {
  const tracks::GeoOrigin origin;
  auto build = [&](const SensorsConfig& c) {
    Rng rng(1);
    SensorSuite s(c, origin, rng);
  };
  SensorsConfig ok;
  EXPECT_NO_THROW(build(ok));
  SensorsConfig c = ok;
  c.gnss.rate_hz = 0.0;
  EXPECT_THROW(build(c), std::invalid_argument);
  c = ok;
  c.imu.accel_noise_mps2 = -1.0;
  EXPECT_THROW(build(c), std::invalid_argument);
  c = ok;
  c.wheels.latency_s = -0.1;
  EXPECT_THROW(build(c), std::invalid_argument);
  c = ok;
  c.steering.rate_hz = std::nan("");
  EXPECT_THROW(build(c), std::invalid_argument);
  c = ok;
  c.imu.faults.windows.push_back({FaultKind::Jump, 1.0, 2.0, 1.0, 0.0, 5.0, 0.0});
  EXPECT_THROW(build(c), std::invalid_argument);
  c = ok;
  c.steering.enabled = false;
  c.steering.rate_hz = -3.0;  // a disabled sensor is not checked
  EXPECT_NO_THROW(build(c));
  Rng rng(1);
  EXPECT_THROW(SensorSuite(ok, tracks::GeoOrigin{95.0, 0.0, 0.0}, rng), std::invalid_argument);
}

}  // namespace
}  // namespace shark::sim
