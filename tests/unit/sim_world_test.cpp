// Cones in the Box2D world (sliding, DOO), determinism, and the cone sensor.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>

#include <box2d/b2_timer.h>

#include "sim/box2d_timer.h"
#include "sim/cone_sensor.h"
#include "sim/world.h"

namespace shark::sim {
namespace {

constexpr double kG = 9.81;

autonomy::ControlCommand cmd(double steer, double throttle, double brake = 0.0) {
  autonomy::ControlCommand c;
  c.steer_rad = steer;
  c.throttle = throttle;
  c.brake = brake;
  return c;
}

tracks::Track cone_track() {
  tracks::Track t;
  t.name = "cones";
  t.start = {0.0, 0.0, 0.0};
  t.cones = {{20.0, 0.0, tracks::ConeRole::Left},
             {20.0, 6.0, tracks::ConeRole::Right},
             {30.0, -6.0, tracks::ConeRole::BigOrange}};
  return t;
}

TEST(Box2dTimers, AreNoOpsForTheWholeProcess) {
  // libbox2d's own calls are bound to sim/box2d_timer.cpp's timers (this
  // binary links sim as shark does): no clock is read, the profile is 0.
  EXPECT_TRUE(box2d_timers_are_noops());
  b2Timer t;
  volatile double x = 0.0;
  for (int i = 0; i < 2000000; ++i) x = x + 1.0;
  EXPECT_EQ(t.GetMilliseconds(), 0.0f);
}

TEST(Cones, HitConeSlidesStopsAndIsDoo) {
  const tracks::Track track = cone_track();
  const VehicleParams p;
  const WorldConfig cfg;
  World w(track, p, cfg);
  w.command(cmd(0.0, 0.4));
  int doo_reports = 0;
  bool braking = false;
  // Track the hit cone's speed once it has left the car, to compare its
  // slide with Coulomb friction: distance = v^2 / (2 mu g).
  double prev_x = track.cones[0].x_m;
  double free_x = -1.0, free_v = 0.0;
  for (int i = 0; i < 8000; ++i) {
    w.step();
    const ConeStatus& c = w.cones()[0];
    for (std::size_t k : w.new_doo()) {
      EXPECT_EQ(k, 0u);
      ++doo_reports;
    }
    if (c.down_or_out && !braking) {
      w.command(cmd(0.0, 0.0, 1.0));
      braking = true;
    }
    const double v = (c.x_m - prev_x) / cfg.dt_s;
    const double gap =
        c.x_m - (w.vehicle().x_m + p.cg_to_front_m + 0.5 * (p.body_length_m - p.wheelbase_m));
    if (braking && free_x < 0.0 && gap > 0.5) {
      free_x = c.x_m;
      free_v = v;
    }
    prev_x = c.x_m;
  }
  const ConeStatus& hit = w.cones()[0];
  EXPECT_EQ(doo_reports, 1);
  EXPECT_TRUE(hit.down_or_out);
  EXPECT_GT(hit.doo_time_s, 0.0);
  EXPECT_GT(hit.max_impulse_ns, cfg.doo_impulse_ns);
  EXPECT_GT(hit.x_m - hit.x0_m, 2.0);
  ASSERT_GT(free_x, 0.0);
  ASSERT_GT(free_v, 3.0);
  const double slide = free_v * free_v / (2.0 * cfg.cone_ground_friction * kG);
  EXPECT_NEAR(hit.x_m - free_x, slide, 0.05 * slide) << "cone speed " << free_v;
  // Stopped: it stays where it is.
  const double x_end = hit.x_m;
  for (int i = 0; i < 500; ++i) w.step();
  EXPECT_EQ(w.cones()[0].x_m, x_end);

  for (std::size_t k : {1u, 2u}) {
    const ConeStatus& c = w.cones()[k];
    EXPECT_FALSE(c.down_or_out);
    EXPECT_EQ(c.x_m, c.x0_m);
    EXPECT_EQ(c.y_m, c.y0_m);
    EXPECT_EQ(c.max_impulse_ns, 0.0);
    EXPECT_EQ(c.doo_time_s, -1.0);
  }
  EXPECT_EQ(w.cones()[2].role, tracks::ConeRole::BigOrange);
}

// A knocked cone slides on alone and hits another cone far from the car
// (which the world only gives a Box2D body when something comes near it).
TEST(Cones, SlidingConeKnocksAnotherFarFromTheCar) {
  tracks::Track track;
  track.start = {0.0, 0.0, 0.0};
  track.cones = {{20.0, 0.0, tracks::ConeRole::Left}, {32.0, 0.0, tracks::ConeRole::Right}};
  for (int i = 0; i < 50; ++i) track.cones.push_back({2.0 * i, 4.0, tracks::ConeRole::Left});
  World w(track, VehicleParams{}, WorldConfig{});
  w.command(cmd(0.0, 0.4));
  bool braking = false;
  double car_x_at_second_hit = -1.0;
  for (int i = 0; i < 8000; ++i) {
    w.step();
    if (w.cones()[0].down_or_out && !braking) {
      w.command(cmd(0.0, 0.0, 1.0));
      braking = true;
    }
    if (car_x_at_second_hit < 0.0 && w.cones()[1].max_impulse_ns > 0.0) {
      car_x_at_second_hit = w.vehicle().x_m;
    }
  }
  ASSERT_GT(car_x_at_second_hit, 0.0) << "the second cone was never hit";
  EXPECT_LT(car_x_at_second_hit, 32.0 - 5.0);  // the car was far away
  EXPECT_NEAR(w.vehicle().vx_mps, 0.0, 1e-3);
  const ConeStatus& b = w.cones()[1];
  EXPECT_TRUE(b.down_or_out);
  EXPECT_GT(b.x_m - b.x0_m, 0.15);
  for (std::size_t k = 2; k < w.cones().size(); ++k) EXPECT_FALSE(w.cones()[k].down_or_out);
}

TEST(Cones, GentleNudgeBelowThresholdsIsNotDoo) {
  // Creep into the cone at walking pace and stop right away: the push is
  // small and short, so the cone moves less than its box.
  tracks::Track track = cone_track();
  track.cones.resize(1);
  track.cones[0].x_m = 3.0;
  const VehicleParams p;
  const WorldConfig cfg;
  World w(track, p, cfg);
  w.command(cmd(0.0, 0.03));
  bool touched = false;
  for (int i = 0; i < 6000 && !touched; ++i) {
    w.step();
    touched = w.cones()[0].max_impulse_ns > 0.0;
  }
  ASSERT_TRUE(touched);
  EXPECT_LT(w.vehicle().vx_mps, 1.5);
  w.command(cmd(0.0, 0.0, 1.0));
  for (int i = 0; i < 2000; ++i) w.step();
  const ConeStatus& c = w.cones()[0];
  const double moved = std::hypot(c.x_m - c.x0_m, c.y_m - c.y0_m);
  EXPECT_GT(moved, 0.01);  // it was really pushed
  EXPECT_LT(moved, cfg.doo_displacement_m);
  EXPECT_LT(c.max_impulse_ns, cfg.doo_impulse_ns);
  EXPECT_FALSE(c.down_or_out);
  EXPECT_TRUE(w.new_doo().empty());
}

void drive_pattern(World& w, int steps, double throttle_scale) {
  for (int i = 0; i < steps; ++i) {
    if (i % 10 == 0) {
      const double t = w.time_s();
      w.command(cmd(0.2 * std::sin(0.7 * t), throttle_scale * (0.5 + 0.3 * std::cos(1.3 * t))));
    }
    w.step();
  }
}

TEST(Determinism, SameInputsSameHash) {
  tracks::Track track = cone_track();
  for (int i = 0; i < 40; ++i) {
    track.cones.push_back(
        {5.0 + 1.5 * i, (i % 2 ? 1.0 : -1.0) * 0.8, tracks::ConeRole::SmallOrange});
  }
  World a(track, VehicleParams{}, WorldConfig{});
  World b(track, VehicleParams{}, WorldConfig{});
  World c(track, VehicleParams{}, WorldConfig{});
  EXPECT_EQ(a.state_hash(), b.state_hash());
  drive_pattern(a, 6000, 1.0);
  drive_pattern(b, 6000, 1.0);
  drive_pattern(c, 6000, 1.0 + 1e-9);
  EXPECT_EQ(a.state_hash(), b.state_hash());
  EXPECT_NE(a.state_hash(), c.state_hash());
  // The drive knocked cones, so the hash really covered moving cones.
  EXPECT_GT(std::count_if(a.cones().begin(), a.cones().end(),
                          [](const ConeStatus& s) { return s.down_or_out; }),
            0);
  for (std::size_t i = 0; i < a.cones().size(); ++i) {
    EXPECT_EQ(a.cones()[i].x_m, b.cones()[i].x_m);
    EXPECT_EQ(a.cones()[i].down_or_out, b.cones()[i].down_or_out);
  }
}

// Golden hash (as Box2D's own determinism test): pins the exact bits of a
// fixed drive through cones on this toolchain (Debian 12, GCC 12, Box2D
// 2.4.1, -ffp-contract=off). A deliberate change to the physics changes it:
// then update the value and say why in the commit.
TEST(Determinism, GoldenHash) {
  tracks::Track track = cone_track();
  for (int i = 0; i < 40; ++i) {
    track.cones.push_back(
        {5.0 + 1.5 * i, (i % 2 ? 1.0 : -1.0) * 0.8, tracks::ConeRole::SmallOrange});
  }
  World w(track, VehicleParams{}, WorldConfig{});
  drive_pattern(w, 6000, 1.0);
  std::printf("golden hash: 0x%016llx\n", static_cast<unsigned long long>(w.state_hash()));
  EXPECT_EQ(w.state_hash(), 0xf122d86188298303ull);
}

TEST(Determinism, HashCoversTime) {
  const tracks::Track track = cone_track();
  World a(track, VehicleParams{}, WorldConfig{});
  const auto h0 = a.state_hash();
  a.step();
  EXPECT_NE(a.state_hash(), h0);  // the car stands still, only time moved
  EXPECT_DOUBLE_EQ(a.time_s(), 0.001);
  EXPECT_EQ(a.steps(), 1u);
}

tracks::Track sensor_track() {
  tracks::Track t;
  t.start = {1.0, 2.0, std::numbers::pi / 2};            // facing +y (north)
  t.cones = {{1.0, 12.0, tracks::ConeRole::Left},        // 10 m ahead
             {-2.0, 6.0, tracks::ConeRole::Right},       // ahead-left
             {4.0, 5.0, tracks::ConeRole::SmallOrange},  // ahead-right
             {1.0, 30.0, tracks::ConeRole::BigOrange},   // out of range
             {1.0, -3.0, tracks::ConeRole::Left}};       // behind
  return t;
}

TEST(ConeSensor, GroundTruthInBodyFrame) {
  const tracks::Track track = sensor_track();
  World w(track, VehicleParams{}, WorldConfig{});
  ConeSensorConfig cfg;
  cfg.fov_rad = 2.0 * std::numbers::pi / 3;  // +-60 deg
  Rng rng(1);
  const auto obs = sense_cones(w, cfg, rng);
  ASSERT_EQ(obs.cones.size(), 3u);
  EXPECT_NEAR(obs.cones[0].x_m, 10.0, 1e-6);
  EXPECT_NEAR(obs.cones[0].y_m, 0.0, 1e-6);
  EXPECT_EQ(obs.cones[0].color, autonomy::ObservedColor::Left);
  EXPECT_NEAR(obs.cones[1].x_m, 4.0, 1e-6);
  EXPECT_NEAR(obs.cones[1].y_m, 3.0, 1e-6);
  EXPECT_EQ(obs.cones[1].color, autonomy::ObservedColor::Right);
  EXPECT_NEAR(obs.cones[2].x_m, 3.0, 1e-6);
  EXPECT_NEAR(obs.cones[2].y_m, -3.0, 1e-6);
  EXPECT_EQ(obs.cones[2].color, autonomy::ObservedColor::SmallOrange);
  EXPECT_EQ(obs.stamp_s, 0.0);

  cfg.fov_rad = std::numbers::pi / 4;  // +-22.5 deg: only the cone dead ahead
  cfg.report_color = false;
  const auto narrow = sense_cones(w, cfg, rng);
  ASSERT_EQ(narrow.cones.size(), 1u);
  EXPECT_EQ(narrow.cones[0].color, autonomy::ObservedColor::Unknown);

  cfg.fov_rad = 2.0 * std::numbers::pi;
  cfg.range_m = 40.0;
  EXPECT_EQ(sense_cones(w, cfg, rng).cones.size(), 5u);

  const auto est = true_state(w);
  EXPECT_DOUBLE_EQ(est.x_m, w.vehicle().x_m);
  EXPECT_DOUBLE_EQ(est.yaw_rad, w.vehicle().yaw_rad);
}

TEST(ConeSensor, NoiseAndMissesHaveTheConfiguredStatistics) {
  tracks::Track track;
  track.start = {0.0, 0.0, 0.0};
  track.cones = {{10.0, 0.0, tracks::ConeRole::Left}};
  World w(track, VehicleParams{}, WorldConfig{});
  ConeSensorConfig cfg;
  cfg.position_noise_m = 0.1;
  cfg.miss_probability = 0.3;
  Rng rng(42);
  const int frames = 4000;
  int seen = 0;
  double sx = 0.0, sy = 0.0, sxx = 0.0, syy = 0.0;
  for (int i = 0; i < frames; ++i) {
    const auto obs = sense_cones(w, cfg, rng);
    for (const auto& o : obs.cones) {
      ++seen;
      sx += o.x_m - 10.0;
      sy += o.y_m;
      sxx += (o.x_m - 10.0) * (o.x_m - 10.0);
      syy += o.y_m * o.y_m;
    }
  }
  // Binomial: sd of the detection rate = sqrt(0.21 / 4000) = 0.0072; 4 sd.
  EXPECT_NEAR(static_cast<double>(seen) / frames, 0.7, 0.029);
  const double n = seen;
  // Mean: sd 0.1/sqrt(2800) = 0.0019; 4 sd. Std: relative sd ~ 1/sqrt(2n) = 1.3%; 4 sd.
  EXPECT_NEAR(sx / n, 0.0, 0.0076);
  EXPECT_NEAR(sy / n, 0.0, 0.0076);
  EXPECT_NEAR(std::sqrt(sxx / n), 0.1, 0.0054);
  EXPECT_NEAR(std::sqrt(syy / n), 0.1, 0.0054);

  // Same seed, same frames.
  Rng r1(9), r2(9);
  const auto o1 = sense_cones(w, cfg, r1);
  const auto o2 = sense_cones(w, cfg, r2);
  ASSERT_EQ(o1.cones.size(), o2.cones.size());
  for (std::size_t i = 0; i < o1.cones.size(); ++i) EXPECT_EQ(o1.cones[i].x_m, o2.cones[i].x_m);
}

}  // namespace
}  // namespace shark::sim
