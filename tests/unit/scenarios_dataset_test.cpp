// The colour dataset: drawn from LiDAR detections on generated tracks,
// labelled from the true cones, nearest first, reproducible, and readable.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <stdexcept>

#include "tracks/generator.h"

#include "scenarios/dataset.h"
#include "scenarios/eval.h"

namespace shark::scenarios {
namespace {

ColourDatasetConfig small_config() {
  ColourDatasetConfig cfg;
  cfg.tracks = 2;
  cfg.seed = 11;
  cfg.samples_per_track = 30;
  cfg.drive.scan_every = 3;
  return cfg;
}

std::string bytes_of(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>()};
}

class ColourDataset : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    samples_ = new std::vector<autonomy::ColourSample>(
        generate_colour_dataset(small_config(), {}, &stats_));
  }
  static void TearDownTestSuite() { delete samples_; }
  static std::vector<autonomy::ColourSample>* samples_;
  static ColourDatasetStats stats_;
};
std::vector<autonomy::ColourSample>* ColourDataset::samples_ = nullptr;
ColourDatasetStats ColourDataset::stats_;

TEST_F(ColourDataset, HasBothLabelsInPlausibleBalanceAndRespectsTheCap) {
  const auto& s = *samples_;
  ASSERT_GE(s.size(), 40u);
  EXPECT_LE(s.size(), 60u);  // 2 tracks x 30
  EXPECT_EQ(stats_.samples, s.size());
  std::size_t left = 0, right = 0, cones = 0;
  for (const auto& smp : s)
    for (const auto l : smp.label) {
      ASSERT_LE(l, 2);
      left += l == 1;
      right += l == 2;
      cones += l != 0;
    }
  EXPECT_EQ(cones, stats_.cones);
  EXPECT_EQ(left, stats_.left);
  // A car between two boundaries sees both: neither side below 30 %.
  EXPECT_GT(left, 3 * cones / 10);
  EXPECT_GT(right, 3 * cones / 10);
  // Several cones per sample on average (the detector sees the track ahead).
  EXPECT_GT(static_cast<double>(cones) / static_cast<double>(s.size()), 4.0);
}

TEST_F(ColourDataset, ConesAreInFrontWithinRangeNearestFirstThenPadding) {
  const double max_range = small_config().max_range_m;
  for (const auto& smp : *samples_) {
    bool padding = false;
    float prev = 0.0f;
    for (int i = 0; i < autonomy::kColourSlots; ++i) {
      const float x = smp.xy[2 * i], y = smp.xy[2 * i + 1], r = smp.range_m[i];
      if (smp.label[i] == 0) {
        padding = true;
        EXPECT_EQ(x, 0.0f);
        EXPECT_EQ(y, 0.0f);
        EXPECT_EQ(r, 0.0f);
        continue;
      }
      ASSERT_FALSE(padding) << "a cone after a padding slot";
      EXPECT_GT(x, 0.0f);
      EXPECT_GT(r, 0.0f);
      EXPECT_LE(r, max_range);
      EXPECT_NEAR(r, std::hypot(x, y), 1e-4);
      EXPECT_GE(r, prev);
      prev = r;
    }
  }
}

TEST_F(ColourDataset, SameSeedSameBytesAndTheFileReadsBack) {
  const auto again = generate_colour_dataset(small_config());
  const auto dir = std::filesystem::temp_directory_path() / "shark_dataset_test";
  std::filesystem::create_directories(dir);
  const std::string a = (dir / "a.bin").string(), b = (dir / "b.bin").string();
  autonomy::write_colour_dataset(a, *samples_);
  autonomy::write_colour_dataset(b, again);
  const std::string ba = bytes_of(a);
  ASSERT_FALSE(ba.empty());
  EXPECT_EQ(ba, bytes_of(b));

  const auto back = autonomy::read_colour_dataset(a);
  ASSERT_EQ(back.size(), samples_->size());
  for (std::size_t i = 0; i < back.size(); ++i) {
    EXPECT_EQ(back[i].xy, (*samples_)[i].xy) << i;
    EXPECT_EQ(back[i].label, (*samples_)[i].label) << i;
    EXPECT_EQ(std::memcmp(back[i].range_m, (*samples_)[i].range_m, sizeof back[i].range_m), 0) << i;
  }
  // Another seed gives other data.
  ColourDatasetConfig other = small_config();
  other.seed = 12;
  other.tracks = 1;
  const auto o = generate_colour_dataset(other);
  ASSERT_FALSE(o.empty());
  EXPECT_NE(std::memcmp(o[0].xy.data(), (*samples_)[0].xy.data(), sizeof o[0].xy), 0);
  std::filesystem::remove_all(dir);
}

// Worker processes (--jobs) give the same samples in the same order and the
// same counts as one process.
TEST_F(ColourDataset, WorkersGiveTheSameSamplesAndCounts) {
  for (const int jobs : {2, 3}) {
    ColourDatasetConfig cfg = small_config();
    cfg.jobs = jobs;  // 3: more workers than tracks
    ColourDatasetStats st;
    const auto got = generate_colour_dataset(cfg, {}, &st);
    ASSERT_EQ(got.size(), samples_->size()) << jobs;
    for (std::size_t i = 0; i < got.size(); ++i) {
      EXPECT_EQ(got[i].xy, (*samples_)[i].xy) << jobs << " " << i;
      EXPECT_EQ(got[i].label, (*samples_)[i].label) << jobs << " " << i;
      EXPECT_EQ(std::memcmp(got[i].range_m, (*samples_)[i].range_m, sizeof got[i].range_m), 0);
    }
    EXPECT_EQ(st.samples, stats_.samples);
    EXPECT_EQ(st.cones, stats_.cones);
    EXPECT_EQ(st.unmatched, stats_.unmatched);
    EXPECT_EQ(st.empty_scans, stats_.empty_scans);
  }
  ColourDatasetConfig bad = small_config();
  bad.jobs = 0;
  EXPECT_THROW(generate_colour_dataset(bad), std::invalid_argument);
}

