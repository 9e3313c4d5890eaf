#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <numbers>

#include "autonomy/planning/local_planner.h"
#include "autonomy_test_util.h"

using namespace shark::autonomy;
using namespace shark::autonomy::testutil;

namespace {

double path_length(const std::vector<PathPoint>& p) {
  double len = 0.0;
  for (std::size_t i = 1; i < p.size(); ++i)
    len += std::hypot(p[i].x_m - p[i - 1].x_m, p[i].y_m - p[i - 1].y_m);
  return len;
}

double dist_to_polyline(double x, double y, const std::vector<std::pair<double, double>>& line) {
  double best = 1e9;
  for (std::size_t i = 0; i + 1 < line.size(); ++i) {
    const double ax = line[i].first, ay = line[i].second;
    const double dx = line[i + 1].first - ax, dy = line[i + 1].second - ay;
    const double t = std::clamp(((x - ax) * dx + (y - ay) * dy) / (dx * dx + dy * dy), 0.0, 1.0);
    best = std::min(best, std::hypot(x - ax - t * dx, y - ay - t * dy));
  }
  return best;
}

// Every cone in one frame, beside or behind the car too (as if seen before),
// in the body frame of a car standing at st.
ConeObservations frame_at(const std::vector<WorldCone>& cones, const VehicleStateEstimate& st,
                          double stamp) {
  ConeObservations f;
  f.stamp_s = stamp;
  const double c = std::cos(st.yaw_rad), s = std::sin(st.yaw_rad);
  for (const WorldCone& k : cones)
    f.cones.push_back({c * (k.x - st.x_m) + s * (k.y - st.y_m),
                       -s * (k.x - st.x_m) + c * (k.y - st.y_m), k.color, 1.0});
  return f;
}

std::vector<WorldCone> corridor(double half_width, bool left, bool right) {
  std::vector<WorldCone> cones;
  for (double x = -10.0; x <= 60.0; x += 5.0) {
    if (left) cones.push_back({x, half_width, ObservedColor::Left});
    if (right) cones.push_back({x, -half_width, ObservedColor::Right});
  }
  return cones;
}

}  // namespace

TEST(LocalPlanner, StraightCorridorGivesTheMiddle) {
  const auto cones = corridor(1.5, true, true);
  // Same corridor seen from a rotated, shifted car: the path is the world midline.
  for (double yaw : {0.0, 0.7, -2.5}) {
    LocalPlanner planner({});
    const double c = std::cos(yaw), s = std::sin(yaw);
    std::vector<WorldCone> rotated;
    for (const auto& k : cones)
      rotated.push_back({3.0 + c * k.x - s * k.y, -4.0 + s * k.x + c * k.y, k.color});
    const auto st = pose(3.0 + c * 0.2, -4.0 + s * 0.2, yaw);
    ASSERT_TRUE(planner.update(st, observe(rotated, st.x_m, st.y_m, yaw, 0.0)));
    const auto& path = planner.path();
    ASSERT_GE(path_length(path), 15.0);
    double prev_along = -1e9;
    for (const auto& p : path) {
      const double along = c * (p.x_m - 3.0) + s * (p.y_m + 4.0);
      const double lateral = -s * (p.x_m - 3.0) + c * (p.y_m + 4.0);
      EXPECT_NEAR(lateral, 0.0, 1e-6);
      EXPECT_GT(along, prev_along);  // ordered forwards
      prev_along = along;
      EXPECT_NEAR(p.width_left_m, 1.5, 1e-6);
      EXPECT_NEAR(p.width_right_m, 1.5, 1e-6);
    }
    // Starts at the first pair ahead (the sensor sees only x > 0, pairs are 5 m apart).
    EXPECT_NEAR(c * (path.front().x_m - st.x_m) + s * (path.front().y_m - st.y_m), 4.8, 1e-6);
    // Even spacing.
    for (std::size_t i = 1; i + 1 < path.size(); ++i)
      EXPECT_NEAR(std::hypot(path[i].x_m - path[i - 1].x_m, path[i].y_m - path[i - 1].y_m), 0.5,
                  1e-6);
  }
}

TEST(LocalPlanner, OneSideOnlyIsOffsetTowardsTheInside) {
  PlannerConfig cfg;
  for (bool left : {true, false}) {
    LocalPlanner planner(cfg);
    const auto cones = corridor(1.5, left, !left);
    const auto st = pose(0.0, 0.0, 0.0);
    ASSERT_TRUE(planner.update(st, observe(cones, 0, 0, 0, 0.0)));
    ASSERT_GE(path_length(planner.path()), 10.0);
    const double expect = left ? 1.5 - cfg.single_side_offset_m : -1.5 + cfg.single_side_offset_m;
    for (const auto& p : planner.path()) EXPECT_NEAR(p.y_m, expect, 1e-6) << left;
  }
}

