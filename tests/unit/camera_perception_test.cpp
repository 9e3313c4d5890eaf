// CameraConePerception on a staged, rendered scene: a fake detector returns
// the ground-truth label boxes of the frame (render/labels.h), the
// calibration comes from `shark calibrate camera`'s code on a rendered frame;
// the cones must land where they stand (body frame), with the colours of the
// scheme, covariances that cover the error, and the drop rules applied.
// (Named without the autonomy_ prefix: it needs the renderer.)
#include "autonomy/perception/vision/camera_cone_perception.h"

#include <gtest/gtest.h>

#include <Eigen/LU>
#include <cmath>
#include <memory>
#include <vector>

#include "render/labels.h"
#include "render/renderer.h"
#include "scenarios/calibration.h"

namespace a = shark::autonomy;
namespace r = shark::render;
namespace sc = shark::scenarios;
using shark::tracks::ConeColor;

namespace {

// Returns the boxes it is given, whatever the image.
class FakeDetector final : public a::ConeDetector {
 public:
  std::vector<a::ImageDetection> boxes;
  int calls = 0;
  std::vector<a::ImageDetection> detect(const a::CameraImage&) override {
    ++calls;
    return boxes;
  }
};

a::ImageDetection from_label(const r::ConeLabel& l, double score = 0.9) {
  a::ImageDetection d;
  d.left_px = l.box.left;
  d.top_px = l.box.top;
  d.right_px = l.box.right;
  d.bottom_px = l.box.bottom;
  d.cls = l.cls;
  d.score = score;
  d.class_prob.fill(0.025);
  d.class_prob[static_cast<std::size_t>(l.cls)] = 0.9;
  return d;
}

struct Staged {
  r::Scene scene;
  a::CameraImage image;
  std::vector<r::ConeLabel> labels;
};

// The car at the origin (body = world), cones of both schemes' colours.
Staged stage(const std::vector<r::SceneCone>& cones) {
  r::OsMesaRenderer renderer(r::CameraConfig{});
  Staged s;
  s.scene.cones = cones;
  const shark::tracks::Pose2 car{0.0, 0.0, 0.0};
  s.image = renderer.render(s.scene, car, 1.5);
  r::IdImage ids;
  renderer.render_ids(s.scene, car, ids);
  s.labels = r::label_cones(s.scene, renderer.camera(), car, ids);
  return s;
}

r::SceneCone cone(double x, double y, ConeColor c) {
  r::SceneCone k;
  k.x_m = x;
  k.y_m = y;
  k.color = c;
  return k;
}

const a::GroundHomography& calibration() {
  static const a::GroundHomography h = sc::calibrate_camera(r::CameraConfig{}).homography;
  return h;
}

}  // namespace

