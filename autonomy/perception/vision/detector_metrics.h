// Detection quality of the camera cone detector: average precision per class
// (PASCAL VOC 2010+ style: detections of a class over all images sorted by
// score, each matched to the not yet matched ground-truth box of its class
// and image with the largest IoU if that IoU >= the threshold, else a false
// positive; AP = area under the all-point interpolated precision-recall
// curve, Everingham et al., IJCV 2010) and mAP = the mean over the classes
// that have ground-truth boxes.
#pragma once

#include <array>
#include <cstddef>
#include <utility>
#include <vector>

#include "autonomy/perception/vision/cone_detector.h"

namespace shark::autonomy {

struct TruthBox {
  double left_px = 0.0, top_px = 0.0, right_px = 0.0, bottom_px = 0.0;  // pixel edges
  int cls = 0;
};

// For each detection (in the order given) the index of the truth box it
// matched or -1: VOC greedy matching, detections taken best score first,
// same class only, IoU >= iou_threshold, each truth box at most once.
std::vector<int> match_detections(const std::vector<ImageDetection>& dets,
                                  const std::vector<TruthBox>& truth, double iou_threshold);

class ApAccumulator {
 public:
  explicit ApAccumulator(double iou_threshold = 0.5) : iou_(iou_threshold) {}
  // One image's detections (any score) and its truth boxes.
  void add_image(const std::vector<ImageDetection>& dets, const std::vector<TruthBox>& truth);
  double ap(int cls) const;  // 0 when the class has no truth boxes
  std::size_t truth_count(int cls) const { return truth_[static_cast<std::size_t>(cls)]; }
  double map() const;  // mean AP over classes with truth boxes (0 if none)

 private:
  double iou_;
  std::array<std::vector<std::pair<double, bool>>, kConeClasses> scored_;  // (score, TP)
  std::array<std::size_t, kConeClasses> truth_{};
};

}  // namespace shark::autonomy
