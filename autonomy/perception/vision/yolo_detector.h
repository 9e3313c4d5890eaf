// The learned camera cone detector: a small single-stage network of the
// YOLO family (the paper used YOLOv3, §II-C) that runs on one CPU core,
// implemented with libtorch. Training: `shark train detector`.
//
// Network (yolo_detector.cpp, the only libtorch translation unit here): the
// 640 x 480 frame is resized (area averaging) to the model's input, e.g.
// 320 x 240, RGB scaled to [0, 1]. Backbone of 3 x 3 convolutions, each
// with batch norm and leaky ReLU (0.1), with c = base_channels:
//     3 -> c s2, c -> 2c s2, 2c -> 2c, 2c -> 4c s2, 4c -> 4c   (P3, stride 8)
//     4c -> 8c s2, 8c -> 8c                                    (P4, stride 16)
// Two heads, YOLOv3's feature-pyramid shape cut down: P4 -> 1 x 1 conv to
// the stride-16 head; P4 -> 1 x 1 to 4c, nearest 2x up, concatenated with P3,
// 3 x 3 to 4c -> 1 x 1 conv to the stride-8 head (the small, far cones: a
// cone at 20 m is ~4 x 7 px in the frame). Each head has 3 anchors a cell
// (k-means of the training boxes, IoU distance; the 3 smallest at stride 8),
// and per anchor tx, ty, tw, th, objectness and 5 class logits, decoded as
// in yolo_decode.h. Then score threshold and per-class NMS.
//
// Training (YOLOv5-like targets, Jocher et al. 2020; yolo_targets.h): a truth
// box is assigned to every anchor whose width and height ratios are within 4x,
// in its cell and the two neighbouring cells nearest its centre (a slot two
// truths reach: YoloTargetSlots); box loss 1 - DIoU (Zheng et
// al., AAAI 2020) over assigned anchors, objectness BCE over all anchors with
// the target the assigned box's IoU (detached), class cross-entropy (softmax,
// as the detector reports class probabilities) over assigned anchors. Adam,
// linear warm-up then cosine decay, optional horizontal flips, optional random
// crops (a network of the frame's full resolution trained on 320 x 240 crops:
// autonomy/models/cone_detector_full_res.pt). One thread, torch::manual_seed
// and shark::Rng: the same seed, the same weights.
//
// Model file: libtorch archive of the weights plus "shark_yolo_version",
// "shark_yolo_arch" (input w, h, base channels, classes, anchors per head)
// and "shark_yolo_anchors" ([2, 3, 2] input px), so a loader rebuilds the
// network from the file alone.
#pragma once

#include <array>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "autonomy/perception/vision/cone_detector.h"

