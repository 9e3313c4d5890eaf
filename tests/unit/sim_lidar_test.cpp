// The ray-cast LiDAR: geometry of single rays against hand-computed values,
// scan layout, stripes, motion distortion, faults, determinism and noise.
#include <gtest/gtest.h>

#include <array>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <map>
#include <numbers>
#include <set>
#include <vector>

#include "sim/lidar.h"
#include "sim/world.h"

namespace shark::sim {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

tracks::Track track_with(std::vector<tracks::Cone> cones) {
  tracks::Track t;
  t.name = "lidar-test";
  t.start = {0.0, 0.0, 0.0};
  t.cones = std::move(cones);
  return t;
}

// Radius of a cone's frustum body at height z above its ground, written out
// from the shape's numbers (linear between the bottom and top radius).
double body_radius(const ConeShape& s, double z) {
  return s.bottom_radius_m - (s.bottom_radius_m - s.top_radius_m) * (z - s.base_height_m) /
                                 (s.height_m - s.base_height_m);
}

// Four walls 20 m around the origin, 10 m high: every VLP-16 ray hits something.
SceneConfig enclosure() {
  SceneConfig s;
  s.boxes = {{20.5, 0.0, 0.0, 1.0, 42.0, 10.0, 0.5},
             {-20.5, 0.0, 0.0, 1.0, 42.0, 10.0, 0.5},
             {0.0, 20.5, 0.0, 42.0, 1.0, 10.0, 0.5},
             {0.0, -20.5, 0.0, 42.0, 1.0, 10.0, 0.5}};
  return s;
}

// Steps a resting car and the LiDAR for `seconds`; the scans with their delivery times.
std::vector<std::pair<double, autonomy::LidarScan>> run_static(const LidarConfig& cfg,
                                                               const SceneConfig& scene,
                                                               double seconds,
                                                               std::uint64_t seed = 1) {
  const tracks::Track track = track_with({{8.0, 2.0, tracks::ConeRole::Left},
                                          {8.0, -2.0, tracks::ConeRole::Right},
                                          {12.0, 0.0, tracks::ConeRole::BigOrange}});
  World w(track, VehicleParams{}, WorldConfig{});
  LidarSim lidar(cfg, scene);
  Rng rng(seed);
  std::vector<std::pair<double, autonomy::LidarScan>> out;
  const int steps = static_cast<int>(std::lround(seconds / w.config().dt_s));
  for (int i = 0; i < steps; ++i) {
    w.step();
    if (auto s = lidar.step(w, rng)) out.emplace_back(w.time_s(), std::move(*s));
  }
  return out;
}

bool same_points(const autonomy::LidarScan& a, const autonomy::LidarScan& b) {
  if (a.points.size() != b.points.size()) return false;
  for (std::size_t i = 0; i < a.points.size(); ++i) {
    const auto &p = a.points[i], &q = b.points[i];
    if (std::memcmp(&p.x_m, &q.x_m, sizeof(float)) || std::memcmp(&p.y_m, &q.y_m, sizeof(float)) ||
        std::memcmp(&p.z_m, &q.z_m, sizeof(float)) || p.intensity != q.intensity ||
        p.ring != q.ring || p.time_offset_s != q.time_offset_s)
      return false;
  }
  return true;
}

TEST(LidarGeometry, ConeShapesFollowTheRules) {
  const ConeShape& s = cone_shape(tracks::ConeRole::Left);
  const ConeShape& b = cone_shape(tracks::ConeRole::BigOrange);
  EXPECT_DOUBLE_EQ(2.0 * s.base_half_m, 0.228);
  EXPECT_DOUBLE_EQ(s.height_m, 0.325);
  EXPECT_DOUBLE_EQ(2.0 * b.base_half_m, 0.285);
  EXPECT_DOUBLE_EQ(b.height_m, 0.505);
  EXPECT_EQ(&cone_shape(tracks::ConeRole::SmallOrange), &s);
}

TEST(LidarGeometry, RayStraightDownHitsGroundAtSensorHeight) {
  const tracks::Track track = track_with({});
  World w(track, VehicleParams{}, WorldConfig{});
  const double o[3] = {0.0, 0.0, 0.75}, d[3] = {0.0, 0.0, -1.0};
  {
    LidarSim lidar(LidarConfig{}, SceneConfig{});
    auto h = lidar.cast(w, o, d);
    ASSERT_TRUE(h);
    EXPECT_NEAR(h->range_m, 0.75, 1e-12);
    EXPECT_GT(h->intensity, 0.0);
  }
  // Sloped and undulating: the range is the height above the ground there.
  SceneConfig scene;
  scene.ground = {0.02, -0.01, 0.05, 10.0, 0.15};
  LidarSim lidar(LidarConfig{}, scene);
  const double o2[3] = {3.3, -1.7, 0.75};
  auto h = lidar.cast(w, o2, d);
  ASSERT_TRUE(h);
  EXPECT_NEAR(h->range_m, 0.75 - scene.ground.height(3.3, -1.7), 1e-6);
  const double up[3] = {0.0, 0.0, 1.0};
  EXPECT_FALSE(lidar.cast(w, o2, up));
}

TEST(LidarGeometry, HorizontalRayHitsSmallConeSurface) {
  const tracks::Track track = track_with({{10.0, 0.0, tracks::ConeRole::Left}});
  World w(track, VehicleParams{}, WorldConfig{});
  LidarConfig cfg;
  cfg.beam_divergence_rad = 0.0;
  LidarSim lidar(cfg, SceneConfig{});
  const ConeShape& s = cone_shape(tracks::ConeRole::Left);
  const double d[3] = {1.0, 0.0, 0.0};
  // Through the axis at 0.2 m: the frustum radius there, by hand:
  // 0.095 - (0.095 - 0.025) * (0.2 - 0.025) / (0.325 - 0.025) = 0.0541667 m.
  const double o[3] = {0.0, 0.0, 0.2};
  auto h = lidar.cast(w, o, d);
  ASSERT_TRUE(h);
  EXPECT_NEAR(body_radius(s, 0.2), 0.0541667, 1e-6);
  EXPECT_NEAR(h->range_m, 10.0 - body_radius(s, 0.2), 1e-9);
  // Off the axis by 3 cm: the chord of the circle of that radius.
  const double o2[3] = {0.0, 0.03, 0.2};
  h = lidar.cast(w, o2, d);
  ASSERT_TRUE(h);
  const double r = body_radius(s, 0.2);
  EXPECT_NEAR(h->range_m, 10.0 - std::sqrt(r * r - 0.03 * 0.03), 1e-9);
  // At 1 cm height the square base plate is hit: its face at 10 - 0.114 m.
  const double o3[3] = {0.0, 0.05, 0.01};
  h = lidar.cast(w, o3, d);
  ASSERT_TRUE(h);
  EXPECT_NEAR(h->range_m, 10.0 - 0.114, 1e-9);
  // Just past the body's silhouette: no return without divergence.
  const double o4[3] = {0.0, r + 0.005, 0.2};
  EXPECT_FALSE(lidar.cast(w, o4, d));
  // The same cone seen from an oblique downward ray: the hit lies on the body.
  const double o5[3] = {4.0, 3.0, 0.75};
  const double d5[3] = {6.0, -3.0, -0.6};
  h = lidar.cast(w, o5, d5);
  ASSERT_TRUE(h);
  const double n5 = std::sqrt(36.0 + 9.0 + 0.36);
  const double hx = 4.0 + h->range_m * 6.0 / n5 - 10.0, hy = 3.0 - h->range_m * 3.0 / n5;
  const double hz = 0.75 - h->range_m * 0.6 / n5;
  EXPECT_NEAR(std::sqrt(hx * hx + hy * hy), body_radius(s, hz), 1e-9);
}

TEST(LidarGeometry, BigConeIsTallerThanSmallCone) {
  const double o[3] = {0.0, 0.0, 0.4}, d[3] = {1.0, 0.0, 0.0};
  {
    const tracks::Track track = track_with({{10.0, 0.0, tracks::ConeRole::Right}});
    World w(track, VehicleParams{}, WorldConfig{});
    LidarSim lidar(LidarConfig{}, SceneConfig{});
    EXPECT_FALSE(lidar.cast(w, o, d));
  }
  const tracks::Track track = track_with({{10.0, 0.0, tracks::ConeRole::BigOrange}});
  World w(track, VehicleParams{}, WorldConfig{});
  LidarSim lidar(LidarConfig{}, SceneConfig{});
  auto h = lidar.cast(w, o, d);
  ASSERT_TRUE(h);
  EXPECT_NEAR(h->range_m, 10.0 - body_radius(cone_shape(tracks::ConeRole::BigOrange), 0.4), 1e-9);
}

TEST(LidarGeometry, GroundSlopeChangesTheGroundRange) {
  const tracks::Track track = track_with({});
  World w(track, VehicleParams{}, WorldConfig{});
  const double e = 5.0 * kDeg;
  const double o[3] = {0.0, 0.0, 0.75};
  const double fwd[3] = {std::cos(e), 0.0, -std::sin(e)},
               back[3] = {-std::cos(e), 0.0, -std::sin(e)};
  LidarSim flat(LidarConfig{}, SceneConfig{});
  EXPECT_NEAR(flat.cast(w, o, fwd)->range_m, 0.75 / std::sin(e), 1e-9);
  SceneConfig scene;
  scene.ground.slope_x = 0.05;  // rising ahead
  LidarSim sloped(LidarConfig{}, scene);
  // 0.75 - t sin e = 0.05 t cos e.
  EXPECT_NEAR(sloped.cast(w, o, fwd)->range_m, 0.75 / (std::sin(e) + 0.05 * std::cos(e)), 1e-9);
  EXPECT_NEAR(sloped.cast(w, o, back)->range_m, 0.75 / (std::sin(e) - 0.05 * std::cos(e)), 1e-9);

  // Undulating: the first crossing found by a fine march agrees with the cast.
  scene.ground = {0.01, 0.0, 0.04, 10.0, 0.15};
  LidarSim wavy(LidarConfig{}, scene);
  const double e2 = 3.0 * kDeg, a = 30.0 * kDeg;
  const double d[3] = {std::cos(e2) * std::cos(a), std::cos(e2) * std::sin(a), -std::sin(e2)};
  auto h = wavy.cast(w, o, d);
  ASSERT_TRUE(h);
  double t_ref = -1.0;
  for (double t = 0.0; t < 100.0; t += 1e-4)
    if (o[2] + t * d[2] < scene.ground.height(t * d[0], t * d[1])) {
      t_ref = t;
      break;
    }
  ASSERT_GT(t_ref, 0.0);
  EXPECT_NEAR(h->range_m, t_ref, 2e-4);
  EXPECT_NEAR(o[2] + h->range_m * d[2], scene.ground.height(h->range_m * d[0], h->range_m * d[1]),
              1e-6);
}

TEST(LidarGeometry, BeamDivergenceGivesEdgeHits) {
  const tracks::Track track = track_with({{10.0, 0.0, tracks::ConeRole::Left}});
  World w(track, VehicleParams{}, WorldConfig{});
  LidarConfig cfg;
  cfg.beam_divergence_rad = 0.003;  // footprint radius 15 mm at 10 m
  LidarSim lidar(cfg, SceneConfig{});
  const double r = body_radius(cone_shape(tracks::ConeRole::Left), 0.2);
  const double d[3] = {1.0, 0.0, 0.0};
  const double direct_o[3] = {0.0, 0.0, 0.2};
  const double near_o[3] = {0.0, r + 0.010, 0.2}, far_o[3] = {0.0, r + 0.020, 0.2};
  auto direct = lidar.cast(w, direct_o, d);
  auto edge = lidar.cast(w, near_o, d);
  ASSERT_TRUE(direct);
  ASSERT_TRUE(edge);
  EXPECT_NEAR(edge->range_m, 10.0, 1e-9);  // closest approach to the axis
  EXPECT_LT(edge->intensity, direct->intensity);
  EXPECT_FALSE(lidar.cast(w, far_o, d));
}

TEST(LidarScan, Vlp16LayoutRingsColumnsAndTimes) {
  const LidarConfig cfg = lidar_preset("vlp16");
  EXPECT_EQ(LidarSim(cfg, SceneConfig{}).columns(), 1800);
  EXPECT_EQ(LidarSim(lidar_preset("hdl32"), SceneConfig{}).columns(), 2250);
  EXPECT_EQ(LidarSim(lidar_preset("os64"), SceneConfig{}).columns(), 1024);
  const auto scans = run_static(cfg, enclosure(), 0.15);
  ASSERT_EQ(scans.size(), 1u);
  const auto& [t_delivered, scan] = scans[0];
  EXPECT_NEAR(t_delivered, 0.1, 1e-9);
  EXPECT_DOUBLE_EQ(scan.stamp_s, 0.0);
  EXPECT_DOUBLE_EQ(scan.duration_s, 0.1);
  EXPECT_EQ(scan.points.size(), 16u * 1800u);  // every ray hits the walls, ground or cones
  std::set<int> rings;
  std::set<float> times;
  for (const auto& p : scan.points) {
    rings.insert(p.ring);
    times.insert(p.time_offset_s);
    EXPECT_GE(p.time_offset_s, 0.0f);
    EXPECT_LT(p.time_offset_s, 0.1f);
    EXPECT_TRUE(std::isfinite(p.x_m) && std::isfinite(p.intensity));
  }
  EXPECT_EQ(rings.size(), 16u);
  EXPECT_EQ(*rings.rbegin(), 15);
  EXPECT_EQ(times.size(), 1800u);
  // Ring 0 is the lowest beam: -15 deg from 0.75 m meets the ground at 2.80 m.
  const auto& p0 = scan.points[0];
  EXPECT_EQ(p0.ring, 0);
  EXPECT_NEAR(std::sqrt(p0.x_m * p0.x_m + p0.y_m * p0.y_m + p0.z_m * p0.z_m),
              0.75 / std::sin(15.0 * kDeg), 0.1);
  EXPECT_NEAR(p0.z_m, -0.75, 0.03);
  EXPECT_LT(p0.x_m, 0.0f);  // the revolution starts looking backwards
}

// A level mount casts a column's rays against one pick of the cones near the
// column's line (from the azimuth fan); every return must be the one the
// ray-by-ray path (LidarSim::cast: its own grid walk per ray) gives for the
// same beam. Sparse cones far apart, no noise.
TEST(LidarScan, ColumnPickFindsWhatEachRayFinds) {
  std::vector<tracks::Cone> cones;
  for (int i = 0; i < 12; ++i) {
    const double a = 2.0 * std::numbers::pi * i / 12.0 + 0.1;
    cones.push_back({1.0 + 28.0 * std::cos(a), 28.0 * std::sin(a),
                     i % 3 == 0 ? tracks::ConeRole::BigOrange : tracks::ConeRole::Left});
    cones.push_back(
        {1.0 + 9.0 * std::cos(a + 0.2), 9.0 * std::sin(a + 0.2), tracks::ConeRole::Right});
  }
  cones.push_back({4.0, 0.3, tracks::ConeRole::Left});
  World w(track_with(cones), VehicleParams{}, WorldConfig{});
  LidarConfig cfg = lidar_preset("vlp16");
  cfg.range_noise_m = 0.0;
  LidarSim lidar(cfg, SceneConfig{});
  Rng rng(3);
  const autonomy::LidarScan scan = lidar.scan_now(w, rng);
  const int n = lidar.columns();
  const double o[3] = {1.0, 0.0, 0.75};  // mount on the resting car at the origin
  std::size_t expected = 0, cone_returns = 0;
  std::size_t next = 0;
  for (int k = 0; k < n; ++k) {
    const double az = std::numbers::pi - 2.0 * std::numbers::pi * k / n;
    for (int ch = 0; ch < cfg.channels; ++ch) {
      const double e = cfg.min_elevation_rad +
                       (cfg.max_elevation_rad - cfg.min_elevation_rad) * ch / (cfg.channels - 1.0);
      const double d[3] = {std::cos(e) * std::cos(az), std::cos(e) * std::sin(az), std::sin(e)};
      const auto h = lidar.cast(w, o, d);
      if (!h || h->range_m < cfg.min_range_m) continue;
      ++expected;
      ASSERT_LT(next, scan.points.size());
      const auto& p = scan.points[next++];
      ASSERT_EQ(p.ring, ch) << "column " << k;
      const double r =
          std::sqrt(double(p.x_m) * p.x_m + double(p.y_m) * p.y_m + double(p.z_m) * p.z_m);
      EXPECT_NEAR(r, h->range_m, 1e-5) << "column " << k << " ring " << ch;
      EXPECT_NEAR(p.intensity, h->intensity, 1e-3) << "column " << k << " ring " << ch;
      // The ground under a level sensor: 0.75 / sin(-e); anything nearer is a cone.
      if (e < 0.0 && h->range_m < 0.75 / std::sin(-e) - 1e-3) ++cone_returns;
    }
  }
  EXPECT_EQ(scan.points.size(), expected);
  EXPECT_GT(cone_returns, 50u);  // the cones were in the beams (98 returns)
}

// The fan is built for the sensor's position and kept while the sensor stays
// within its slack (1.5 m): a scan from a sensor that built it elsewhere is
// the scan of a new sensor, bit for bit (range noise on), near and past the
// slack, turned and not.
TEST(LidarScan, FanKeptOrRebuiltGivesTheScanOfANewSensor) {
  std::vector<tracks::Cone> cones;
  for (int i = 0; i < 40; ++i) {
    const double a = 2.0 * std::numbers::pi * i / 40.0;
    const double r = 4.0 + 0.9 * (i % 9);
    cones.push_back({r * std::cos(a), r * std::sin(a),
                     i % 5 == 0 ? tracks::ConeRole::BigOrange : tracks::ConeRole::Right});
  }
  const LidarConfig cfg = lidar_preset("vlp16");
  LidarSim kept(cfg, SceneConfig{});
  auto world_at = [&](double x, double y, double yaw) {
    tracks::Track t = track_with(cones);
    t.start = {x, y, yaw};
    return World(t, VehicleParams{}, WorldConfig{});
  };
  {
    Rng rng(5);
    (void)kept.scan_now(world_at(0.0, 0.0, 0.0), rng);  // builds the fan here
  }
  for (const auto& [x, y, yaw] : std::vector<std::array<double, 3>>{
           {0.9, 0.9, 0.0},      // the sensor 1.27 m from where the fan was built: kept
           {-0.4, 0.0, 0.5},     // 0.71 m: kept
           {1.2, -0.6, -0.2},    // 1.42 m: kept
           {3.0, 0.0, 3.1},      // 1.0 m, turned round: kept
           {6.0, 2.0, 1.0},      // 6.2 m: rebuilt
           {6.5, 2.8, -1.0}}) {  // 1.0 m from there: kept
    const World w = world_at(x, y, yaw);
    LidarSim fresh(cfg, SceneConfig{});
    Rng ra(11), rb(11);
    const autonomy::LidarScan a = kept.scan_now(w, ra), b = fresh.scan_now(w, rb);
    ASSERT_EQ(a.points.size(), b.points.size()) << x << ", " << y;
    std::size_t cone_returns = 0;
    for (std::size_t i = 0; i < a.points.size(); ++i) {
      ASSERT_EQ(a.points[i].x_m, b.points[i].x_m) << i;
      ASSERT_EQ(a.points[i].y_m, b.points[i].y_m) << i;
      ASSERT_EQ(a.points[i].z_m, b.points[i].z_m) << i;
      ASSERT_EQ(a.points[i].intensity, b.points[i].intensity) << i;
      // The ground under the level sensor is 0.75 m down: higher returns are cones.
      cone_returns += a.points[i].z_m > -0.70f;
    }
    EXPECT_GT(cone_returns, 100u) << x << ", " << y;
  }
}

TEST(LidarScan, StripeBandReturnsOtherIntensity) {
  // Small cones at 3..8 m in a fan; the sensor is 1 m ahead of the CoG, 0.75 m up.
  std::vector<tracks::Cone> cones;
  for (int i = 0; i <= 10; ++i) {
    const double dist = 3.0 + 0.5 * i, a = (-50.0 + 10.0 * i) * kDeg;
    cones.push_back({1.0 + dist * std::cos(a), dist * std::sin(a), tracks::ConeRole::Right});
  }
  const tracks::Track track = track_with(cones);
  World w(track, VehicleParams{}, WorldConfig{});
  LidarConfig cfg = lidar_preset("vlp16");
  cfg.range_noise_m = 0.0;
  cfg.beam_divergence_rad = 0.0;
  SceneConfig scene;
  LidarSim lidar(cfg, scene);
  Rng rng(3);
  const auto scan = lidar.scan_now(w, rng);
  const ConeShape& s = cone_shape(tracks::ConeRole::Right);
  double sum_in = 0.0, sum_out = 0.0;
  int n_in = 0, n_out = 0;
  for (const auto& p : scan.points) {
    const double x = p.x_m + 1.0, y = p.y_m, z = p.z_m + 0.75;
    for (const auto& c : cones) {
      if (std::hypot(x - c.x_m, y - c.y_m) > 0.12 || z < s.base_height_m + 0.01) continue;
      const double f = (z - s.base_height_m) / (s.height_m - s.base_height_m);
      if (f > 0.41 && f < 0.59) {
        sum_in += p.intensity;
        ++n_in;
      } else if (f < 0.39 || f > 0.61) {
        sum_out += p.intensity;
        ++n_out;
      }
    }
  }
  ASSERT_GT(n_in, 5);
  ASSERT_GT(n_out, 5);
  const double ratio = (sum_in / n_in) / (sum_out / n_out);
  // Reflectivity 0.9 against 0.6; incidence and range vary a little between the sets.
  EXPECT_GT(ratio, 1.3);
  EXPECT_LT(ratio, 1.7);
}

TEST(LidarScan, MotionDistortionSkewsARearWall) {
  const tracks::Track track = track_with({});
  World w(track, VehicleParams{}, WorldConfig{});
  SceneConfig scene;
  scene.boxes = {{-10.5, 0.0, 0.0, 1.0, 40.0, 3.0, 0.5}};  // a wall behind the start
  LidarConfig cfg = lidar_preset("vlp16");
  cfg.range_noise_m = 0.0;
  LidarConfig still = cfg;
  still.motion_distortion = false;
  LidarSim moving(cfg, scene), frozen_pose(still, scene);
  Rng rng_a(1), rng_b(1);
  std::map<std::uint64_t, double> x_at;  // step -> car x
  autonomy::ControlCommand go;
  go.throttle = 1.0;
  w.command(go);
  bool fast = false;
  double t_fast = 0.0;
  std::optional<autonomy::LidarScan> sa, sb;
  for (int i = 0; i < 20000 && !sa; ++i) {
    w.step();
    x_at[w.steps()] = w.vehicle().x_m;
    if (!fast && w.vehicle().vx_mps >= 10.0) {
      fast = true;
      t_fast = w.time_s();
      w.command(autonomy::ControlCommand{});  // coast
    }
    auto a = moving.step(w, rng_a);
    auto b = frozen_pose.step(w, rng_b);
    ASSERT_EQ(a.has_value(), b.has_value());
    // The first revolution that starts once the car is at speed.
    if (fast && a && a->stamp_s >= t_fast) {
      sa = std::move(a);
      sb = std::move(b);
    }
  }
  ASSERT_TRUE(sa && sb);
  ASSERT_TRUE(fast);
  const double col_dt = 0.1 / 1800.0;
  const double t0 = sa->stamp_s, t1 = t0 + 1799 * col_dt;
  auto x_of = [&](double t) {  // car x at time t, interpolated between steps
    const auto lo = static_cast<std::uint64_t>(std::floor(t / 0.001 + 1e-9));
    const double a = t / 0.001 - static_cast<double>(lo);
    return x_at.at(lo) + a * (x_at.at(lo + 1) - x_at.at(lo));
  };
  const double travel = x_of(t1) - x_of(t0);
  EXPECT_NEAR(travel, 1.0, 0.1);  // ~10 m/s for one revolution

  // First and last column of each ring that sees the wall straight back
  // (beyond 15 m: the lower rings meet the ground nearer).
  auto wall_x = [&](const autonomy::LidarScan& s, bool first, int ring) {
    const float tsel = first ? 0.0f : static_cast<float>(1799 * col_dt);
    for (const auto& p : s.points)
      if (p.ring == ring && p.time_offset_s == tsel && p.x_m < -15.0f) return double(p.x_m);
    return std::numeric_limits<double>::quiet_NaN();
  };
  int rings = 0;
  for (int ring = 0; ring < 16; ++ring) {
    const double a0 = wall_x(*sa, true, ring), a1 = wall_x(*sa, false, ring);
    const double b0 = wall_x(*sb, true, ring), b1 = wall_x(*sb, false, ring);
    if (std::isnan(a0) || std::isnan(a1) || std::isnan(b0) || std::isnan(b1)) continue;
    ++rings;
    // The wall is a plane x = const: with distortion the last column is one
    // revolution's travel farther; without, both columns see it alike.
    EXPECT_NEAR(a1 - a0, -travel, 0.01) << "ring " << ring;
    std::printf("ring %d: wall skew %.4f m (distorted), %.4f m (start pose); travel %.4f m\n", ring,
                a1 - a0, b1 - b0, travel);
    EXPECT_NEAR(b1 - b0, 0.0, 0.002) << "ring " << ring;
    EXPECT_NEAR(a0, b0, 0.002);
  }
  EXPECT_GE(rings, 2);
}

TEST(LidarFaults, OffDropsScansInTheWindow) {
  LidarConfig cfg = lidar_preset("vlp16");
  cfg.faults.windows = {{FaultKind::Off, 0.25, 0.55}};
  const auto scans = run_static(cfg, SceneConfig{}, 0.85);
  std::vector<double> stamps;
  for (const auto& [t, s] : scans) {
    EXPECT_FALSE(t >= 0.25 && t < 0.55) << "delivered at " << t;
    stamps.push_back(s.stamp_s);
  }
  ASSERT_EQ(stamps.size(), 5u);
  EXPECT_NEAR(stamps[1], 0.1, 1e-9);
  EXPECT_NEAR(stamps[2], 0.5, 1e-9);  // completes at 0.6, after the window
}

TEST(LidarFaults, FrozenRepeatsTheLastCloud) {
  LidarConfig cfg = lidar_preset("vlp16");
  cfg.faults.windows = {{FaultKind::Frozen, 0.25}};
  const auto scans = run_static(cfg, SceneConfig{}, 0.6);
  ASSERT_EQ(scans.size(), 6u);
  EXPECT_FALSE(same_points(scans[0].second, scans[1].second));  // noise: scans differ
  for (std::size_t i = 2; i < scans.size(); ++i) {
    EXPECT_TRUE(same_points(scans[i].second, scans[1].second)) << i;
    EXPECT_NEAR(scans[i].second.stamp_s, 0.1 * static_cast<double>(i), 1e-9);  // new stamps
  }
}

TEST(LidarFaults, BadValuesGiveNaN) {
  LidarConfig cfg = lidar_preset("vlp16");
  cfg.faults.windows = {{FaultKind::BadValues, 0.25, 0.45}};
  const auto scans = run_static(cfg, SceneConfig{}, 0.6);
  ASSERT_EQ(scans.size(), 6u);
  for (const auto& [t, s] : scans) {
    ASSERT_FALSE(s.points.empty());
    const bool bad = t >= 0.25 && t < 0.45;
    for (const auto& p : s.points) ASSERT_EQ(std::isnan(p.x_m), bad) << t;
  }
}

TEST(LidarFaults, DelayedShiftsTheDelivery) {
  LidarConfig cfg = lidar_preset("vlp16");
  const auto plain = run_static(cfg, SceneConfig{}, 0.5);
  cfg.faults.windows = {{FaultKind::Delayed, 0.0}};
  cfg.faults.windows[0].delay_s = 0.05;
  const auto late = run_static(cfg, SceneConfig{}, 0.5);
  ASSERT_EQ(plain.size(), 5u);
  ASSERT_EQ(late.size(), 4u);  // the last one is still in flight
  for (std::size_t i = 0; i < late.size(); ++i) {
    EXPECT_NEAR(late[i].first - plain[i].first, 0.05, 1e-9);
    EXPECT_DOUBLE_EQ(late[i].second.stamp_s, plain[i].second.stamp_s);
    EXPECT_TRUE(same_points(late[i].second, plain[i].second));
  }
}

TEST(LidarFaults, RateReducedKeepsEveryNth) {
  LidarConfig cfg = lidar_preset("vlp16");
  cfg.faults.windows = {{FaultKind::RateReduced, 0.0}};
  cfg.faults.windows[0].factor = 3.0;
  const auto scans = run_static(cfg, SceneConfig{}, 0.75);
  ASSERT_EQ(scans.size(), 3u);
  for (std::size_t i = 0; i < scans.size(); ++i)
    EXPECT_NEAR(scans[i].second.stamp_s, 0.3 * static_cast<double>(i), 1e-9);
}

TEST(LidarConfigCheck, PresetsAndBadInput) {
  EXPECT_THROW(lidar_preset("vlp17"), std::invalid_argument);
  LidarConfig c;
  c.channels = 0;
  EXPECT_THROW(LidarSim(c, SceneConfig{}), std::invalid_argument);
  c = LidarConfig{};
  c.elevations_rad = {0.1, 0.0};
  c.channels = 2;
  EXPECT_THROW(LidarSim(c, SceneConfig{}), std::invalid_argument);
  c = LidarConfig{};
  c.faults.windows = {{FaultKind::Jump, 0.0}};
  EXPECT_THROW(LidarSim(c, SceneConfig{}), std::invalid_argument);
  const LidarConfig h = lidar_preset("hdl32");
  EXPECT_EQ(h.channels, 32);
  EXPECT_NEAR(h.min_elevation_rad, -30.67 * kDeg, 1e-12);
}

TEST(LidarScan, SameSeedSamePoints) {
  LidarConfig cfg = lidar_preset("vlp16");
  cfg.dropout_probability = 0.05;
  const auto a = run_static(cfg, SceneConfig{}, 0.3, 7);
  const auto b = run_static(cfg, SceneConfig{}, 0.3, 7);
  const auto c = run_static(cfg, SceneConfig{}, 0.3, 8);
  ASSERT_EQ(a.size(), 3u);
  ASSERT_EQ(b.size(), 3u);
  ASSERT_EQ(c.size(), 3u);
  for (std::size_t i = 0; i < a.size(); ++i) {
    EXPECT_TRUE(same_points(a[i].second, b[i].second));
    EXPECT_FALSE(same_points(a[i].second, c[i].second));
  }
}

// restart() (kept tables and cone grid) gives the scans a new LidarSim
// gives from the same step and generator state, on a moving, turning car.
TEST(LidarScan, RestartGivesTheScansOfANewSensor) {
  const tracks::Track track = track_with({{8.0, 2.0, tracks::ConeRole::Left},
                                          {8.0, -2.0, tracks::ConeRole::Right},
                                          {12.0, 0.0, tracks::ConeRole::BigOrange},
                                          {5.0, 1.5, tracks::ConeRole::Left}});
  World w(track, VehicleParams{}, WorldConfig{});
  autonomy::ControlCommand cmd;
  cmd.throttle = 0.5;
  cmd.steer_rad = 0.1;
  w.command(cmd);
  LidarConfig cfg = lidar_preset("vlp16");
  cfg.dropout_probability = 0.05;
  LidarSim reused(cfg, SceneConfig{});
  Rng rng_a(3);
  const int steps_before = static_cast<int>(std::lround(0.23 / w.config().dt_s));
  int before = 0;
  for (int i = 0; i < steps_before; ++i) {
    w.step();
    before += reused.step(w, rng_a).has_value() ? 1 : 0;
  }
  ASSERT_EQ(before, 2);  // and a third revolution half fired
  reused.restart();
  LidarSim fresh(cfg, SceneConfig{});
  Rng rng_b = rng_a;
  int compared = 0;
  const int steps_after = static_cast<int>(std::lround(0.35 / w.config().dt_s));
  for (int i = 0; i < steps_after; ++i) {
    w.step();
    const auto a = reused.step(w, rng_a);
    const auto b = fresh.step(w, rng_b);
    ASSERT_EQ(a.has_value(), b.has_value()) << "step " << i;
    if (!a) continue;
    EXPECT_EQ(a->stamp_s, b->stamp_s);
    EXPECT_GT(a->points.size(), 10000u);
    EXPECT_TRUE(same_points(*a, *b)) << "step " << i;
    ++compared;
  }
  EXPECT_GE(compared, 2);
  EXPECT_EQ(rng_a.next_u64(), rng_b.next_u64());  // the same number of draws
}

TEST(LidarScan, DropoutFraction) {
  LidarConfig cfg = lidar_preset("vlp16");
  cfg.dropout_probability = 0.25;
  const auto scans = run_static(cfg, enclosure(), 0.15);
  ASSERT_EQ(scans.size(), 1u);
  const double n = 28800.0, expected = 0.75 * n, sd = std::sqrt(n * 0.25 * 0.75);
  EXPECT_NEAR(static_cast<double>(scans[0].second.points.size()), expected, 4.0 * sd);
}

// Range residuals on a flat wall 12 m ahead, against the noise-free cast of
// the same beam.
std::vector<double> wall_residuals(const LidarConfig& cfg, bool through_step) {
  const tracks::Track track = track_with({});
  World w(track, VehicleParams{}, WorldConfig{});
  SceneConfig scene;
  scene.boxes = {{12.5, 0.0, 0.0, 1.0, 30.0, 4.0, 0.5}};
  LidarSim lidar(cfg, scene);
  Rng rng(11);
  autonomy::LidarScan scan;
  if (through_step) {
    for (int i = 0; i < 100; ++i) {
      w.step();
      if (auto s = lidar.step(w, rng)) scan = std::move(*s);
    }
  } else {
    scan = lidar.scan_now(w, rng);
  }
  const double o[3] = {1.0, 0.0, 0.75};  // mount on the resting car
  std::vector<double> res;
  for (const auto& p : scan.points) {
    if (p.x_m < 5.0f) continue;
    const double r =
        std::sqrt(double(p.x_m) * p.x_m + double(p.y_m) * p.y_m + double(p.z_m) * p.z_m);
    const double d[3] = {p.x_m / r, p.y_m / r, p.z_m / r};
    const auto h = lidar.cast(w, o, d);
    if (!h || h->range_m < 11.5) continue;  // the wall, not the ground
    res.push_back(r - h->range_m);
  }
  return res;
}

void expect_noise(const std::vector<double>& res, double sigma) {
  ASSERT_GT(res.size(), 500u);
  const double n = static_cast<double>(res.size());
  double mean = 0.0, var = 0.0;
  for (double r : res) mean += r;
  mean /= n;
  for (double r : res) var += (r - mean) * (r - mean);
  const double sd = std::sqrt(var / (n - 1.0));
  EXPECT_NEAR(mean, 0.0, 4.0 * sigma / std::sqrt(n));
  EXPECT_NEAR(sd, sigma, 4.0 * sigma / std::sqrt(2.0 * n));
}

TEST(LidarScan, RangeNoiseStatistics) {
  LidarConfig cfg = lidar_preset("vlp16");
  cfg.range_noise_m = 0.02;
  cfg.beam_divergence_rad = 0.0;
  expect_noise(wall_residuals(cfg, false), 0.02);
  cfg.faults.windows = {{FaultKind::NoiseScaled, 0.0}};
  cfg.faults.windows[0].factor = 3.0;
  expect_noise(wall_residuals(cfg, true), 0.06);
}

}  // namespace
}  // namespace shark::sim
