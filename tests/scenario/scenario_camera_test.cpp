// Issue 5's closed loop: the stack drives the test field on its own camera
// cones (OSMesa frames -> YOLO-style detector -> ground homography) + EKF
// (scenarios/camera_cones_test_field.yaml), with no ground-truth and no LiDAR
// cones. Also the wiring on its own: the stack's camera path with a fixed
// detector (motion from the image's stamp to the step), the same loop with
// the frames' label boxes in place of the learned detector, determinism, and
// that a camera which only watches changes nothing.
#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "autonomy/motion.h"
#include "autonomy/perception/vision/yolo_detector.h"
#include "autonomy/stack.h"
#include "scenarios/config_io.h"
#include "scenarios/runner/runner.h"
#include "tests/scenario/scenario_support.h"

namespace sc = shark::scenarios;
using namespace shark::scenarios::test;
namespace a = shark::autonomy;

namespace {

// Gives the same boxes for every frame and counts its calls.
class FixedBoxes final : public a::ConeDetector {
 public:
  FixedBoxes(std::vector<a::ImageDetection> boxes, int& calls)
      : boxes_(std::move(boxes)), calls_(calls) {}
  std::vector<a::ImageDetection> detect(const a::CameraImage&) override {
    ++calls_;
    return boxes_;
  }

 private:
  std::vector<a::ImageDetection> boxes_;
  int& calls_;
};

a::ImageDetection box(double u, double bottom, double w, double h, int cls) {
  a::ImageDetection d;
  d.left_px = u - 0.5 * w;
  d.right_px = u + 0.5 * w;
  d.top_px = bottom - h;
  d.bottom_px = bottom;
  d.cls = cls;
  d.score = 0.9;
  d.class_prob[static_cast<std::size_t>(cls)] = 0.9;
  d.class_prob[cls == 0 ? 2 : 0] = 0.1;
  return d;
}

a::StackConfig camera_stack_config() {
  a::StackConfig c;
  c.localization.mode = a::LocalizationMode::GroundTruth;
  c.perception.cones = a::ConeSource::Camera;
  c.perception.camera.calibration = sc::default_camera_calibration();
  return c;
}

a::CameraImage frame(double stamp_s) {
  a::CameraImage img;
  img.stamp_s = stamp_s;
  img.width = 640;
  img.height = 480;
  img.rgb.assign(640u * 480u * 3u, 0);
  return img;
}

}  // namespace

// A frame's cones reach the planner in the body frame of the step it arrives
// in: placed at the image's stamp by the homography, then moved by the
// estimate's motion since (here 10 m/s and 0.5 rad/s for 0.08 s).
TEST(StackCamera, FrameConesMovedFromImageStampToStep) {
  const std::vector<a::ImageDetection> boxes = {box(200.0, 300.0, 20.0, 30.0, 2),
                                                box(460.0, 320.0, 24.0, 36.0, 0)};
  int calls = 0, ref_calls = 0;
  const a::StackConfig cfg = camera_stack_config();
  a::Stack stack(cfg, {}, std::make_unique<FixedBoxes>(boxes, calls));
  // What the camera pipeline itself reports at the image's stamp.
  a::CameraConePerception ref(cfg.perception.camera,
                              a::GroundHomography::load(cfg.perception.camera.calibration),
                              std::make_unique<FixedBoxes>(boxes, ref_calls));
  const a::CameraImage img = frame(0.92);
  const a::ConeObservations at_stamp = ref.process(img);
  ASSERT_EQ(at_stamp.cones.size(), 2u);

  a::VehicleStateEstimate truth;
  truth.stamp_s = 1.0;
  truth.vx_mps = 10.0;
  truth.yaw_rate_radps = 0.5;
  a::ConeObservations ignored;  // ground-truth cones are not used with camera cones
  ignored.cones.resize(5);
  a::SensorInputs in;
  in.ground_truth = &truth;
  in.cones = &ignored;
  in.camera = &img;
  stack.step(1.0, in, {});
  EXPECT_EQ(calls, 1);
  const a::StackDiagnostics& d = stack.diagnostics();
  EXPECT_EQ(d.camera_frames, 1u);
  EXPECT_EQ(d.camera_detections, 2u);
  EXPECT_EQ(d.camera_cones, 2u);
  EXPECT_EQ(d.camera_coloured, 2u);
  const a::ConeObservations& got = stack.camera_cones();
  EXPECT_DOUBLE_EQ(got.stamp_s, 1.0);
  ASSERT_EQ(got.cones.size(), 2u);
  const Eigen::Vector3d m = a::integrate_body_motion(10.0, 0.0, 0.5, 0.08);
  const double c = std::cos(m.z()), s = std::sin(m.z());
  for (std::size_t i = 0; i < 2; ++i) {
    const a::ConeObservation& o = at_stamp.cones[i];
    const double x = o.x_m - m.x(), y = o.y_m - m.y();
    EXPECT_NEAR(got.cones[i].x_m, c * x + s * y, 1e-9);
    EXPECT_NEAR(got.cones[i].y_m, -s * x + c * y, 1e-9);
    EXPECT_EQ(got.cones[i].color, o.color);
    // The covariance turns with the frame: its trace does not change.
    EXPECT_NEAR(got.cones[i].var_x_m2 + got.cones[i].var_y_m2, o.var_x_m2 + o.var_y_m2, 1e-12);
  }
  EXPECT_EQ(got.cones[0].color, a::ObservedColor::Left);   // red on FSAC
  EXPECT_EQ(got.cones[1].color, a::ObservedColor::Right);  // blue
  // The car moved 0.8 m forward: the cones are nearer than at the stamp.
  EXPECT_LT(got.cones[0].x_m, at_stamp.cones[0].x_m - 0.7);

  // A step without a frame runs no detector and keeps the counters.
  in.camera = nullptr;
  truth.stamp_s = 1.02;
  stack.step(1.02, in, {});
  EXPECT_EQ(calls, 1);
  EXPECT_EQ(stack.diagnostics().camera_frames, 1u);
}