TEST(LocalPlanner, TestFieldCircleAllTheWayRound) {
  const auto cones = test_field();
  LocalPlanner planner({});
  // 200 frames round the 15 m circle (20 Hz at ~9 m/s), car on the centerline.
  int valid = 0;
  for (int i = 0; i < 200; ++i) {
    const double a = 2.0 * std::numbers::pi * i / 200.0;
    const auto st = pose(15.0 * std::cos(a), 15.0 * std::sin(a), a + std::numbers::pi / 2.0);
    if (!planner.update(st, observe(cones, st.x_m, st.y_m, st.yaw_rad, 0.05 * i))) continue;
    ++valid;
    const auto& path = planner.path();
    EXPECT_GE(path_length(path), 10.0) << i;
    double prev = -1e9;
    for (const auto& p : path) {
      EXPECT_NEAR(std::hypot(p.x_m, p.y_m), 15.0, 0.12) << "frame " << i;
      // Counter-clockwise: the angle relative to the car grows along the path.
      double rel = std::atan2(p.y_m, p.x_m) - a;
      while (rel < -1.0) rel += 2.0 * std::numbers::pi;
      EXPECT_GT(rel, prev);
      prev = rel;
    }
  }
  EXPECT_EQ(valid, 200);
}

TEST(LocalPlanner, TightHairpin) {
  // 15 m straight, 180 deg left hairpin of 5 m centerline radius, 3 m wide,
  // outer cones 4 m apart, inner ones closer; then back. Centerline polyline too.
  std::vector<WorldCone> cones;
  std::vector<std::pair<double, double>> center;
  const double r = 5.0, w = 1.5;
  for (double x = -5.0; x <= 15.0; x += 4.0) {
    cones.push_back({x, w, ObservedColor::Left});
    cones.push_back({x, -w, ObservedColor::Right});
  }
  for (double x = -5.0; x <= 15.0; x += 0.5) center.push_back({x, 0.0});
  const double cx = 15.0, cy = r;  // hairpin centre
  for (int i = 1; i <= 8; ++i) {
    const double a = -std::numbers::pi / 2 + std::numbers::pi * i / 8.0;
    cones.push_back({cx + (r + w) * std::cos(a), cy + (r + w) * std::sin(a), ObservedColor::Right});
  }
  for (int i = 1; i <= 5; ++i) {
    const double a = -std::numbers::pi / 2 + std::numbers::pi * i / 5.0;
    cones.push_back({cx + (r - w) * std::cos(a), cy + (r - w) * std::sin(a), ObservedColor::Left});
  }
  for (int i = 1; i <= 40; ++i) {
    const double a = -std::numbers::pi / 2 + std::numbers::pi * i / 40.0;
    center.push_back({cx + r * std::cos(a), cy + r * std::sin(a)});
  }
  for (double x = 15.0; x >= -5.0; x -= 4.0) {
    cones.push_back({x, 2 * r + w, ObservedColor::Right});
    cones.push_back({x, 2 * r - w, ObservedColor::Left});
  }
  for (double x = 14.5; x >= -5.0; x -= 0.5) center.push_back({x, 2 * r});

  // Drive the centerline; every frame's path must stay near the centerline.
  LocalPlanner planner({});
  double max_err = 0.0;
  int valid = 0, frames = 0;
  for (std::size_t k = 10; k + 20 < center.size(); k += 2, ++frames) {
    const double x = center[k].first, y = center[k].second;
    const double yaw = std::atan2(center[k + 1].second - y, center[k + 1].first - x);
    const auto st = pose(x, y, yaw);
    if (!planner.update(st, observe(cones, x, y, yaw, 0.05 * frames))) {
      ADD_FAILURE() << "no path at " << x << ", " << y;
      continue;
    }
    ++valid;
    EXPECT_GE(path_length(planner.path()), 5.0) << k;
    for (const auto& p : planner.path())
      max_err = std::max(max_err, dist_to_polyline(p.x_m, p.y_m, center));
  }
  EXPECT_EQ(valid, frames);
  // Midpoints of 3 m wide staggered pairs on a 5 m radius are not exactly on
  // the centerline; they must stay well inside the 1.5 m half width.
  EXPECT_LT(max_err, 0.5);
  std::printf("hairpin: max path distance from the centerline %.3f m\n", max_err);
}

