#include "scenarios/detector_eval.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "autonomy/perception/vision/detector_metrics.h"
#include "autonomy/perception/vision/yolo_decode.h"
#include "render/renderer.h"

namespace shark::scenarios {

// From scenarios/calibration.h, which cannot be included beside eval.h (both
// define a RangeBin).
autonomy::HomographyCamera homography_camera(const render::CameraModel& cam);

namespace {

// Per-track frame stream, salted apart from the dataset's (the seeds differ
// anyway: held-out tracks).
constexpr std::uint64_t kEvalRngSalt = 0xDE7EC7E5A1ull;

std::size_t bin_of(const std::vector<DetectorRangeBin>& bins, double range_m) {
  for (std::size_t i = 0; i < bins.size(); ++i)
    if (range_m >= bins[i].lo_m && range_m < bins[i].hi_m) return i;
  return bins.size() - 1;
}

// The camera's ground homography from exact projections of ground points
// (what `shark calibrate camera` measures, without its pixel error).
autonomy::GroundHomography exact_homography(const render::CameraModel& cam) {
  std::vector<autonomy::GroundPointPair> pairs;
  for (const auto& [x, y] : {std::pair{4.0, 2.5}, {4.0, -2.5}, {20.0, 4.0}, {20.0, -4.0}}) {
    const auto uv = cam.project_body(Eigen::Vector3d(x, y, 0.0));
    if (!uv) throw std::invalid_argument("eval detector: the camera does not see the ground");
    pairs.push_back({uv->x(), uv->y(), x, y});
  }
  return autonomy::GroundHomography::fit(pairs, homography_camera(cam), "exact projections");
}

// d has at least half its area inside one of the boxes.
bool on_any(const autonomy::ImageDetection& d, const std::vector<autonomy::TruthBox>& boxes) {
  const double area = (d.right_px - d.left_px) * (d.bottom_px - d.top_px);
  if (!(area > 0.0)) return false;
  for (const autonomy::TruthBox& b : boxes) {
    const double w = std::min(d.right_px, b.right_px) - std::max(d.left_px, b.left_px);
    const double h = std::min(d.bottom_px, b.bottom_px) - std::max(d.top_px, b.top_px);
    if (w > 0.0 && h > 0.0 && w * h >= 0.5 * area) return true;
  }
  return false;
}

// The error breakdown of one frame (DetectorEvalResult::confusion etc.).
void tally_errors(const std::vector<autonomy::ImageDetection>& op,
                  const std::vector<autonomy::TruthBox>& truth, const std::vector<int>& match,
                  const std::vector<bool>& found, double iou_threshold, DetectorEvalResult& r) {
  constexpr double kLocIou = 0.1;
  auto iou = [](const autonomy::ImageDetection& d, const autonomy::TruthBox& t) {
    autonomy::ImageDetection b;
    b.left_px = t.left_px;
    b.top_px = t.top_px;
    b.right_px = t.right_px;
    b.bottom_px = t.bottom_px;
    return autonomy::box_iou(d, b);
  };
  for (std::size_t j = 0; j < truth.size(); ++j) {
    const auto t = static_cast<std::size_t>(truth[j].cls);
    if (found[j]) {
      ++r.confusion[t][t];
      continue;
    }
    double best_other = 0.0, best_same = 0.0;
    int other_cls = -1;
    for (const autonomy::ImageDetection& d : op) {
      const double v = iou(d, truth[j]);
      if (d.cls == truth[j].cls) {
        best_same = std::max(best_same, v);
      } else if (v > best_other) {
        best_other = v;
        other_cls = d.cls;
      }
    }
    if (best_other >= iou_threshold)
      ++r.confusion[t][static_cast<std::size_t>(other_cls)];
    else if (best_same >= kLocIou)
      ++r.mislocated[t];
    else
      ++r.missed[t];
  }
  for (std::size_t i = 0; i < op.size(); ++i) {
    if (match[i] >= 0) continue;
    const auto c = static_cast<std::size_t>(op[i].cls);
    double best_other = 0.0, best_same = 0.0;
    for (const autonomy::TruthBox& t : truth) {
      double& best = t.cls == op[i].cls ? best_same : best_other;
      best = std::max(best, iou(op[i], t));
    }
    if (best_same >= iou_threshold)
      ++r.fp_duplicate[c];
    else if (best_other >= iou_threshold)
      ++r.fp_other_class[c];
    else if (std::max(best_same, best_other) >= kLocIou)
      ++r.fp_mislocated[c];
    else
      ++r.fp_background[c];
  }
}

}  // namespace

DetectorEvalResult eval_detector(autonomy::ConeDetector& detector, const DetectorEvalConfig& cfg,
                                 const std::function<void(std::size_t, std::size_t)>& progress) {
  if (cfg.tracks < 1) throw std::invalid_argument("eval detector: tracks must be >= 1");
  if (cfg.frames_per_track < 1)
    throw std::invalid_argument("eval detector: frames_per_track must be >= 1");
  if (!(cfg.iou_threshold > 0.0 && cfg.iou_threshold <= 1.0))
    throw std::invalid_argument("eval detector: iou_threshold must be in (0, 1]");
  if (!(cfg.score_threshold >= 0.0 && cfg.score_threshold <= 1.0))
    throw std::invalid_argument("eval detector: score_threshold must be in [0, 1]");
  validate(cfg.frames);

  DetectorEvalResult r;
  const double inf = std::numeric_limits<double>::infinity();
  for (const auto& [lo, hi] :
       {std::pair{0.0, 5.0}, {5.0, 10.0}, {10.0, 15.0}, {15.0, 20.0}, {20.0, inf}}) {
    DetectorRangeBin b;
    b.lo_m = lo;
    b.hi_m = hi;
    r.bins.push_back(b);
  }
  r.all.lo_m = 0.0;
  r.all.hi_m = inf;
  autonomy::ApAccumulator acc(cfg.iou_threshold), strict(cfg.iou_threshold);
  render::LabelConfig any_px = cfg.frames.labels;
  any_px.min_visible_px = 1;
  render::OsMesaRenderer renderer(cfg.frames.camera);
  const render::CameraModel& cam = renderer.camera();
  if (cfg.roi) {
    if (!(cfg.roi_margin_px >= 0.0 && std::isfinite(cfg.roi_margin_px)))
      throw std::invalid_argument("eval detector: roi_margin_px must be >= 0");
    r.roi_first_row = autonomy::detector_roi_first_row(exact_homography(cam), cfg.roi_margin_px);
  }
  const std::size_t total =
      static_cast<std::size_t>(cfg.tracks) * static_cast<std::size_t>(cfg.frames_per_track);
  double detect_s = 0.0;
  for (int ti = 0; ti < cfg.tracks; ++ti) {
    const std::uint64_t tseed = cfg.seed + static_cast<std::uint64_t>(ti);
    tracks::GeneratorConfig g = cfg.frames.generator;
    g.scheme = cfg.frames.scheme;
    const tracks::Track track = tracks::generate_track(tseed, g);
    const std::vector<render::SceneCone> base = render::cones_from_track(track);
    Rng trng(tseed ^ kEvalRngSalt);
    for (int fi = 0; fi < cfg.frames_per_track; ++fi) {
      // The same draws, in the same order, as write_camera_dataset.
      Rng rng = trng.fork();
      const DatasetPose pose = draw_pose(track, cfg.frames, rng);
      render::Scene scene;
      scene.look = render::draw_appearance(cfg.frames.appearance, rng);
      scene.cones = base;
      render::vary_cones(scene.cones, cfg.frames.appearance, rng);
      const autonomy::CameraImage img =
          renderer.render(scene, pose.car, 0.1 * static_cast<double>(fi));
      render::IdImage ids;
      renderer.render_ids(scene, pose.car, ids);
      const std::vector<render::ConeLabel> labels =
          render::label_cones(scene, cam, pose.car, ids, cfg.frames.labels);
      // Every cone with a visible pixel; those not labelled above are too small.
      std::vector<autonomy::TruthBox> unlabelled;
      for (const render::ConeLabel& l : render::label_cones(scene, cam, pose.car, ids, any_px)) {
        bool labelled = false;
        for (const render::ConeLabel& m : labels) labelled = labelled || m.cone == l.cone;
        if (!labelled)
          unlabelled.push_back(
              {l.box.left - 1.0, l.box.top - 1.0, l.box.right + 1.0, l.box.bottom + 1.0, l.cls});
      }
      r.unlabelled_cones += unlabelled.size();

      const auto t0 = std::chrono::steady_clock::now();
      const std::vector<autonomy::ImageDetection> all_dets =
          r.roi_first_row > 0 ? detector.detect_rows(img, r.roi_first_row) : detector.detect(img);
      detect_s += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();

      std::vector<autonomy::TruthBox> truth;
      for (const render::ConeLabel& l : labels)
        truth.push_back({l.box.left, l.box.top, l.box.right, l.box.bottom, l.cls});
      strict.add_image(all_dets, truth);
      // Removing unmatched detections leaves the greedy matches of the others
      // as they are.
      std::vector<autonomy::ImageDetection> dets;
      const std::vector<int> all_match =
          autonomy::match_detections(all_dets, truth, cfg.iou_threshold);
      for (std::size_t i = 0; i < all_dets.size(); ++i) {
        if (all_match[i] < 0 && on_any(all_dets[i], unlabelled)) {
          ++r.ignored;
          if (cfg.ignore_unlabelled_cones) continue;
        }
        dets.push_back(all_dets[i]);
      }
      acc.add_image(dets, truth);
      ++r.images;
      r.boxes += labels.size();

      std::vector<autonomy::ImageDetection> op;
      for (const autonomy::ImageDetection& d : dets)
        if (d.score >= cfg.score_threshold) op.push_back(d);
      const std::vector<int> match = autonomy::match_detections(op, truth, cfg.iou_threshold);
      std::vector<bool> found(labels.size(), false);
      for (std::size_t i = 0; i < op.size(); ++i) {
        std::size_t b = 0;
        if (match[i] >= 0) {
          found[static_cast<std::size_t>(match[i])] = true;
          b = bin_of(r.bins, labels[static_cast<std::size_t>(match[i])].range_m);
        } else {
          const auto g0 = cam.pixel_to_ground(op[i].contact_u_px(), op[i].contact_v_px(), pose.car);
          if (g0) {
            const Eigen::Vector3d c = cam.world_to_camera(pose.car).inverse().translation();
            b = bin_of(r.bins, std::hypot((*g0)(0) - c(0), (*g0)(1) - c(1)));
          } else {
            b = r.bins.size() - 1;
          }
        }
        for (DetectorRangeBin* x : {&r.bins[b], &r.all}) {
          ++x->detected;
          x->correct += match[i] >= 0 ? 1 : 0;
        }
      }
      tally_errors(op, truth, match, found, cfg.iou_threshold, r);
      for (std::size_t j = 0; j < labels.size(); ++j) {
        for (DetectorRangeBin* x : {&r.bins[bin_of(r.bins, labels[j].range_m)], &r.all}) {
          ++x->truth;
          x->found += found[j] ? 1 : 0;
        }
        if (labels[j].hidden_by_cone) {
          const auto c = static_cast<std::size_t>(labels[j].cls);
          ++r.hidden[c];
          r.hidden_found[c] += found[j] ? 1 : 0;
        }
      }
      if (progress) progress(r.images, total);
    }
  }
  r.map = acc.map();
  for (int c = 0; c < autonomy::kConeClasses; ++c) {
    r.ap[static_cast<std::size_t>(c)] = acc.ap(c);
    r.truth_per_class[static_cast<std::size_t>(c)] = acc.truth_count(c);
    r.ap_strict[static_cast<std::size_t>(c)] = strict.ap(c);
  }
  r.map_strict = strict.map();
  r.mean_detect_ms = r.images > 0 ? 1000.0 * detect_s / static_cast<double>(r.images) : 0.0;
  return r;
}

}  // namespace shark::scenarios
