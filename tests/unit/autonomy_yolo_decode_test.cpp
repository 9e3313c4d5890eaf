// YOLO head decoding, per-class NMS and the AP@0.5 computation, on
// hand-made head outputs and boxes with values worked out by hand.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "autonomy/perception/vision/detector_metrics.h"
#include "autonomy/perception/vision/yolo_decode.h"

namespace shark::autonomy {
namespace {

constexpr int kDepth = 5 + kConeClasses;

// One head: 1 anchor (8 x 16 input px), 2 x 3 grid (rows x cols), stride 8;
// every cell's objectness logit -20 (nothing) unless set.
struct Head {
  std::vector<float> data = std::vector<float>(2 * 3 * kDepth, 0.0f);
  Head() {
    for (int cell = 0; cell < 6; ++cell) data[static_cast<std::size_t>(cell * kDepth + 4)] = -20.f;
  }
  float* cell(int row, int col) { return data.data() + (row * 3 + col) * kDepth; }
  YoloHead view() const {
    YoloHead h;
    h.data = data.data();
    h.anchors = 1;
    h.grid_h = 2;
    h.grid_w = 3;
    h.stride = 8.0;
    h.anchor_wh = {{8.0, 16.0}};
    return h;
  }
};

TEST(YoloDecode, BoxClassAndScoreFromLogits) {
  Head h;
  float* p = h.cell(1, 2);
  p[0] = 0.0f;                   // sigmoid 0.5 -> centre offset 0.5 cell
  p[1] = std::log(3.0f);         // sigmoid 0.75 -> offset 1.0 cell
  p[2] = 0.0f;                   // (2 * 0.5)^2 = 1 x anchor w
  p[3] = std::log(1.0f / 3.0f);  // sigmoid 0.25 -> (0.5)^2 = 0.25 x anchor h
  p[4] = std::log(0.9f / 0.1f);  // objectness 0.9
  p[5 + 1] = std::log(3.0f);     // yellow: e^ln3 / (4 + 3) = 3/7
  // Input 24 x 16, image 48 x 32: scale 2.
  const auto d = decode_yolo({h.view()}, kConeClasses, 24, 16, 48, 32, 0.1);
  ASSERT_EQ(d.size(), 1u);
  const double cx = (0.5 + 2) * 8.0, cy = (1.0 + 1) * 8.0, w = 8.0, hh = 4.0;
  EXPECT_NEAR(d[0].left_px, (cx - w / 2) * 2.0 - 0.5, 1e-5);
  EXPECT_NEAR(d[0].right_px, (cx + w / 2) * 2.0 - 0.5, 1e-5);
  EXPECT_NEAR(d[0].top_px, (cy - hh / 2) * 2.0 - 0.5, 1e-5);
  EXPECT_NEAR(d[0].bottom_px, (cy + hh / 2) * 2.0 - 0.5, 1e-5);
  EXPECT_EQ(d[0].cls, 1);
  EXPECT_NEAR(d[0].class_prob[1], 3.0 / 7.0, 1e-6);
  EXPECT_NEAR(d[0].class_prob[0], 1.0 / 7.0, 1e-6);
  double sum = 0.0;
  for (double q : d[0].class_prob) sum += q;
  EXPECT_NEAR(sum, 1.0, 1e-12);
  EXPECT_NEAR(d[0].score, 0.9 * 3.0 / 7.0, 1e-6);
  EXPECT_NEAR(d[0].contact_v_px(), d[0].bottom_px, 0.0);

  // Above the score: dropped.
  EXPECT_TRUE(decode_yolo({h.view()}, kConeClasses, 24, 16, 48, 32, 0.39).empty());
  EXPECT_EQ(decode_yolo({h.view()}, kConeClasses, 24, 16, 48, 32, 0.38).size(), 1u);
}

TEST(YoloDecode, CentreStaysWithinOneAndAHalfCells) {
  Head h;
  float* p = h.cell(0, 0);
  p[0] = 50.0f;   // sigmoid -> 1: offset 1.5 cells
  p[1] = -50.0f;  // sigmoid -> 0: offset -0.5 cells
  p[2] = 50.0f;   // w -> 4 x anchor
  p[4] = 10.0f;
  const auto d = decode_yolo({h.view()}, kConeClasses, 24, 16, 24, 16, 0.01);
  ASSERT_EQ(d.size(), 1u);
  EXPECT_NEAR(0.5 * (d[0].left_px + d[0].right_px) + 0.5, 1.5 * 8.0, 1e-4);
  EXPECT_NEAR(0.5 * (d[0].top_px + d[0].bottom_px) + 0.5, -0.5 * 8.0, 1e-4);
  EXPECT_NEAR(d[0].right_px - d[0].left_px, 32.0, 1e-4);
}

ImageDetection box(double l, double t, double r, double b, int cls, double score) {
  ImageDetection d;
  d.left_px = l;
  d.top_px = t;
  d.right_px = r;
  d.bottom_px = b;
  d.cls = cls;
  d.score = score;
  d.class_prob[static_cast<std::size_t>(cls)] = 1.0;
  return d;
}

TEST(YoloNms, IouByHand) {
  // 10x10 and the same shifted by 5: intersection 50, union 150.
  EXPECT_NEAR(box_iou(box(0, 0, 10, 10, 0, 1), box(5, 0, 15, 10, 0, 1)), 1.0 / 3.0, 1e-12);
  EXPECT_EQ(box_iou(box(0, 0, 10, 10, 0, 1), box(10, 0, 20, 10, 0, 1)), 0.0);
  EXPECT_NEAR(box_iou(box(0, 0, 4, 4, 0, 1), box(0, 0, 4, 4, 1, 1)), 1.0, 1e-12);
}

TEST(YoloNms, SuppressesWithinAClassOnlyAndSortsByScore) {
  std::vector<ImageDetection> d = {
      box(0, 0, 10, 10, 0, 0.6),                             // suppressed by the 0.9 one (IoU 0.82)
      box(0, 0, 10, 11, 0, 0.9), box(0, 0, 10, 10, 1, 0.5),  // other class: kept
      box(5, 0, 15, 10, 0, 0.7),  // IoU 1/3 with the 0.9 box (<= 0.45): kept
      box(40, 40, 50, 50, 2, 0.95)};
  const auto k = nms_per_class(d, 0.45, 100);
  ASSERT_EQ(k.size(), 4u);
  EXPECT_DOUBLE_EQ(k[0].score, 0.95);
  EXPECT_DOUBLE_EQ(k[1].score, 0.9);
  EXPECT_DOUBLE_EQ(k[2].score, 0.7);
  EXPECT_DOUBLE_EQ(k[3].score, 0.5);
  EXPECT_EQ(k[3].cls, 1);
  // A stricter NMS drops the 1/3-overlap box too; max_detections caps.
  EXPECT_EQ(nms_per_class(d, 0.3, 100).size(), 3u);
  EXPECT_EQ(nms_per_class(d, 0.45, 2).size(), 2u);
}

TEST(YoloFuse, TwoPassesBoxesByHand) {
  // One cone in both passes (IoU 100 / 110 > 0.55): the score-weighted mean box
  // and the mean score. A box only one pass found: half its score. Another
  // class on the same pixels: its own cluster.
  ImageDetection a = box(0, 0, 10, 10, 0, 0.9), b = box(0, 0, 10, 11, 0, 0.6);
  b.class_prob = {0.5, 0.0, 0.5, 0.0, 0.0};
  const std::vector<ImageDetection> d = {b, box(40, 40, 50, 50, 2, 0.8), a,
                                         box(0, 0, 10, 10, 1, 0.4)};
  const auto f = fuse_boxes(d, 0.55, 2);
  ASSERT_EQ(f.size(), 3u);
  EXPECT_DOUBLE_EQ(f[0].score, 0.75);
  EXPECT_EQ(f[0].cls, 0);
  EXPECT_NEAR(f[0].bottom_px, (0.9 * 10 + 0.6 * 11) / 1.5, 1e-12);
  EXPECT_NEAR(f[0].class_prob[0], (0.9 + 0.6 * 0.5) / 1.5, 1e-12);
  EXPECT_NEAR(f[0].class_prob[2], 0.6 * 0.5 / 1.5, 1e-12);
  EXPECT_DOUBLE_EQ(f[1].score, 0.4);  // 0.8 / 2
  EXPECT_EQ(f[1].cls, 2);
  EXPECT_DOUBLE_EQ(f[2].score, 0.2);  // class 1: not fused with class 0
  EXPECT_EQ(f[2].cls, 1);
  // Over the threshold nothing fuses: every box alone, half its score.
  const auto g = fuse_boxes(d, 0.95, 2);
  ASSERT_EQ(g.size(), 4u);
  EXPECT_DOUBLE_EQ(g[0].score, 0.45);
  // One pass: a box keeps its score.
  EXPECT_DOUBLE_EQ(fuse_boxes({a}, 0.55, 1)[0].score, 0.9);
}

TEST(DetectorMetrics, ApByHand) {
  ApAccumulator acc(0.5);
  const std::vector<TruthBox> truth = {{0, 0, 10, 10, 0}, {20, 0, 30, 10, 0}};
  // Scores 0.9 TP, 0.8 FP (nowhere), 0.7 TP: P/R = (1, .5), (.5, .5), (2/3, 1).
  acc.add_image(
      {box(0, 0, 10, 10, 0, 0.9), box(50, 50, 60, 60, 0, 0.8), box(21, 0, 31, 10, 0, 0.7)}, truth);
  // All-point interpolated: 0.5 x 1 + 0.5 x 2/3.
  EXPECT_NEAR(acc.ap(0), 0.5 + 0.5 * 2.0 / 3.0, 1e-12);
  EXPECT_EQ(acc.truth_count(0), 2u);
  EXPECT_NEAR(acc.map(), acc.ap(0), 1e-12);  // only class 0 has truth

  // A second image with a class-1 box found perfectly and a duplicate of it.
  acc.add_image({box(0, 0, 10, 10, 1, 0.6), box(0, 0, 10, 10, 1, 0.5)}, {{0, 0, 10, 10, 1}});
  EXPECT_NEAR(acc.ap(1), 1.0, 1e-12);  // the duplicate comes after full recall
  EXPECT_NEAR(acc.map(), 0.5 * (acc.ap(0) + 1.0), 1e-12);
}

TEST(DetectorMetrics, MatchingIsClassAwareAndOneToOne) {
  const std::vector<TruthBox> truth = {{0, 0, 10, 10, 0}};
  const auto m = match_detections({box(0, 0, 10, 10, 1, 0.9), box(0, 0, 10, 10, 0, 0.5),
                                   box(0, 0, 10, 9, 0, 0.8), box(0, 0, 10, 4, 0, 0.95)},
                                  truth, 0.5);
  EXPECT_EQ(m[0], -1);  // wrong class
  EXPECT_EQ(m[3], -1);  // IoU 0.4
  EXPECT_EQ(m[2], 0);   // best score among the class-0 boxes that overlap enough
  EXPECT_EQ(m[1], -1);  // the truth box is taken
}

}  // namespace
}  // namespace shark::autonomy