TEST(CameraPerception, StagedSceneLandsWhereTheConesStand) {
  const Staged s =
      stage({cone(6.0, 1.5, ConeColor::Red), cone(6.0, -1.5, ConeColor::Blue),
             cone(10.0, 1.8, ConeColor::Red), cone(10.0, -1.8, ConeColor::Blue),
             cone(14.0, 1.5, ConeColor::Red), cone(14.0, -1.5, ConeColor::Blue),
             cone(8.0, 0.3, ConeColor::Orange), cone(12.0, -3.0, ConeColor::BigOrange)});
  ASSERT_EQ(s.labels.size(), s.scene.cones.size());
  auto det = std::make_unique<FakeDetector>();
  for (const auto& l : s.labels) det->boxes.push_back(from_label(l));
  FakeDetector* raw = det.get();
  a::CameraConePerception p({}, calibration(), std::move(det));
  const a::ConeObservations obs = p.process(s.image);
  EXPECT_EQ(raw->calls, 1);
  EXPECT_EQ(obs.stamp_s, 1.5);
  ASSERT_EQ(obs.cones.size(), s.labels.size());
  EXPECT_EQ(p.last_debug().kept, s.labels.size());
  double prev_var_x = 0.0;
  for (std::size_t i = 0; i < obs.cones.size(); ++i) {
    const a::ConeObservation& o = obs.cones[i];
    const r::SceneCone& c = s.scene.cones[s.labels[i].cone];
    const double range = std::hypot(c.x_m + 0.2, c.y_m);
    const Eigen::Vector2d e(o.x_m - c.x_m, o.y_m - c.y_m);
    // The figure: <= 2 % of range (label boxes: pixel-exact edges).
    EXPECT_LT(e.norm(), 0.02 * range) << "cone " << i << " at " << c.x_m << ", " << c.y_m;
    // The covariance covers the error (chi-square 2 dof, 99.9 %).
    Eigen::Matrix2d cov;
    cov << o.var_x_m2, o.cov_xy_m2, o.cov_xy_m2, o.var_y_m2;
    EXPECT_LT(e.dot(cov.inverse() * e), 13.8) << "cone " << i;
    EXPECT_GE(o.var_y_m2, 0.05 * 0.05);
    EXPECT_DOUBLE_EQ(o.confidence, 0.9);
    if (c.color == ConeColor::Red) {
      EXPECT_EQ(o.color, a::ObservedColor::Left);
      EXPECT_DOUBLE_EQ(o.p_left, 0.9);
      EXPECT_DOUBLE_EQ(o.p_right, 0.025);
      // Along the ray the uncertainty grows with range (left cones in range order).
      EXPECT_GT(o.var_x_m2, prev_var_x);
      prev_var_x = o.var_x_m2;
    } else if (c.color == ConeColor::Blue) {
      EXPECT_EQ(o.color, a::ObservedColor::Right);
      EXPECT_DOUBLE_EQ(o.p_right, 0.9);
    } else if (c.color == ConeColor::Orange) {
      EXPECT_EQ(o.color, a::ObservedColor::SmallOrange);
    } else {
      EXPECT_EQ(o.color, a::ObservedColor::BigOrange);
    }
  }
}

TEST(CameraPerception, FsgSchemeAndUnknownColours) {
  const Staged s = stage({cone(7.0, 1.5, ConeColor::Blue), cone(7.0, -1.5, ConeColor::Yellow),
                          cone(9.0, 0.0, ConeColor::Red)});
  ASSERT_EQ(s.labels.size(), 3u);
  FakeDetector det;
  for (const auto& l : s.labels) det.boxes.push_back(from_label(l));
  a::CameraPerceptionConfig cfg;
  cfg.scheme = a::ConeColourScheme::Fsg;
  a::CameraConePerception p(cfg, calibration(), det);
  const auto obs = p.process(s.image);
  ASSERT_EQ(obs.cones.size(), 3u);
  for (std::size_t i = 0; i < 3; ++i) {
    const ConeColor c = s.scene.cones[s.labels[i].cone].color;
    const a::ObservedColor want = c == ConeColor::Blue     ? a::ObservedColor::Left
                                  : c == ConeColor::Yellow ? a::ObservedColor::Right
                                                           : a::ObservedColor::Unknown;
    EXPECT_EQ(obs.cones[i].color, want) << i;
  }
  // A box whose winning class is not sure enough: Unknown, probabilities kept.
  a::ImageDetection unsure = from_label(s.labels[0]);
  unsure.class_prob = {0.45, 0.4, 0.05, 0.05, 0.05};
  const auto o = p.observe(unsure);
  ASSERT_TRUE(o);
  EXPECT_EQ(o->color, a::ObservedColor::Unknown);
  EXPECT_DOUBLE_EQ(o->p_left, 0.45);
  EXPECT_DOUBLE_EQ(o->p_right, 0.4);
}

