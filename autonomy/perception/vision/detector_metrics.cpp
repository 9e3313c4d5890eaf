#include "autonomy/perception/vision/detector_metrics.h"

#include <algorithm>
#include <numeric>

#include "autonomy/perception/vision/yolo_decode.h"

namespace shark::autonomy {

namespace {

double iou(const ImageDetection& a, const TruthBox& b) {
  ImageDetection t;
  t.left_px = b.left_px;
  t.top_px = b.top_px;
  t.right_px = b.right_px;
  t.bottom_px = b.bottom_px;
  return box_iou(a, t);
}

}  // namespace

std::vector<int> match_detections(const std::vector<ImageDetection>& dets,
                                  const std::vector<TruthBox>& truth, double iou_threshold) {
  std::vector<std::size_t> order(dets.size());
  std::iota(order.begin(), order.end(), std::size_t{0});
  std::stable_sort(order.begin(), order.end(),
                   [&](std::size_t i, std::size_t j) { return dets[i].score > dets[j].score; });
  std::vector<int> match(dets.size(), -1);
  std::vector<bool> taken(truth.size(), false);
  for (std::size_t i : order) {
    // VOC: the best-overlapping truth box of the class; if it is taken, the
    // detection is a false positive (a duplicate), it does not fall back.
    double best = 0.0;
    int best_j = -1;
    for (std::size_t j = 0; j < truth.size(); ++j) {
      if (truth[j].cls != dets[i].cls) continue;
      const double o = iou(dets[i], truth[j]);
      if (o > best) {
        best = o;
        best_j = static_cast<int>(j);
      }
    }
    if (best_j >= 0 && best >= iou_threshold && !taken[static_cast<std::size_t>(best_j)]) {
      taken[static_cast<std::size_t>(best_j)] = true;
      match[i] = best_j;
    }
  }
  return match;
}

void ApAccumulator::add_image(const std::vector<ImageDetection>& dets,
                              const std::vector<TruthBox>& truth) {
  const std::vector<int> m = match_detections(dets, truth, iou_);
  for (std::size_t i = 0; i < dets.size(); ++i)
    if (dets[i].cls >= 0 && dets[i].cls < kConeClasses)
      scored_[static_cast<std::size_t>(dets[i].cls)].emplace_back(dets[i].score, m[i] >= 0);
  for (const TruthBox& t : truth)
    if (t.cls >= 0 && t.cls < kConeClasses) ++truth_[static_cast<std::size_t>(t.cls)];
}

double ApAccumulator::ap(int cls) const {
  const std::size_t n_truth = truth_[static_cast<std::size_t>(cls)];
  if (n_truth == 0) return 0.0;
  std::vector<std::pair<double, bool>> s = scored_[static_cast<std::size_t>(cls)];
  std::stable_sort(s.begin(), s.end(),
                   [](const auto& a, const auto& b) { return a.first > b.first; });
  std::vector<double> rec(s.size()), prec(s.size());
  std::size_t tp = 0;
  for (std::size_t i = 0; i < s.size(); ++i) {
    tp += s[i].second ? 1 : 0;
    rec[i] = static_cast<double>(tp) / static_cast<double>(n_truth);
    prec[i] = static_cast<double>(tp) / static_cast<double>(i + 1);
  }
  // All-point interpolation: precision made non-increasing from the right,
  // summed over the recall steps.
  for (std::size_t i = s.size(); i-- > 1;) prec[i - 1] = std::max(prec[i - 1], prec[i]);
  double ap = 0.0, r_prev = 0.0;
  for (std::size_t i = 0; i < s.size(); ++i) {
    ap += (rec[i] - r_prev) * prec[i];
    r_prev = rec[i];
  }
  return ap;
}

double ApAccumulator::map() const {
  double sum = 0.0;
  int n = 0;
  for (int c = 0; c < kConeClasses; ++c) {
    if (truth_[static_cast<std::size_t>(c)] == 0) continue;
    sum += ap(c);
    ++n;
  }
  return n > 0 ? sum / n : 0.0;
}

}  // namespace shark::autonomy