TEST(StackCamera, MissingCalibrationOrModelIsAnError) {
  a::StackConfig cfg = camera_stack_config();
  cfg.perception.camera.calibration.clear();
  EXPECT_THROW(a::Stack{cfg}, std::runtime_error);
  cfg = camera_stack_config();  // no detector given and no model path
  EXPECT_THROW(a::Stack{cfg}, std::runtime_error);
  cfg.perception.camera.detector_model = "/nonexistent/cone_detector.pt";
  EXPECT_THROW(a::Stack{cfg}, std::runtime_error);
  cfg.perception.camera.detector_model = sc::default_detector_model();
  EXPECT_NO_THROW(a::Stack{cfg});
}

TEST(CameraScenario, LoadsAndRejectsBadCameraSetups) {
  const sc::Scenario s = library_scenario("camera_cones_test_field");
  EXPECT_EQ(s.autonomy.perception.cones, a::ConeSource::Camera);
  EXPECT_TRUE(s.sensors.camera.enabled);
  EXPECT_FALSE(s.sensors.camera.label_boxes);
  // The detector as its mAP is measured: the far band zoomed 2x, no flip.
  auto expect_zoomed_band = [](const a::CameraPerceptionConfig& cam) {
    const a::YoloDetectorConfig z = a::with_zoomed_far_band({});
    EXPECT_EQ(cam.detector_far_band_rows, z.far_band_rows);
    EXPECT_EQ(cam.detector_far_band_zoom, z.far_band_zoom);
    EXPECT_EQ(cam.detector_far_band_context_px, z.far_band_context_px);
    EXPECT_EQ(cam.detector_far_band_blur_px, z.far_band_blur_sigma_px);
    EXPECT_EQ(cam.detector_far_band_score_scale, z.far_band_score_scale);
  };
  EXPECT_FALSE(s.autonomy.perception.camera.detector_flip_tta);
  expect_zoomed_band(s.autonomy.perception.camera);
  // The resolved file reads back the same.
  sc::Scenario flipped = s;
  flipped.autonomy.perception.camera.detector_flip_tta = true;
  const sc::Scenario back = sc::parse_scenario(sc::write_scenario(flipped), "resolved.yaml",
                                               SHARK_SOURCE_DIR "/scenarios");
  EXPECT_EQ(back.autonomy.perception.cones, a::ConeSource::Camera);
  EXPECT_TRUE(back.sensors.camera.enabled);
  EXPECT_TRUE(back.autonomy.perception.camera.detector_flip_tta);
  expect_zoomed_band(back.autonomy.perception.camera);
  // The stack's default has no band pass.
  const a::CameraPerceptionConfig& def =
      library_scenario("full_stack_test_field").autonomy.perception.camera;
  EXPECT_FALSE(def.detector_flip_tta);
  EXPECT_EQ(def.detector_far_band_rows, 0);
  // A zoom out of range is refused with the key's name.
  try {
    sc::parse_scenario(
        "name: x\ntrack: {stock: test_field}\nsensors: {camera: {enabled: true}}\n"
        "autonomy: {perception: {cones: camera, camera: {detector_far_band_zoom: 5}}}\n",
        "zoom.yaml", SHARK_SOURCE_DIR "/scenarios");
    ADD_FAILURE() << "far band zoom 5 accepted";
  } catch (const std::exception& e) {
    EXPECT_NE(std::string(e.what()).find("detector_far_band_zoom"), std::string::npos) << e.what();
  }

  sc::Scenario off = s;
  off.sensors.camera.enabled = false;
  try {
    sc::validate(off);
    ADD_FAILURE() << "camera cones without a camera accepted";
  } catch (const std::exception& e) {
    EXPECT_NE(std::string(e.what()).find("'camera' needs sensors.camera.enabled"),
              std::string::npos)
        << e.what();
  }
  sc::Scenario boxes = library_scenario("fsac_test_field");
  boxes.sensors.camera.enabled = true;
  boxes.sensors.camera.label_boxes = true;  // with ground-truth cones: means nothing
  EXPECT_THROW(sc::validate(boxes), std::exception);
  // A calibration made for another frame size would see nothing: refused.
  sc::Scenario small = s;
  small.sensors.camera.config.width_px = 320;
  small.sensors.camera.config.height_px = 240;
  try {
    run_scenario(small);
    ADD_FAILURE() << "calibration of the wrong size accepted";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("is for 640 x 480 px frames"), std::string::npos)
        << e.what();
  }
}

