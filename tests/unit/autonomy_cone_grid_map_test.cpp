// The cone grid map (paper §II-D, eq. 12-17): the log-odds arithmetic,
// accumulation of noisy detections into cones, colour fusion, ghosts fading
// under negative evidence, cells out of view left alone, memory bounded as
// laps repeat, and the raster.
#include "autonomy/mapping/cone_grid_map.h"

#include <gtest/gtest.h>

#include <cmath>

#include "common/rng.h"

using namespace shark::autonomy;

namespace {

ConeObservation det(double x, double y, ObservedColor c = ObservedColor::Unknown, double pl = 0.0,
                    double pr = 0.0, double var = 0.0) {
  ConeObservation o;
  o.x_m = x;
  o.y_m = y;
  o.color = c;
  o.p_left = pl;
  o.p_right = pr;
  o.var_x_m2 = o.var_y_m2 = var;
  return o;
}

MapView everywhere() {
  MapView v;
  v.min_range_m = 0.0;
  v.max_range_m = 1e6;
  return v;
}

MapView nowhere() {
  MapView v;
  v.max_range_m = 0.0;
  return v;
}

}  // namespace

TEST(ConeGridMap, LogOddsAddUpPerEq17AndClamp) {
  ConeMapConfig cfg;
  ConeGridMap map(cfg);
  // At a cell centre with the smallest footprint, the centre cell gets lomeas exactly.
  const double x = 3.05, y = -1.95;
  map.integrate({det(x, y)}, nowhere());
  EXPECT_NEAR(map.log_odds(x, y), cfg.hit_log_odds, 1e-6);
  map.integrate({det(x, y)}, nowhere());
  EXPECT_NEAR(map.log_odds(x, y), 2.0 * cfg.hit_log_odds, 1e-6);
  // The neighbour one cell away gets the Gaussian share exp(-0.1^2 / (2 0.06^2)).
  const double g = std::exp(-0.5 * 0.01 / (cfg.footprint_sigma_min_m * cfg.footprint_sigma_min_m));
  EXPECT_NEAR(map.log_odds(x + 0.1, y), 2.0 * cfg.hit_log_odds * g, 1e-5);
  for (int i = 0; i < 50; ++i) map.integrate({det(x, y)}, nowhere());
  EXPECT_NEAR(map.log_odds(x, y), cfg.max_log_odds, 1e-6);
  EXPECT_EQ(map.log_odds(40.0, 40.0), 0.0);
}

TEST(ConeGridMap, NoisyDetectionsAccumulateIntoTheTrueConesAndOneOffGhostsStayOut) {
  shark::Rng rng(7);
  std::vector<std::pair<double, double>> truth;
  for (int i = 0; i < 10; ++i) {
    truth.push_back({5.0 * i, 1.5});
    truth.push_back({5.0 * i, -1.5});
  }
  ConeGridMap map;
  for (int frame = 0; frame < 40; ++frame) {
    std::vector<ConeObservation> z;
    for (const auto& [x, y] : truth) {
      if (rng.bernoulli(0.2)) continue;  // missed this frame
      z.push_back(det(x + 0.05 * rng.normal(), y + 0.05 * rng.normal(), ObservedColor::Unknown, 0.0,
                      0.0, 0.0025));
    }
    z.push_back(det(rng.uniform(0.0, 45.0), rng.uniform(-8.0, 8.0)));  // a ghost, never twice
    map.integrate(z, everywhere());
  }
  const auto cones = map.cones();
  ASSERT_EQ(cones.size(), truth.size());
  double se = 0.0;
  for (const auto& [x, y] : truth) {
    double best = 1e9;
    for (const auto& c : cones) best = std::min(best, std::hypot(c.x_m - x, c.y_m - y));
    se += best * best;
  }
  EXPECT_LT(std::sqrt(se / truth.size()), 0.03);
  for (const auto& c : cones) {
    EXPECT_GT(c.var_x_m2, 0.0);
    EXPECT_LT(std::sqrt(c.var_x_m2), 0.1);
  }
}

TEST(ConeGridMap, ColourBeliefFusesTheClassifiersAndOrangeWins) {
  ConeGridMap map;
  for (int i = 0; i < 7; ++i)
    map.integrate(
        {det(1.0, 2.0, ObservedColor::Left, 0.8, 0.2), det(4.0, 0.0, ObservedColor::BigOrange)},
        nowhere());
  for (int i = 0; i < 3; ++i)
    map.integrate({det(1.0, 2.0, ObservedColor::Right, 0.1, 0.9),
                   det(4.0, 0.0, ObservedColor::Right, 0.0, 0.0)},
                  nowhere());
  const auto cones = map.cones();
  ASSERT_EQ(cones.size(), 2u);
  EXPECT_EQ(cones[0].color, ObservedColor::Left);
  EXPECT_NEAR(cones[0].p_left, (7 * 0.8 + 3 * 0.1) / 10.0, 1e-3);
  EXPECT_EQ(cones[1].color, ObservedColor::BigOrange);
}

