// The camera detector's far band (YoloDetectorConfig::far_band_rows): the
// rows it runs on, far cones of a rendered frame found by the full-resolution
// pass with their boxes in full-frame pixels, and the merge of the two passes
// (each box from its pass, no duplicates). Named without the autonomy_
// prefix: it needs the renderer.
#include <gtest/gtest.h>

#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "autonomy/perception/vision/yolo_decode.h"
#include "autonomy/perception/vision/yolo_detector.h"
#include "render/labels.h"
#include "render/renderer.h"

namespace a = shark::autonomy;
namespace r = shark::render;
using shark::tracks::ConeColor;

namespace {

const std::string kModel = SHARK_SOURCE_DIR "/autonomy/models/cone_detector.pt";
// The stack's first row with the shipped calibration (horizon 207.46 - 8 px,
// camera_perception_roi_test).
constexpr int kFirstRow = 199;

// The band as measured best (yolo_detector.h); the default is off.
a::YoloDetectorConfig band_on() {
  a::YoloDetectorConfig c;
  c.far_band_rows = 40;
  return c;
}

struct Frame {
  a::CameraImage image;
  std::vector<r::ConeLabel> labels;
};

// Two lines of cones 3 m apart from 4 m to 16 m ahead (FSAC colours) and ten
// cones from 18 m to 31 m across the view: beyond 20 m a cone is a few pixels
// under the horizon.
const Frame& frame() {
  static const Frame f = [] {
    r::Scene scene;
    auto add = [&](double x, double y, ConeColor c) {
      r::SceneCone k;
      k.x_m = x;
      k.y_m = y;
      k.color = c;
      scene.cones.push_back(k);
    };
    for (double x = 4.0; x <= 16.0; x += 3.0) {
      add(x, 1.5, ConeColor::Red);
      add(x, -1.5, ConeColor::Blue);
    }
    // Far cones fanned out across the view, none hiding another.
    for (int i = 0; i < 10; ++i) {
      const double x = 18.0 + 1.4 * i, y = -7.0 + 1.6 * i;
      add(x, y, i % 2 == 0 ? ConeColor::Blue : ConeColor::Red);
    }
    r::OsMesaRenderer renderer(r::CameraConfig{});
    const shark::tracks::Pose2 car{0.0, 0.0, 0.0};
    Frame out;
    out.image = renderer.render(scene, car, 1.0);
    r::IdImage ids;
    renderer.render_ids(scene, car, ids);
    out.labels = r::label_cones(scene, renderer.camera(), car, ids);
    return out;
  }();
  return f;
}

a::ImageDetection as_box(const r::ConeLabel& l) {
  a::ImageDetection t;
  t.left_px = l.box.left;
  t.top_px = l.box.top;
  t.right_px = l.box.right;
  t.bottom_px = l.box.bottom;
  t.cls = l.cls;
  return t;
}

// Labelled cones beyond min_range_m that some box of their class (score >=
// min_score) overlaps at IoU >= 0.5.
int found_beyond(const std::vector<a::ImageDetection>& dets, double min_range_m, int* labelled,
                 double min_score = 0.3) {
  int found = 0;
  *labelled = 0;
  for (const r::ConeLabel& l : frame().labels) {
    if (l.range_m < min_range_m) continue;
    ++*labelled;
    for (const a::ImageDetection& d : dets)
      if (d.cls == l.cls && d.score >= min_score && a::box_iou(d, as_box(l)) >= 0.5) {
        ++found;
        break;
      }
  }
  return found;
}

bool same_box(const a::ImageDetection& p, const a::ImageDetection& q) {
  return p.cls == q.cls && p.left_px == q.left_px && p.top_px == q.top_px &&
         p.right_px == q.right_px && p.bottom_px == q.bottom_px && p.score == q.score;
}

bool contains(const std::vector<a::ImageDetection>& ds, const a::ImageDetection& d) {
  for (const a::ImageDetection& e : ds)
    if (same_box(e, d)) return true;
  return false;
}

TEST(DetectorBand, RowsItRunsOn) {
  a::YoloConeDetector det(kModel, band_on());
  // 199 - 32 context rows down to a multiple of 16; 199 + 40 + 32 up to one.
  EXPECT_EQ(det.band_rows(640, 480, kFirstRow), (std::pair<int, int>{160, 272}));
  // Near the bottom: cut at the frame's last whole cell, >= 32 rows.
  EXPECT_EQ(det.band_rows(640, 480, 470), (std::pair<int, int>{432, 480}));
  EXPECT_EQ(det.band_rows(640, 480, 20), (std::pair<int, int>{0, 96}));
  // No horizon (the whole frame), a width the strides do not divide: no band.
  EXPECT_EQ(det.band_rows(640, 480, 0), (std::pair<int, int>{0, 0}));
  EXPECT_EQ(det.band_rows(630, 480, kFirstRow), (std::pair<int, int>{0, 0}));
  a::YoloConeDetector none(kModel);  // the default: no band
  EXPECT_EQ(none.band_rows(640, 480, kFirstRow), (std::pair<int, int>{0, 0}));
  EXPECT_TRUE(none.detect_band(frame().image, kFirstRow).empty());
  EXPECT_TRUE(det.detect_band(a::CameraImage{}, kFirstRow).empty());
}

// A network that takes the frame at its own size (the full-resolution
// model) has no band pass at zoom 1 (far_band_zoom): detect_rows() is its
// window pass alone.
TEST(DetectorBand, NoneForAFullResolutionNetworkUnzoomed) {
  const std::string full_res = SHARK_SOURCE_DIR "/autonomy/models/cone_detector_full_res.pt";
  a::YoloConeDetector det(full_res, band_on());
  a::YoloConeDetector plain(full_res);
  ASSERT_EQ(det.arch().input_w, 640);
  EXPECT_EQ(det.band_rows(640, 480, kFirstRow), (std::pair<int, int>{0, 0}));
  EXPECT_TRUE(det.detect_band(frame().image, kFirstRow).empty());
  const std::vector<a::ImageDetection> with = det.detect_rows(frame().image, kFirstRow);
  const std::vector<a::ImageDetection> without = plain.detect_rows(frame().image, kFirstRow);
  ASSERT_GE(without.size(), 10u);
  ASSERT_EQ(with.size(), without.size());
  for (const a::ImageDetection& d : without) EXPECT_TRUE(contains(with, d));
}

TEST(DetectorBand, BadConfigIsRefused) {
  for (int field = 0; field < 7; ++field) {
    a::YoloDetectorConfig c = band_on();
    if (field == 0) c.far_band_rows = -1;
    if (field == 1) c.far_band_context_px = -1;
    if (field == 2) c.far_band_blur_sigma_px = -0.1;
    if (field == 3) c.far_band_score_scale = 0.0;
    if (field == 4) c.far_band_zoom = 0.5;
    if (field == 5) c.far_band_zoom = 4.5;
    if (field == 6) c.tta_fuse_iou = 1.5;
    EXPECT_THROW(a::YoloConeDetector(kModel, c), std::runtime_error) << field;
  }
}

// The full-resolution pass finds the far cones the half-resolution pass
// misses, boxes in full-frame pixels (they match the frame's label boxes).
TEST(DetectorBand, FindsFarConesInFullFramePixels) {
  const Frame& f = frame();
  a::YoloConeDetector det(kModel, band_on());
  a::YoloConeDetector half(kModel);  // no band
  const std::vector<a::ImageDetection> band = det.detect_band(f.image, kFirstRow);
  ASSERT_FALSE(band.empty());
  for (const a::ImageDetection& d : band) {  // in the band's rows, not shifted by 160
    EXPECT_GE(0.5 * (d.top_px + d.bottom_px), 160.0 - 0.5);
    EXPECT_LE(0.5 * (d.top_px + d.bottom_px), 272.0 - 0.5);
  }
  int far_labels = 0, far_labels_half = 0;
  const int by_band = found_beyond(band, 17.0, &far_labels);
  const int by_half = found_beyond(half.detect_rows(f.image, kFirstRow), 17.0, &far_labels_half);
  ASSERT_GE(far_labels, 8);
  // Measured: 6 of the 8 labelled cones beyond 17 m (7 by the half-resolution
  // pass on this clean frame; on the varied frames of shark eval detector the
  // band finds 82 % beyond 20 m, the half-resolution pass 67 %).
  EXPECT_GE(by_band, far_labels * 2 / 3) << by_band << " of " << far_labels;
  EXPECT_GE(by_half, 1);
  // And the merged output keeps them.
  int n = 0;
  EXPECT_GE(found_beyond(det.detect_rows(f.image, kFirstRow), 17.0, &n), by_band - 1);
  EXPECT_EQ(n, far_labels);
}

// detect_rows() = band boxes with contacts above the seam + half-resolution
// boxes below it, per-class NMS on the union: every box from one of the two
// passes on its side of the seam, no two boxes of a class overlapping more
// than nms_iou, no labelled cone found more often than by its pass.
TEST(DetectorBand, MergesThePassesWithoutDuplicates) {
  const Frame& f = frame();
  a::YoloConeDetector det(kModel, band_on());
  a::YoloConeDetector half(kModel);  // no band
  const std::vector<a::ImageDetection> merged = det.detect_rows(f.image, kFirstRow);
  const std::vector<a::ImageDetection> band = det.detect_band(f.image, kFirstRow);
  const std::vector<a::ImageDetection> low = half.detect_rows(f.image, kFirstRow);
  const double seam = kFirstRow + det.config().far_band_rows - 0.5;
  std::size_t from_band = 0, from_half = 0;
  for (const a::ImageDetection& d : merged) {
    if (d.bottom_px < seam) {
      EXPECT_TRUE(contains(band, d)) << "box at (" << d.left_px << ", " << d.top_px << ")";
      ++from_band;
    } else {
      EXPECT_TRUE(contains(low, d)) << "box at (" << d.left_px << ", " << d.top_px << ")";
      ++from_half;
    }
  }
  EXPECT_GE(from_band, 8u);
  EXPECT_GE(from_half, 8u);
  for (std::size_t i = 0; i < merged.size(); ++i)
    for (std::size_t j = i + 1; j < merged.size(); ++j) {
      if (merged[i].cls != merged[j].cls) continue;
      EXPECT_LE(a::box_iou(merged[i], merged[j]), det.config().nms_iou) << i << " " << j;
    }
  // The merge adds no second box of a cone: per labelled cone no more boxes
  // of its class match it than in the pass whose side of the seam it is on.
  auto hits = [](const std::vector<a::ImageDetection>& ds, const r::ConeLabel& l) {
    int n = 0;
    for (const a::ImageDetection& d : ds)
      n += d.cls == l.cls && d.score >= 0.3 && a::box_iou(d, as_box(l)) >= 0.5 ? 1 : 0;
    return n;
  };
  for (const r::ConeLabel& l : f.labels)
    EXPECT_LE(hits(merged, l), l.box.bottom < seam ? hits(band, l) : hits(low, l))
        << "cone at " << l.range_m << " m";
  // Near cones are the half-resolution pass's, as without the band.
  int near_labels = 0, near_off = 0;
  EXPECT_EQ(found_beyond(merged, 0.0, &near_labels) - found_beyond(merged, 17.5, &near_off),
            found_beyond(low, 0.0, &near_labels) - found_beyond(low, 17.5, &near_off));
}

}  // namespace
