// Held-out evaluation of a camera cone detector (issue 5): fresh frames of
// generated tracks the detector was not trained on (seeds from
// kHeldOutSeed), rendered in memory exactly as `shark dataset camera` makes
// them (scenarios/camera_dataset.h: draw_pose, a fresh appearance and cone
// variation per frame, ground-truth labels from the id pass), run through the
// detector. Figures:
//   - AP@0.5 per class and mAP (mean over the classes with truth boxes),
//     VOC all-point interpolation (autonomy/perception/vision/detector_metrics.h),
//     from every detection the detector returns: give it a low score
//     threshold (e.g. 0.01) for a full precision-recall curve;
//   - at the operating threshold (score_threshold), recall and precision by
//     range bin, class-aware one-to-one matching at IoU >= iou_threshold. A
//     truth box's range is its label's (camera to the cone's base centre on
//     the ground); a matched detection falls in its truth box's bin, an
//     unmatched one in the bin of the range where its contact point (bottom-
//     edge midpoint) meets the flat ground (20+ m when above the horizon).
#pragma once

#include <array>
#include <cstdint>
#include <functional>
#include <vector>

#include "autonomy/perception/vision/camera_cone_perception.h"
#include "autonomy/perception/vision/cone_detector.h"
#include "scenarios/camera_dataset.h"
#include "scenarios/eval.h"

namespace shark::scenarios {

struct DetectorEvalConfig {
  int tracks = 10;
  int frames_per_track = 20;
  std::uint64_t seed = kHeldOutSeed;  // first track seed
  CameraDatasetConfig frames;         // camera, appearance, labels, poses (tracks/seed unused)
  double iou_threshold = 0.5;         // a detection matches a truth box at this IoU
  double score_threshold = 0.3;       // operating point of the recall/precision table
  // The detector sees the rows below the horizon as in the closed loop
  // (CameraPerceptionConfig::detector_roi; the horizon of the camera's exact
  // ground homography) or, false, the whole frame.
  bool roi = true;
  double roi_margin_px = autonomy::CameraPerceptionConfig{}.roi_margin_px;  // [px]
  // Cones in view but too small to label (fewer than frames.labels.
  // min_visible_px visible pixels: far ones a few pixels wide) are, as PASCAL
  // VOC's "difficult" objects and KITTI's "DontCare" regions, left out: a
  // detection that matches no labelled cone and lies on such a cone (its area
  // at least half inside the cone's box by frames.labels.boxes, grown by
  // 1 px) counts neither as a true nor as a false positive. false: it is a
  // false positive (the strict figures are computed either way).
  bool ignore_unlabelled_cones = true;
};

struct DetectorRangeBin {
  double lo_m = 0.0, hi_m = 0.0;  // [lo, hi) [m]
  std::size_t truth = 0;          // truth boxes
  std::size_t found = 0;          // truth boxes matched
  std::size_t detected = 0;       // detections (score >= threshold)
  std::size_t correct = 0;        // detections matched
  double recall() const { return truth > 0 ? static_cast<double>(found) / truth : 0.0; }
  double precision() const { return detected > 0 ? static_cast<double>(correct) / detected : 0.0; }
};

struct DetectorEvalResult {
  std::size_t images = 0, boxes = 0;
  double map = 0.0;  // with the config's ignore_unlabelled_cones
  std::array<double, autonomy::kConeClasses> ap{};
  // Every detection off a labelled cone a false positive.
  double map_strict = 0.0;
  std::array<double, autonomy::kConeClasses> ap_strict{};
  std::size_t unlabelled_cones = 0;  // visible cones too small to label
  std::size_t ignored = 0;  // detections (any score) on them, out of the figures when ignored
  std::array<std::size_t, autonomy::kConeClasses> truth_per_class{};
  std::vector<DetectorRangeBin> bins;  // 0-5, 5-10, 10-15, 15-20, 20+ m
  DetectorRangeBin all;
  // Where the errors are, at the operating threshold (score_threshold),
  // after the one-to-one class-aware matching; best IoU over the frame's
  // boxes of any class:
  //   confusion[t][d]: truth boxes of class t found (d == t) or, unmatched,
  //     overlapped at IoU >= iou_threshold by a detection of class d != t
  //     (the wrong class; the most overlapping one);
  //   mislocated[t]: unmatched, no such detection, but one of class t at
  //     0.1 <= IoU < iou_threshold (a box off by a pixel or two);
  //   missed[t]: the rest (nothing there);
  //   fp_*[d]: unmatched detections of class d: on a cone of another class
  //     (IoU >= iou_threshold), a second box of an already matched cone of
  //     its class, a poorly placed box (0.1 <= IoU < iou_threshold), or
  //     background.
  using ClassCounts = std::array<std::size_t, autonomy::kConeClasses>;
  std::array<ClassCounts, autonomy::kConeClasses> confusion{};
  ClassCounts mislocated{}, missed{};
  ClassCounts fp_other_class{}, fp_duplicate{}, fp_mislocated{}, fp_background{};
  // Truth boxes of cones a nearer cone partly hides (render::ConeLabel::
  // hidden_by_cone: a gate's rear cone, a cone behind another in a bend), and
  // how many of them the operating threshold found, per class.
  ClassCounts hidden{}, hidden_found{};
  double mean_detect_ms = 0.0;  // wall time of detect() per frame (load-dependent)
  int roi_first_row = 0;        // the first row given to the detector (0: whole frame)
};

// progress(frames done, frames in all); may be empty. Throws
// std::invalid_argument on a bad config.
DetectorEvalResult eval_detector(
    autonomy::ConeDetector& detector, const DetectorEvalConfig& cfg,
    const std::function<void(std::size_t, std::size_t)>& progress = {});

}  // namespace shark::scenarios