// The camera pipeline without the learned detector's error: each frame's
// ground-truth label boxes (sensors.camera.label_boxes) through the
// homography to the planner. Seed 1 gave 6.3 cones a frame, 0 false
// positives, RMSE 0.064 m (0.090 m with the visible pixels' boxes, before
// render::LabelBoxRule::Whole), all colours right.
TEST(CameraScenario, LabelBoxesCompleteFsacWithoutPenalties) {
  sc::Scenario s = library_scenario("camera_cones_test_field");
  s.sensors.camera.label_boxes = true;
  const sc::RunOutcome o = run_scenario(s);
  expect_clean_finish(o);
  const sc::PerceptionSummary& p = o.perception;
  EXPECT_EQ(p.cones, "camera");
  EXPECT_GT(p.frames, 200u);  // 10 Hz over ~27 s
  EXPECT_GT(p.mean_detections, 5.0);
  EXPECT_LE(p.false_positives, p.matched / 100);
  EXPECT_LT(p.position_rmse_m, 0.12);
  EXPECT_EQ(p.colour_correct, p.coloured);
  EXPECT_GT(p.coloured_10m, 500u);
}

// Same seed, same pixels, same run (the learned detector sees the pixels, so
// its cones are the same bit for bit); a camera that only watches
// (ground-truth cones) changes nothing of the run.
TEST(CameraScenario, DeterministicAndAWatchingCameraChangesNothing) {
  sc::Scenario s = library_scenario("camera_cones_test_field");
  s.time_limit_s = 7.0;
  const sc::RunOutcome x = run_scenario(s);
  const sc::RunOutcome y = run_scenario(s);
  EXPECT_EQ(x.state_hash, y.state_hash);
  EXPECT_EQ(x.perception.frames, 69u);  // 10 Hz for 6.9 s: the first frame comes at 0.1 s
  EXPECT_GT(x.perception.matched, 0u);
  EXPECT_EQ(x.perception.matched, y.perception.matched);
  EXPECT_EQ(x.perception.false_positives, y.perception.false_positives);
  EXPECT_EQ(x.perception.position_rmse_m, y.perception.position_rmse_m);
  EXPECT_EQ(x.perception.colour_correct, y.perception.colour_correct);

  sc::Scenario g = library_scenario("fsac_test_field");
  g.time_limit_s = 8.0;
  const sc::RunOutcome without = run_scenario(g);
  g.sensors.camera.enabled = true;
  const sc::RunOutcome with = run_scenario(g);
  EXPECT_EQ(without.state_hash, with.state_hash);
  EXPECT_EQ(with.perception.cones, "ground_truth");
  EXPECT_EQ(with.perception.frames, 0u);
}

// The acceptance: the learned detector (autonomy/models/cone_detector.pt)
// + homography + EKF drive both FSAC laps with 0 DOO and 0 OC.
class CameraConesTestField : public ::testing::TestWithParam<int> {};

TEST_P(CameraConesTestField, CompletesFsacWithoutPenalties) {
  sc::Scenario s = library_scenario("camera_cones_test_field");
  s.seed = static_cast<std::uint64_t>(GetParam());
  const sc::RunOutcome o = run_scenario(s);
  const sc::PerceptionSummary& p = o.perception;
  SCOPED_TRACE(testing::Message() << "camera cones: " << p.frames << " frames, "
                                  << p.mean_detections << " a frame, " << p.matched << " matched, "
                                  << p.false_positives << " false positives, RMSE "
                                  << p.position_rmse_m << " m, colour " << p.colour_accuracy()
                                  << " (" << p.colour_accuracy_10m() << " within 10 m)");
  expect_clean_finish(o);
  EXPECT_EQ(p.cones, "camera");
  EXPECT_GT(p.frames, 200u);
  EXPECT_GT(p.mean_detections, 4.0);
  EXPECT_LT(p.position_rmse_m, 0.25);
  EXPECT_GE(p.colour_accuracy_10m(), 0.95);
}

// Seed 9: at the start gate a misplaced red cone stood nearer the right gate
// cones than any blue one, and the gate cones joined the left side (2 cones
// hit) until orange cones took the side of the boundary passing nearest.
// Seed 57: just past the start line a right-side box seen in one frame drew
// the left gate cone to the right side (a cone hit) with the planner's
// defaults (min_sightings 1, merge_radius_m 0.7); the scenario's settings
// (2 and 1.0) pass it.
INSTANTIATE_TEST_SUITE_P(Seeds, CameraConesTestField, ::testing::Values(1, 9, 57));