// Each track its own layout within the ranges, from its seed alone; equal
// ends fix it; a bad range is refused before any work.
TEST(ColourDatasetLayout, EachTrackDrawsItsWidthAndSpacingWithinTheRanges) {
  ColourDatasetConfig cfg;
  double wlo = 1e9, whi = 0.0, slo = 1e9, shi = 0.0;
  for (std::uint64_t seed = 1; seed <= 40; ++seed) {
    const tracks::GeneratorConfig g = dataset_track_generator(cfg, seed);
    EXPECT_GE(g.width_m, cfg.width_min_m);
    EXPECT_LE(g.width_m, cfg.width_max_m);
    EXPECT_GE(g.cone_spacing_m, cfg.spacing_min_m);
    EXPECT_LE(g.cone_spacing_m, cfg.spacing_max_m);
    EXPECT_EQ(g.width_m, dataset_track_generator(cfg, seed).width_m);
    wlo = std::min(wlo, g.width_m), whi = std::max(whi, g.width_m);
    slo = std::min(slo, g.cone_spacing_m), shi = std::max(shi, g.cone_spacing_m);
  }
  // 40 draws cover most of each 2 m range.
  EXPECT_GT(whi - wlo, 1.5);
  EXPECT_GT(shi - slo, 1.5);
  // Generated tracks with the drawn layouts pass the rules (generate_track checks them).
  for (std::uint64_t seed = 1; seed <= 3; ++seed) {
    const tracks::GeneratorConfig g = dataset_track_generator(cfg, seed);
    const tracks::Track t = tracks::generate_track(seed, g);
    EXPECT_NEAR(t.centerline.front().width_left_m + t.centerline.front().width_right_m, g.width_m,
                1e-9);
  }
  cfg.width_min_m = cfg.width_max_m = 4.0;
  cfg.spacing_min_m = cfg.spacing_max_m = 4.96;
  const tracks::GeneratorConfig fixed = dataset_track_generator(cfg, 7);
  EXPECT_EQ(fixed.width_m, 4.0);
  EXPECT_EQ(fixed.cone_spacing_m, 4.96);
  cfg.width_max_m = 3.0;  // below the min
  EXPECT_THROW(dataset_track_generator(cfg, 1), std::invalid_argument);
  cfg.tracks = 1;
  EXPECT_THROW(generate_colour_dataset(cfg), std::invalid_argument);
}

TEST(ColourSampleLabels, NearestTrueConeOrTheSideOfTheCenterline) {
  tracks::GeneratorConfig g;
  const tracks::Track track = tracks::generate_track(5, g);
  sim::World world(track, sim::VehicleParams{}, sim::WorldConfig{});
  const PoseAt pose{track.start.x_m, track.start.y_m, track.start.yaw_rad};
  // The nearest left and right cones ahead of the start.
  const sim::ConeStatus* left = nullptr;
  const sim::ConeStatus* right = nullptr;
  double dl = 1e9, dr = 1e9;
  for (const auto& c : world.cones()) {
    const BodyPoint p = to_body(pose, c.x_m, c.y_m);
    const double r = std::hypot(p.x_m, p.y_m);
    if (p.x_m < 2.0) continue;
    if (c.role == tracks::ConeRole::Left && r < dl) dl = r, left = &c;
    if (c.role == tracks::ConeRole::Right && r < dr) dr = r, right = &c;
  }
  ASSERT_TRUE(left && right);
  const BodyPoint bl = to_body(pose, left->x_m, left->y_m);
  const BodyPoint br = to_body(pose, right->x_m, right->y_m);
  std::vector<autonomy::ConeObservation> det(4);
  det[0].x_m = br.x_m + 0.2, det[0].y_m = br.y_m;  // right cone, 0.2 m off
  det[1].x_m = bl.x_m, det[1].y_m = bl.y_m - 0.3;  // left cone, 0.3 m off
  det[2].x_m = 3.0, det[2].y_m = 0.8;              // nothing there, left of the centerline
  det[3].x_m = -3.0, det[3].y_m = 0.0;             // behind the car: left out
  ColourDatasetConfig cfg;
  autonomy::ColourSample s;
  std::size_t unmatched = 0;
  ASSERT_TRUE(make_colour_sample(det, pose, track, world.cones(), cfg, s, &unmatched));
  EXPECT_EQ(unmatched, 1u);
  // Nearest first: the phantom at ~3.1 m, then the two boundary cones.
  EXPECT_EQ(s.label[0], 1);
  EXPECT_FLOAT_EQ(s.xy[0], 3.0f);
  const bool right_first = std::hypot(det[0].x_m, det[0].y_m) < std::hypot(det[1].x_m, det[1].y_m);
  EXPECT_EQ(s.label[1], right_first ? 2 : 1);
  EXPECT_EQ(s.label[2], right_first ? 1 : 2);
  EXPECT_EQ(s.label[3], 0);
  // Everything out of range or behind: no sample.
  cfg.max_range_m = 1.0;
  EXPECT_FALSE(make_colour_sample(det, pose, track, world.cones(), cfg, s));
}

}  // namespace
}  // namespace shark::scenarios
