#include "autonomy/perception/vision/yolo_decode.h"

#include <algorithm>
#include <cmath>
#include <numeric>

namespace shark::autonomy {

namespace {

double sigmoid(double x) { return 1.0 / (1.0 + std::exp(-x)); }

}  // namespace

std::vector<ImageDetection> decode_yolo(const std::vector<YoloHead>& heads, int classes,
                                        int input_w, int input_h, int image_w, int image_h,
                                        double score_threshold) {
  std::vector<ImageDetection> out;
  if (classes != kConeClasses) return out;
  const double sx = static_cast<double>(image_w) / input_w;
  const double sy = static_cast<double>(image_h) / input_h;
  // score <= sigmoid(obj): skip cells whose objectness cannot reach the threshold.
  const double obj_logit_min = score_threshold <= 0.0 ? -1e300
                               : score_threshold >= 1.0
                                   ? 1e300
                                   : std::log(score_threshold / (1.0 - score_threshold));
  const int depth = 5 + classes;
  for (const YoloHead& h : heads) {
    for (int a = 0; a < h.anchors; ++a) {
      for (int r = 0; r < h.grid_h; ++r) {
        for (int c = 0; c < h.grid_w; ++c) {
          const float* p =
              h.data + ((static_cast<std::size_t>(a) * h.grid_h + r) * h.grid_w + c) * depth;
          if (p[4] < obj_logit_min) continue;
          const double obj = sigmoid(p[4]);
          double m = p[5];
          for (int k = 1; k < classes; ++k) m = std::max(m, static_cast<double>(p[5 + k]));
          ImageDetection d;
          double sum = 0.0;
          for (int k = 0; k < classes; ++k) {
            d.class_prob[static_cast<std::size_t>(k)] = std::exp(p[5 + k] - m);
            sum += d.class_prob[static_cast<std::size_t>(k)];
          }
          int best = 0;
          for (int k = 0; k < classes; ++k) {
            d.class_prob[static_cast<std::size_t>(k)] /= sum;
            if (d.class_prob[static_cast<std::size_t>(k)] >
                d.class_prob[static_cast<std::size_t>(best)])
              best = k;
          }
          d.cls = best;
          d.score = obj * d.class_prob[static_cast<std::size_t>(best)];
          if (d.score < score_threshold) continue;
          const double cx = (2.0 * sigmoid(p[0]) - 0.5 + c) * h.stride;
          const double cy = (2.0 * sigmoid(p[1]) - 0.5 + r) * h.stride;
          const double tw = 2.0 * sigmoid(p[2]), th = 2.0 * sigmoid(p[3]);
          const double w = tw * tw * h.anchor_wh[static_cast<std::size_t>(a)][0];
          const double hh = th * th * h.anchor_wh[static_cast<std::size_t>(a)][1];
          d.left_px = (cx - 0.5 * w) * sx - 0.5;
          d.right_px = (cx + 0.5 * w) * sx - 0.5;
          d.top_px = (cy - 0.5 * hh) * sy - 0.5;
          d.bottom_px = (cy + 0.5 * hh) * sy - 0.5;
          out.push_back(d);
        }
      }
    }
  }
  return out;
}

double box_iou(const ImageDetection& a, const ImageDetection& b) {
  const double iw = std::min(a.right_px, b.right_px) - std::max(a.left_px, b.left_px);
  const double ih = std::min(a.bottom_px, b.bottom_px) - std::max(a.top_px, b.top_px);
  if (iw <= 0.0 || ih <= 0.0) return 0.0;
  const double inter = iw * ih;
  const double ua = (a.right_px - a.left_px) * (a.bottom_px - a.top_px) +
                    (b.right_px - b.left_px) * (b.bottom_px - b.top_px) - inter;
  return ua > 0.0 ? inter / ua : 0.0;
}

std::vector<ImageDetection> nms_per_class(std::vector<ImageDetection> dets, double iou_threshold,
                                          int max_detections) {
  std::vector<std::size_t> order(dets.size());
  std::iota(order.begin(), order.end(), std::size_t{0});
  std::stable_sort(order.begin(), order.end(),
                   [&](std::size_t i, std::size_t j) { return dets[i].score > dets[j].score; });
  std::vector<ImageDetection> kept;
  for (std::size_t i : order) {
    if (static_cast<int>(kept.size()) >= max_detections) break;
    const ImageDetection& d = dets[i];
    bool keep = true;
    for (const ImageDetection& k : kept)
      if (k.cls == d.cls && box_iou(k, d) > iou_threshold) {
        keep = false;
        break;
      }
    if (keep) kept.push_back(d);
  }
  return kept;
}

std::vector<ImageDetection> fuse_boxes(std::vector<ImageDetection> dets, double iou_threshold,
                                       int passes) {
  std::stable_sort(dets.begin(), dets.end(), [](const ImageDetection& a, const ImageDetection& b) {
    return a.score > b.score;
  });
  struct Cluster {
    ImageDetection fused;
    double weight = 0.0;  // sum of the members' scores
    double l = 0.0, t = 0.0, r = 0.0, b = 0.0;
    std::array<double, kConeClasses> prob{};
    int members = 0;
  };
  std::vector<Cluster> clusters;
  for (const ImageDetection& d : dets) {
    Cluster* c = nullptr;
    for (Cluster& k : clusters)
      if (k.fused.cls == d.cls && box_iou(k.fused, d) > iou_threshold) {
        c = &k;
        break;
      }
    if (!c) {
      clusters.emplace_back();
      c = &clusters.back();
      c->fused = d;
    }
    const double w = d.score;
    c->weight += w;
    c->l += w * d.left_px;
    c->t += w * d.top_px;
    c->r += w * d.right_px;
    c->b += w * d.bottom_px;
    for (int k = 0; k < kConeClasses; ++k)
      c->prob[static_cast<std::size_t>(k)] += w * d.class_prob[static_cast<std::size_t>(k)];
    ++c->members;
    if (c->weight > 0.0) {
      c->fused.left_px = c->l / c->weight;
      c->fused.top_px = c->t / c->weight;
      c->fused.right_px = c->r / c->weight;
      c->fused.bottom_px = c->b / c->weight;
    }
  }
  std::vector<ImageDetection> out;
  out.reserve(clusters.size());
  for (Cluster& c : clusters) {
    ImageDetection f = c.fused;
    f.score = c.weight / c.members * std::min(c.members, passes) / passes;
    if (c.weight > 0.0)
      for (int k = 0; k < kConeClasses; ++k)
        f.class_prob[static_cast<std::size_t>(k)] = c.prob[static_cast<std::size_t>(k)] / c.weight;
    out.push_back(f);
  }
  std::stable_sort(out.begin(), out.end(), [](const ImageDetection& a, const ImageDetection& b) {
    return a.score > b.score;
  });
  return out;
}

}  // namespace shark::autonomy
