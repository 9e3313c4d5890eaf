// The camera cone detector end to end: a short training run on a tiny
// freshly rendered dataset learns (loss falls) and is deterministic; the
// SHIPPED model beats a threshold on fresh frames of held-out tracks; the
// evaluation's bookkeeping (bins, counts) is consistent.
#include <gtest/gtest.h>

#include <filesystem>
#include <stdexcept>
#include <string>
#include <utility>

#include "autonomy/perception/vision/yolo_detector.h"
#include "render/image_io.h"
#include "scenarios/camera_dataset.h"
#include "scenarios/detector_eval.h"

namespace shark::scenarios {
namespace {

const std::string kModel = SHARK_SOURCE_DIR "/autonomy/models/cone_detector.pt";
// Thresholds of the shipped-model check, well below what the shipped weights
// give: on these 10 frames of session 29's renderer (`shark eval detector
// --tracks 2 --frames-per-track 5 --seed 2000000`) mAP@0.5 0.922 (strict the
// same), recall < 10 m 100 % (34 boxes), precision 91 % at score 0.3; on the
// README's 200 frames of 10 held-out tracks mAP@0.5 0.812 (strict 0.807),
// recall < 10 m 98.5 %, precision 92 %. (On session 27's frames: 0.926 here,
// 0.809 there; the 20-epoch weights before them: 0.878 here, 0.752 there,
// against visible boxes.)
constexpr double kMinMap = 0.6;
// The full-resolution network (autonomy/models/cone_detector_full_res.pt,
// session 31's weights) on the same 10 frames: mAP@0.5 0.989 (strict 0.988),
// recall 96.5 %, precision 96.5 % at score 0.3; on 200 frames of 10 held-out
// tracks 0.929, on 100 tracks 0.905 (with the zoomed far band 0.939 and
// 0.952). (Session 29's weights: 0.982 here, 0.929 on the 10 tracks.)
const std::string kFullResModel = SHARK_SOURCE_DIR "/autonomy/models/cone_detector_full_res.pt";
constexpr double kMinMapFullRes = 0.85;
constexpr double kMinNearRecall = 0.9;
constexpr double kMinPrecision = 0.75;

// A fresh dataset folder in the temp directory.
std::string tiny_dataset(const std::string& name = "data", int tracks = 2, int frames = 4,
                         int val_tracks = 1, std::uint64_t seed = 4242, double near_start_m = 0.0) {
  const auto dir = std::filesystem::temp_directory_path() / ("shark_detector_eval_test_" + name);
  std::filesystem::remove_all(dir);
  CameraDatasetConfig cfg;
  cfg.tracks = tracks;
  cfg.frames_per_track = frames;
  cfg.val_tracks = val_tracks;
  cfg.seed = seed;
  cfg.near_start_m = near_start_m;
  write_camera_dataset(cfg, dir.string());
  return dir.string();
}

// The short training runs of these tests: 20 epochs of batch 4, validation
// once, after the last epoch.
autonomy::YoloTrainConfig short_run() {
  autonomy::YoloTrainConfig cfg;
  cfg.epochs = 20;
  cfg.batch = 4;
  cfg.warmup_iterations = 2;
  cfg.val_every = 100;
  return cfg;
}

TEST(DetectorTraining, ShortRunLowersTheLossAndIsDeterministic) {
  const std::string data = tiny_dataset();
  autonomy::YoloTrainConfig cfg = short_run();
  // 30 epochs (30 steps of the 4 images): since the CPU ground's frames
  // (session 29) 20 took the loss to 0.505 of the first epoch's, 30 to 0.48.
  cfg.epochs = 30;
  const auto tmp = std::filesystem::temp_directory_path();
  const std::string a = (tmp / "shark_detector_eval_test_a.pt").string();
  const std::string b = (tmp / "shark_detector_eval_test_b.pt").string();
  const autonomy::YoloTrainResult r = autonomy::train_yolo_detector(data, cfg, a);
  ASSERT_EQ(r.epochs.size(), 30u);
  EXPECT_EQ(r.train_images, 4u);
  EXPECT_EQ(r.val_images, 4u);
  EXPECT_GT(r.train_boxes, 10u);
  const double first = r.epochs.front().total, last = r.epochs.back().total;
  EXPECT_LT(last, 0.5 * first) << first << " -> " << last;
  EXPECT_LT(r.epochs.back().box, r.epochs.front().box);
  EXPECT_GE(r.final_val_map, 0.0);
  EXPECT_TRUE(std::filesystem::exists(a + ".json"));

  // The same seed, the same run.
  const autonomy::YoloTrainResult r2 = autonomy::train_yolo_detector(data, cfg, b);
  for (std::size_t i = 0; i < r.epochs.size(); ++i)
    EXPECT_EQ(r.epochs[i].total, r2.epochs[i].total) << i;
  autonomy::CameraImage img;
  img.width = 640;
  img.height = 480;
  img.rgb.assign(640 * 480 * 3, 90);
  autonomy::YoloConeDetector da(a), db(b);
  EXPECT_EQ(da.raw_output(img), db.raw_output(img));
}

// Random crops: a network of the frame's full resolution (640 x 480 input)
// trained on 320 x 240 crops learns as the resized one does (the loss falls
// to under half), the same seed gives the same run, and the model it writes
// takes the whole frame. Crops that are not whole cells or do not fit in the
// input are refused.
TEST(DetectorTraining, RandomCropsAtFullResolution) {
  const std::string data = tiny_dataset("crop_data");
  autonomy::YoloTrainConfig cfg = short_run();
  cfg.input_w = 640;
  cfg.input_h = 480;
  cfg.crop_w = 320;
  cfg.crop_h = 240;
  const auto tmp = std::filesystem::temp_directory_path();
  const std::string a = (tmp / "shark_detector_eval_test_crop_a.pt").string();
  const std::string b = (tmp / "shark_detector_eval_test_crop_b.pt").string();
  const autonomy::YoloTrainResult r = autonomy::train_yolo_detector(data, cfg, a);
  ASSERT_EQ(r.epochs.size(), 20u);
  const double first = r.epochs.front().total, last = r.epochs.back().total;
  EXPECT_LT(last, 0.5 * first) << first << " -> " << last;
  EXPECT_EQ(r.arch.input_w, 640);
  EXPECT_EQ(r.arch.input_h, 480);
  const autonomy::YoloTrainResult r2 = autonomy::train_yolo_detector(data, cfg, b);
  for (std::size_t i = 0; i < r.epochs.size(); ++i)
    EXPECT_EQ(r.epochs[i].total, r2.epochs[i].total) << i;
  autonomy::YoloConeDetector det(a);
  EXPECT_EQ(det.arch().input_w, 640);
  for (const auto& [w, h] : {std::pair{330, 240}, {320, 16}, {704, 240}, {320, 496}}) {
    autonomy::YoloTrainConfig bad = cfg;
    bad.crop_w = w;
    bad.crop_h = h;
    EXPECT_THROW(autonomy::train_yolo_detector(data, bad, b), std::runtime_error) << w << "x" << h;
  }
  autonomy::YoloTrainConfig bad_top = cfg;
  bad_top.crop_top_fraction = 1.5;
  EXPECT_THROW(autonomy::train_yolo_detector(data, bad_top, b), std::runtime_error);
}

// Fine-tuning: --init starts from a model's weights and anchors (a first
// epoch from there has a far lower loss than one from fresh weights), --extra
// adds another folder's training images; a model of another input size is
// refused by name.
TEST(DetectorTraining, FineTuneStartsFromTheModelAndTakesExtraData) {
  // Folders of its own: ctest runs the tests of this file in parallel.
  const std::string data = tiny_dataset("ft_data");
  const std::string extra = tiny_dataset("ft_extra", 1, 3, 0, 4343, 20.0);
  const auto tmp = std::filesystem::temp_directory_path();
  const autonomy::YoloTrainConfig cfg = short_run();
  const std::string base = (tmp / "shark_detector_eval_test_base.pt").string();
  const autonomy::YoloTrainResult r0 = autonomy::train_yolo_detector(data, cfg, base);
  autonomy::YoloTrainConfig ft = cfg;
  ft.epochs = 1;
  ft.learning_rate = 1e-5;
  ft.init_model = base;
  const std::string tuned = (tmp / "shark_detector_eval_test_tuned.pt").string();
  const autonomy::YoloTrainResult r1 = autonomy::train_yolo_detector(data, ft, tuned);
  EXPECT_EQ(r1.train_images, 4u);
  ASSERT_EQ(r1.epochs.size(), 1u);
  // Where the 20 epochs ended, not where fresh weights start.
  EXPECT_LT(r1.epochs[0].total, 0.6 * r0.epochs.front().total)
      << "fresh " << r0.epochs.front().total << ", after 20 epochs " << r0.epochs.back().total
      << ", from the model " << r1.epochs[0].total;
  ft.extra_train_dirs = {extra};
  const autonomy::YoloTrainResult r2 = autonomy::train_yolo_detector(data, ft, tuned);
  EXPECT_EQ(r2.train_images, 4u + 3u);
  EXPECT_GT(r2.train_boxes, r1.train_boxes);
  ft.input_w = 384;
  ft.input_h = 288;
  try {
    autonomy::train_yolo_detector(data, ft, tuned);
    FAIL() << "a 320x240 model was fine-tuned at 384x288";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("--input"), std::string::npos) << e.what();
  }
}

// Finds nothing: recall 0, every truth box counted once, mAP 0.
class NoDetector final : public autonomy::ConeDetector {
 public:
  std::vector<autonomy::ImageDetection> detect(const autonomy::CameraImage&) override { return {}; }
};

TEST(DetectorEval, BookkeepingWithoutDetections) {
  NoDetector none;
  DetectorEvalConfig cfg;
  cfg.tracks = 1;
  cfg.frames_per_track = 3;
  const DetectorEvalResult r = eval_detector(none, cfg);
  EXPECT_EQ(r.images, 3u);
  EXPECT_GT(r.boxes, 0u);
  EXPECT_EQ(r.all.truth, r.boxes);
  std::size_t sum = 0;
  for (const auto& b : r.bins) {
    sum += b.truth;
    EXPECT_EQ(b.found, 0u);
  }
  EXPECT_EQ(sum, r.boxes);
  EXPECT_EQ(r.map, 0.0);
  // Every truth box missed; nothing to ignore.
  std::size_t missed = 0;
  for (std::size_t k = 0; k < autonomy::kConeClasses; ++k) {
    EXPECT_EQ(r.missed[k], r.truth_per_class[k]);
    EXPECT_EQ(r.mislocated[k], 0u);
    for (std::size_t d = 0; d < autonomy::kConeClasses; ++d) EXPECT_EQ(r.confusion[k][d], 0u);
    EXPECT_LE(r.hidden[k], r.truth_per_class[k]);
    EXPECT_EQ(r.hidden_found[k], 0u);
    missed += r.missed[k];
  }
  EXPECT_EQ(missed, r.boxes);
  EXPECT_EQ(r.ignored, 0u);
  EXPECT_GT(r.unlabelled_cones, 0u);  // far cones under 12 visible px
  EXPECT_EQ(r.bins.size(), 5u);
  cfg.tracks = 0;
  EXPECT_THROW(eval_detector(none, cfg), std::invalid_argument);
}

// The shipped weights on 10 fresh frames of 2 held-out tracks (seeds
// 2,000,000-2,000,001, never used for training or the README's eval).
// Thresholds well below the README's full evaluation (see
// autonomy/models/README.md).
// Every box down to score 0.01, as the AP needs.
autonomy::YoloDetectorConfig all_boxes() {
  autonomy::YoloDetectorConfig dc;
  dc.score_threshold = 0.01;
  dc.max_detections = 300;
  return dc;
}

// The checks' frames: 5 of each of tracks 2,000,000 and 2,000,001.
DetectorEvalConfig check_frames() {
  DetectorEvalConfig cfg;
  cfg.tracks = 2;
  cfg.frames_per_track = 5;
  cfg.seed = 2000000;
  return cfg;
}

TEST(DetectorEval, ShippedModelOnHeldOutFrames) {
  autonomy::YoloConeDetector det(kModel, all_boxes());
  const DetectorEvalResult r = eval_detector(det, check_frames());
  EXPECT_GT(r.boxes, 50u);
  EXPECT_GE(r.map, kMinMap) << "mAP@0.5 " << r.map;
  // Near cones (< 10 m) are what the car steers by: found almost always.
  const std::size_t near_truth = r.bins[0].truth + r.bins[1].truth;
  const std::size_t near_found = r.bins[0].found + r.bins[1].found;
  ASSERT_GT(near_truth, 10u);
  EXPECT_GE(static_cast<double>(near_found) / near_truth, kMinNearRecall);
  EXPECT_GE(r.all.precision(), kMinPrecision);
  // The error breakdown accounts for every truth box and every detection at
  // the operating threshold.
  std::size_t found = 0, fp = 0;
  for (std::size_t k = 0; k < autonomy::kConeClasses; ++k) {
    std::size_t row = r.mislocated[k] + r.missed[k];
    for (std::size_t d = 0; d < autonomy::kConeClasses; ++d) row += r.confusion[k][d];
    EXPECT_EQ(row, r.truth_per_class[k]) << k;
    found += r.confusion[k][k];
    fp += r.fp_other_class[k] + r.fp_duplicate[k] + r.fp_mislocated[k] + r.fp_background[k];
  }
  EXPECT_EQ(found, r.all.found);
  EXPECT_EQ(fp, r.all.detected - r.all.correct);
  // Cones a nearer cone partly hides: some in these frames, a part of the
  // truth and of the found boxes of their class.
  std::size_t hidden = 0;
  for (std::size_t k = 0; k < autonomy::kConeClasses; ++k) {
    EXPECT_LE(r.hidden[k], r.truth_per_class[k]);
    EXPECT_LE(r.hidden_found[k], std::min(r.hidden[k], r.confusion[k][k]));
    hidden += r.hidden[k];
  }
  EXPECT_GT(hidden, 0u);
  // Leaving out detections of cones too small to label only removes false
  // positives: AP can only rise.
  EXPECT_GT(r.ignored, 0u);
  EXPECT_GE(r.map, r.map_strict);
  for (std::size_t k = 0; k < autonomy::kConeClasses; ++k) EXPECT_GE(r.ap[k], r.ap_strict[k]);
}

// The full-resolution network on the same frames: above its own threshold,
// and above the half-resolution network it was made to beat.
TEST(DetectorEval, FullResolutionModelBeatsTheHalfResolutionOne) {
  autonomy::YoloConeDetector full(kFullResModel, all_boxes()), half(kModel, all_boxes());
  ASSERT_EQ(full.arch().input_w, 640);
  ASSERT_EQ(half.arch().input_w, 320);
  const DetectorEvalResult rf = eval_detector(full, check_frames());
  const DetectorEvalResult rh = eval_detector(half, check_frames());
  EXPECT_EQ(rf.boxes, rh.boxes);
  EXPECT_GE(rf.map, kMinMapFullRes) << "mAP@0.5 " << rf.map;
  EXPECT_GT(rf.map, rh.map) << "full " << rf.map << ", half " << rh.map;
  EXPECT_GT(rf.all.found, rh.all.found);
}

// One rendered frame of held-out track 2,000,001 (a dataset folder `name`).
autonomy::CameraImage one_frame(const std::string& name) {
  const std::string data = tiny_dataset(name, 1, 1, 0, 2000001);
  for (const auto& e : std::filesystem::directory_iterator(data + "/images"))
    return render::read_png(e.path().string());
  return {};
}

autonomy::CameraImage mirror_image(const autonomy::CameraImage& img) {
  autonomy::CameraImage m = img;
  for (int y = 0; y < img.height; ++y)
    for (int x = 0; x < img.width; ++x)
      for (int c = 0; c < 3; ++c)
        m.rgb[(static_cast<std::size_t>(y) * img.width + x) * 3 + c] =
            img.rgb[(static_cast<std::size_t>(y) * img.width + (img.width - 1 - x)) * 3 + c];
  return m;
}

// b, the boxes of the mirror image of a frame `width` px wide, are a's mirrored.
void expect_mirrored(const std::vector<autonomy::ImageDetection>& a,
                     const std::vector<autonomy::ImageDetection>& b, int width) {
  ASSERT_GT(a.size(), 3u);
  ASSERT_EQ(a.size(), b.size());
  const double w1 = width - 1.0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].cls, b[i].cls) << i;
    EXPECT_NEAR(a[i].score, b[i].score, 1e-6) << i;
    EXPECT_NEAR(a[i].left_px, w1 - b[i].right_px, 1e-6) << i;
    EXPECT_NEAR(a[i].top_px, b[i].top_px, 1e-6) << i;
  }
}

