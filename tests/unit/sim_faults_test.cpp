// Sensor faults: the generic channel on a toy stream, then every fault kind
// through the SensorSuite against a fault-free run with the same seed. Each
// fault must do what it says inside its window and change nothing outside.
#include <gtest/gtest.h>

#include <GeographicLib/LocalCartesian.hpp>
#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <vector>

#include "sim/faults.h"
#include "sim/sensors.h"
#include "sim/world.h"

namespace shark::sim {
namespace {

// ---- FaultyChannel on a toy message ------------------------------------------

struct Msg {
  double stamp_s = 0.0;
  double value = 0.0;
};
void poison_msg(Msg& m) { m.value = std::nan(""); }

FaultWindow window(FaultKind k, double start, double end) {
  FaultWindow w;
  w.kind = k;
  w.start_s = start;
  w.end_s = end;
  return w;
}

// Feeds one message per 0.1 s (value = 10 * stamp) for 2 s and delivers at each tick.
std::vector<std::pair<double, Msg>> feed(const FaultSchedule& f, double latency = 0.0) {
  FaultyChannel<Msg> ch(f, latency, &poison_msg);
  std::vector<std::pair<double, Msg>> out;
  std::vector<Msg> got;
  for (int k = 1; k <= 40; ++k) {
    const double t = 0.1 * k;
    if (k <= 20) ch.push({t, 10.0 * t});
    ch.deliver(t, got);
    for (const Msg& m : got) out.push_back({t, m});
    got.clear();
  }
  return out;
}

TEST(FaultyChannel, NoFaultsPassesEverythingAfterTheLatency) {
  const auto out = feed({}, 0.3);
  ASSERT_EQ(out.size(), 20u);
  for (const auto& [at, m] : out) {
    EXPECT_NEAR(at - m.stamp_s, 0.3, 1e-9);
    EXPECT_EQ(m.value, 10.0 * m.stamp_s);
  }
}

TEST(FaultyChannel, OffFrozenBadValues) {
  FaultSchedule off;
  off.windows.push_back(window(FaultKind::Off, 0.45, 1.05));  // stamps 0.5 ... 1.0
  auto out = feed(off);
  EXPECT_EQ(out.size(), 14u);
  for (const auto& [at, m] : out) EXPECT_FALSE(m.stamp_s > 0.45 && m.stamp_s < 1.05);

  FaultSchedule frozen;
  frozen.windows.push_back(window(FaultKind::Frozen, 0.45, 1.05));
  out = feed(frozen);
  ASSERT_EQ(out.size(), 20u);
  for (const auto& [at, m] : out) {
    const bool in = m.stamp_s > 0.45 && m.stamp_s < 1.05;
    EXPECT_EQ(m.value, in ? 10.0 * out[3].second.stamp_s : 10.0 * m.stamp_s) << m.stamp_s;
    EXPECT_EQ(at, m.stamp_s);  // new stamps, delivered on time
  }
  // Frozen from before the first message: nothing to repeat.
  FaultSchedule frozen_early;
  frozen_early.windows.push_back(window(FaultKind::Frozen, 0.0, 0.35));
  out = feed(frozen_early);
  ASSERT_EQ(out.size(), 17u);
  EXPECT_NEAR(out.front().second.stamp_s, 0.4, 1e-12);

  FaultSchedule bad;
  bad.windows.push_back(window(FaultKind::BadValues, 0.45, 1.05));
  out = feed(bad);
  ASSERT_EQ(out.size(), 20u);
  for (const auto& [at, m] : out) {
    const bool in = m.stamp_s > 0.45 && m.stamp_s < 1.05;
    EXPECT_EQ(std::isnan(m.value), in);
    EXPECT_TRUE(std::isfinite(m.stamp_s));
  }
}

TEST(FaultyChannel, RateReducedKeepsOneInN) {
  FaultSchedule f;
  FaultWindow w = window(FaultKind::RateReduced, 0.45, 1.65);  // 12 messages: 0.5 ... 1.6
  w.factor = 3.0;
  f.windows.push_back(w);
  const auto out = feed(f);
  std::vector<double> in_window;
  for (const auto& [at, m] : out)
    if (m.stamp_s > 0.45 && m.stamp_s < 1.65) in_window.push_back(m.stamp_s);
  ASSERT_EQ(in_window.size(), 4u);
  for (std::size_t i = 0; i < 4; ++i) EXPECT_NEAR(in_window[i], 0.5 + 0.3 * i, 1e-9);
  EXPECT_EQ(out.size(), 8u + 4u);
}

TEST(FaultyChannel, DelayedIsFifo) {
  FaultSchedule f;
  FaultWindow w = window(FaultKind::Delayed, 0.45, 1.05);
  w.delay_s = 0.5;
  f.windows.push_back(w);
  const auto out = feed(f, 0.1);
  ASSERT_EQ(out.size(), 20u);
  for (std::size_t i = 0; i < out.size(); ++i) {
    const auto& [at, m] = out[i];
    const double lag = at - m.stamp_s;
    if (m.stamp_s > 0.45 && m.stamp_s < 1.05) {
      EXPECT_NEAR(lag, 0.6, 1e-9);
    } else if (m.stamp_s > 1.05 + 0.5) {
      EXPECT_NEAR(lag, 0.1, 1e-9);
    } else {
      // Just after the window: held behind the delayed ones, never overtaking.
      EXPECT_GE(lag, 0.1 - 1e-9);
      EXPECT_LE(lag, 0.6 + 1e-9);
    }
    if (i > 0) {
      EXPECT_GT(m.stamp_s, out[i - 1].second.stamp_s);
      EXPECT_GE(at, out[i - 1].first);
    }
  }
}

TEST(FaultSchedule, NamesAndValidation) {
  for (FaultKind k : {FaultKind::Off, FaultKind::Frozen, FaultKind::NoiseScaled, FaultKind::Delayed,
                      FaultKind::RateReduced, FaultKind::BadValues, FaultKind::Jump})
    EXPECT_EQ(fault_kind_from_string(to_string(k)), k);
  EXPECT_THROW(fault_kind_from_string("exploded"), std::invalid_argument);
  auto check = [](FaultWindow w, bool jump_ok = true) {
    FaultSchedule f;
    f.windows.push_back(w);
    validate(f, "test", jump_ok);
  };
  EXPECT_NO_THROW(check(window(FaultKind::Off, 1.0, 2.0)));
  EXPECT_THROW(check(window(FaultKind::Off, 2.0, 1.0)), std::invalid_argument);
  FaultWindow w = window(FaultKind::RateReduced, 0.0, 1.0);
  w.factor = 0.5;
  EXPECT_THROW(check(w), std::invalid_argument);
  w = window(FaultKind::NoiseScaled, 0.0, 1.0);
  w.factor = -2.0;
  EXPECT_THROW(check(w), std::invalid_argument);
  w = window(FaultKind::Delayed, 0.0, 1.0);
  w.delay_s = -0.1;
  EXPECT_THROW(check(w), std::invalid_argument);
  w = window(FaultKind::Jump, 0.0, 1.0);
  EXPECT_NO_THROW(check(w, true));
  EXPECT_THROW(check(w, false), std::invalid_argument);
  // The default window (start 0, end inf) is valid: a fault from the start to the end.
  EXPECT_NO_THROW(check(FaultWindow{}));
}

// ---- Every fault through the SensorSuite --------------------------------------

template <class T>
struct Delivered {
  double at_s;
  T msg;
};

struct Recording {
  std::vector<Delivered<autonomy::GnssFix>> gnss;
  std::vector<Delivered<autonomy::ImuSample>> imu;
  std::vector<Delivered<autonomy::WheelSpeeds>> wheels;
  std::vector<Delivered<autonomy::SteeringAngle>> steering;
};

// The car drives a gentle curve (so values change every sample) or stands still.
Recording run(const SensorsConfig& cfg, double seconds, bool drive = true, std::uint64_t seed = 5) {
  tracks::Track track;
  track.name = "faults";
  World world(track, VehicleParams{}, WorldConfig{});
  Rng rng(seed);
  SensorSuite suite(cfg, track.origin, rng);
  autonomy::SensorInputs in;
  Recording r;
  const auto n = std::llround(seconds / world.config().dt_s);
  for (long long i = 0; i < n; ++i) {
    if (drive && i % 10 == 0) {
      autonomy::ControlCommand c;
      c.steer_rad = 0.05;
      c.throttle = std::clamp(0.5 * (8.0 - world.vehicle().vx_mps), 0.0, 1.0);
      world.command(c);
    }
    world.step();
    suite.step(world);
    suite.take(in);
    const double t = world.time_s();
    for (const auto& m : in.gnss) r.gnss.push_back({t, m});
    for (const auto& m : in.imu) r.imu.push_back({t, m});
    for (const auto& m : in.wheels) r.wheels.push_back({t, m});
    for (const auto& m : in.steering) r.steering.push_back({t, m});
    in = autonomy::SensorInputs{};
  }
  return r;
}

bool in_window(double t, double a, double b) { return t >= a && t < b; }

bool same(const autonomy::GnssFix& a, const autonomy::GnssFix& b) {
  return a.stamp_s == b.stamp_s && a.lat_deg == b.lat_deg && a.lon_deg == b.lon_deg &&
         a.alt_m == b.alt_m && a.vel_enu_mps == b.vel_enu_mps && a.has_heading == b.has_heading &&
         a.heading_rad == b.heading_rad && a.pos_std_m == b.pos_std_m &&
         a.vel_std_mps == b.vel_std_mps && a.heading_std_rad == b.heading_std_rad;
}
bool same_values(const autonomy::ImuSample& a, const autonomy::ImuSample& b) {
  return a.accel_mps2 == b.accel_mps2 && a.gyro_radps == b.gyro_radps;
}
bool same(const autonomy::ImuSample& a, const autonomy::ImuSample& b) {
  return a.stamp_s == b.stamp_s && same_values(a, b);
}
bool same(const autonomy::WheelSpeeds& a, const autonomy::WheelSpeeds& b) {
  return a.stamp_s == b.stamp_s && a.speed_mps == b.speed_mps;
}
bool same(const autonomy::SteeringAngle& a, const autonomy::SteeringAngle& b) {
  return a.stamp_s == b.stamp_s && a.angle_rad == b.angle_rad;
}

// The faulted stream outside [a, b) equals the clean one outside [a, b)
// (values, stamps and delivery times); returns the clean messages inside.
template <class T>
std::vector<Delivered<T>> expect_untouched_outside(const std::vector<Delivered<T>>& clean,
                                                   const std::vector<Delivered<T>>& faulted,
                                                   double a, double b) {
  std::vector<Delivered<T>> c_out, f_out, c_in;
  for (const auto& d : clean) (in_window(d.msg.stamp_s, a, b) ? c_in : c_out).push_back(d);
  for (const auto& d : faulted)
    if (!in_window(d.msg.stamp_s, a, b)) f_out.push_back(d);
  EXPECT_EQ(c_out.size(), f_out.size());
  for (std::size_t i = 0; i < std::min(c_out.size(), f_out.size()); ++i) {
    EXPECT_TRUE(same(c_out[i].msg, f_out[i].msg)) << "stamp " << c_out[i].msg.stamp_s;
    EXPECT_EQ(c_out[i].at_s, f_out[i].at_s);
  }
  return c_in;
}

template <class T>
std::vector<Delivered<T>> inside(const std::vector<Delivered<T>>& v, double a, double b) {
  std::vector<Delivered<T>> out;
  for (const auto& d : v)
    if (in_window(d.msg.stamp_s, a, b)) out.push_back(d);
  return out;
}

constexpr double kA = 2.0, kB = 4.0;  // the fault window
constexpr double kForever = std::numeric_limits<double>::infinity();

TEST(SensorFaults, OffDeliversNothingInTheWindow) {
  const SensorsConfig clean_cfg;
  SensorsConfig cfg = clean_cfg;
  cfg.gnss.faults.windows.push_back(window(FaultKind::Off, kA, kB));
  const Recording c = run(clean_cfg, 6.0), f = run(cfg, 6.0);
  EXPECT_EQ(expect_untouched_outside(c.gnss, f.gnss, kA, kB).size(), 20u);
  EXPECT_TRUE(inside(f.gnss, kA, kB).empty());
  // Other sensors untouched.
  EXPECT_EQ(expect_untouched_outside(c.imu, f.imu, 0.0, 0.0).size(), 0u);
  // A window without an end: off until the end of the run.
  SensorsConfig forever = clean_cfg;
  forever.wheels.faults.windows.push_back(window(FaultKind::Off, 3.0, kForever));
  const Recording g = run(forever, 6.0);
  expect_untouched_outside(c.wheels, g.wheels, 3.0, kForever);
  ASSERT_FALSE(g.wheels.empty());
  EXPECT_LT(g.wheels.back().msg.stamp_s, 3.0);
}

TEST(SensorFaults, FrozenRepeatsTheLastMessageBitForBit) {
  const SensorsConfig clean_cfg;
  SensorsConfig cfg = clean_cfg;
  cfg.imu.faults.windows.push_back(window(FaultKind::Frozen, kA, kB));
  const Recording c = run(clean_cfg, 6.0), f = run(cfg, 6.0);
  const auto c_in = expect_untouched_outside(c.imu, f.imu, kA, kB);
  const auto f_in = inside(f.imu, kA, kB);
  ASSERT_EQ(f_in.size(), c_in.size());
  ASSERT_EQ(f_in.size(), 400u);
  const autonomy::ImuSample* last = nullptr;
  for (const auto& d : c.imu)
    if (d.msg.stamp_s < kA) last = &d.msg;
  ASSERT_NE(last, nullptr);
  for (std::size_t i = 0; i < f_in.size(); ++i) {
    EXPECT_TRUE(same_values(f_in[i].msg, *last));
    EXPECT_EQ(f_in[i].msg.stamp_s, c_in[i].msg.stamp_s);  // new stamps
    EXPECT_EQ(f_in[i].at_s, c_in[i].at_s);
    // The real readings change meanwhile (the car is driving, noise).
    EXPECT_FALSE(same_values(c_in[i].msg, *last));
  }
}

TEST(SensorFaults, NoiseScaledMultipliesTheNoise) {
  const tracks::GeoOrigin origin;
  const GeographicLib::LocalCartesian enu(origin.lat_deg, origin.lon_deg, origin.alt_m);
  SensorsConfig clean_cfg;
  clean_cfg.gnss.rate_hz = 50.0;
  SensorsConfig cfg = clean_cfg;
  FaultWindow w = window(FaultKind::NoiseScaled, 10.0, 30.0);
  w.factor = 5.0;
  cfg.gnss.faults.windows.push_back(w);
  // At rest at the origin: the position is pure noise.
  const Recording c = run(clean_cfg, 40.0, false), f = run(cfg, 40.0, false);
  const auto c_in = expect_untouched_outside(c.gnss, f.gnss, 10.0, 30.0);
  const auto f_in = inside(f.gnss, 10.0, 30.0);
  ASSERT_EQ(f_in.size(), c_in.size());
  ASSERT_EQ(f_in.size(), 1000u);
  double ss_in = 0.0, ss_out = 0.0;
  std::size_t n_out = 0;
  for (std::size_t i = 0; i < f_in.size(); ++i) {
    double e, n, u, ce, cn, cu;
    enu.Forward(f_in[i].msg.lat_deg, f_in[i].msg.lon_deg, f_in[i].msg.alt_m, e, n, u);
    enu.Forward(c_in[i].msg.lat_deg, c_in[i].msg.lon_deg, c_in[i].msg.alt_m, ce, cn, cu);
    // Same draws, five times the size.
    EXPECT_NEAR(e, 5.0 * ce, 1e-6);
    EXPECT_NEAR(n, 5.0 * cn, 1e-6);
    EXPECT_EQ(f_in[i].msg.pos_std_m, 5.0 * clean_cfg.gnss.pos_noise_m);
    EXPECT_EQ(f_in[i].msg.vel_std_mps, 5.0 * clean_cfg.gnss.vel_noise_mps);
    EXPECT_EQ(f_in[i].msg.heading_std_rad, 5.0 * clean_cfg.gnss.heading_noise_rad);
    EXPECT_NEAR(f_in[i].msg.vel_enu_mps[0], 5.0 * c_in[i].msg.vel_enu_mps[0], 1e-12);
    ss_in += e * e + n * n;
  }
  for (const auto& d : f.gnss) {
    if (in_window(d.msg.stamp_s, 10.0, 30.0)) continue;
    double e, n, u;
    enu.Forward(d.msg.lat_deg, d.msg.lon_deg, d.msg.alt_m, e, n, u);
    ss_out += e * e + n * n;
    n_out += 2;
    EXPECT_EQ(d.msg.pos_std_m, clean_cfg.gnss.pos_noise_m);
  }
  const double std_in = std::sqrt(ss_in / (2.0 * static_cast<double>(f_in.size())));
  const double std_out = std::sqrt(ss_out / static_cast<double>(n_out));
  // 2000 and ~1000 squares: each std within ~3 % at 1 sigma; ratio within 15 %.
  EXPECT_NEAR(std_in / std_out, 5.0, 0.75) << std_in << " / " << std_out;
  EXPECT_NEAR(std_out, clean_cfg.gnss.pos_noise_m, 0.15 * clean_cfg.gnss.pos_noise_m);
}

TEST(SensorFaults, DelayedArrivesLateInOrder) {
  const SensorsConfig clean_cfg;
  SensorsConfig cfg = clean_cfg;
  FaultWindow w = window(FaultKind::Delayed, kA, kB);
  w.delay_s = 0.25;
  cfg.wheels.faults.windows.push_back(w);
  const Recording c = run(clean_cfg, 6.0), f = run(cfg, 6.0);
  ASSERT_EQ(c.wheels.size(), f.wheels.size());
  const double latency = clean_cfg.wheels.latency_s;
  for (std::size_t i = 0; i < f.wheels.size(); ++i) {
    const auto& d = f.wheels[i];
    EXPECT_TRUE(same(d.msg, c.wheels[i].msg));  // same values and stamps
    const double lag = d.at_s - d.msg.stamp_s;
    const double t = d.msg.stamp_s;
    if (in_window(t, kA, kB)) {
      EXPECT_GE(lag, latency + 0.25 - 1e-9);
      EXPECT_LT(lag, latency + 0.25 + 0.001);
    } else if (t < kA || t >= kB + 0.25) {
      EXPECT_EQ(d.at_s, c.wheels[i].at_s);
    }
    if (i > 0) {
      EXPECT_GE(d.at_s, f.wheels[i - 1].at_s);
    }
  }
}

TEST(SensorFaults, RateReducedKeepsEveryNth) {
  const SensorsConfig clean_cfg;
  SensorsConfig cfg = clean_cfg;
  FaultWindow w = window(FaultKind::RateReduced, kA, kB);
  w.factor = 4.0;
  cfg.steering.faults.windows.push_back(w);
  const Recording c = run(clean_cfg, 6.0), f = run(cfg, 6.0);
  const auto c_in = expect_untouched_outside(c.steering, f.steering, kA, kB);
  const auto f_in = inside(f.steering, kA, kB);
  ASSERT_EQ(c_in.size(), 200u);
  ASSERT_EQ(f_in.size(), 50u);
  for (std::size_t i = 0; i < f_in.size(); ++i) EXPECT_TRUE(same(f_in[i].msg, c_in[4 * i].msg));
}

TEST(SensorFaults, BadValuesAreNaNAndOnlyInTheWindow) {
  const SensorsConfig clean_cfg;
  SensorsConfig cfg = clean_cfg;
  for (FaultSchedule* s :
       {&cfg.gnss.faults, &cfg.imu.faults, &cfg.wheels.faults, &cfg.steering.faults})
    s->windows.push_back(window(FaultKind::BadValues, kA, kB));
  const Recording c = run(clean_cfg, 6.0), f = run(cfg, 6.0);
  expect_untouched_outside(c.gnss, f.gnss, kA, kB);
  expect_untouched_outside(c.imu, f.imu, kA, kB);
  expect_untouched_outside(c.wheels, f.wheels, kA, kB);
  expect_untouched_outside(c.steering, f.steering, kA, kB);
  const auto g = inside(f.gnss, kA, kB);
  ASSERT_EQ(g.size(), 20u);
  for (const auto& d : g) {
    EXPECT_TRUE(std::isfinite(d.msg.stamp_s));
    for (double v : {d.msg.lat_deg, d.msg.lon_deg, d.msg.alt_m, d.msg.vel_enu_mps[0],
                     d.msg.vel_enu_mps[1], d.msg.vel_enu_mps[2], d.msg.heading_rad, d.msg.pos_std_m,
                     d.msg.vel_std_mps, d.msg.heading_std_rad})
      EXPECT_TRUE(std::isnan(v));
  }
  const auto imu = inside(f.imu, kA, kB);
  ASSERT_EQ(imu.size(), 400u);
  for (const auto& d : imu)
    for (std::size_t i = 0; i < 3; ++i)
      EXPECT_TRUE(std::isnan(d.msg.accel_mps2[i]) && std::isnan(d.msg.gyro_radps[i]));
  const auto wh = inside(f.wheels, kA, kB);
  ASSERT_EQ(wh.size(), 200u);
  for (const auto& d : wh)
    for (double v : d.msg.speed_mps) EXPECT_TRUE(std::isnan(v));
  const auto st = inside(f.steering, kA, kB);
  ASSERT_EQ(st.size(), 200u);
  for (const auto& d : st) EXPECT_TRUE(std::isnan(d.msg.angle_rad));
}

TEST(SensorFaults, JumpOffsetsTheGnssPosition) {
  const tracks::GeoOrigin origin;
  const GeographicLib::LocalCartesian enu(origin.lat_deg, origin.lon_deg, origin.alt_m);
  const SensorsConfig clean_cfg;
  SensorsConfig cfg = clean_cfg;
  FaultWindow w = window(FaultKind::Jump, kA, kB);
  w.jump_east_m = 5.0;
  w.jump_north_m = -3.0;
  cfg.gnss.faults.windows.push_back(w);
  const Recording c = run(clean_cfg, 6.0), f = run(cfg, 6.0);
  const auto c_in = expect_untouched_outside(c.gnss, f.gnss, kA, kB);
  const auto f_in = inside(f.gnss, kA, kB);
  ASSERT_EQ(f_in.size(), c_in.size());
  ASSERT_EQ(f_in.size(), 20u);
  for (std::size_t i = 0; i < f_in.size(); ++i) {
    double e, n, u, ce, cn, cu;
    enu.Forward(f_in[i].msg.lat_deg, f_in[i].msg.lon_deg, f_in[i].msg.alt_m, e, n, u);
    enu.Forward(c_in[i].msg.lat_deg, c_in[i].msg.lon_deg, c_in[i].msg.alt_m, ce, cn, cu);
    EXPECT_NEAR(e - ce, 5.0, 1e-6);
    EXPECT_NEAR(n - cn, -3.0, 1e-6);
    EXPECT_NEAR(u - cu, 0.0, 1e-6);
    // Velocity and heading are not affected by multipath here.
    EXPECT_EQ(f_in[i].msg.vel_enu_mps, c_in[i].msg.vel_enu_mps);
    EXPECT_EQ(f_in[i].msg.heading_rad, c_in[i].msg.heading_rad);
  }
}

}  // namespace
}  // namespace shark::sim