TEST(LocalPlanner, OrangeStartConesBridgeTheGap) {
  // Corridor with the pair at x = 5 replaced by big orange cones.
  auto cones = corridor(1.5, true, true);
  for (auto& k : cones)
    if (k.x == 5.0) k.color = ObservedColor::BigOrange;
  LocalPlanner planner({});
  ASSERT_TRUE(planner.update(pose(0, 0, 0), observe(cones, 0, 0, 0, 0.0)));
  // Pairs at x = 5 (orange), 10, 15 are in the 20 m range.
  EXPECT_NEAR(planner.path().front().x_m, 5.0, 1e-9);
  EXPECT_NEAR(planner.path().back().x_m, 15.0, 1e-9);
  for (const auto& p : planner.path()) EXPECT_NEAR(p.y_m, 0.0, 1e-6);
}

// The planner's cones at the start gate of camera_cones_test_field seed 9
// (lap 2, t = 16.2 s; memory dumped from the run), the car 4.4 m before the
// gate. The true gate: big orange cones at (+-0.3, +-2.0); boundary cones
// left (-4.2, 2.7), (4.2, 2.7), right (-5.5, -1.1), (5.5, -1.1). The camera
// added a red cone at (2.31, 2.34), blue ones at (6.51, 1.62) and (9.22,
// 1.61), and orange ones around the true four. The red one stands nearer the
// right gate cones (4.8 m) than any blue cone (5.2 m): an orange cone taking
// the side of the nearest boundary cone made the right gate cones left ones,
// the walk paired them with the right boundary and the path ran through them
// (2 cones hit). The right boundary passes 1 m from them, the left 4.4 m.
TEST(LocalPlanner, GateConesJoinTheBoundaryThatPassesNearest) {
  const std::vector<WorldCone> cones = {
      {-5.55, -1.06, ObservedColor::Right},     {-8.13, 4.72, ObservedColor::Left},
      {0.34, -2.03, ObservedColor::BigOrange},  {-0.35, -2.00, ObservedColor::BigOrange},
      {0.01, -2.15, ObservedColor::BigOrange},  {-4.43, 2.67, ObservedColor::Left},
      {5.48, -1.08, ObservedColor::Right},      {-0.23, 1.93, ObservedColor::BigOrange},
      {-0.45, -1.69, ObservedColor::BigOrange}, {10.11, 1.54, ObservedColor::Right},
      {6.51, 1.62, ObservedColor::Right},       {4.34, 2.74, ObservedColor::Left},
      {9.22, 1.61, ObservedColor::Right},       {0.97, 2.28, ObservedColor::BigOrange},
      {1.34, 2.04, ObservedColor::BigOrange},   {14.14, 5.66, ObservedColor::Right},
      {2.31, 2.34, ObservedColor::Left}};
  const auto st = pose(-4.35, 0.59, -0.301);
  // One frame holding them all (some stand beside or behind the car: seen before).
  LocalPlanner planner({});
  ASSERT_TRUE(planner.update(st, frame_at(cones, st, 0.0)));
  bool through_gate = false;
  for (const auto& p : planner.path()) {
    if (std::abs(p.x_m) > 0.6) continue;
    through_gate = true;
    EXPECT_LT(std::abs(p.y_m), 1.2) << "at x " << p.x_m;  // between the gate's orange cones
  }
  EXPECT_TRUE(through_gate);
}

