#include <gtest/gtest.h>

#include "tracks/formats.h"
#include "tracks/generator.h"
#include "tracks/rules.h"

using namespace shark::tracks;

TEST(Generator, ThousandSeedsAllPassTheRules) {
  const GeneratorConfig cfg;
  for (std::uint64_t seed = 0; seed < 1000; ++seed) {
    const Track t = generate_track(seed, cfg);
    const auto v = check_rules(t, cfg.rules);
    ASSERT_TRUE(v.empty()) << "seed " << seed << ": " << v[0].rule << " " << v[0].message;
    ASSERT_GE(t.length_m(), cfg.min_length_m);
    ASSERT_LE(t.length_m(), cfg.max_length_m);
    ASSERT_TRUE(t.centerline_closed);
    ASSERT_EQ(t.kind, TrackKind::Loop);
  }
}

TEST(Generator, SameSeedSameBytesOtherSeedOtherTrack) {
  const std::string a = write_shark_yaml(generate_track(42));
  const std::string b = write_shark_yaml(generate_track(42));
  EXPECT_EQ(a, b);
  EXPECT_NE(a, write_shark_yaml(generate_track(43)));
}

TEST(Generator, OptionsHonoured) {
  GeneratorConfig cfg;
  cfg.min_length_m = 300;
  cfg.max_length_m = 320;
  cfg.width_m = 4.0;
  cfg.cone_spacing_m = 3.0;
  cfg.min_corner_radius_m = 9.0;
  cfg.scheme = ColorScheme::FSG;
  for (std::uint64_t seed = 0; seed < 20; ++seed) {
    const Track t = generate_track(seed, cfg);
    EXPECT_GE(t.length_m(), 300.0);
    EXPECT_LE(t.length_m(), 320.0);
    EXPECT_EQ(t.scheme, ColorScheme::FSG);
    for (const auto& p : t.centerline) {
      EXPECT_NEAR(p.width_left_m + p.width_right_m, 4.0, 1e-12);
      EXPECT_LE(std::abs(p.curvature_1pm), 1.0 / 9.0 + 1e-12);
    }
    const auto left = t.boundary(ConeRole::Left);
    for (std::size_t i = 1; i < left.size(); ++i)
      EXPECT_LE((left[i] - left[i - 1]).norm(), 3.0 + 1e-9);
  }
}

TEST(Generator, BadOptionsRejected) {
  GeneratorConfig narrow;
  narrow.width_m = 2.5;
  EXPECT_THROW(generate_track(1, narrow), std::invalid_argument);
  GeneratorConfig sparse;
  sparse.cone_spacing_m = 6.0;
  EXPECT_THROW(generate_track(1, sparse), std::invalid_argument);
  GeneratorConfig lengths;
  lengths.min_length_m = 600;
  lengths.max_length_m = 700;
  EXPECT_THROW(generate_track(1, lengths), std::invalid_argument);
}
