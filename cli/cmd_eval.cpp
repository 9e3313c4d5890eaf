// shark eval colour|lidar|detector|fig15: the figures issues 4, 5 and 7 ask
// for, on held-out generated tracks (scenarios/eval.h,
// scenarios/detector_eval.h, scenarios/fig15.h).
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "autonomy/perception/vision/yolo_detector.h"
#include "cli/args.h"
#include "cli/commands.h"
#include "render/labels.h"
#include "scenarios/config_io.h"
#include "scenarios/detector_eval.h"
#include "scenarios/eval.h"
#include "scenarios/fig15.h"

namespace shark::cli {

namespace {

const char* kUsage =
    "usage: shark eval <colour|lidar|detector|fig15> ...\n"
    "  colour MODEL --tracks N [--seed S] [--scheme fsac|fsg] [--csv FILE]\n"
    "  lidar --tracks N [--preset vlp16|hdl32|os64] [--seed S] [--csv FILE]\n"
    "  detector MODEL --tracks N [--seed S] [--frames-per-track K] [--csv FILE]\n"
    "  fig15 [SCENARIO] --tracks N [--seed S] [--out DIR] [--bin-m 1|2]\n";

const char* kFig15Help =
    "usage: shark eval fig15 [SCENARIO] --tracks N [options]\n"
    "The paper's Fig. 15 in the closed loop: the whole stack drives FSAC (two laps) on\n"
    "held-out generated tracks, and the colour accuracy of the LiDAR colour CNN, of the\n"
    "camera detector and of the cone map (its cones within 20 m at every LiDAR scan) is\n"
    "measured against range (paper: CNN 76.76 % within 10 m). Each detection is matched\n"
    "to the nearest true cone within 0.5 m (one to one, the true pose of its step); its\n"
    "colour is right when the true cone stands on that side (orange cones by their side\n"
    "of the centerline; big orange only on big orange). Matched cones without a colour\n"
    "are counted as uncoloured, outside the accuracy. Writes DIR/fig15.csv, fig15.json,\n"
    "fig15.png and resolved.yaml; the table on stdout, one line per track on stderr.\n"
    "Exit 0.\n"
    "  SCENARIO          the run (default scenarios/full_stack_test_field.yaml); its\n"
    "                    track is replaced by {generate: {seed}} per track\n"
    "  --tracks N        held-out tracks (required)\n"
    "  --seed S          first track seed (default 1000000: far from the colour CNN's\n"
    "                    training seeds 1-90 and the detector's 1-170)\n"
    "  --out DIR         output folder (default runs/fig15)\n"
    "  --bin-m B         range bin width in m, 1 or 2 (default 2), bins out to 20 m\n"
    "  --time-limit S    simulated seconds per track (default 300)\n"
    "  --set KEY=VALUE   override a scenario field (repeatable; as shark run)\n"
    "  --jobs N          worker processes, each running every N-th track (default: all\n"
    "                    cores; the same figures and files for any N; 1: this process)\n"
    "  --no-plot         skip fig15.png\n";

const char* kDetectorHelp =
    "usage: shark eval detector MODEL --tracks N [options]\n"
    "Camera cone detector (shark train detector) on fresh frames of held-out generated\n"
    "tracks, rendered in memory as shark dataset camera makes them: AP@0.5 per class and\n"
    "mAP@0.5 (VOC all-point; all detections with score >= 0.01), and recall and precision\n"
    "by range at the operating threshold (class-aware, IoU >= 0.5). Target mAP >= 0.95.\n"
    "  --tracks N            held-out tracks (required)\n"
    "  --seed S              first track seed (default 1000000, far from the training seeds)\n"
    "  --frames-per-track K  frames per track (default 20)\n"
    "  --score T             operating score threshold of the range table (default 0.3)\n"
    "  --scheme fsac|fsg     cone colours (default fsac)\n"
    "  --boxes whole|visible|amodal\n"
    "                        the truth boxes, as shark dataset camera --boxes (default\n"
    "                        whole)\n"
    "  --band-rows N         far band of the detector (YoloDetectorConfig::far_band_rows,\n"
    "                        frame px below the ROI's first row; 0: off; default: the\n"
    "                        stack's, 0; 40 measured best for the half-resolution network)\n"
    "  --band-context N      its context rows above and below (frame px; default: the\n"
    "                        stack's)\n"
    "  --band-blur S         Gaussian blur of the band, sigma in frame px (0: none)\n"
    "  --band-score-scale F  the band's scores times F (0 < F <= 1)\n"
    "  --band-zoom Z         the band upsampled Z times (1..4; default 1) before the network:\n"
    "                        for a network at the frame's full resolution, which has no\n"
    "                        band pass at zoom 1\n"
    "  --zoom-band           the far band as scenarios/camera_cones_test_field.yaml runs the\n"
    "                        full-resolution network: --band-rows 48 --band-context 16\n"
    "                        --band-zoom 2 --band-blur 0 --band-score-scale 1 (band options\n"
    "                        after it override)\n"
    "  --nms-iou F           boxes of one class overlapping more than F are merged\n"
    "                        (YoloDetectorConfig::nms_iou; default: the stack's)\n"
    "  --flip-tta            also run the network on the mirror image and fuse the boxes\n"
    "                        (YoloDetectorConfig::flip_tta; twice the CPU)\n"
    "  --band-union          every box of both passes, NMS alone merges them\n"
    "  --band-flip           the band pass also on the band's mirror image, boxes fused\n"
    "  --precision P         the network's arithmetic: auto (default: bf16 where the CPU\n"
    "                        has AVX-512 BF16, else f32) | f32 | bf16\n"
    "  --strict              a detection on a cone too small to label (< 12 visible px)\n"
    "                        is a false positive (default: left out, as VOC's difficult\n"
    "                        objects; the strict mAP is printed either way)\n"
    "  --csv FILE            also write the range table as CSV\n"
    "The detector runs as the closed loop runs it (the rows below the horizon, and the\n"
    "far band). Also printed: the error breakdown per class at the operating threshold\n"
    "(scenarios/detector_eval.h: truth boxes found, taken for another class, mislocated\n"
    "or missed; false positives on another class, duplicates, mislocated, background), and\n"
    "the recall of the cones a nearer cone partly hides against the others'.\n";

const char* kColourHelp =
    "usage: shark eval colour MODEL --tracks N [options]\n"
    "Colour accuracy of a trained CNN (shark train colour) against range, on samples made\n"
    "like shark dataset colour on held-out generated tracks (the paper's Fig. 15: 76.76 %\n"
    "within 10 m; target >= 97 %). A cone is right when the arg max of (padding, left,\n"
    "right) is its label. Exit 0.\n"
    "  --tracks N          held-out tracks (required)\n"
    "  --seed S            first track seed (default 1000000, far from the training seeds)\n"
    "  --scheme fsac|fsg   cone colours (default fsac)\n"
    "  --scan-every k      take every k-th LiDAR revolution (default 1)\n"
    "  --lidar PRESET      vlp16|hdl32|os64 (default vlp16)\n"
    "  --width A:B         each track's width from A..B m (default 3:5; A alone fixes it)\n"
    "  --cone-spacing A:B  each track's cone spacing from A..B m (default 3:5)\n"
    "  --jobs N            worker processes making the samples (default: all cores)\n"
    "  --csv FILE          also write the table as CSV\n";

const char* kLidarHelp =
    "usage: shark eval lidar --tracks N [options]\n"
    "LiDAR cone detection on held-out generated tracks, driven on ground truth: recall and\n"
    "precision by range bin (one-to-one matching within 0.5 m, against the true cones in the\n"
    "sensor's field, occluded ones included) and the position error of matched cones.\n"
    "  --tracks N          tracks (required)\n"
    "  --preset P          vlp16|hdl32|os64 (default vlp16)\n"
    "  --seed S            first track seed (default 1000000)\n"
    "  --scan-every k      take every k-th LiDAR revolution (default 5)\n"
    "  --truth-at-firing-time 0|1  1: true cones from the car's pose when their azimuth\n"
    "                      fired (motion distortion out of the figures); 0 (default): in\n"
    "                      the body frame at the scan's stamp, the detector's contract\n"
    "  --csv FILE          also write the table as CSV\n";

struct Common {
  long long tracks = -1;
  long long seed = static_cast<long long>(scenarios::kHeldOutSeed);
  long long every = -1;
  std::string csv;
};

// Parses the shared options; returns false on an option it does not know.
bool common_option(Common& c, const std::string& k, const std::string& v) {
  if (k == "--tracks")
    c.tracks = to_int(k, v);
  else if (k == "--seed")
    c.seed = to_int(k, v);
  else if (k == "--scan-every")
    c.every = to_int(k, v);
  else if (k == "--csv")
    c.csv = v;
  else
    return false;
  return true;
}

void check(const Common& c, const char* verb) {
  if (c.tracks < 1)
    throw std::runtime_error(std::string(verb) + ": --tracks N (N >= 1) is required");
  if (c.seed < 0) throw std::runtime_error(std::string(verb) + ": --seed must be >= 0");
  if (c.every == 0 || c.every < -1)
    throw std::runtime_error(std::string(verb) + ": --scan-every must be >= 1");
}

std::string range_name(const scenarios::RangeBin& b) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g-%g m", b.lo_m, b.hi_m);
  return buf;
}

int eval_colour(int argc, char** argv) {
  Common c;
  std::string model;
  scenarios::ColourDatasetConfig cfg;
  cfg.jobs = default_jobs();
  for (ArgWalker a(argc, argv, "eval colour"); a.next();) {
    const std::string& k = a.arg();
    if (a.is_help()) {
      std::printf("%s", kColourHelp);
      return 0;
    }
    if (!a.is_option()) {
      if (!model.empty()) throw std::runtime_error("eval colour: unexpected '" + k + "'");
      model = k;
      continue;
    }
    const std::string v = a.value();
    if (common_option(c, k, v)) continue;
    if (k == "--scheme") {
      if (v == "fsac")
        cfg.scheme = tracks::ColorScheme::FSAC;
      else if (v == "fsg")
        cfg.scheme = tracks::ColorScheme::FSG;
      else
        throw std::runtime_error("--scheme must be fsac or fsg, got '" + v + "'");
    } else if (k == "--lidar") {
      cfg.drive.lidar_preset = v;
    } else if (k == "--width") {
      to_range(k, v, cfg.width_min_m, cfg.width_max_m);
    } else if (k == "--cone-spacing") {
      to_range(k, v, cfg.spacing_min_m, cfg.spacing_max_m);
    } else if (k == "--jobs") {
      cfg.jobs = job_count(k, v);
    } else {
      a.unknown();
    }
  }
  if (model.empty()) throw std::runtime_error("eval colour: MODEL is required");
  check(c, "eval colour");
  sim::lidar_preset(cfg.drive.lidar_preset);
  // Only checked here, loaded after the samples are made: the sample
  // workers fork from this process before libtorch has started any threads.
  if (!std::filesystem::exists(model))
    throw std::runtime_error("eval colour: model " + model + " not found");
  cfg.tracks = static_cast<int>(c.tracks);
  cfg.seed = static_cast<std::uint64_t>(c.seed);
  cfg.drive.scan_every = c.every > 0 ? static_cast<int>(c.every) : 1;
  const bool tty = isatty(STDERR_FILENO) != 0;
  const auto samples = scenarios::generate_colour_dataset(cfg, [&](int d, int n, std::size_t s) {
    if (tty) std::fprintf(stderr, "\rtrack %d/%d, %zu samples", d, n, s);
  });
  if (tty) std::fprintf(stderr, "\n");
  const autonomy::ColourNet net(model);
  const scenarios::ColourEvalResult r = scenarios::eval_colour(net, samples);
  std::printf("colour accuracy, %zu samples from %d held-out tracks (seeds %lld..%lld)\n",
              r.samples, cfg.tracks, c.seed, c.seed + c.tracks - 1);
  std::printf("%-10s %8s %10s\n", "range", "cones", "accuracy");
  std::ofstream csv;
  if (!c.csv.empty()) {
    csv.open(c.csv);
    if (!csv) throw std::runtime_error("eval colour: cannot write " + c.csv);
    csv << "range_lo_m,range_hi_m,cones,correct,accuracy\n";
  }
  auto row = [&](const std::string& name, const scenarios::ColourEvalBin& b) {
    std::printf("%-10s %8zu %9.2f %%\n", name.c_str(), b.cones, 100.0 * b.accuracy());
    if (csv)
      csv << b.range.lo_m << ',' << b.range.hi_m << ',' << b.cones << ',' << b.correct << ','
          << b.accuracy() << '\n';
  };
  for (const auto& b : r.bins) row(range_name(b.range), b);
  row("< 10 m", r.within_10m);
  row("all", r.all);
  std::printf("within 10 m: %.2f %% (paper 76.76 %%, target >= 97 %%)\n",
              100.0 * r.within_10m.accuracy());
  return 0;
}

int eval_lidar(int argc, char** argv) {
  Common c;
  scenarios::LidarEvalConfig cfg;
  for (ArgWalker a(argc, argv, "eval lidar"); a.next();) {
    const std::string& k = a.arg();
    if (a.is_help()) {
      std::printf("%s", kLidarHelp);
      return 0;
    }
    if (!a.is_option()) throw std::runtime_error("eval lidar: unexpected '" + k + "'");
    const std::string v = a.value();
    if (common_option(c, k, v)) continue;
    if (k == "--preset")
      cfg.drive.lidar_preset = v;
    else if (k == "--truth-at-firing-time") {
      if (v != "0" && v != "1") throw std::runtime_error(k + " takes 0 or 1");
      cfg.truth_at_firing_time = v == "1";
    } else
      a.unknown();
  }
  check(c, "eval lidar");
  sim::lidar_preset(cfg.drive.lidar_preset);
  cfg.tracks = static_cast<int>(c.tracks);
  cfg.seed = static_cast<std::uint64_t>(c.seed);
  cfg.drive.scan_every = c.every > 0 ? static_cast<int>(c.every) : 5;
  const bool tty = isatty(STDERR_FILENO) != 0;
  const scenarios::LidarEvalResult r = scenarios::eval_lidar(cfg, [&](int d, int n, std::size_t s) {
    if (tty) std::fprintf(stderr, "\rtrack %d/%d, %zu scans", d, n, s);
  });
  if (tty) std::fprintf(stderr, "\n");
  std::printf("LiDAR cone detection (%s), %zu scans from %d tracks (seeds %lld..%lld), truth %s\n",
              cfg.drive.lidar_preset.c_str(), r.scans, cfg.tracks, c.seed, c.seed + c.tracks - 1,
              cfg.truth_at_firing_time ? "at firing time" : "at the stamp");
  std::printf("%-10s %8s %8s %9s %10s\n", "range", "truth", "detected", "recall", "precision");
  std::ofstream csv;
  if (!c.csv.empty()) {
    csv.open(c.csv);
    if (!csv) throw std::runtime_error("eval lidar: cannot write " + c.csv);
    csv << "range_lo_m,range_hi_m,truth,found,detected,correct,recall,precision\n";
  }
  for (const auto& b : r.bins) {
    std::printf("%-10s %8zu %8zu %7.2f %% %8.2f %%\n", range_name(b.range).c_str(), b.truth,
                b.detected, 100.0 * b.recall(), 100.0 * b.precision());
    if (csv)
      csv << b.range.lo_m << ',' << b.range.hi_m << ',' << b.truth << ',' << b.found << ','
          << b.detected << ',' << b.correct << ',' << b.recall() << ',' << b.precision() << '\n';
  }
  std::printf("position error of %zu matched cones: mean %.3f m, rms %.3f m, bias (%.3f, %.3f) m\n",
              r.matched, r.mean_error_m, r.rms_error_m, r.bias_x_m, r.bias_y_m);
  return 0;
}

int eval_detector(int argc, char** argv) {
  Common c;
  std::string model;
  scenarios::DetectorEvalConfig cfg;
  autonomy::YoloDetectorConfig dc;  // the stack's, but for the score threshold below
  for (ArgWalker a(argc, argv, "eval detector"); a.next();) {
    const std::string& k = a.arg();
    if (a.is_help()) {
      std::printf("%s", kDetectorHelp);
      return 0;
    }
    if (!a.is_option()) {
      if (!model.empty()) throw std::runtime_error("eval detector: unexpected '" + k + "'");
      model = k;
      continue;
    }
    if (k == "--strict") {
      cfg.ignore_unlabelled_cones = false;
      continue;
    }
    if (k == "--band-union") {
      dc.far_band_union = true;
      continue;
    }
    if (k == "--flip-tta") {
      dc.flip_tta = true;
      continue;
    }
    if (k == "--zoom-band") {  // the full-resolution network as camera_cones_test_field runs it
      dc = autonomy::with_zoomed_far_band(dc);
      continue;
    }
    if (k == "--band-flip") {
      dc.far_band_flip = true;
      continue;
    }
    const std::string v = a.value();
    if (k == "--scan-every") a.unknown();  // the detector eval takes frames, not scans
    if (common_option(c, k, v)) continue;
    if (k == "--frames-per-track") {
      const long long f = to_int(k, v);
      if (f < 1 || f > 100000) throw std::runtime_error(k + " must be in 1..100000");
      cfg.frames_per_track = static_cast<int>(f);
    } else if (k == "--score") {
      cfg.score_threshold = to_double(k, v);
      if (!(cfg.score_threshold >= 0.01 && cfg.score_threshold <= 1.0))
        throw std::runtime_error("--score must be in [0.01, 1], got " + v);
    } else if (k == "--band-rows" || k == "--band-context") {
      const long long n = to_int(k, v);
      if (n < 0 || n > 480) throw std::runtime_error(k + " must be in 0..480, got " + v);
      (k == "--band-rows" ? dc.far_band_rows : dc.far_band_context_px) = static_cast<int>(n);
    } else if (k == "--band-zoom") {
      dc.far_band_zoom = to_double(k, v);
      if (!(dc.far_band_zoom >= 1.0 && dc.far_band_zoom <= 4.0))
        throw std::runtime_error(k + " must be in [1, 4], got " + v);
    } else if (k == "--band-score-scale") {
      dc.far_band_score_scale = to_double(k, v);
      if (!(dc.far_band_score_scale > 0.0 && dc.far_band_score_scale <= 1.0))
        throw std::runtime_error("--band-score-scale must be in (0, 1], got " + v);
    } else if (k == "--tta-fuse-iou") {
      dc.tta_fuse_iou = to_double(k, v);
    } else if (k == "--nms-iou") {
      dc.nms_iou = to_double(k, v);
      if (!(dc.nms_iou > 0.0 && dc.nms_iou <= 1.0))
        throw std::runtime_error("--nms-iou must be in (0, 1], got " + v);
    } else if (k == "--band-blur") {
      dc.far_band_blur_sigma_px = to_double(k, v);
      if (!(dc.far_band_blur_sigma_px >= 0.0 && dc.far_band_blur_sigma_px <= 10.0))
        throw std::runtime_error("--band-blur must be in [0, 10], got " + v);
    } else if (k == "--precision") {
      if (v == "auto")
        dc.precision = autonomy::DetectorPrecision::Auto;
      else if (v == "f32")
        dc.precision = autonomy::DetectorPrecision::F32;
      else if (v == "bf16")
        dc.precision = autonomy::DetectorPrecision::Bf16;
      else
        throw std::runtime_error("--precision must be auto, f32 or bf16, got '" + v + "'");
    } else if (k == "--boxes") {
      cfg.frames.labels.boxes = render::parse_label_box_rule(v);
    } else if (k == "--scheme") {
      if (v == "fsac")
        cfg.frames.scheme = tracks::ColorScheme::FSAC;
      else if (v == "fsg")
        cfg.frames.scheme = tracks::ColorScheme::FSG;
      else
        throw std::runtime_error("--scheme must be fsac or fsg, got '" + v + "'");
    } else {
      a.unknown();
    }
  }
  if (model.empty()) throw std::runtime_error("eval detector: MODEL is required");
  check(c, "eval detector");
  cfg.tracks = static_cast<int>(c.tracks);
  cfg.seed = static_cast<std::uint64_t>(c.seed);
  // Low threshold: the whole precision-recall curve for the AP.
  dc.score_threshold = 0.01;
  dc.max_detections = 300;
  autonomy::YoloConeDetector det(model, dc);
  const bool tty = isatty(STDERR_FILENO) != 0;
  const scenarios::DetectorEvalResult r =
      scenarios::eval_detector(det, cfg, [&](std::size_t d, std::size_t n) {
        if (tty) std::fprintf(stderr, "\rframe %zu/%zu", d, n);
      });
  if (tty) std::fprintf(stderr, "\n");
  std::printf(
      "camera cone detector %s (input %dx%d), %zu frames of %d held-out tracks (seeds "
      "%lld..%lld), %zu boxes\n",
      model.c_str(), det.arch().input_w, det.arch().input_h, r.images, cfg.tracks, c.seed,
      c.seed + c.tracks - 1, r.boxes);
  if (dc.far_band_rows > 0)
    std::printf(
        "far band: %d rows below the first row %d, zoom %.2f, context %d px, blur %.2f px, scores "
        "x %.2f, %s\n",
        dc.far_band_rows, r.roi_first_row, dc.far_band_zoom, dc.far_band_context_px,
        dc.far_band_blur_sigma_px, dc.far_band_score_scale,
        dc.far_band_union ? "union of both passes" : "far contacts from the band");
  else
    std::printf("far band: off\n");
  std::printf("arithmetic: %s; truth boxes: %s\n", det.precision(),
              render::label_box_rule_name(cfg.frames.labels.boxes));
  static const char* kNames[] = {"blue", "yellow", "red", "orange", "big_orange"};
  for (int k = 0; k < autonomy::kConeClasses; ++k)
    if (r.truth_per_class[static_cast<std::size_t>(k)] > 0)
      std::printf("  AP@0.5 %-10s %.4f  (%zu boxes)\n", kNames[k],
                  r.ap[static_cast<std::size_t>(k)],
                  r.truth_per_class[static_cast<std::size_t>(k)]);
  std::printf(
      "mAP@0.5 %.4f (target >= 0.95)%s\n", r.map,
      cfg.ignore_unlabelled_cones ? ", detections on cones too small to label ignored" : "");
  std::printf("strict (every detection off a labelled cone false): mAP@0.5 %.4f, AP", r.map_strict);
  for (int k = 0; k < autonomy::kConeClasses; ++k)
    if (r.truth_per_class[static_cast<std::size_t>(k)] > 0)
      std::printf(" %s %.4f", kNames[k], r.ap_strict[static_cast<std::size_t>(k)]);
  std::printf("\n%zu visible cones too small to label (< %d px), %zu detections on them%s\n",
              r.unlabelled_cones, cfg.frames.labels.min_visible_px, r.ignored,
              cfg.ignore_unlabelled_cones ? " (ignored)" : "");
  std::printf("at score >= %.2f:\n%-10s %8s %8s %9s %10s\n", cfg.score_threshold, "range", "truth",
              "detected", "recall", "precision");
  std::ofstream csv;
  if (!c.csv.empty()) {
    csv.open(c.csv);
    if (!csv) throw std::runtime_error("eval detector: cannot write " + c.csv);
    csv << "range_lo_m,range_hi_m,truth,found,detected,correct,recall,precision\n";
  }
  auto row = [&](const std::string& name, const scenarios::DetectorRangeBin& b) {
    std::printf("%-10s %8zu %8zu %7.2f %% %8.2f %%\n", name.c_str(), b.truth, b.detected,
                100.0 * b.recall(), 100.0 * b.precision());
    if (csv)
      csv << b.lo_m << ',' << b.hi_m << ',' << b.truth << ',' << b.found << ',' << b.detected << ','
          << b.correct << ',' << b.recall() << ',' << b.precision() << '\n';
  };
  for (const auto& b : r.bins) {
    char name[32];
    if (std::isfinite(b.hi_m))
      std::snprintf(name, sizeof name, "%g-%g m", b.lo_m, b.hi_m);
    else
      std::snprintf(name, sizeof name, "%g+ m", b.lo_m);
    row(name, b);
  }
  row("all", r.all);
  std::printf(
      "errors at score >= %.2f (truth: found / as another class / mislocated / missed;\n"
      "false positives: on another class / duplicate / mislocated / background):\n",
      cfg.score_threshold);
  for (std::size_t k = 0; k < autonomy::kConeClasses; ++k) {
    if (r.truth_per_class[k] == 0) continue;
    std::size_t other = 0;
    std::string as;
    for (std::size_t d = 0; d < autonomy::kConeClasses; ++d) {
      if (d == k || r.confusion[k][d] == 0) continue;
      other += r.confusion[k][d];
      as +=
          std::string(as.empty() ? "" : ", ") + kNames[d] + " " + std::to_string(r.confusion[k][d]);
    }
    std::printf("  %-10s truth %4zu / %3zu%s / %3zu / %3zu; fp %3zu / %3zu / %3zu / %3zu\n",
                kNames[k], r.confusion[k][k], other, as.empty() ? "" : (" (" + as + ")").c_str(),
                r.mislocated[k], r.missed[k], r.fp_other_class[k], r.fp_duplicate[k],
                r.fp_mislocated[k], r.fp_background[k]);
  }
  std::printf("recall at score >= %.2f of cones a nearer cone partly hides / of the others:\n",
              cfg.score_threshold);
  for (std::size_t k = 0; k < autonomy::kConeClasses; ++k) {
    if (r.truth_per_class[k] == 0) continue;
    const std::size_t n = r.truth_per_class[k] - r.hidden[k];
    const std::size_t f = r.confusion[k][k] - r.hidden_found[k];
    auto pct = [](std::size_t a, std::size_t b) { return b > 0 ? 100.0 * a / b : 0.0; };
    std::printf("  %-10s %4zu / %4zu (%5.1f %%)   %5zu / %5zu (%5.1f %%)\n", kNames[k],
                r.hidden_found[k], r.hidden[k], pct(r.hidden_found[k], r.hidden[k]), f, n,
                pct(f, n));
  }
  std::printf("detect() %.2f ms per frame (wall, this run; see bench_detector)\n",
              r.mean_detect_ms);
  return 0;
}

std::string percent_cell(const scenarios::Fig15Bin& b) {
  char buf[48];
  if (b.coloured)
    std::snprintf(buf, sizeof buf, "%7.3f %% %7zu", 100.0 * b.accuracy(), b.coloured);
  else
    std::snprintf(buf, sizeof buf, "%9s %7zu", "-", b.coloured);
  return buf;
}

int eval_fig15(int argc, char** argv) {
  std::string scenario_path =
      std::string(SHARK_SOURCE_DIR) + "/scenarios/full_stack_test_field.yaml";
  bool have_scenario = false;
  long long tracks = -1;
  long long seed = static_cast<long long>(scenarios::kHeldOutSeed);
  std::string out = "runs/fig15";
  std::vector<std::string> sets;
  bool plot = true;
  scenarios::Fig15Config cfg;
  cfg.jobs = default_jobs();
  for (ArgWalker a(argc, argv, "eval fig15"); a.next();) {
    const std::string& k = a.arg();
    if (a.is_help()) {
      std::printf("%s", kFig15Help);
      return 0;
    }
    if (!a.is_option()) {
      if (have_scenario) throw std::runtime_error("eval fig15: unexpected '" + k + "'");
      scenario_path = k;
      have_scenario = true;
      continue;
    }
    if (k == "--no-plot") {
      plot = false;
      continue;
    }
    if (k != "--tracks" && k != "--seed" && k != "--out" && k != "--bin-m" && k != "--time-limit" &&
        k != "--set" && k != "--jobs")
      a.unknown();
    const std::string v = a.value();
    if (k == "--jobs") {
      cfg.jobs = job_count(k, v);
    } else if (k == "--tracks") {
      tracks = to_int(k, v);
    } else if (k == "--seed") {
      seed = to_int(k, v);
    } else if (k == "--out") {
      if (v.empty()) throw std::runtime_error("--out needs a folder");
      out = v;
    } else if (k == "--bin-m") {
      if (v != "1" && v != "2") throw std::runtime_error("--bin-m must be 1 or 2, got '" + v + "'");
      cfg.bin_m = v == "1" ? 1.0 : 2.0;
    } else if (k == "--time-limit") {
      cfg.time_limit_s = to_double(k, v);
      if (!(cfg.time_limit_s > 0.0 && cfg.time_limit_s <= 3600.0))
        throw std::runtime_error("--time-limit must be in (0, 3600] s, got " + v);
    } else {
      sets.push_back(v);
    }
  }
  if (tracks < 1 || tracks > 100000)
    throw std::runtime_error("eval fig15: --tracks N (1 <= N <= 100000) is required");
  if (seed < 0) throw std::runtime_error("eval fig15: --seed must be >= 0");
  cfg.scenario = scenarios::load_scenario(scenario_path);
  for (const std::string& a : sets) scenarios::apply_override(cfg.scenario, a);
  scenarios::validate(cfg.scenario);
  cfg.tracks = static_cast<int>(tracks);
  cfg.seed = static_cast<std::uint64_t>(seed);
  const scenarios::Fig15Result r =
      scenarios::run_fig15(cfg, [&](int done, int n, const scenarios::Fig15Track& t) {
        std::fprintf(stderr,
                     "track %d/%d %s (seed %llu): %s%s%s, %zu laps, %.1f s simulated, %zu LiDAR "
                     "scans, %zu camera frames\n",
                     done, n, t.track.c_str(), static_cast<unsigned long long>(t.seed),
                     t.result.c_str(), t.result == "pass" ? "" : " - ",
                     t.result == "pass" ? "" : t.reason.c_str(), t.laps, t.sim_time_s, t.frames[0],
                     t.frames[1]);
      });
  const bool plotted = scenarios::write_fig15(out, r, cfg, plot);
  std::printf(
      "Fig. 15: colour accuracy against range, scenario %s on %d held-out generated track%s "
      "(seeds %lld..%lld)\n",
      cfg.scenario.name.c_str(), cfg.tracks, cfg.tracks == 1 ? "" : "s", seed, seed + tracks - 1);
  std::printf("%-10s %17s %17s %17s\n", "range", "LiDAR CNN (n)", "camera (n)", "map (n)");
  using scenarios::Fig15Source;
  const auto& L = r.curve(Fig15Source::Lidar);
  const auto& C = r.curve(Fig15Source::Camera);
  const auto& M = r.curve(Fig15Source::Map);
  auto row = [&](const std::string& name, const scenarios::Fig15Bin& l,
                 const scenarios::Fig15Bin& c, const scenarios::Fig15Bin& m) {
    std::printf("%-10s %17s %17s %17s\n", name.c_str(), percent_cell(l).c_str(),
                percent_cell(c).c_str(), percent_cell(m).c_str());
  };
  for (std::size_t i = 0; i < L.bins.size(); ++i) {
    char name[32];
    std::snprintf(name, sizeof name, "%g-%g m", L.bins[i].lo_m, L.bins[i].hi_m);
    row(name, L.bins[i], C.bins[i], M.bins[i]);
  }
  row("<= 10 m", L.near, C.near, M.near);
  row("< 20 m", L.all, C.all, M.all);
  std::printf(
      "uncoloured within 20 m: LiDAR %zu, camera %zu, map %zu; unmatched: LiDAR %zu, camera "
      "%zu, map %zu\n",
      L.all.uncoloured(), C.all.uncoloured(), M.all.uncoloured(), L.all.unmatched, C.all.unmatched,
      M.all.unmatched);
  std::printf("LiDAR CNN within 10 m: %.3f %% (paper 76.76 %%)\n", 100.0 * L.near.accuracy());
  std::printf("wrote %s/fig15.csv, fig15.json, resolved.yaml%s\n", out.c_str(),
              plot && plotted ? ", fig15.png" : "");
  return 0;
}

}  // namespace

int cmd_eval(int argc, char** argv) {
  if (argc < 1 || std::string(argv[0]) == "--help" || std::string(argv[0]) == "-h") {
    std::printf("%s", kUsage);
    return argc < 1 ? 2 : 0;
  }
  try {
    const std::string kind = argv[0];
    if (kind == "colour") return eval_colour(argc - 1, argv + 1);
    if (kind == "lidar") return eval_lidar(argc - 1, argv + 1);
    if (kind == "detector") return eval_detector(argc - 1, argv + 1);
    if (kind == "fig15") return eval_fig15(argc - 1, argv + 1);
    throw std::runtime_error("eval: unknown kind '" + kind +
                             "' (colour, lidar, detector or fig15)");
  } catch (const std::exception& e) {
    std::fprintf(stderr, "shark eval: %s\n", e.what());
    return 2;
  }
}

}  // namespace shark::cli