namespace shark::autonomy {

// The arithmetic of the detector's oneDNN path. Bf16: activations and
// weights rounded to bfloat16 (8 significant bits), products summed in float,
// bias, leaky ReLU and the heads' outputs in float; on a CPU with AVX-512 BF16
// (vdpbf16ps: two products per float lane) the convolutions take ~55 % of the
// f32 time. Measured on held-out frames (shark eval detector --precision):
// mAP@0.5 0.7519 against 0.7521 (10 tracks), 0.7381 against 0.7387 (30
// tracks), the same recall to 0.2 % in every range bin (docs/camera.md).
// Auto: Bf16 where the CPU has those instructions, else F32 (oneDNN would
// emulate them, slower than f32).
enum class DetectorPrecision { Auto, F32, Bf16 };

struct YoloDetectorConfig {
  double score_threshold = 0.3;  // objectness x class probability
  double nms_iou = 0.45;         // boxes of one class overlapping more than this are merged
  int max_detections = 100;
  // Inference with the batch norms folded into the convolutions, all run by
  // oneDNN (yolo_detector.cpp): the same outputs up to float rounding, ~40 %
  // less CPU per frame here (bench_detector). false: the trained modules.
  bool fused_inference = true;
  // ... and that network run on oneDNN directly (dnnl_yolo.h: weights
  // reordered once, the leaky ReLU a post-op of its convolution, activations
  // kept channels-last): the same numbers as through libtorch's
  // mkldnn_convolution, bit for bit, at less CPU. false: through libtorch.
  bool onednn_direct = true;
  // ... in this arithmetic (DetectorPrecision); the libtorch paths are f32.
  DetectorPrecision precision = DetectorPrecision::Auto;
  // detect_rows(): network input rows the network also sees above the first
  // row, so that boxes there come out as on the whole frame. Zero padding at
  // the cut changes every output whose receptive field reaches it: up to 55
  // input px for the stride-8 head (43 for stride 16) plus the 1.5 cells a
  // box centre may lie from its cell. Measured on 80 held-out frames (cut
  // at the horizon minus N input px): N = 56 gave the whole frame's mAP and
  // recall to 4 digits, N = 40 lost 14 points of recall at 15-20 m.
  int roi_context_px = 48;  // [input px]
  // Far band, detect_rows() only: a second pass of the same network at the
  // frame's full resolution (no resize) on the frame rows around the horizon,
  // where every far cone is. In the 320 x 240 input a cone beyond 20 m is
  // 2-4 x 3-6 px and IoU >= 0.5 needs sub-pixel boxes; at full resolution it
  // has the pixel size a cone at half its range has there. The band pass owns
  // the boxes whose bottom edge (ground contact) lies above frame row
  // first_row + far_band_rows, the half-resolution pass the ones below; then
  // per-class NMS on the union (duplicates at the seam). The band pass sees
  // far_band_context_px real frame rows above and below (zero padding at its
  // cuts, see roi_context_px), rounded out to whole 16-row cells. With the
  // shipped calibration (horizon row 207.5, camera 1.15 m up, fy 457 px)
  // first_row is 199; 40 rows put the seam at a contact ~17 m ahead and the
  // band pass runs on rows 160..271 (640 x 112 px, ~1.2x the half-resolution
  // pass's pixels). Measured on 200 held-out frames (shark eval detector
  // --tracks 10; detections on cones too small to label ignored): seam rows
  // 36/40/44/48 gave mAP@0.5 0.771/0.788/0.777/0.777 (context 32, blur 0.56;
  // 44 and more cost 10-15 m recall: at 13-15 m the band's boxes are a pixel
  // or two taller than the labels, 36 and less lose 15-20 m recall); context
  // 16/32/48 gave 0.765/0.788/0.789; the union rule (below) 0.764. 0: no band
  // pass (0.752). Default 0, off: in the closed loop the band changes nothing
  // (default scenario and camera_cones_test_field seeds 1-3 bit-identical:
  // the stack keeps cones within 20 m at min_score 0.5) and doubles the
  // detector's CPU (bench_detector 4.5 -> 9.5 ms a frame, the default
  // scenario's run 5.3 -> 6.6 s wall on one core); on 600 held-out frames it
  // lifts mAP@0.5 0.739 -> 0.777 (strict 0.736 -> 0.737) and recall beyond
  // 20 m 68.7 -> 80.0 %. 40 when the mAP matters.
  int far_band_rows = 0;         // [frame px] below first_row; 40 recommended when on
  int far_band_context_px = 32;  // [frame px] above and below the band
  // Gaussian blur of the band before the network (sigma, frame px): the net
  // learnt on area-averaged frames, whose sensor noise the 2 x 2 average
  // halves; sigma 0.56 px halves white noise too. Measured (as above):
  // sigma 0 / 0.56 / 0.8 gave 0.764 / 0.777 / 0.777 at 48 rows, 0.56 / 0.8
  // 0.788 / 0.786 at 40. 0: none.
  double far_band_blur_sigma_px = 0.56;  // [frame px]
  // The band pass's scores times this: the network sees full-resolution
  // pixels it was not trained on, and its far boxes at a given score are
  // right less often than the half-resolution pass's. Measured (as above, 40
  // rows): scale 1 / 0.7 / 0.6 / 0.5 gave mAP 0.788 / 0.786 / 0.784 / 0.782
  // and at score 0.3 recall 89.9 / 89.2 / 88.7 / 87.6 % at precision 71.4 /
  // 82.1 / 86.3 / 90.4 % (no band: 84.1 % at 89.8 %). The stack keeps boxes
  // from min_score 0.5 (camera_cone_perception.h): a band box then needs a
  // network score of 0.83.
  double far_band_score_scale = 0.6;
  // true: the band pass contributes every box, not only the far ones, and
  // per-class NMS alone picks between the passes' boxes of one cone.
  bool far_band_union = false;
  // The band pass's rows upsampled this many times (bilinear, zoom_rgb in
  // detector_data.h; the size rounded to whole 16 px cells) before the
  // network: 1 = the frame's own pixels. A network whose input is the
  // frame's size runs a band pass only with a zoom above 1: the full-
  // resolution network's far band at 2x is what a half-resolution network's
  // band at 1x is, a cone 40 m away as large as one at 20 m. Its weights
  // learnt such pixels from zoomed training crops (YoloTrainConfig::
  // crop_zoom_probability). Measured, session 31 (shark eval detector
  // --band-rows 48 --band-context 16 --band-zoom 2 --band-blur 0
  // --band-score-scale 1, the full-resolution weights; rows, context and
  // zoom chosen on 20 and 100 tracks from seed 3,000,000): mAP@0.5 on 100
  // held-out tracks 0.952 against 0.929 without the band for the weights
  // before (10 tracks); recall beyond 20 m 97.0 %. Zoom 1.5 / 1.75 / 3 on
  // the 20 tracks: 0.919 / 0.934 (with the band's flip) / 0.918 against
  // 0.927 at 2 (weights without zoomed crops). Band context 16 px gave the
  // same boxes as 32 at 75 % of the band's pixels. bench_detector
  // BM_DetectorFrameRoi/0/0/0/2: 11.3 ms a frame against 4.95 ms without.
  double far_band_zoom = 1.0;
  // The band pass also on the band's mirror image, the boxes fused
  // (tta_fuse_iou), as flip_tta does for the main pass. Measured with the
  // zoomed band and the shipped weights: 0.959 on 100 held-out tracks
  // against 0.952, at 17.9 ms a frame (BM_DetectorFrameRoi/0/0/0/3), over
  // the 15 ms budget: off.
  bool far_band_flip = false;
  // Test-time flip (off): the network also runs on the window's mirror
  // image, and the two passes' boxes, the mirrored ones mirrored back, are
  // fused (fuse_boxes, yolo_decode.h: boxes of one class overlapping by more
  // than tta_fuse_iou become their score-weighted mean at the mean score, a
  // box on its own keeps half its score) before the NMS. Measured with the
  // full-resolution weights (shark eval detector --flip-tta, session 30):
  // mAP@0.5 0.929 -> 0.936 on 10 held-out tracks, 0.905 -> 0.922 on 30, 0.896
  // -> 0.903 on the 20 tracks from seed 3,000,000 that chose tta_fuse_iou
  // (0.55 / 0.85 / 0.95 / no fusion: 0.890 / 0.900 / 0.903 / 0.901); detect()
  // 5.6 -> 11.5 ms a frame. A cone the two passes box a little differently
  // comes out at half its score, so at the stack's min_score 0.5 the flip
  // keeps the boxes both passes agree on: scenarios/camera_cones_test_field
  // runs with it (false positives 5/4/5 against 12/10/8 on seeds 1-3).
  bool flip_tta = false;
  double tta_fuse_iou = 0.95;
};

// c with the far band the full-resolution network was measured with (and
// scenarios/camera_cones_test_field.yaml runs): contacts 48 rows below the
// first row, zoom 2, context 16 px, no blur, scores as they are.
inline YoloDetectorConfig with_zoomed_far_band(YoloDetectorConfig c) {
  c.far_band_rows = 48;
  c.far_band_context_px = 16;
  c.far_band_zoom = 2.0;
  c.far_band_blur_sigma_px = 0.0;
  c.far_band_score_scale = 1.0;
  return c;
}

inline constexpr int kYoloHeads = 2;  // strides 8 and 16
inline constexpr int kYoloAnchorsPerHead = 3;
inline constexpr double kYoloStrides[kYoloHeads] = {8.0, 16.0};  // [input px]

struct YoloArch {
  int input_w = 320;       // [px] network input (the frame is resized to it)
  int input_h = 240;       // [px]
  int base_channels = 16;  // c of the backbone
  int classes = kConeClasses;
  // [head][anchor] (w, h) in input pixels; head 0 is stride 8, head 1 stride 16.
  std::array<std::array<std::array<double, 2>, kYoloAnchorsPerHead>, kYoloHeads> anchors{};
};

class YoloConeDetector final : public ConeDetector {
 public:
  // Loads weights written by the trainer; throws std::runtime_error naming
  // the file when it is missing or not a detector model.
  explicit YoloConeDetector(const std::string& model_path, const YoloDetectorConfig& cfg = {});
  ~YoloConeDetector() override;
  YoloConeDetector(const YoloConeDetector&) = delete;
  YoloConeDetector& operator=(const YoloConeDetector&) = delete;

