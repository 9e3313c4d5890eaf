// The detector's training targets: which anchors of which cells each truth
// box trains (YOLOv5-like, Jocher et al. 2020): every anchor whose width and
// height ratios to the box are within kYoloAnchorRatioMax, in the cell of the
// box's centre and the two neighbouring cells nearest it; a box no anchor
// fits that well goes to its best anchor. Kept apart from yolo_detector.cpp
// (the libtorch translation unit) so the rule is tested without torch.
#pragma once

#include <cstddef>
#include <vector>

#include "autonomy/perception/vision/detector_data.h"
#include "autonomy/perception/vision/yolo_detector.h"

namespace shark::autonomy {

inline constexpr double kYoloAnchorRatioMax = 4.0;  // YOLOv5's anchor_t

// One target: truth `truth` (its index over the batch's boxes, image by
// image) on anchor `anchor` of head `head` in cell (gx, gy) of image `image`.
struct YoloTarget {
  int head = 0, image = 0, anchor = 0, gx = 0, gy = 0, cls = 0;
  std::size_t truth = 0;
  double cx = 0.0, cy = 0.0, w = 0.0, h = 0.0;  // the box [input px]
  double anchor_ratio = 0.0;  // the worse of the box's two size ratios to the anchor
  bool centre_cell = false;   // the cell of the box's centre (else a neighbour)
};

// The targets of a batch: labels[i] are image i's boxes (normalised),
// flipped[i] whether it was mirrored; arch gives the input size and the
// anchors. With YoloTargetSlots::SmallestBox a slot (image, head, anchor,
// cell) that several truths reach trains on the smallest of them only (the
// first on a tie), unless that leaves one of them without any slot: that one
// keeps all of its own. In the order the truths and their anchors come.
std::vector<YoloTarget> yolo_targets(const std::vector<const std::vector<YoloLabel>*>& labels,
                                     const std::vector<bool>& flipped, const YoloArch& arch,
                                     YoloTargetSlots rule);

}  // namespace shark::autonomy