// Camera-only generated track 4 at the start (shipped weights; world frame,
// the planner's memory dumped from the run). The gate's big orange pairs
// stand 5.9-6.1 m ahead, the first boundary cones 10.4 m ahead. The rear
// left gate cone (body (6.10, 1.71)) lies just past the left boundary's
// first chord extended one chord back (t = -1.007) and just inside the
// right one's (t = -0.998): when the extension was a cut-off, only the
// right boundary was measured there (3.5 m against the left cone's 4.3 m),
// the two left gate cones stood on opposite sides 0.24 m apart, no gate
// pair formed and the car stopped in EBS without a path. Measured to the
// extended chord's end, the left boundary passes 0.1 m from it.
TEST(LocalPlanner, GateConeJustPastAChordsExtensionKeepsItsSide) {
  const std::vector<WorldCone> cones = {
      {-22.49, 22.85, ObservedColor::Left},      {-20.64, 19.90, ObservedColor::Right},
      {-18.84, 24.97, ObservedColor::Left},      {-16.69, 22.19, ObservedColor::Right},
      {-14.91, 27.18, ObservedColor::Left},      {-26.43, 20.69, ObservedColor::BigOrange},
      {-24.58, 17.56, ObservedColor::BigOrange}, {-24.70, 17.70, ObservedColor::BigOrange},
      {-26.20, 20.72, ObservedColor::BigOrange}};
  const double x = -30.60, y = 16.16, yaw = 0.529;
  LocalPlanner planner({});
  ASSERT_TRUE(planner.update(pose(x, y, yaw), observe(cones, x, y, yaw, 0.0)));
  // Through the gate, midway between its pairs (body frame).
  const double c = std::cos(yaw), s = std::sin(yaw);
  bool through_gate = false;
  for (const auto& p : planner.path()) {
    const double bx = c * (p.x_m - x) + s * (p.y_m - y), by = -s * (p.x_m - x) + c * (p.y_m - y);
    if (bx < 5.8 || bx > 6.2) continue;
    through_gate = true;
    EXPECT_LT(std::abs(by), 0.5) << "at body x " << bx;
  }
  EXPECT_TRUE(through_gate);
}

// Camera-only test field seed 33 with other detector weights, just past the
// finish gate (world frame; the planner's memory dumped from the run). The
// left cone (4.22, 2.70) was seen as left in four frames, then once as big
// orange. Taken for an orange cone whose side the boundaries decide, it
// went right: the left boundary then had only the cone 8.4 m behind it, the
// right one's 11 m chord passed 3.0 m from the left gate cones, they went
// right too, and the path hooked left through the left cones into a cone.
// With four sightings' evidence for the left it stays left.
TEST(LocalPlanner, ALeftConeOnceTakenForOrangeKeepsItsSide) {
  std::vector<WorldCone> cones = {
      {-5.53, -1.06, ObservedColor::Right},    {-4.26, 2.66, ObservedColor::Left},
      {5.51, -1.07, ObservedColor::Right},     {10.26, 1.59, ObservedColor::Right},
      {14.07, 5.68, ObservedColor::Right},     {-0.21, -2.07, ObservedColor::BigOrange},
      {0.63, -2.13, ObservedColor::BigOrange}, {0.50, 1.93, ObservedColor::BigOrange},
      {-0.30, 2.00, ObservedColor::BigOrange}, {4.22, 2.70, ObservedColor::Left}};
  const auto st = pose(-3.52, 0.32, -0.259);
  // Frames of the car standing there: the ones before see the cone as left.
  LocalPlanner planner({});
  for (int i = 0; i < 4; ++i) ASSERT_TRUE(planner.update(st, frame_at(cones, st, 0.1 * i)));
  cones.back().color = ObservedColor::BigOrange;
  ASSERT_TRUE(planner.update(st, frame_at(cones, st, 0.4)));
  // The path stays right of the left boundary from the gate to that cone.
  bool checked = false;
  for (const auto& p : planner.path()) {
    if (p.x_m < 0.0 || p.x_m > 4.2) continue;
    checked = true;
    EXPECT_LT(p.y_m, 2.0 - 0.5) << "at x " << p.x_m;
    EXPECT_GT(p.y_m, -2.0 + 0.5) << "at x " << p.x_m;
  }
  EXPECT_TRUE(checked);
}

// LiDAR test field seed 16, just past the finish gate (world frame; the
// planner's memory dumped from the run, the gate cones given the sides their
// summed evidence says). The cones seen for a while stand in frames 1-4;
// frame 5 adds two one-frame right-hand ghosts 1.5 m from the left cone
// (4.21, 2.77), 3.6 m across the lane from the right cone (5.54, -1.04). No
// pair forms past the gate, so the walk offsets lone cones inwards; the
// right cone's tangent towards a ghost ran across the lane, its offset point
// came out along the lane (3.51, -0.95), the next step from there to (7.57,
// -1.13) ran through the cone, and the car hit it.
TEST(LocalPlanner, AGhostAcrossTheLaneDoesNotSetATangent) {
  const std::vector<WorldCone> seen = {
      {0.28, 2.04, ObservedColor::Left},    {-0.33, 2.04, ObservedColor::Left},
      {-0.29, -2.02, ObservedColor::Right}, {0.32, -2.02, ObservedColor::Right},
      {4.21, 2.77, ObservedColor::Left},    {7.98, 4.85, ObservedColor::Left},
      {5.54, -1.04, ObservedColor::Right},  {10.47, 1.68, ObservedColor::Right}};
  const std::vector<WorldCone> ghosts = {{5.70, 2.53, ObservedColor::Right},
                                         {5.74, 2.90, ObservedColor::Right}};
  const auto st = pose(-0.43, -0.05, -0.047);
  LocalPlanner planner({});
  for (int i = 0; i < 4; ++i) ASSERT_TRUE(planner.update(st, frame_at(seen, st, 0.1 * i)));
  std::vector<WorldCone> all = seen;
  all.insert(all.end(), ghosts.begin(), ghosts.end());
  ASSERT_TRUE(planner.update(st, frame_at(all, st, 0.4)));
  for (const auto& p : planner.path())
    EXPECT_GT(std::hypot(p.x_m - 5.54, p.y_m + 1.04), 1.0) << "at " << p.x_m << ", " << p.y_m;
}