// Test-time flip (YoloDetectorConfig::flip_tta): the boxes of a frame's
// mirror image are the frame's boxes mirrored (the two passes swap), and on
// the check frames it stays above the full-resolution threshold.
TEST(DetectorEval, FlipTtaIsMirrorSymmetric) {
  autonomy::YoloDetectorConfig tta = all_boxes();
  tta.flip_tta = true;
  tta.tta_fuse_iou = 0.95;
  autonomy::YoloConeDetector det(kFullResModel, tta);
  const DetectorEvalResult r = eval_detector(det, check_frames());
  EXPECT_GE(r.map, kMinMapFullRes) << "mAP@0.5 " << r.map;
  // A rendered frame and its mirror image.
  const autonomy::CameraImage img = one_frame("tta_data");
  ASSERT_GT(img.width, 0);
  expect_mirrored(det.detect(img), det.detect(mirror_image(img)), img.width);
}

// The far band zoomed 2x (YoloDetectorConfig::far_band_zoom, as
// scenarios/camera_cones_test_field.yaml runs the full-resolution network):
// a network at the frame's size gets a band pass only with the zoom, and on
// the check frames the band finds far cones the frame's own pixels miss
// (shipped weights: 39 of 39 beyond 20 m against 35; mAP@0.5 0.999 against
// 0.989).
TEST(DetectorEval, ZoomedBandFindsTheFarCones) {
  autonomy::YoloDetectorConfig unzoomed = autonomy::with_zoomed_far_band(all_boxes());
  unzoomed.far_band_zoom = 1.0;
  autonomy::YoloConeDetector plain(kFullResModel, unzoomed),
      zoom(kFullResModel, autonomy::with_zoomed_far_band(all_boxes()));
  const DetectorEvalResult rp = eval_detector(plain, check_frames());
  const DetectorEvalResult rz = eval_detector(zoom, check_frames());
  ASSERT_GT(rz.roi_first_row, 0);
  EXPECT_EQ(plain.band_rows(640, 480, rz.roi_first_row), std::make_pair(0, 0));
  const auto [lo, hi] = zoom.band_rows(640, 480, rz.roi_first_row);
  EXPECT_LE(lo, rz.roi_first_row - 16);
  EXPECT_GE(hi, rz.roi_first_row + 48 + 16);
  EXPECT_EQ((hi - lo) % 16, 0);
  const DetectorRangeBin& far_p = rp.bins.back();
  const DetectorRangeBin& far_z = rz.bins.back();
  ASSERT_GT(far_z.truth, 20u);
  EXPECT_GT(far_z.found, far_p.found)
      << "beyond 20 m: " << far_z.found << " and " << far_p.found << " of " << far_z.truth;
  EXPECT_GE(rz.map, kMinMapFullRes) << "mAP@0.5 " << rz.map;
  // The band's boxes are in full-frame pixels: their centres in the band's
  // rows (a box may reach a little past the rows the network saw, as YOLO
  // boxes past the frame's edges).
  const autonomy::CameraImage img = one_frame("zoom_data");
  ASSERT_GT(img.width, 0);
  const std::vector<autonomy::ImageDetection> band = zoom.detect_band(img, rz.roi_first_row);
  ASSERT_GT(band.size(), 2u);
  for (const autonomy::ImageDetection& d : band) {
    const double cy = 0.5 * (d.top_px + d.bottom_px);
    EXPECT_GE(cy, lo - 0.5);
    EXPECT_LE(cy, hi - 0.5);
    EXPECT_LT(d.left_px, d.right_px);
    EXPECT_LT(d.top_px, d.bottom_px);
  }
}

// The band's own flip (far_band_flip) with the main pass's (flip_tta): the
// whole detector is then mirror symmetric, the band included.
TEST(DetectorEval, ZoomedBandFlipIsMirrorSymmetric) {
  autonomy::YoloDetectorConfig dc = autonomy::with_zoomed_far_band(all_boxes());
  dc.flip_tta = true;
  dc.far_band_flip = true;
  autonomy::YoloConeDetector det(kFullResModel, dc);
  const autonomy::CameraImage img = one_frame("zoom_flip_data");
  ASSERT_GT(img.width, 0);
  const int row = 200;
  ASSERT_GT(det.band_rows(img.width, img.height, row).second, 0);
  expect_mirrored(det.detect_rows(img, row), det.detect_rows(mirror_image(img), row), img.width);
}

}  // namespace
}  // namespace shark::scenarios
