// The map's score against the true track (scenarios/runner/map_eval.h):
// counts, RMSE, colour accuracy, the in-view mask; the map as a track and a PNG.
#include "scenarios/runner/map_eval.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>

#include "render/image_io.h"
#include "sim/cone_sensor.h"
#include "tracks/stock.h"

using namespace shark;

TEST(MapEval, CountsMissesGhostsColourAndRmse) {
  const tracks::Track truth = tracks::stock_track("test_field", tracks::ColorScheme::FSAC);
  const std::size_t n = truth.cones.size();
  ASSERT_GT(n, 20u);
  std::vector<autonomy::MappedCone> mapped;
  for (std::size_t j = 0; j < n; ++j) {
    if (j == 3 || j == 7) continue;  // missed
    autonomy::MappedCone m;
    m.x_m = truth.cones[j].x_m + 0.03;
    m.y_m = truth.cones[j].y_m - 0.04;  // 0.05 m off
    m.color = sim::observed_color(truth.cones[j].role);
    if (j == 10) m.color = autonomy::ObservedColor::Unknown;  // no colour: counts as wrong
    mapped.push_back(m);
  }
  autonomy::MappedCone ghost;
  ghost.x_m = 500.0;
  mapped.push_back(ghost);
  const auto s = scenarios::score_map(mapped, truth);
  EXPECT_EQ(s.true_cones, n);
  EXPECT_EQ(s.mapped, n - 1);
  EXPECT_EQ(s.matched, n - 2);
  EXPECT_EQ(s.missed, 2u);
  EXPECT_EQ(s.ghosts, 1u);
  EXPECT_EQ(s.colour_correct, n - 3);
  EXPECT_NEAR(s.position_rmse_m, 0.05, 1e-9);
  EXPECT_NEAR(s.missed_fraction(), 2.0 / n, 1e-12);

  // Only the cones the car had in view count: the two missed ones were not.
  std::vector<bool> in_view(n, true);
  in_view[3] = in_view[7] = false;
  const auto v = scenarios::score_map(mapped, truth, 0.5, &in_view);
  EXPECT_EQ(v.true_cones, n - 2);
  EXPECT_EQ(v.missed, 0u);
  EXPECT_EQ(v.ghosts, 1u);
  std::vector<bool> short_mask(n - 1, true);
  EXPECT_THROW(scenarios::score_map(mapped, truth, 0.5, &short_mask), std::invalid_argument);

  const auto t = scenarios::map_as_track(mapped, truth, "mapped");
  EXPECT_EQ(t.cones.size(), mapped.size() - 2);  // the Unknown ones left out
}

TEST(MapEval, MapPictureHasTheConesCells) {
  autonomy::ConeGridMap map;
  autonomy::ConeObservation z;
  z.x_m = 1.05;
  z.y_m = 1.05;
  z.color = autonomy::ObservedColor::Left;
  autonomy::MapView nowhere;
  nowhere.max_range_m = 0.0;
  for (int i = 0; i < 5; ++i) map.integrate({z}, nowhere);
  const std::string path = (std::filesystem::temp_directory_path() / "shark_map_test.png").string();
  scenarios::write_map_png(map, tracks::ColorScheme::FSAC, path);
  const auto img = render::read_png(path);
  const auto r = map.raster();
  ASSERT_EQ(img.width, r.width);
  const int col = static_cast<int>(std::floor((1.05 - r.x0_m) / 0.1));
  const int row = static_cast<int>(std::floor((r.y1_m - 1.05) / 0.1));
  const std::size_t i = 3 * (static_cast<std::size_t>(row) * img.width + col);
  EXPECT_GT(img.rgb[i], 150);  // red
  EXPECT_LT(img.rgb[i + 1], 100);
  EXPECT_EQ(img.rgb[0], 255);  // background white
  std::filesystem::remove(path);
}