// LiDAR test field seed 50, after the finish (world frame; the planner's
// memory dumped from the run, the gate cones given the sides their summed
// evidence says). The cones seen for a while stand in frames 1-4; frame 5
// adds one-frame ghosts, among them a left one 1.1 m outside the left cone
// (4.28, 2.73). No pair forms past the gate; as the nearest same-side cone
// the ghost set that cone's boundary tangent across the lane, the offset
// point fell on the left boundary (2.32, 2.37) and the car went off the
// track. A cone seen more than once takes its tangent from cones seen more
// than once.
TEST(LocalPlanner, AOneFrameGhostDoesNotSetATangent) {
  const std::vector<WorldCone> seen = {
      {-4.22, 2.73, ObservedColor::Left},   {-5.52, -1.11, ObservedColor::Right},
      {4.28, 2.73, ObservedColor::Left},    {5.57, -1.08, ObservedColor::Right},
      {-0.28, 2.01, ObservedColor::Left},   {0.32, 2.00, ObservedColor::Left},
      {-0.29, -2.00, ObservedColor::Right}, {0.33, -2.00, ObservedColor::Right}};
  const std::vector<WorldCone> ghosts = {{4.08, 3.84, ObservedColor::Left},
                                         {4.26, 3.44, ObservedColor::Right},
                                         {8.00, 4.77, ObservedColor::Left},
                                         {9.02, -6.53, ObservedColor::Right}};
  const auto st = pose(-4.16, 0.46, -0.295);
  LocalPlanner planner({});
  for (int i = 0; i < 4; ++i) ASSERT_TRUE(planner.update(st, frame_at(seen, st, 0.1 * i)));
  std::vector<WorldCone> all = seen;
  all.insert(all.end(), ghosts.begin(), ghosts.end());
  ASSERT_TRUE(planner.update(st, frame_at(all, st, 0.4)));
  bool checked = false;
  for (const auto& p : planner.path()) {
    if (p.x_m < 0.5 || p.x_m > 4.5) continue;
    checked = true;
    EXPECT_LT(p.y_m, 2.0 - 0.5) << "at x " << p.x_m;  // off the left boundary
  }
  EXPECT_TRUE(checked);
}

TEST(LocalPlanner, MemoryBridgesAnEmptyFrameAndForgets) {
  PlannerConfig cfg;
  LocalPlanner planner(cfg);
  const auto cones = corridor(1.5, true, true);
  ASSERT_TRUE(planner.update(pose(0, 0, 0), observe(cones, 0, 0, 0, 0.0)));
  ConeObservations empty;
  empty.stamp_s = 0.5;
  EXPECT_TRUE(planner.update(pose(1, 0, 0), empty));
  empty.stamp_s = 0.5 + cfg.memory_s + 0.1;
  EXPECT_FALSE(planner.update(pose(1, 0, 0), empty));
  EXPECT_TRUE(planner.path().empty());
}

