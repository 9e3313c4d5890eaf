// `shark calibrate camera` end to end on rendered frames: the four marks are
// found in the picture, the homography maps other ground points back within
// tolerance (with and without lens distortion), missing marks are a clear
// error; the homography's cone error against range on label boxes; and the
// camera blocks of the scenario YAML (sensors.camera,
// autonomy.perception.camera): strict loading and the resolved.yaml round trip.
#include "scenarios/calibration.h"

#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>
#include <string>

#include "render/camera.h"
#include "scenarios/config_io.h"

namespace sc = shark::scenarios;
namespace a = shark::autonomy;
namespace r = shark::render;

namespace {

// Ground points mapped through the camera model to pixels, then back with H.
double worst_relative_error(const a::GroundHomography& h, const r::CameraConfig& cfg) {
  const r::CameraModel cam(cfg);
  double worst = 0.0;
  for (double x : {4.0, 6.0, 9.0, 12.0, 18.0})
    for (double y : {-2.0, -1.0, 0.5, 2.0}) {
      const auto uv = cam.project_body({x, y, 0.0});
      EXPECT_TRUE(uv && cam.in_image(*uv)) << x << ", " << y;
      if (!uv) continue;
      const auto g = h.image_to_ground(uv->x(), uv->y());
      EXPECT_TRUE(g);
      if (!g) continue;
      const double range = std::hypot(x - cfg.mount.x_m, y);
      worst = std::max(worst, (*g - Eigen::Vector2d(x, y)).norm() / range);
    }
  return worst;
}

std::string parse_error(const std::string& yaml) {
  try {
    sc::parse_scenario(yaml, "inline.yaml", ".");
  } catch (const std::runtime_error& e) {
    return e.what();
  }
  ADD_FAILURE() << "parsed without error:\n" << yaml;
  return "";
}

}  // namespace

TEST(Calibration, FourMarksFoundAndOtherPointsMapBack) {
  const r::CameraConfig cam;
  const sc::CalibrationResult res = sc::calibrate_camera(cam);
  ASSERT_EQ(res.marks.size(), 4u);
  for (const sc::FoundMark& m : res.marks) {
    EXPECT_TRUE(m.found);
    EXPECT_LT(m.error_m, 1e-4);  // four points: an exact fit
    EXPECT_GT(m.area_px, 30);
  }
  // The marks were identified right: the left near mark is left and low.
  EXPECT_LT(res.marks[0].centroid_px.x(), res.marks[1].centroid_px.x());
  EXPECT_GT(res.marks[0].centroid_px.y(), res.marks[2].centroid_px.y());
  // Check marks (found in their own frame, not fitted): within 0.5 % of range.
  std::size_t found = 0;
  for (const sc::FoundMark& m : res.checks) {
    if (!m.found) continue;
    ++found;
    EXPECT_LT(m.error_m, 0.005 * m.ground_m.norm()) << m.ground_m.transpose();
  }
  EXPECT_EQ(found, res.checks.size());
  // Projected ground points (the camera model) come back within 0.5 %.
  EXPECT_LT(worst_relative_error(res.homography, cam), 0.005);
}

TEST(Calibration, PerspectiveBiasCorrectionHelps) {
  const r::CameraConfig cam;
  sc::CalibrationConfig plain;
  plain.refine_iterations = 0;
  const double with = worst_relative_error(sc::calibrate_camera(cam).homography, cam);
  const double without = worst_relative_error(sc::calibrate_camera(cam, plain).homography, cam);
  EXPECT_LT(with, without);
}

TEST(Calibration, DistortedLens) {
  r::CameraConfig cam;
  cam.k1 = -0.15;
  cam.k2 = 0.03;
  const sc::CalibrationResult res = sc::calibrate_camera(cam);
  EXPECT_TRUE(res.homography.camera().has_distortion());
  EXPECT_LT(worst_relative_error(res.homography, cam), 0.01);
}

TEST(Calibration, MissingMarksAreAClearError) {
  sc::CalibrationConfig cfg;
  cfg.points = {{5.0, 2.0}, {5.0, -2.0}, {15.0, 30.0}, {15.0, -30.0}};  // far pair out of view
  try {
    sc::calibrate_camera(r::CameraConfig{}, cfg);
    FAIL() << "no error";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("found 2 marks in the calibration frame, expected 4"),
              std::string::npos)
        << e.what();
  }
  cfg.points = {{5.0, 2.0}, {5.0, 2.0}, {15.0, 2.0}, {15.0, -2.0}};
  EXPECT_THROW(sc::calibrate_camera(r::CameraConfig{}, cfg), std::invalid_argument);
}