  // libtorch inference without autograd on one intra-op thread (set
  // process-wide when the model loads). An empty image gives no boxes.
  std::vector<ImageDetection> detect(const CameraImage& image) override;
  // Boxes of the cones from frame row first_row down, as detect() finds
  // them: the network sees the frame from window_first_row(H, first_row)
  // (roi_context_px input rows higher, rounded up to the coarsest stride, 16
  // input px = 32 frame px at 640 x 480 -> 320 x 240), boxes in full-frame
  // pixels. Its cost scales with the rows it sees. With far_band_rows > 0
  // and first_row > 0 plus the full-resolution band pass (config above).
  std::vector<ImageDetection> detect_rows(const CameraImage& image, int first_row) override;
  // The first frame row detect_rows() looks at (0: the whole frame).
  int window_first_row(int image_h, int first_row) const;
  // Frame rows [first, last) the band pass of detect_rows(first_row) runs
  // the network on, context included; {0, 0} when there is no band pass
  // (off, first_row <= 0, a frame width not a multiple of 16, or a network
  // whose input is the frame's size: its main pass is at full resolution).
  std::pair<int, int> band_rows(int image_w, int image_h, int first_row) const;
  // The band pass alone: its boxes (every one, not only the far ones) in
  // full-frame pixels, scores times far_band_score_scale, after the score
  // threshold and per-class NMS; empty without a band pass.
  std::vector<ImageDetection> detect_band(const CameraImage& image, int first_row);