// min_sightings 2: a cone one frame shows and the next does not is kept out
// of the path (a camera ghost), one seen twice is used. The ghost is a
// right-side cone 2.2 m right of the left boundary, in the middle of the
// lane: taken at once (min_sightings 1), it pairs with the left cones and
// pulls the path towards them.
TEST(LocalPlanner, SightingsKeepASingleFrameGhostOut) {
  const auto cones = corridor(2.0, true, true);
  std::vector<WorldCone> with_ghost = cones;
  with_ghost.push_back({12.5, -0.2, ObservedColor::Right});
  // Largest |lateral| of the path points between x = 10 and 15.
  auto offset_near_ghost = [](const std::vector<PathPoint>& path) {
    double worst = 0.0;
    for (const auto& p : path)
      if (p.x_m > 10.0 && p.x_m < 15.0) worst = std::max(worst, std::abs(p.y_m));
    return worst;
  };
  for (const int sightings : {1, 2}) {
    PlannerConfig cfg;
    cfg.min_sightings = sightings;
    LocalPlanner planner(cfg);
    const auto st0 = pose(0.0, 0.0, 0.0), st1 = pose(0.5, 0.0, 0.0);
    const bool first = planner.update(st0, observe(cones, 0.0, 0.0, 0.0, 0.0));
    // Needs a second frame before any cone is used.
    EXPECT_EQ(first, sightings == 1);
    ASSERT_TRUE(planner.update(st1, observe(with_ghost, 0.5, 0.0, 0.0, 0.1)));
    const double off = offset_near_ghost(planner.path());
    if (sightings == 1)
      EXPECT_GT(off, 0.4) << "the ghost should bend the path when taken at once";
    else
      EXPECT_LT(off, 0.1) << "a ghost seen once must not move the path";
    // Seen again, it counts (min_sightings 2: the second sighting).
    ASSERT_TRUE(planner.update(pose(1.0, 0.0, 0.0), observe(with_ghost, 1.0, 0.0, 0.0, 0.2)));
    EXPECT_GT(offset_near_ghost(planner.path()), 0.4) << "min_sightings " << sightings;
  }
}

// One boundary in view, its cones first classified right (four frames),
// then left: on raw detections the planner keeps the side with more summed
// evidence (still right: the path runs beside them on the far side); on the
// map's fused cones (fused_input, each frame's colour already the sum of all
// the evidence) it takes the latest colour and the path moves inside.
TEST(LocalPlanner, FusedInputTakesTheLatestColour) {
  const auto left_only = corridor(2.0, true, false);
  auto frame = [&](ObservedColor c) {
    std::vector<WorldCone> k = left_only;
    for (auto& w : k) w.color = c;
    return k;
  };
  auto mean_y = [](const std::vector<PathPoint>& path) {
    double sum = 0.0;
    for (const auto& p : path) sum += p.y_m;
    return path.empty() ? 0.0 : sum / static_cast<double>(path.size());
  };
  for (const bool fused : {false, true}) {
    PlannerConfig cfg;
    cfg.fused_input = fused;
    LocalPlanner planner(cfg);
    for (int i = 0; i < 4; ++i)
      ASSERT_TRUE(planner.update(pose(0.0, 2.0, 0.0),
                                 observe(frame(ObservedColor::Right), 0.0, 2.0, 0.0, 0.1 * i)));
    EXPECT_GT(mean_y(planner.path()), 3.0) << "classified right: the path left of the cones";
    ASSERT_TRUE(planner.update(pose(0.0, 2.0, 0.0),
                               observe(frame(ObservedColor::Left), 0.0, 2.0, 0.0, 0.4)));
    if (fused)
      EXPECT_LT(mean_y(planner.path()), 1.0) << "fused: the latest colour, left";
    else
      EXPECT_GT(mean_y(planner.path()), 3.0) << "raw: the summed evidence, still right";
  }
}

// The first pair in view 7 m ahead (a camera misses the cones beside the
// car): no path within the default 6 m first step, a path from the car
// through that pair with max_first_step_m 8.
TEST(LocalPlanner, FirstStepReachesAFarFirstPair) {
  std::vector<WorldCone> cones;
  for (double x = 7.0; x <= 40.0; x += 5.0) {
    cones.push_back({x, 1.75, ObservedColor::Left});
    cones.push_back({x, -1.75, ObservedColor::Right});
  }
  for (const double first_step : {6.0, 8.0}) {
    PlannerConfig cfg;
    cfg.max_first_step_m = first_step;
    LocalPlanner planner(cfg);
    const bool ok = planner.update(pose(0.0, 0.0, 0.0), observe(cones, 0.0, 0.0, 0.0, 0.0));
    if (first_step < 7.0) {
      EXPECT_FALSE(ok);
      continue;
    }
    ASSERT_TRUE(ok);
    const auto& path = planner.path();
    // The pairs within the sensor's 20 m: x = 7, 12, 17.
    EXPECT_NEAR(path_length(path), 10.0, 0.01);
    EXPECT_NEAR(path.front().x_m, 7.0, 0.01);
    for (const auto& p : path) EXPECT_NEAR(p.y_m, 0.0, 0.05);
  }
}