TEST(Calibration, ConeErrorAgainstRange) {
  const sc::CalibrationResult res = sc::calibrate_camera(r::CameraConfig{});
  sc::HomographyEvalConfig cfg;
  cfg.tracks = 1;
  cfg.frames_per_track = 12;
  const sc::HomographyEval ev = sc::evaluate_homography(res.homography, r::CameraConfig{}, cfg);
  ASSERT_EQ(ev.bins.size(), 4u);
  EXPECT_GT(ev.cones, 40u);
  for (const sc::HomographyRangeBin& b : ev.bins) {
    if (b.cones == 0) continue;
    EXPECT_LT(b.mean_pct, 2.0) << b.lo_m << "-" << b.hi_m;
    // Without the base correction the point is half a plate near.
    EXPECT_GT(b.mean_raw_error_m, 0.1);
    EXPECT_LT(b.mean_error_m, b.mean_raw_error_m);
  }
}

TEST(CameraConfig, SensorsAndPerceptionBlocksLoadAndRoundTrip) {
  const auto s = sc::parse_scenario(R"(
sensors:
  camera:
    enabled: true
    width_px: 800
    height_px: 600
    fx_px: 520.0
    k1: -0.05
    rate_hz: 20.0
    mount: {x: 0.1, z: 1.2, pitch: 0.05}
autonomy:
  perception:
    camera:
      scheme: fsg
      min_score: 0.4
      max_range_m: 18.0
      pixel_sigma_px: 1.5
)",
                                    "inline.yaml", ".");
  const auto& c = s.sensors.camera;
  EXPECT_TRUE(c.enabled);
  EXPECT_EQ(c.config.width_px, 800);
  EXPECT_EQ(c.config.height_px, 600);
  EXPECT_EQ(c.config.fx_px, 520.0);
  EXPECT_EQ(c.config.k1, -0.05);
  EXPECT_EQ(c.config.rate_hz, 20.0);
  EXPECT_EQ(c.config.mount.x_m, 0.1);
  EXPECT_EQ(c.config.mount.pitch_rad, 0.05);
  EXPECT_EQ(c.config.hfov_rad, r::CameraConfig{}.hfov_rad);  // untouched default
  const auto& p = s.autonomy.perception.camera;
  EXPECT_EQ(p.scheme, a::ConeColourScheme::Fsg);
  EXPECT_EQ(p.min_score, 0.4);
  EXPECT_EQ(p.max_range_m, 18.0);
  EXPECT_EQ(p.pixel_sigma_px, 1.5);
  EXPECT_TRUE(p.calibration.empty());

  const std::string text = sc::write_scenario(s);
  EXPECT_NE(text.find("camera:"), std::string::npos);
  const auto back = sc::parse_scenario(text, "resolved.yaml", ".");
  EXPECT_EQ(sc::write_scenario(back), text);
  EXPECT_TRUE(back.sensors.camera.enabled);
  EXPECT_EQ(back.sensors.camera.config.fx_px, 520.0);
  EXPECT_EQ(back.autonomy.perception.camera.scheme, a::ConeColourScheme::Fsg);
}

TEST(CameraConfig, Defaults) {
  const auto s = sc::parse_scenario("name: x\n", "inline.yaml", ".");
  EXPECT_FALSE(s.sensors.camera.enabled);
  EXPECT_EQ(s.sensors.camera.config.width_px, 640);
  EXPECT_EQ(s.sensors.camera.config.height_px, 480);
  EXPECT_EQ(s.sensors.camera.config.rate_hz, 10.0);
  EXPECT_EQ(s.autonomy.perception.camera.scheme, a::ConeColourScheme::Fsac);
}

TEST(CameraConfig, StrictErrors) {
  std::string e = parse_error("sensors:\n  camera:\n    widht_px: 800\n");
  EXPECT_NE(e.find("sensors.camera.widht_px: unknown key (did you mean 'width_px'?)"),
            std::string::npos)
      << e;
  e = parse_error("sensors:\n  camera:\n    enabled: maybe\n");
  EXPECT_NE(e.find("sensors.camera.enabled: wrong type"), std::string::npos) << e;
  e = parse_error("sensors:\n  camera:\n    width_px: 8\n");
  EXPECT_NE(e.find("sensors.camera.width_px: value 8 out of range"), std::string::npos) << e;
  e = parse_error("sensors:\n  camera:\n    k1: abc\n");
  EXPECT_NE(e.find("sensors.camera.k1: wrong type: expected a number"), std::string::npos) << e;
  e = parse_error("autonomy:\n  perception:\n    camera:\n      scheme: fsx\n");
  EXPECT_NE(e.find("autonomy.perception.camera.scheme: unknown value 'fsx'"), std::string::npos)
      << e;
  e = parse_error("autonomy:\n  perception:\n    camera:\n      calibration: nope.yaml\n");
  EXPECT_NE(e.find("autonomy.perception.camera.calibration: file 'nope.yaml' not found"),
            std::string::npos)
      << e;
  e = parse_error("autonomy:\n  perception:\n    camera:\n      min_score: 2\n");
  EXPECT_NE(e.find("autonomy.perception.camera.min_score: value 2 out of range"), std::string::npos)
      << e;
}
