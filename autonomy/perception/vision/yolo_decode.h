// Decoding of the YOLO-style head (yolo_detector.h) and per-class non-maximum
// suppression, on plain arrays so they are testable without libtorch.
//
// One head is a grid of grid_h x grid_w cells at `stride` network-input
// pixels, `anchors` anchor boxes per cell. Its raw output is laid out
// [anchor][row][col][5 + classes]: tx, ty, tw, th, objectness logit, class
// logits. The box (YOLOv5's bounded form, Jocher et al. 2020, which keeps the
// centre within 1.5 cells and the size within 4x the anchor):
//     cx = (2 sigmoid(tx) - 0.5 + col) stride,  cy likewise with row,
//     w  = (2 sigmoid(tw))^2 anchor_w,          h likewise,
// in network-input pixels with the input's edges at 0 and W_in. Class
// probabilities are the softmax of the class logits; score = sigmoid(obj) x
// the probability of the arg-max class. The box is mapped to the camera
// image (pixel (0, 0) centred at (0, 0), edges at -0.5 and W - 0.5) by
// x_img = x_in * image_w / input_w - 0.5.
#pragma once

#include <array>
#include <vector>

#include "autonomy/perception/vision/cone_detector.h"

namespace shark::autonomy {

struct YoloHead {
  const float* data = nullptr;  // [anchors][grid_h][grid_w][5 + classes]
  int anchors = 0;
  int grid_h = 0, grid_w = 0;
  double stride = 0.0;                           // [input px] per cell
  std::vector<std::array<double, 2>> anchor_wh;  // [input px] w, h per anchor
};

// Boxes whose score reaches score_threshold, in camera-image pixels (not
// sorted, not suppressed). classes must equal kConeClasses.
std::vector<ImageDetection> decode_yolo(const std::vector<YoloHead>& heads, int classes,
                                        int input_w, int input_h, int image_w, int image_h,
                                        double score_threshold);

// Intersection over union of two detections' boxes (0 for empty boxes).
double box_iou(const ImageDetection& a, const ImageDetection& b);

// Greedy NMS within each class: best score first, a box overlapping a kept
// box of its class by more than iou_threshold is dropped. Returns at most
// max_detections boxes, best score first (ties: the order given).
std::vector<ImageDetection> nms_per_class(std::vector<ImageDetection> dets, double iou_threshold,
                                          int max_detections);

// Weighted boxes fusion (Solovyev, Wang & Gabruseva, Image Vis. Comput. 2021)
// of the boxes of `passes` passes over one image (e.g. the frame and its
// mirror image): best score first, a box joins the first cluster of its class
// whose fused box it overlaps by more than iou_threshold, else starts one. A
// cluster's box and class probabilities are its members' score-weighted
// means, its score their mean score times min(members, passes) / passes, so a
// box only one pass found keeps 1/passes of its score. Returns the clusters,
// best score first.
std::vector<ImageDetection> fuse_boxes(std::vector<ImageDetection> dets, double iou_threshold,
                                       int passes);

}  // namespace shark::autonomy
