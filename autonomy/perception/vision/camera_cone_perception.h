// The camera cone perception (paper §II-C), the counterpart of
// LidarConePerception: a ConeDetector (the learned YOLO-style network, or
// any other) gives boxes with class probabilities; each box's bottom-edge
// midpoint (the paper's contact point) goes through the ground homography
// (eq. 10-11) to the flat ground in the body frame; the base correction
// (ground_homography.h: that pixel shows the plate's front edge, the centre
// lies half a plate further) gives the cone's position.
//
// Position covariance: the contact pixel's uncertainty, sigma_px =
// pixel_sigma_px + box_sigma_fraction * box height per axis (a box edge is
// uncertain by a pixel or two and more on big, near boxes), through the
// homography's Jacobian J = d(x, y)/d(u, v): Sigma = J diag(s_u^2, s_v^2) J^T,
// plus min_std_m^2 on each axis (base correction and flat-ground error).
// At range d one pixel in v is ~d^2 / (fy h) on the ground (0.19 m at 10 m
// with the default camera), so the covariance grows with d^2 along the ray.
//
// Colour from the class and the scheme (render/labels.h classes: 0 blue,
// 1 yellow, 2 red, 3 orange, 4 big_orange): FSAC left red, right blue; FSG
// left blue, right yellow; p_left/p_right are the class probabilities of the
// scheme's left and right classes. The colour is Left/Right when that class
// wins with at least min_colour_probability, SmallOrange/BigOrange for the
// orange classes, otherwise Unknown (e.g. a yellow box on an FSAC track).
//
// One cone, one box: the detector's NMS works within each class, so a cone
// it is unsure of can come out twice, as a red and as a blue box on nearly
// the same pixels. Such a pair would stand in the planner as a left and a
// right cone 0.1-0.2 m apart (generated track 8: a far right-hand cone read
// both ways, the walk paired across it and hooked into the left cones).
// A box overlapping a better-scored box of another class by more than
// cross_class_iou is dropped; the kept box's class probabilities already
// carry the doubt.
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <string>

#include "autonomy/io.h"
#include "autonomy/perception/vision/cone_detector.h"
#include "autonomy/perception/vision/ground_homography.h"
#include "autonomy/perception/vision/yolo_detector.h"

