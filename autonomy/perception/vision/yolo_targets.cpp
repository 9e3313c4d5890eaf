#include "autonomy/perception/vision/yolo_targets.h"

#include <algorithm>
#include <array>
#include <map>
#include <utility>

namespace shark::autonomy {
namespace {

using SlotKey = std::array<int, 5>;  // image, head, anchor, gy, gx
SlotKey key(const YoloTarget& t) { return {t.image, t.head, t.anchor, t.gy, t.gx}; }

// YoloTargetSlots::OwnSlotEach on the shared rule's targets of `truths` truths.
std::vector<YoloTarget> own_slot_each(std::vector<YoloTarget> cand, std::size_t truths) {
  std::map<SlotKey, int> reach;
  for (const YoloTarget& t : cand) ++reach[key(t)];
  std::vector<bool> has_own(truths, false);
  for (const YoloTarget& t : cand)
    if (reach[key(t)] == 1) has_own[t.truth] = true;
  // A truth without a slot of its own takes the one of its centre cell on the
  // anchor it fits best; two such truths on one slot: the smaller box.
  std::vector<double> best_ratio(truths, 1e300);
  std::vector<std::size_t> best(truths, cand.size());
  for (std::size_t i = 0; i < cand.size(); ++i) {
    const YoloTarget& t = cand[i];
    if (has_own[t.truth] || !t.centre_cell) continue;
    if (t.anchor_ratio < best_ratio[t.truth]) {
      best_ratio[t.truth] = t.anchor_ratio;
      best[t.truth] = i;
    }
  }
  std::map<SlotKey, std::size_t> taken;  // slot -> the candidate that takes it
  for (std::size_t u = 0; u < truths; ++u) {
    if (best[u] == cand.size()) continue;
    const auto [it, fresh] = taken.try_emplace(key(cand[best[u]]), best[u]);
    const YoloTarget& o = cand[it->second];
    if (!fresh && cand[best[u]].w * cand[best[u]].h < o.w * o.h) it->second = best[u];
  }
  std::vector<YoloTarget> out;
  for (std::size_t i = 0; i < cand.size(); ++i) {
    const auto it = taken.find(key(cand[i]));
    if (it == taken.end() || it->second == i) out.push_back(cand[i]);
  }
  return out;
}

}  // namespace

std::vector<YoloTarget> yolo_targets(const std::vector<const std::vector<YoloLabel>*>& labels,
                                     const std::vector<bool>& flipped, const YoloArch& arch,
                                     YoloTargetSlots rule) {
  int grid_w[kYoloHeads], grid_h[kYoloHeads];
  for (int l = 0; l < kYoloHeads; ++l) {
    grid_w[l] = arch.input_w / static_cast<int>(kYoloStrides[l]);
    grid_h[l] = arch.input_h / static_cast<int>(kYoloStrides[l]);
  }
  std::vector<YoloTarget> cand;
  std::size_t truth = 0;
  // The targets of one truth box (cx, cy, w, h; input px) on anchor a of
  // head l, whose worse size ratio to the box is r: its centre's cell first.
  auto add_cells = [&](int l, int b, int a, double r, double cx, double cy, double w, double h,
                       int cls) {
    const double s = kYoloStrides[l];
    const int gx = std::clamp(static_cast<int>(cx / s), 0, grid_w[l] - 1);
    const int gy = std::clamp(static_cast<int>(cy / s), 0, grid_h[l] - 1);
    const double fx = cx / s - gx, fy = cy / s - gy;
    auto add = [&](int x, int y) {
      cand.push_back({l, b, a, x, y, cls, truth, cx, cy, w, h, r, x == gx && y == gy});
    };
    add(gx, gy);
    if (fx < 0.5 && gx > 0) add(gx - 1, gy);
    if (fx > 0.5 && gx < grid_w[l] - 1) add(gx + 1, gy);
    if (fy < 0.5 && gy > 0) add(gx, gy - 1);
    if (fy > 0.5 && gy < grid_h[l] - 1) add(gx, gy + 1);
  };
  for (std::size_t b = 0; b < labels.size(); ++b) {
    for (const YoloLabel& lab : *labels[b]) {
      const double cx = (flipped[b] ? 1.0 - lab.cx : lab.cx) * arch.input_w;
      const double cy = lab.cy * arch.input_h;
      const double w = std::max(lab.w * arch.input_w, 0.5);
      const double h = std::max(lab.h * arch.input_h, 0.5);
      bool any = false;
      double best_r = 1e300;
      int best_l = 0, best_a = 0;
      for (int l = 0; l < kYoloHeads; ++l)
        for (int a = 0; a < kYoloAnchorsPerHead; ++a) {
          const auto& an = arch.anchors[static_cast<std::size_t>(l)][static_cast<std::size_t>(a)];
          const double r = std::max({w / an[0], an[0] / w, h / an[1], an[1] / h});
          if (r < best_r) {
            best_r = r;
            best_l = l;
            best_a = a;
          }
          if (r < kYoloAnchorRatioMax) {
            add_cells(l, static_cast<int>(b), a, r, cx, cy, w, h, lab.cls);
            any = true;
          }
        }
      if (!any) add_cells(best_l, static_cast<int>(b), best_a, best_r, cx, cy, w, h, lab.cls);
      ++truth;
    }
  }
  if (rule == YoloTargetSlots::Shared) return cand;
  if (rule == YoloTargetSlots::OwnSlotEach) return own_slot_each(std::move(cand), truth);
  // Each slot's owner: the smallest box that reaches it (FCOS's rule for a
  // location inside several boxes, Tian et al., ICCV 2019).
  std::map<SlotKey, std::size_t> owner;
  for (std::size_t i = 0; i < cand.size(); ++i) {
    const YoloTarget& c = cand[i];
    const auto [it, fresh] = owner.try_emplace(key(c), i);
    const YoloTarget& o = cand[it->second];
    if (!fresh && c.w * c.h < o.w * o.h) it->second = i;
  }
  std::vector<bool> keep(cand.size(), false), has_slot(truth, false);
  for (const auto& [slot, i] : owner) {
    keep[i] = true;
    has_slot[cand[i].truth] = true;
  }
  std::vector<YoloTarget> out;
  for (std::size_t i = 0; i < cand.size(); ++i)
    if (keep[i] || !has_slot[cand[i].truth]) out.push_back(cand[i]);
  return out;
}

}  // namespace shark::autonomy