// The LiDAR's colour CNN tells the side of the track from the layout. Where
// the LiDAR cannot tell a big cone from a small one (size_known false), its
// votes say nothing about orange: a start gate's big orange cone seen far
// more often from afar (CNN: left) than near (height test: big orange) stays
// big orange, on the left. Near, where the height test would have fired, the
// CNN's votes do count against orange: a small cone with one stray big-orange
// reading stays a boundary cone. From the camera every class counts.
TEST(ConeGridMap, FarLayoutVotesTellTheSideNotOrange) {
  auto lidar = [](ConeObservation o, bool size_known) {
    o.size_known = size_known;
    return o;
  };
  MapView lidar_view = nowhere();
  lidar_view.side_from_layout = true;
  ConeGridMap map;
  for (int i = 0; i < 12; ++i)  // from afar
    map.integrate({lidar(det(4.0, 0.0, ObservedColor::Left, 0.95, 0.05), false),
                   lidar(det(1.0, 2.0, ObservedColor::Left, 0.9, 0.1), false)},
                  lidar_view);
  for (int i = 0; i < 8; ++i)  // near
    map.integrate({lidar(det(4.0, 0.0, ObservedColor::BigOrange), true),
                   lidar(det(1.0, 2.0, ObservedColor::Left, 0.9, 0.1), true)},
                  lidar_view);
  map.integrate({lidar(det(1.0, 2.0, ObservedColor::BigOrange), true)}, lidar_view);
  auto cones = map.cones();
  ASSERT_EQ(cones.size(), 2u);
  EXPECT_EQ(cones[0].color, ObservedColor::Left);
  EXPECT_NEAR(cones[0].p_left, 0.9, 1e-3);
  EXPECT_EQ(cones[1].color, ObservedColor::BigOrange);

  // The same far votes counted as colour (the camera's view, or a detector
  // that knows the size) outvote the height test: big orange is lost.
  ConeGridMap plain;
  for (int i = 0; i < 12; ++i)
    plain.integrate({lidar(det(4.0, 0.0, ObservedColor::Left, 0.95, 0.05), true)}, lidar_view);
  for (int i = 0; i < 8; ++i)
    plain.integrate({lidar(det(4.0, 0.0, ObservedColor::BigOrange), true)}, lidar_view);
  cones = plain.cones();
  ASSERT_EQ(cones.size(), 1u);
  EXPECT_EQ(cones[0].color, ObservedColor::Left);

  // Camera frames (side_from_layout false) ignore size_known.
  ConeGridMap camera;
  for (int i = 0; i < 12; ++i)
    camera.integrate({lidar(det(4.0, 0.0, ObservedColor::Left, 0.95, 0.05), false)}, nowhere());
  for (int i = 0; i < 8; ++i)
    camera.integrate({det(4.0, 0.0, ObservedColor::BigOrange)}, nowhere());
  cones = camera.cones();
  ASSERT_EQ(cones.size(), 1u);
  EXPECT_EQ(cones[0].color, ObservedColor::Left);
}

TEST(ConeGridMap, AGhostInViewFadesAConeOutOfViewStays) {
  ConeGridMap map;
  for (int i = 0; i < 3; ++i) map.integrate({det(5.0, 0.0), det(-5.0, 0.0)}, nowhere());
  ASSERT_EQ(map.cones().size(), 2u);
  // The car at the origin looks forwards (+x, 60 deg half field of view): the
  // cone ahead is not detected any more, the one behind is out of view.
  MapView v;
  v.half_fov_rad = 1.05;
  for (int i = 0; i < 10; ++i) map.integrate({}, v);
  const auto cones = map.cones();
  ASSERT_EQ(cones.size(), 1u);
  EXPECT_NEAR(cones[0].x_m, -5.0, 0.05);
  EXPECT_LE(map.log_odds(5.0, 0.0), 0.0);
  // A detection near the ghost's place keeps the cells in view from the miss.
  ConeGridMap kept;
  for (int i = 0; i < 3; ++i) kept.integrate({det(5.0, 0.0)}, nowhere());
  for (int i = 0; i < 10; ++i) kept.integrate({det(5.02, 0.01)}, v);
  EXPECT_EQ(kept.cones().size(), 1u);
}

