// LiDAR cone detector on synthetic point clouds made here: ground removal
// precision/recall on sloped and undulating ground, cone position, envelope
// rejection of boxes and walls, NaN handling.
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <limits>
#include <numbers>
#include <vector>

#include "autonomy/motion.h"
#include "autonomy/perception/lidar/lidar_cone_detector.h"

namespace shark::autonomy {
namespace {

constexpr double kPi = std::numbers::pi;
using Ground = std::function<double(double, double)>;  // body-frame ground height z(x, y)

// A scan built in the body frame (mount at (1, 0, 0.75), level), with a
// truth flag per point (1 = ground).
struct Synthetic {
  LidarScan scan;
  std::vector<std::uint8_t> truth;
  void add(double bx, double by, double bz, bool ground) {
    LidarPoint p;
    p.x_m = static_cast<float>(bx - 1.0);
    p.y_m = static_cast<float>(by);
    p.z_m = static_cast<float>(bz - 0.75);
    scan.points.push_back(p);
    truth.push_back(ground ? 1 : 0);
  }
};

// Ground points on a polar grid around the sensor (every 0.25 m, 0.5 deg) out to 30 m.
void add_ground(Synthetic& s, const Ground& g) {
  for (double r = 2.0; r < 30.0; r += 0.25)
    for (double a = -kPi; a < kPi; a += 0.5 * kPi / 180.0) {
      const double x = 1.0 + r * std::cos(a), y = r * std::sin(a);
      s.add(x, y, g(x, y), true);
    }
}

// The near half of a small cone (frustum radius 0.095 -> 0.025 m over 0.325 m)
// standing on the ground at (cx, cy): points from 8 cm up, as a LiDAR sees it.
void add_cone(Synthetic& s, double cx, double cy, const Ground& g) {
  const double base = g(cx, cy);
  const double facing = std::atan2(-(cy - 0.0), -(cx - 1.0));  // towards the sensor
  for (double z = 0.08; z <= 0.31; z += 0.04) {
    const double rad = 0.095 - 0.07 * z / 0.325;
    for (double a = -1.2; a <= 1.2; a += 0.2)
      s.add(cx + rad * std::cos(facing + a), cy + rad * std::sin(facing + a), base + z, false);
  }
}

struct Score {
  double precision, recall;
};
Score score(const std::vector<std::uint8_t>& mask, const std::vector<std::uint8_t>& truth) {
  double tp = 0, fp = 0, fn = 0;
  for (std::size_t i = 0; i < mask.size(); ++i) {
    if (mask[i] && truth[i]) ++tp;
    if (mask[i] && !truth[i]) ++fp;
    if (!mask[i] && truth[i]) ++fn;
  }
  return {tp / (tp + fp), tp / (tp + fn)};
}

const std::vector<std::pair<double, double>> kCones = {
    {6.0, 1.5}, {6.0, -1.5}, {11.0, 2.0}, {11.0, -2.0}, {16.0, 0.5}, {-4.0, 3.0}, {3.0, -7.0}};

void check_ground(const Ground& g) {
  Synthetic s;
  add_ground(s, g);
  for (auto [x, y] : kCones) add_cone(s, x, y, g);
  LidarConeDetector det{LidarConeDetectorConfig{}};
  const auto mask = det.ground_mask(s.scan);
  ASSERT_EQ(mask.size(), s.scan.points.size());
  const Score sc = score(mask, s.truth);
  EXPECT_GE(sc.precision, 0.99);
  EXPECT_GE(sc.recall, 0.99);
  // No cone point above 10 cm is taken for ground.
  for (std::size_t i = 0; i < mask.size(); ++i)
    if (!s.truth[i] && mask[i]) {
      const double bx = s.scan.points[i].x_m + 1.0, by = s.scan.points[i].y_m;
      EXPECT_LT(s.scan.points[i].z_m + 0.75 - g(bx, by), 0.1) << bx << " " << by;
    }
  // Every cone found, within 5 cm.
  const ConeObservations obs = det.detect(s.scan);
  EXPECT_EQ(obs.cones.size(), kCones.size());
  for (auto [x, y] : kCones) {
    double best = 1e9;
    for (const auto& c : obs.cones) best = std::min(best, std::hypot(c.x_m - x, c.y_m - y));
    EXPECT_LT(best, 0.05) << "cone at " << x << ", " << y;
  }
}

TEST(GroundRemoval, SlopedPlaneFivePercent) {
  check_ground([](double x, double) { return 0.05 * (x - 0.0); });
  check_ground([](double x, double y) { return -0.04 * x + 0.03 * y; });
}

TEST(GroundRemoval, UndulatingSurface) {
  // The sim's GroundConfig form: amplitude 5 cm, wavelength 25 m, plus a 2 % slope.
  check_ground([](double x, double y) {
    const double k = 2.0 * kPi / 25.0;
    return 0.02 * x + 0.05 * std::sin(k * (x + 3.0)) * std::cos(k * y) -
           0.05 * std::sin(k * 3.0);  // 0 under the CoG, as the sim's body frame
  });
}

// Sparse rings (VLP-16 at 0.75 m: ground hits at 2.8, 3.3, ... 8.6, 14.3 m):
// a cone standing in a bin without ground points must not become a line.
TEST(GroundRemoval, ConeInBinWithoutGroundIsNotGround) {
  const Ground flat = [](double, double) { return 0.0; };
  Synthetic s;
  for (int ring = 0; ring < 7; ++ring) {  // -15 .. -3 deg (-1 deg lands at 43 m)
    const double e = (-15.0 + 2.0 * ring) * kPi / 180.0;
    const double r = 0.75 / std::tan(-e);
    for (double a = -kPi; a < kPi; a += 0.2 * kPi / 180.0)
      s.add(1.0 + r * std::cos(a), r * std::sin(a), 0.0, true);
  }
  add_cone(s, 11.0, 0.0, flat);
  add_cone(s, 6.0, 3.0, flat);
  LidarConeDetector det{LidarConeDetectorConfig{}};
  const auto mask = det.ground_mask(s.scan);
  const Score sc = score(mask, s.truth);
  EXPECT_GE(sc.recall, 0.99);
  EXPECT_DOUBLE_EQ(sc.precision, 1.0);
  const ConeObservations obs = det.detect(s.scan);
  ASSERT_EQ(obs.cones.size(), 2u);
}

// The scene of the two tests below, built from the deskewed scan of test
// field seed 16 at 7.9 s: VLP-16 rings on flat ground, and in sector 110
// (40..42 deg) the lowest points of its bins in that scan, a far cone seen
// by one ring 7.3 cm up at 13.24 m and, with near_cone, a cone whose foot
// (4.3 cm up) is the lowest point of the -9 deg ring's bin at 4.78 m.
struct NextRingScene {
  Synthetic s;
  std::vector<std::size_t> far;  // the -3 deg ring's points in the sector
  std::vector<std::pair<double, double>> cones;
};
NextRingScene next_ring_scene(bool near_cone) {
  const Ground flat = [](double, double) { return 0.0; };
  const double deg = kPi / 180.0, lo = 40.0 * deg, hi = 42.0 * deg, az = 41.0 * deg;
  // Range, height above the ground (the scan's noise).
  const std::vector<std::pair<double, double>> rings = {{3.140, -0.0054}, {3.588, -0.0059},
                                                        {4.202, -0.0032}, {6.446, -0.0010},
                                                        {8.918, -0.0013}, {14.670, -0.0012}};
  NextRingScene sc;
  Synthetic& s = sc.s;
  for (int ring = 0; ring < 7; ++ring) {
    const double e = (-15.0 + 2.0 * ring) * deg;
    const double r = 0.75 / std::tan(-e);
    for (double a = -kPi; a < kPi; a += 0.2 * deg)
      if (a < lo - 0.05 * deg || a > hi + 0.05 * deg)
        s.add(1.0 + r * std::cos(a), r * std::sin(a), 0.0, true);
  }
  auto sector_ring = [&](double r, double z, bool far) {
    for (double a = lo + 0.1 * deg; a < hi - 0.05 * deg; a += 0.2 * deg) {
      if (far) sc.far.push_back(s.truth.size());
      s.add(1.0 + r * std::cos(a), r * std::sin(a), z, true);
    }
  };
  for (const auto& [r, z] : rings) sector_ring(r, z, r > 14.0);
  const auto at = [&](double r) { return std::pair{1.0 + r * std::cos(az), r * std::sin(az)}; };
  if (near_cone) {
    const auto [nx, ny] = at(4.779 + 0.09);
    for (double a = -1.0; a <= 1.0; a += 0.25)
      s.add(nx - 0.09 * std::cos(az + a), ny - 0.09 * std::sin(az + a), 0.0433, false);
    add_cone(s, nx, ny, flat);
    sc.cones.push_back({nx, ny});
  } else {
    sector_ring(4.735, -0.0020, false);
  }
  const auto [fx, fy] = at(13.240 + 0.08);
  for (double a = -0.6; a <= 0.6; a += 0.3)
    s.add(fx - 0.08 * std::cos(az + a), fy - 0.08 * std::sin(az + a), 0.0733, false);
  sc.cones.push_back({fx, fy});
  return sc;
}

void check_next_ring_scene(const NextRingScene& sc) {
  ASSERT_GT(sc.far.size(), 5u);
  LidarConeDetector det{LidarConeDetectorConfig{}};
  const auto mask = det.ground_mask(sc.s.scan);
  int far_ground = 0;
  for (std::size_t i : sc.far) far_ground += mask[i];
  EXPECT_EQ(far_ground, static_cast<int>(sc.far.size())) << "the -3 deg ring's ground";
  const ConeObservations obs = det.detect(sc.s.scan);
  EXPECT_EQ(obs.cones.size(), sc.cones.size());
  for (const auto& [x, y] : sc.cones) {
    double best = 1e9;
    for (const auto& o : obs.cones) best = std::min(best, std::hypot(o.x_m - x, o.y_m - y));
    EXPECT_LT(best, 0.2) << "cone at (" << x << ", " << y << ")";
  }
}

// The near cone's foot starts a ground line with the next two rings, tilted
// by -0.01; continued over the 5.7 m to the -3 deg ring that line put the
// ground 6.5 cm low, and the sector's piece of the ring was clustered into
// a cone 14.7 m away. The ring's one bin on the ground now marks the ground.
TEST(GroundRemoval, TheNextRingInOneBinIsGround) { check_next_ring_scene(next_ring_scene(true)); }

// Without the tilt, the far cone's one ring (7.3 cm up) and the next ring's
// ground made a two-bin line sloping 0.056 down, and the cone was ground.
TEST(GroundRemoval, AFarConeAndTheNextRingAreNotOneLine) {
  check_next_ring_scene(next_ring_scene(false));
}

TEST(Clustering, ConePositionAndCovariance) {
  const Ground flat = [](double, double) { return 0.0; };
  Synthetic s;
  add_ground(s, flat);
  add_cone(s, 8.0, -3.0, flat);
  LidarConeDetector det{LidarConeDetectorConfig{}};
  LidarDetectionDebug dbg;
  s.scan.stamp_s = 4.2;
  const ConeObservations obs = det.detect(s.scan, &dbg);
  EXPECT_DOUBLE_EQ(obs.stamp_s, 4.2);
  ASSERT_EQ(obs.cones.size(), 1u);
  const ConeObservation& c = obs.cones[0];
  EXPECT_NEAR(c.x_m, 8.0, 0.05);
  EXPECT_NEAR(c.y_m, -3.0, 0.05);
  EXPECT_EQ(c.color, ObservedColor::Unknown);
  EXPECT_GT(c.confidence, 0.9);
  const double sd = 0.03 + 0.004 * std::hypot(c.x_m, c.y_m);
  EXPECT_NEAR(c.var_x_m2, sd * sd, 1e-9);
  EXPECT_NEAR(c.var_y_m2, sd * sd, 1e-9);
  EXPECT_EQ(dbg.input_points, s.scan.points.size());
  EXPECT_EQ(dbg.is_ground.size(), s.scan.points.size());
  std::size_t g = 0;
  for (auto f : dbg.is_ground) g += f;
  EXPECT_EQ(g, dbg.ground_points);
}

// A box 1 m wide, 0.3 m high and a wall 0.3 m wide, 1.2 m high: not cones.
TEST(Clustering, RejectsWideAndTallObjects) {
  const Ground flat = [](double, double) { return 0.0; };
  Synthetic s;
  add_ground(s, flat);
  for (double y = -0.5; y <= 0.5; y += 0.03)
    for (double z = 0.08; z <= 0.3; z += 0.04) s.add(7.0, 2.0 + y, z, false);
  for (double y = -0.15; y <= 0.15; y += 0.03)
    for (double z = 0.08; z <= 1.2; z += 0.04) s.add(9.0, -3.0 + y, z, false);
  add_cone(s, 5.0, 0.0, flat);
  LidarConeDetector det{LidarConeDetectorConfig{}};
  const ConeObservations obs = det.detect(s.scan);
  ASSERT_EQ(obs.cones.size(), 1u);
  EXPECT_NEAR(obs.cones[0].x_m, 5.0, 0.05);
}

TEST(Detector, IgnoresNaNAndInfPoints) {
  const Ground flat = [](double, double) { return 0.0; };
  Synthetic s;
  add_ground(s, flat);
  add_cone(s, 6.0, 1.0, flat);
  LidarConeDetector det{LidarConeDetectorConfig{}};
  const auto clean = det.detect(s.scan);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const float inf = std::numeric_limits<float>::infinity();
  for (int i = 0; i < 50; ++i) {
    LidarPoint p;
    p.x_m = i % 2 ? nan : 3.0f;
    p.y_m = i % 3 ? 0.1f : inf;
    p.z_m = i % 5 ? -0.2f : nan;
    if (i % 2 == 0 && i % 3 != 0 && i % 5 != 0) p.z_m = nan;
    s.scan.points.push_back(p);
  }
  LidarDetectionDebug dbg;
  const auto dirty = det.detect(s.scan, &dbg);
  ASSERT_EQ(dirty.cones.size(), clean.cones.size());
  ASSERT_EQ(dirty.cones.size(), 1u);
  EXPECT_DOUBLE_EQ(dirty.cones[0].x_m, clean.cones[0].x_m);
  EXPECT_DOUBLE_EQ(dirty.cones[0].y_m, clean.cones[0].y_m);
  const auto mask = det.ground_mask(s.scan);
  for (std::size_t i = s.scan.points.size() - 50; i < mask.size(); ++i) EXPECT_EQ(mask[i], 0);
}

TEST(Detector, MountRotationAndBadConfig) {
  // A sensor pitched 10 deg down: the same world points, given in its frame.
  LidarConeDetectorConfig cfg;
  cfg.mount.pitch_rad = 10.0 * kPi / 180.0;
  const Ground flat = [](double, double) { return 0.0; };
  Synthetic s;
  add_ground(s, flat);
  add_cone(s, 7.0, -1.0, flat);
  const double c = std::cos(cfg.mount.pitch_rad), sn = std::sin(cfg.mount.pitch_rad);
  for (LidarPoint& p : s.scan.points) {  // sensor = R^T * levelled, R = Ry(pitch)
    const double x = p.x_m, z = p.z_m;
    p.x_m = static_cast<float>(c * x - sn * z);
    p.z_m = static_cast<float>(sn * x + c * z);
  }
  LidarConeDetector det{cfg};
  const auto obs = det.detect(s.scan);
  ASSERT_EQ(obs.cones.size(), 1u);
  EXPECT_NEAR(obs.cones[0].x_m, 7.0, 0.05);
  EXPECT_NEAR(obs.cones[0].y_m, -1.0, 0.05);

  LidarConeDetectorConfig bad;
  bad.ground.sectors = 0;
  EXPECT_THROW(LidarConeDetector{bad}, std::invalid_argument);
  bad = {};
  bad.cluster.tolerance_m = -1.0;
  EXPECT_THROW(LidarConeDetector{bad}, std::invalid_argument);
  bad = {};
  bad.ground.max_new_line_slope_change = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(LidarConeDetector{bad}, std::invalid_argument);
}

}  // namespace
// Motion distortion: the car drives at 10 m/s and the cone's azimuth fires
// 0.05 s into the scan, so in the sensor frame of that moment the cone is
// 0.5 m nearer than at the scan's stamp. With the velocity the detector puts
// it back where it was at the stamp; without, it stays 0.5 m off.
TEST(Detector, DeskewWithTheBodyVelocity) {
  const Ground flat = [](double, double) { return 0.0; };
  Synthetic s;
  add_ground(s, flat);
  add_cone(s, 7.5, -3.0, flat);  // where it is 0.05 s into the scan (true stamp position: 8.0)
  for (auto& p : s.scan.points) p.time_offset_s = 0.05f;
  LidarConeDetector det{LidarConeDetectorConfig{}};
  const ConeObservations raw = det.detect(s.scan);
  ASSERT_EQ(raw.cones.size(), 1u);
  EXPECT_NEAR(raw.cones[0].x_m, 7.5, 0.05);
  const ConeObservations fixed = det.detect(s.scan, Eigen::Vector3d(10.0, 0.0, 0.0));
  ASSERT_EQ(fixed.cones.size(), 1u);
  EXPECT_NEAR(fixed.cones[0].x_m, 8.0, 0.05);
  EXPECT_NEAR(fixed.cones[0].y_m, -3.0, 0.05);
  // A turn as well: yaw rate 0.5 rad/s moves the cone by the rotation too.
  const ConeObservations turning = det.detect(s.scan, Eigen::Vector3d(10.0, 0.0, 0.5));
  ASSERT_EQ(turning.cones.size(), 1u);
  const Eigen::Vector3d m = integrate_body_motion(10.0, 0.0, 0.5, 0.05);
  const double c = std::cos(m.z()), sn = std::sin(m.z());
  EXPECT_NEAR(turning.cones[0].x_m, c * 7.5 + sn * 3.0 + m.x(), 0.05);
  EXPECT_NEAR(turning.cones[0].y_m, sn * 7.5 - c * 3.0 + m.y(), 0.05);
}

}  // namespace shark::autonomy
