// The rendering side of the camera's ground calibration (`shark calibrate
// camera`, paper §II-C: "four pairs of different corresponding points"), and
// the measurement of the homography's cone position error against range.
//
// Calibration, as the paper's team did it on a real car: the car stands on
// flat ground (no cones) with four white marks painted at known body-frame
// points; one frame is rendered with the car's camera; the marks are FOUND in
// the picture (threshold on the darkest channel, connected components,
// components touching the border dropped - the sky -, too small ones
// dropped); each mark's centre is the centroid of its pixels; the four
// centres and the four ground points give H (autonomy/perception/vision/
// ground_homography.h). Identification without the camera model: the two
// marks lowest in the image are the two nearest points, the left one of each
// pair is the one with the larger body y.
//
// Perspective bias: a mark's pixel centroid is not the image of its centre
// (the near half looks larger). For a diamond of length L at range d it lies
// ~L^2 / (6 d) nearer (3.8 cm for 2.25 m at 15 m). Known target geometry
// corrects it, as circle-grid calibrations do: with the current H the mark's
// corners are taken into the image, the area centroid of that quadrilateral
// minus the image of its centre is the bias, it is taken off the measured
// centroid and H refitted (refine_iterations times).
//
// Marks: diamonds with the long diagonal along x, scaled with range so each
// covers about the same number of pixels (length 0.15 d, width 0.05 d).
//
// Check points: a second frame of the same pose with marks at other points
// (a grid 4..20 m ahead, y = -2.5, 0, 2.5 m), found the same way, put on the
// ground with H, each matched to the nearest true point: the error there
// is the calibration's error where it was not fitted.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "autonomy/io.h"
#include "autonomy/perception/vision/ground_homography.h"
#include "render/camera.h"
#include "render/scene.h"
#include "tracks/track.h"

namespace shark::scenarios {

struct CalibrationConfig {
  // The four marked points [m], body frame: two nearer (equal or not) and two
  // farther, two left and two right.
  std::vector<Eigen::Vector2d> points = {{5.0, 2.0}, {5.0, -2.0}, {15.0, 2.0}, {15.0, -2.0}};
  std::vector<Eigen::Vector2d> check_points;  // empty: the default grid (see above)
  double mark_length_per_m = 0.15;            // diamond diagonal along x per metre of range
  double mark_width_per_m = 0.05;             // across, per metre of range
  double mark_min_length_m = 0.4;             // [m]
  double mark_min_width_m = 0.2;              // [m]
  int threshold_dn = 235;                     // a mark pixel: every channel at least this (8-bit)
  int min_mark_px = 6;                        // smaller components are noise
  int refine_iterations = 2;  // perspective-bias correction rounds (0: plain centroids)
  render::Appearance look;    // light, ground (default: render/scene.h's)
};
void validate(const CalibrationConfig& c);

// The default check grid.
std::vector<Eigen::Vector2d> default_check_points();

// The diamonds drawn for ground points (body frame) with the car at `car`.
std::vector<render::GroundMarker> marks_for(const std::vector<Eigen::Vector2d>& body_points,
                                            const CalibrationConfig& cfg, const tracks::Pose2& car);

struct FoundMark {
  Eigen::Vector2d ground_m = Eigen::Vector2d::Zero();     // true point, body frame
  Eigen::Vector2d centroid_px = Eigen::Vector2d::Zero();  // measured
  Eigen::Vector2d pixel_px = Eigen::Vector2d::Zero();     // after the bias correction
  int area_px = 0;
  bool found = false;                                  // check points: seen and matched
  Eigen::Vector2d mapped_m = Eigen::Vector2d::Zero();  // H(pixel_px)
  double error_m = 0.0;                                // |mapped - ground|
};

struct CalibrationResult {
  autonomy::GroundHomography homography;
  std::vector<FoundMark> marks;       // the four, in the order of cfg.points
  std::vector<FoundMark> checks;      // in the order of the check points
  autonomy::CameraImage image;        // the calibration frame
  autonomy::CameraImage check_image;  // the check frame
};

// The camera's HomographyCamera (intrinsics, distortion, mount).
autonomy::HomographyCamera homography_camera(const render::CameraModel& cam);

// Renders, finds, fits, checks. Throws std::runtime_error with a clear
// message when the marks are not found as expected (count, layout), and
// std::invalid_argument on a bad config.
CalibrationResult calibrate_camera(const render::CameraConfig& camera,
                                   const CalibrationConfig& cfg = {});

// A copy of the image with the found mark centres (red crosses) and, for the
// check frame, the mapped check points drawn.
autonomy::CameraImage draw_calibration(const autonomy::CameraImage& img,
                                       const std::vector<FoundMark>& marks);

// ---- cone position error of the homography against range ----------------

struct HomographyEvalConfig {
  int tracks = 8;                // generated tracks, seeds seed .. seed + tracks - 1
  int frames_per_track = 20;     // car poses per track (as `shark dataset camera`)
  std::uint64_t seed = 1000000;  // tracks no training saw
  double bin_m = 5.0;            // [m] range bins 0-5, 5-10, ...
  double max_range_m = 20.0;     // [m]
  int min_visible_px = 12;
  // The box's bottom-edge midpoint is the cone's nearest ground point, not
  // its centre: the plate's front edge, half a plate (small 0.114 m, big
  // 0.1425 m, render/scene.h) nearer in the camera's forward direction.
  bool correct_base = true;
};

// One range bin of the homography evaluation.
struct HomographyRangeBin {
  double lo_m = 0.0, hi_m = 0.0;
  std::size_t cones = 0;
  double mean_error_m = 0.0, p95_error_m = 0.0;
  double mean_pct = 0.0, p95_pct = 0.0;  // error / range [%]
  double mean_raw_error_m = 0.0;         // without the base correction
  double mean_bias_m = 0.0;              // signed, along the viewing ray (+: too far)
};

struct HomographyEval {
  std::vector<HomographyRangeBin> bins;
  std::size_t frames = 0, cones = 0;
  std::size_t skipped = 0;  // labels left out: truncated, bottom hidden, knocked over
  // At 10 m (the cones 9-11 m): the figure.
  double at10_mean_pct = 0.0, at10_p95_pct = 0.0;
  std::size_t at10_cones = 0;
};

// Ground-truth label boxes (render/labels.h) of rendered frames: contact
// point -> H (-> base correction) vs the true base centre in the body frame.
// Range = distance from the camera's ground point to the true base centre.
HomographyEval evaluate_homography(const autonomy::GroundHomography& h,
                                   const render::CameraConfig& camera,
                                   const HomographyEvalConfig& cfg = {});

}  // namespace shark::scenarios