TEST(ConeGridMap, MemoryIsBoundedAsLapsRepeat) {
  // A 500 m circle (radius 79.6 m), cones every 5 m on both sides, 10 laps of
  // detections of the cones within 15 m of a car driving it.
  const double R = 500.0 / (2.0 * M_PI);
  std::vector<std::pair<double, double>> truth;
  for (int i = 0; i < 100; ++i) {
    const double a = 2.0 * M_PI * i / 100.0;
    truth.push_back({(R + 1.5) * std::cos(a), (R + 1.5) * std::sin(a)});
    truth.push_back({(R - 1.5) * std::cos(a), (R - 1.5) * std::sin(a)});
  }
  ConeGridMap map;
  shark::Rng rng(3);
  std::size_t tiles_after_lap1 = 0, bytes_after_lap1 = 0;
  for (int lap = 0; lap < 10; ++lap) {
    for (int step = 0; step < 500; ++step) {
      const double a = 2.0 * M_PI * step / 500.0;
      MapView v;
      v.x_m = R * std::cos(a);
      v.y_m = R * std::sin(a);
      v.yaw_rad = a + M_PI / 2;
      std::vector<ConeObservation> z;
      for (const auto& [x, y] : truth)
        if (std::hypot(x - v.x_m, y - v.y_m) < 15.0)
          z.push_back(det(x + 0.03 * rng.normal(), y + 0.03 * rng.normal()));
      map.integrate(z, v);
    }
    if (lap == 0) {
      tiles_after_lap1 = map.tiles();
      bytes_after_lap1 = map.memory_bytes();
    }
  }
  // Nine more laps add at most a few tiles where noise spills over a tile edge.
  EXPECT_LE(map.tiles(), tiles_after_lap1 + tiles_after_lap1 / 20);
  EXPECT_LE(map.memory_bytes(), bytes_after_lap1 + bytes_after_lap1 / 10);
  EXPECT_LT(map.memory_bytes(), 16u << 20);
  EXPECT_EQ(map.cones().size(), truth.size());
}

TEST(ConeGridMap, RasterPutsCellsWhereTheyAre) {
  ConeGridMap map;
  for (int i = 0; i < 5; ++i)
    map.integrate({det(0.35, 0.65, ObservedColor::Right, 0.0, 1.0)}, nowhere());
  const auto r = map.raster();
  ASSERT_GT(r.width, 0);
  const int col = static_cast<int>(std::floor((0.35 - r.x0_m) / map.config().cell_m));
  const int row = static_cast<int>(std::floor((r.y1_m - 0.65) / map.config().cell_m));
  const std::size_t i = static_cast<std::size_t>(row) * r.width + col;
  EXPECT_NEAR(r.log_odds[i], map.log_odds(0.35, 0.65), 1e-6);
  EXPECT_EQ(r.color_class[i], 2);
}

// The start line's big orange pair (0.6 m apart) seen for long with vague
// (camera-like) footprints: S reaches its clamp over both and between them,
// so no valley is left; the map still gives two cones, each near its own.
TEST(ConeGridMap, ABigOrangePairStaysTwoConesWhenSaturated) {
  shark::Rng rng(3);
  const std::pair<double, double> a{10.0, 2.0}, b{10.6, 2.0};
  ConeGridMap map;
  for (int frame = 0; frame < 120; ++frame) {
    std::vector<ConeObservation> z;
    for (const auto& [x, y] : {a, b})
      z.push_back(det(x + 0.05 * rng.normal(), y + 0.05 * rng.normal(), ObservedColor::BigOrange,
                      0.0, 0.0, 0.2 * 0.2));
    map.integrate(z, everywhere());
  }
  ConeMapConfig cfg;
  EXPECT_NEAR(map.log_odds(10.3, 2.0), cfg.max_log_odds, 1e-3);  // no valley in S
  const auto cones = map.cones();
  ASSERT_EQ(cones.size(), 2u);
  for (const auto& [x, y] : {a, b}) {
    double best = 1e9;
    for (const auto& c : cones) best = std::min(best, std::hypot(c.x_m - x, c.y_m - y));
    EXPECT_LT(best, 0.15);
  }
  for (const auto& c : cones) EXPECT_EQ(c.color, ObservedColor::BigOrange);
}