namespace shark::autonomy {

enum class ConeColourScheme : std::uint8_t { Fsac, Fsg };

struct CameraPerceptionConfig {
  // Ground homography file (ground_homography.h); "" = the shipped
  // autonomy/models/camera_default_calibration.yaml (resolved by the caller).
  std::string calibration;
  // Detector weights; "" = the shipped autonomy/models/cone_detector.pt.
  std::string detector_model;
  // The YOLO detector's arithmetic (yolo_detector.h): auto = bf16 on CPUs
  // with AVX-512 BF16, else f32.
  DetectorPrecision detector_precision = DetectorPrecision::Auto;
  // The YOLO detector's test-time flip (YoloDetectorConfig::flip_tta): twice
  // its CPU, and a box only one pass found keeps half its score.
  bool detector_flip_tta = false;
  // The YOLO detector's far band (YoloDetectorConfig::far_band_*; its
  // defaults): rows below the first row (0: no band pass), the band's zoom,
  // its context rows, blur and score scale.
  int detector_far_band_rows = YoloDetectorConfig{}.far_band_rows;
  double detector_far_band_zoom = YoloDetectorConfig{}.far_band_zoom;
  int detector_far_band_context_px = YoloDetectorConfig{}.far_band_context_px;
  double detector_far_band_blur_px = YoloDetectorConfig{}.far_band_blur_sigma_px;
  double detector_far_band_score_scale = YoloDetectorConfig{}.far_band_score_scale;
  ConeColourScheme scheme = ConeColourScheme::Fsac;  // class -> left/right
  double min_score = 0.5;                            // detections below are dropped (0..1)
  double max_range_m = 20.0;                         // [m] from the camera, on the ground
  double min_forward_m = 0.0;        // [m] body x at least this (behind the camera: never)
  double pixel_sigma_px = 1.0;       // [px] contact-pixel 1-sigma per axis ...
  double box_sigma_fraction = 0.02;  // ... plus this fraction of the box height
  double min_std_m = 0.05;           // [m] position 1-sigma floor per axis
  // Contact pixel -> cone centre along the ray. The defaults (half a plate)
  // suit boxes of the visible pixels (cone_detector.pt's labels), whose
  // bottom row lies up to a pixel above the plate's lowest point. A
  // whole-cone box's bottom is the plate's nearest corner, h (|cos psi| +
  // |sin psi|) ahead of the centre for half side h and plate yaw psi against
  // the ray: h 4/pi on average over uniform yaws
  // (scenarios/camera_cones_test_field.yaml, autonomy/models/README.md).
  double small_base_offset_m = 0.114;   // [m] half the small cone's plate (228 mm)
  double big_base_offset_m = 0.1425;    // [m] half the big cone's plate (285 mm)
  double min_colour_probability = 0.5;  // below: colour Unknown
  double cross_class_iou = 0.45;  // boxes of other classes overlapping more: one cone (1: off)
  // Region of interest: the detector looks for cones only from the row of
  // the horizon's highest point (GroundHomography::horizon_top_px) minus
  // roi_margin_px down (with its own context rows above, yolo_detector.h);
  // the sky holds no cone, every cone being lower than the camera. The margin
  // covers ground that rises ahead, which the flat-ground homography does not
  // know: 5 % more grade lifts a big cone 20 m ahead to fy (20 x 0.05 + 0.505
  // - 1.15) / 20 = 8 px above the horizon. At 640 x 480 (horizon row 207.5)
  // the YOLO detector then sees rows 96..479: 80 % of the frame.
  bool detector_roi = true;
  double roi_margin_px = 8.0;  // [px] above the horizon row
};
// Throws std::invalid_argument naming the field.
void validate(const CameraPerceptionConfig& cfg);

// The row holding h.horizon_top_px() - margin_px, clamped to the image; 0
// (the whole frame) when no pixel sees the ground. Never throws.
int detector_roi_first_row(const GroundHomography& h, double margin_px);

struct CameraPerceptionDebug {
  std::size_t detections = 0;    // from the detector
  std::size_t kept = 0;          // reported
  std::size_t low_score = 0;     // below min_score
  std::size_t off_ground = 0;    // contact at or above the horizon
  std::size_t out_of_range = 0;  // beyond max_range_m or behind min_forward_m
  std::size_t cross_class = 0;   // on a better box of another class (one cone)
  bool size_mismatch = false;    // the frame's size is not the calibration's: nothing reported
};

class CameraConePerception {
 public:
  // Throws std::invalid_argument on a bad config or a null detector.
  CameraConePerception(const CameraPerceptionConfig& cfg, GroundHomography homography,
                       std::unique_ptr<ConeDetector> detector);
  // A detector owned elsewhere (tests, a shared network).
  CameraConePerception(const CameraPerceptionConfig& cfg, GroundHomography homography,
                       ConeDetector& detector);
  ~CameraConePerception();

  // Cones in the body frame at image.stamp_s. Never throws (a detector that
  // throws gives an empty frame).
  ConeObservations process(const CameraImage& image);
  // One detection -> observation (nullopt if dropped; counts in last_debug()).
  std::optional<ConeObservation> observe(const ImageDetection& d);

  const CameraPerceptionDebug& last_debug() const { return debug_; }
  // The detector's boxes of the last processed frame, before the score and
  // range cuts (for videos and plots).
  const std::vector<ImageDetection>& last_detections() const { return detections_; }
  const CameraPerceptionConfig& config() const { return cfg_; }
  // The first row given to the detector (0: the whole frame).
  int roi_first_row() const { return roi_first_row_; }
  const GroundHomography& homography() const { return homography_; }
  const ConeDetector& detector() const { return *detector_; }

 private:
  CameraPerceptionConfig cfg_;
  GroundHomography homography_;
  std::unique_ptr<ConeDetector> owned_;
  ConeDetector* detector_;
  int roi_first_row_ = 0;
  CameraPerceptionDebug debug_;
  std::vector<ImageDetection> detections_;
  std::vector<const ImageDetection*> kept_;  // this frame's reported boxes (process)
};

}  // namespace shark::autonomy