  const YoloArch& arch() const;
  const YoloDetectorConfig& config() const;
  // The arithmetic the network runs in (Auto resolved): "f32" or "bf16".
  const char* precision() const override;
  // The heads' raw outputs for `image`, head 0 then head 1, each laid out as
  // yolo_decode.h describes (for tests: a saved and reloaded model gives the
  // same numbers).
  std::vector<float> raw_output(const CameraImage& image);
  // Writes the model (same format as the trainer); throws on failure.
  void save(const std::string& path) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// Which truth a target slot (an anchor of a cell) trains on when the
// assignments of two truths meet there. Shared: both (YOLOv5's way; the
// slot's box is pulled between the two and its objectness takes the later
// one), so a gate's rear cone, a sliver beside its twin, shares every slot
// with the twin in a third of the start-gate frames. SmallestBox: the smaller
// box's (FCOS's rule), unless that leaves a truth without any slot.
// OwnSlotEach: shared, except that a truth sharing all of its slots takes
// the one of its centre cell on its best-fitting anchor for itself.
enum class YoloTargetSlots { Shared, SmallestBox, OwnSlotEach };

struct YoloTrainConfig {
  int epochs = 30;
  int batch = 16;
  double learning_rate = 0.002;     // Adam, peak (after warm-up)
  double final_lr_fraction = 0.05;  // cosine decay to this fraction of the peak
  int warmup_iterations = 200;
  std::uint64_t seed = 1;            // initial weights, shuffling, flips
  int input_w = 320, input_h = 240;  // [px]
  int base_channels = 16;
  int max_images = 0;        // 0: all of train.txt, else the first N
  int max_val_images = 300;  // validation mAP on at most this many of val.txt
  int val_every = 5;         // validation mAP every N epochs (and after the last)
  bool flip = true;          // horizontal flips with probability 0.5
  double box_gain = 0.05, obj_gain = 0.5, cls_gain = 0.05;  // loss weights
  double obj_balance_p3 = 4.0;  // stride-8 objectness weight (stride 16: 1), YOLOv5's
  int threads = 1;              // libtorch intra-op threads
  // Fine-tuning: start from this model's weights and anchors (its input
  // size and base channels must be the config's) instead of fresh weights
  // and k-means anchors. "": from scratch.
  std::string init_model;
  // More `shark dataset camera` folders whose train.txt images join the
  // training set (their val.txt is not read; validation stays DATA's).
  std::vector<std::string> extra_train_dirs;
  // Random crops (0 x 0: off). Each training image is seen a epoch as one
  // crop of crop_w x crop_h input px, drawn anew every time, its boxes
  // clipped to it (crop_yolo_labels; what keeps under crop_min_area_px is
  // left out). The network is fully convolutional, so it can then run at the
  // frame's full resolution (--input 640x480, no resize: a cone 20 m away is
  // 8 x 13 px instead of 4 x 7) for the training cost per image of a 320 x
  // 240 input. The crop's top row is drawn from [crop_top_fraction *
  // input_h, input_h - crop_h]: the rows above row 96 of 480 (0.2) are sky
  // above every inference window the shipped calibration gives (rows 96-479
  // for a 320 x 240 network, 144-479 at full resolution; docs/camera.md).
  int crop_w = 0, crop_h = 0;      // [input px], multiples of 16, within the input
  double crop_top_fraction = 0.2;  // of input_h
  double crop_min_area_px = 12.0;  // [input px^2] the labelling floor's pixel count
  // Zoomed crops (the far band's zoom at inference, far_band_zoom): with this
  // probability a crop is a region crop_zoom times smaller, upsampled
  // bilinearly to crop_w x crop_h as the band pass upsamples the band (its
  // boxes scaled with it; the labelling floor applies to the frame's
  // pixels). Its rows lie in [zoom_rows_lo, zoom_rows_hi) x input_h, around
  // the horizon where the far cones are. 0: off (no random draws).
  double crop_zoom_probability = 0.0;
  int crop_zoom = 2;
  double zoom_rows_lo = 0.3, zoom_rows_hi = 0.667;  // of input_h
  YoloTargetSlots target_slots = YoloTargetSlots::Shared;
  std::string command;  // recorded in MODEL.json
};

struct YoloEpochStats {
  int epoch = 0;
  double box = 0.0, obj = 0.0, cls = 0.0, total = 0.0;  // mean weighted loss parts
  double seconds = 0.0;                                 // wall time of the epoch
  double val_map = -1.0;  // mAP@0.5 on the validation images, -1 when not evaluated
};

struct YoloTrainResult {
  std::vector<YoloEpochStats> epochs;
  double final_val_map = -1.0;
  std::array<double, kConeClasses> final_val_ap{};
  std::size_t train_images = 0, val_images = 0, train_boxes = 0;
  YoloArch arch;
  double wall_s = 0.0;  // wall time of the whole run (loading included)
};

// Trains on a `shark dataset camera` folder (DATA/train.txt, DATA/val.txt,
// DATA/labels/*.txt) and writes out_path and out_path.json. Throws
// std::runtime_error on bad data (naming the file and line) or config.
// progress(stats) after each epoch; log(text) for other messages.
YoloTrainResult train_yolo_detector(
    const std::string& data_dir, const YoloTrainConfig& cfg, const std::string& out_path,
    const std::function<void(const YoloEpochStats&)>& progress = nullptr,
    const std::function<void(const std::string&)>& log = nullptr);

}  // namespace shark::autonomy