// The ghost of generated track 18 (FSAC, 2026-12-13): camera detections of a
// cone ~19 m ahead are one pixel off at the box's bottom edge, 0.7 m along the
// ray, with a 0.8 m std along it (the footprint capped at 0.4 m). Their cells
// 0.4-0.75 m from the cone were later missed by no LiDAR frame, as they lay
// within the fixed 0.6 m clearing radius of the cone's sharp detections, and
// stayed a second cone beside it. A cell a frame's detection cannot explain
// (outside its footprint and the small clearing radius) is missed.
TEST(ConeGridMap, AVagueDetectionsTailBesideAConeIsClearedBySharpFrames) {
  const double cx = 20.0, cy = 2.0;
  ConeObservation far = det(cx - 0.7, cy);  // one pixel short at 19 m
  far.var_x_m2 = 0.8 * 0.8;
  far.var_y_m2 = 0.1 * 0.1;
  far.confidence = 0.3 * 0.75;  // camera weight x detector score
  ConeGridMap map;
  for (int i = 0; i < 4; ++i) map.integrate({far}, nowhere());  // beyond the camera's miss range
  // The car drives up to the cone and past it; the LiDAR sees it sharp.
  for (double x = 6.0; x <= 26.0; x += 1.0) {
    MapView lidar;
    lidar.x_m = x;
    map.integrate({det(cx, cy, ObservedColor::Unknown, 0.0, 0.0, 0.06 * 0.06)}, lidar);
  }
  const auto cones = map.cones();
  ASSERT_EQ(cones.size(), 1u);
  EXPECT_NEAR(cones[0].x_m, cx, 0.05);
  EXPECT_NEAR(cones[0].y_m, cy, 0.05);
  EXPECT_LE(map.log_odds(cx - 0.5, cy), 0.0);
}

// Beyond the footprint's cap the evidence thins as cap / sigma per axis: the
// camera box of a cone 19 m ahead (0.8 m std along the ray) is half as sure
// of its centre cell as one whose std is at the cap (0.4 m). Generated track
// 18's car crawled to its stop ~19 m short of a cone and put five frames of
// the same one-pixel-off box 0.75 m short of it, beyond any sensor's miss
// range: before, they made a cone there.
TEST(ConeGridMap, AVagueDetectionCountsLessThanASharpOne) {
  ConeMapConfig cfg;
  auto camera = [](double sd_along) {
    ConeObservation o = det(19.35, 2.05);  // a cell centre
    o.var_x_m2 = sd_along * sd_along;
    o.var_y_m2 = 0.115 * 0.115;
    o.confidence = 0.3 * 0.75;
    return o;
  };
  ConeGridMap at_cap, vague;
  at_cap.integrate({camera(cfg.footprint_sigma_max_m)}, nowhere());
  vague.integrate({camera(0.8)}, nowhere());
  EXPECT_NEAR(at_cap.log_odds(19.35, 2.05), 0.225 * cfg.hit_log_odds, 1e-6);
  EXPECT_NEAR(vague.log_odds(19.35, 2.05), 0.225 * cfg.hit_log_odds * 0.4 / 0.8, 1e-6);
  // Both footprints reach as far (the cap).
  EXPECT_GT(vague.log_odds(19.35 + 0.9, 2.05), 0.0);
  EXPECT_EQ(vague.log_odds(19.35 + 1.1, 2.05), 0.0);
  for (int i = 0; i < 4; ++i) vague.integrate({camera(0.8)}, nowhere());
  EXPECT_TRUE(vague.cones().empty());
}

// A saturated cone with a weak, bumpy tail beside it (its camera footprints
// smeared along the rays; generated track 9, autocross: peak 8 and 1.3, 0.5 m
// apart, S 0.9 between them) is one cone: a half whose peak is under half
// the other's is not split off, valley or not.
TEST(ConeGridMap, AWeakTailIsNotSplitOffASaturatedCone) {
  ConeGridMap map;
  ConeObservation strong = det(10.05, 0.05, ObservedColor::Left, 1.0, 0.0, 0.06 * 0.06);
  ConeObservation bridge = det(9.8, 0.05, ObservedColor::Left, 1.0, 0.0, 0.08 * 0.08);
  ConeObservation tail = det(9.45, 0.05, ObservedColor::Left, 1.0, 0.0, 0.15 * 0.15);
  bridge.confidence = 0.8;
  tail.confidence = 0.55;
  for (int i = 0; i < 10; ++i) map.integrate({strong}, nowhere());
  map.integrate({bridge}, nowhere());
  for (int i = 0; i < 2; ++i) map.integrate({tail}, nowhere());
  ASSERT_GT(map.log_odds(9.45, 0.05), 1.0);                             // the tail's peak ...
  ASSERT_LT(map.log_odds(9.75, 0.05), 0.8 * map.log_odds(9.45, 0.05));  // ... and a "valley"
  for (const double x : {9.75, 9.85})                                   // one blob
    ASSERT_GE(map.log_odds(x, 0.05), map.config().occupied_log_odds);
  const auto cones = map.cones();
  ASSERT_EQ(cones.size(), 1u);
  EXPECT_NEAR(cones[0].x_m, 10.0, 0.15);
}