TEST(CameraPerception, DropRules) {
  const Staged s = stage({cone(6.0, 1.0, ConeColor::Red), cone(16.0, -1.0, ConeColor::Blue)});
  ASSERT_EQ(s.labels.size(), 2u);
  FakeDetector det;
  det.boxes.push_back(from_label(s.labels[0], 0.3));  // low score
  det.boxes.push_back(from_label(s.labels[1]));       // beyond 12 m
  a::ImageDetection sky = from_label(s.labels[0]);    // bottom above the horizon
  sky.top_px = 20.0;
  sky.bottom_px = 60.0;
  det.boxes.push_back(sky);
  det.boxes.push_back(from_label(s.labels[0]));  // kept
  a::CameraPerceptionConfig cfg;
  cfg.max_range_m = 12.0;
  a::CameraConePerception p(cfg, calibration(), det);
  const auto obs = p.process(s.image);
  ASSERT_EQ(obs.cones.size(), 1u);
  EXPECT_NEAR(obs.cones[0].x_m, 6.0, 0.12);
  EXPECT_EQ(p.last_debug().detections, 4u);
  EXPECT_EQ(p.last_debug().low_score, 1u);
  EXPECT_EQ(p.last_debug().out_of_range, 1u);
  EXPECT_EQ(p.last_debug().off_ground, 1u);
  // A frame of another size than the calibration's: nothing, flagged.
  a::CameraImage small;
  small.width = 320;
  small.height = 240;
  small.rgb.assign(320 * 240 * 3, 0);
  EXPECT_TRUE(p.process(small).cones.empty());
  EXPECT_TRUE(p.last_debug().size_mismatch);
}

// Generated track 8, camera-only: a far cone the network was unsure of came
// out as a blue box (0.86) and a red one (0.71) on nearly the same pixels
// (per-class NMS keeps both). Reported as two cones, the planner had a left
// and a right cone 0.15 m apart and the path hooked into the left cones.
TEST(CameraPerception, TwoClassesOnOneBoxAreOneCone) {
  const Staged s = stage({cone(12.0, -1.5, ConeColor::Blue), cone(12.0, 1.5, ConeColor::Red)});
  ASSERT_EQ(s.labels.size(), 2u);
  const std::size_t blue = s.scene.cones[s.labels[0].cone].color == ConeColor::Blue ? 0 : 1;
  FakeDetector det;
  det.boxes.push_back(from_label(s.labels[blue], 0.86));
  det.boxes.push_back(from_label(s.labels[1 - blue], 0.80));  // the other cone: kept
  a::ImageDetection twin = from_label(s.labels[blue], 0.71);  // best first, as detect() gives
  twin.cls = 2;                                               // red
  twin.class_prob = {0.3, 0.0, 0.6, 0.05, 0.05};
  twin.left_px += 1.0;
  twin.right_px += 1.0;
  det.boxes.push_back(twin);
  a::CameraConePerception p({}, calibration(), det);
  const auto obs = p.process(s.image);
  ASSERT_EQ(obs.cones.size(), 2u);
  EXPECT_EQ(p.last_debug().cross_class, 1u);
  EXPECT_EQ(p.last_debug().kept, 2u);
  EXPECT_EQ(obs.cones[0].color, a::ObservedColor::Right);
  EXPECT_LT(obs.cones[0].y_m, 0.0);
  EXPECT_EQ(obs.cones[1].color, a::ObservedColor::Left);
  EXPECT_GT(obs.cones[1].y_m, 0.0);
  // Off (1): both boxes of the blue cone are reported.
  a::CameraPerceptionConfig off;
  off.cross_class_iou = 1.0;
  a::CameraConePerception q(off, calibration(), det);
  const auto both = q.process(s.image);
  ASSERT_EQ(both.cones.size(), 3u);
  EXPECT_EQ(q.last_debug().cross_class, 0u);
  EXPECT_EQ(both.cones[2].color, a::ObservedColor::Left);
  EXPECT_LT(
      std::hypot(both.cones[2].x_m - both.cones[0].x_m, both.cones[2].y_m - both.cones[0].y_m),
      0.3);
}

TEST(CameraPerception, BadConfigIsRefused) {
  a::CameraPerceptionConfig cfg;
  cfg.min_score = 1.5;
  EXPECT_THROW(a::CameraConePerception(cfg, calibration(), std::make_unique<FakeDetector>()),
               std::invalid_argument);
  cfg = {};
  cfg.cross_class_iou = 0.0;
  EXPECT_THROW(a::CameraConePerception(cfg, calibration(), std::make_unique<FakeDetector>()),
               std::invalid_argument);
  EXPECT_THROW(a::CameraConePerception({}, calibration(), std::unique_ptr<a::ConeDetector>()),
               std::invalid_argument);
}
