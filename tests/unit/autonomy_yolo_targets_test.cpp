// The detector's training targets (yolo_targets.h): which anchors of which
// cells a truth box trains, and the rule for a slot two truths reach.
#include <gtest/gtest.h>

#include <array>
#include <map>
#include <set>
#include <tuple>
#include <vector>

#include "autonomy/perception/vision/yolo_targets.h"

namespace shark::autonomy {
namespace {

// A 320 x 240 network with cone-shaped anchors (w, h in input px).
YoloArch arch() {
  YoloArch a;
  a.input_w = 320;
  a.input_h = 240;
  const double wh[2][3][2] = {{{4.5, 6.0}, {7.0, 8.4}, {11.0, 12.5}},
                              {{17.4, 20.2}, {28.9, 34.3}, {48.6, 59.9}}};
  for (int l = 0; l < 2; ++l)
    for (int k = 0; k < 3; ++k) a.anchors[l][k] = {wh[l][k][0], wh[l][k][1]};
  return a;
}

// A box given in input px.
YoloLabel box(int cls, double cx, double cy, double w, double h) {
  return {cls, cx / 320.0, cy / 240.0, w / 320.0, h / 240.0};
}

using Slot = std::tuple<int, int, int, int, int>;  // image, head, anchor, gy, gx
Slot slot(const YoloTarget& t) { return {t.image, t.head, t.anchor, t.gy, t.gx}; }

std::map<std::size_t, std::set<Slot>> slots_by_truth(const std::vector<YoloTarget>& ts) {
  std::map<std::size_t, std::set<Slot>> m;
  for (const YoloTarget& t : ts) m[t.truth].insert(slot(t));
  return m;
}

TEST(YoloTargets, OneBoxTrainsItsCellAndTheTwoNearestNeighboursOfEveryFittingAnchor) {
  // Centre (99, 53): stride-8 cell (12, 6), in its left and lower half, so
  // the cells (11, 6) and (12, 7) join it. 7 x 10 px fits the three stride-8
  // anchors within 4x and the stride-16 anchor 17.4 x 20.2 (ratio 2.5), not
  // 28.9 x 34.3 (ratio 4.1) or the largest.
  const std::vector<YoloLabel> img = {box(2, 99.0, 53.0, 7.0, 10.0)};
  const auto ts = yolo_targets({&img}, {false}, arch(), YoloTargetSlots::Shared);
  std::set<Slot> want;
  for (int a = 0; a < 3; ++a)
    for (auto [gx, gy] : {std::pair{12, 6}, {11, 6}, {12, 7}}) want.insert({0, 0, a, gy, gx});
  // Stride 16: cell (6, 3) at fraction (0.31, 0.31): (5, 3) and (6, 2).
  for (auto [gx, gy] : {std::pair{6, 3}, {5, 3}, {6, 2}}) want.insert({0, 1, 0, gy, gx});
  EXPECT_EQ(slots_by_truth(ts)[0], want);
  EXPECT_EQ(ts.size(), want.size());
  for (const YoloTarget& t : ts) {
    EXPECT_EQ(t.cls, 2);
    EXPECT_DOUBLE_EQ(t.cx, 99.0);
    EXPECT_DOUBLE_EQ(t.w, 7.0);
  }
  // Mirrored: the centre at 320 - 99 = 221.
  const auto fl = yolo_targets({&img}, {true}, arch(), YoloTargetSlots::Shared);
  ASSERT_FALSE(fl.empty());
  EXPECT_DOUBLE_EQ(fl[0].cx, 221.0);
  EXPECT_EQ(fl[0].gx, 27);
}

TEST(YoloTargets, ABoxNoAnchorFitsGoesToItsBestAnchor) {
  // 1 x 40 px: the worse of its two ratios is 6.7 for the smallest anchor
  // (4.5 x 6), more for every other, so it trains that anchor alone, in its
  // cell (12, 12) and, its centre in the lower right quarter, (13, 12) and
  // (12, 13).
  const std::vector<YoloLabel> img = {box(0, 101.0, 101.0, 1.0, 40.0)};
  const auto ts = yolo_targets({&img}, {false}, arch(), YoloTargetSlots::Shared);
  const std::set<Slot> want = {{0, 0, 0, 12, 12}, {0, 0, 0, 12, 13}, {0, 0, 0, 13, 12}};
  EXPECT_EQ(slots_by_truth(ts)[0], want);
  EXPECT_EQ(ts.size(), 3u);
}

// A start gate's pair far away: the front cone 7 x 10 px and the sliver of
// the rear one that shows, 2 x 10 px, their centres 1.5 px apart in the same
// quarter of stride-8 cell (12, 6). The sliver fits two stride-8 anchors
// (4.5 and 7 px wide), the front cone those and more.
std::vector<YoloLabel> gate_pair() {
  return {box(4, 99.5, 53.0, 7.0, 10.0), box(4, 98.0, 53.0, 2.0, 10.0)};
}

TEST(YoloTargets, SharedRuleGivesTwoTruthsTheSameSlots) {
  const std::vector<YoloLabel> img = gate_pair();
  const auto by = slots_by_truth(yolo_targets({&img}, {false}, arch(), YoloTargetSlots::Shared));
  std::set<Slot> common;
  for (const Slot& s : by.at(1))
    if (by.at(0).count(s)) common.insert(s);
  // The sliver's slots are all the front cone's too: it has none of its own.
  EXPECT_EQ(common, by.at(1));
  EXPECT_FALSE(common.empty());
}

TEST(YoloTargets, SmallestBoxRuleGivesEachSharedSlotToTheSmallerBox) {
  const std::vector<YoloLabel> img = gate_pair();
  const auto shared =
      slots_by_truth(yolo_targets({&img}, {false}, arch(), YoloTargetSlots::Shared));
  const auto ts = yolo_targets({&img}, {false}, arch(), YoloTargetSlots::SmallestBox);
  const auto by = slots_by_truth(ts);
  // The sliver keeps every slot it had; the front cone keeps those the sliver
  // does not reach, and no slot trains on both.
  EXPECT_EQ(by.at(1), shared.at(1));
  std::set<Slot> front_only;
  for (const Slot& s : shared.at(0))
    if (!shared.at(1).count(s)) front_only.insert(s);
  ASSERT_FALSE(front_only.empty());
  EXPECT_EQ(by.at(0), front_only);
  std::set<Slot> seen;
  for (const YoloTarget& t : ts) EXPECT_TRUE(seen.insert(slot(t)).second);
}

TEST(YoloTargets, OwnSlotEachRuleGivesATruthWithoutOwnSlotsItsBestOne) {
  const std::vector<YoloLabel> img = gate_pair();
  const auto shared =
      slots_by_truth(yolo_targets({&img}, {false}, arch(), YoloTargetSlots::Shared));
  const auto by =
      slots_by_truth(yolo_targets({&img}, {false}, arch(), YoloTargetSlots::OwnSlotEach));
  // The sliver (2 x 10 px) fits the 4.5 x 6 anchor best (ratio 2.25): its
  // centre cell (12, 6) on that anchor becomes its own; it keeps the others,
  // still shared, and the front cone loses that one slot only.
  const Slot own = {0, 0, 0, 6, 12};
  EXPECT_EQ(by.at(1), shared.at(1));
  std::set<Slot> front = shared.at(0);
  ASSERT_EQ(front.erase(own), 1u);
  EXPECT_EQ(by.at(0), front);
  // A box with slots of its own changes nothing.
  const std::vector<YoloLabel> one = {box(2, 99.0, 53.0, 7.0, 10.0)};
  EXPECT_EQ(slots_by_truth(yolo_targets({&one}, {false}, arch(), YoloTargetSlots::OwnSlotEach)),
            slots_by_truth(yolo_targets({&one}, {false}, arch(), YoloTargetSlots::Shared)));
}

TEST(YoloTargets, SmallestBoxRuleLeavesNoTruthWithoutSlots) {
  // Two boxes of one size and centre: the first owns every slot on the tie,
  // so the second, left with none, keeps all of its own (shared).
  const std::vector<YoloLabel> img = {box(0, 60.0, 60.0, 6.0, 9.0), box(2, 60.0, 60.0, 6.0, 9.0)};
  const auto shared =
      slots_by_truth(yolo_targets({&img}, {false}, arch(), YoloTargetSlots::Shared));
  const auto by =
      slots_by_truth(yolo_targets({&img}, {false}, arch(), YoloTargetSlots::SmallestBox));
  EXPECT_EQ(by.at(0), shared.at(0));
  EXPECT_EQ(by.at(1), shared.at(1));
  // Slots are per image: the same box in two images does not compete.
  const std::vector<YoloLabel> a = {box(0, 60.0, 60.0, 6.0, 9.0)};
  const std::vector<YoloLabel> b = {box(0, 60.0, 60.0, 4.0, 9.0)};
  const auto two = yolo_targets({&a, &b}, {false, false}, arch(), YoloTargetSlots::SmallestBox);
  const auto by2 = slots_by_truth(two);
  EXPECT_EQ(by2.at(0).size(), shared.at(0).size());
  EXPECT_FALSE(by2.at(1).empty());
}

}  // namespace
}  // namespace shark::autonomy
