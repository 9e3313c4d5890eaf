// `shark dataset camera`'s library side and the scenario frame glue: a tiny
// dataset writes readable, consistent files, reproducibly; the camera's cone
// sizes are the LiDAR's; DOO cones are drawn lying down.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "render/image_io.h"
#include "render/labels.h"
#include "scenarios/camera_dataset.h"
#include "scenarios/config_io.h"
#include "scenarios/render_frame.h"
#include "scenarios/runner/runner.h"
#include "sim/lidar.h"

namespace {

namespace fs = std::filesystem;
using namespace shark;

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

scenarios::CameraDatasetConfig tiny() {
  scenarios::CameraDatasetConfig c;
  c.tracks = 1;
  c.frames_per_track = 2;
  c.seed = 42;
  c.camera.width_px = 320;
  c.camera.height_px = 240;
  return c;
}

TEST(CameraDataset, TinyDatasetWritesReadableFiles) {
  const fs::path dir = fs::temp_directory_path() / "shark_camera_dataset_test";
  fs::remove_all(dir);
  const auto st = scenarios::write_camera_dataset(tiny(), dir.string());
  EXPECT_EQ(st.images, 2u);
  ASSERT_GT(st.boxes, 0u);
  for (const char* f : {"classes.txt", "train.txt", "val.txt", "manifest.json"})
    EXPECT_TRUE(fs::exists(dir / f)) << f;
  const nlohmann::json m = nlohmann::json::parse(slurp(dir / "manifest.json"));
  EXPECT_EQ(m["seed"], 42);
  EXPECT_EQ(m["label_boxes"], "whole");
  EXPECT_EQ(m["counts"]["images"], 2);
  EXPECT_EQ(m["counts"]["boxes"], st.boxes);
  ASSERT_EQ(m["images"].size(), 2u);
  ASSERT_EQ(m["tracks"].size(), 1u);
  EXPECT_EQ(m["tracks"][0]["seed"], 42);
  std::size_t boxes = 0;
  for (const auto& im : m["images"]) {
    const auto img = render::read_png((dir / im["file"].get<std::string>()).string());
    EXPECT_EQ(img.width, 320);
    EXPECT_EQ(img.height, 240);
    const auto labels = render::read_yolo((dir / im["labels"].get<std::string>()).string());
    EXPECT_EQ(labels.size(), im["boxes"].get<std::size_t>());
    boxes += labels.size();
    for (const auto& y : labels) {
      // FSAC: red left, blue right, orange.
      EXPECT_TRUE(y.cls == 0 || y.cls == 2 || y.cls == 3 || y.cls == 4);
      EXPECT_GT(y.w, 0.0);
      EXPECT_GT(y.h, 0.0);
    }
  }
  EXPECT_EQ(boxes, st.boxes);
  // train.txt lists both images (no validation tracks asked for).
  std::ifstream train(dir / "train.txt");
  std::string line;
  int n = 0;
  while (std::getline(train, line)) {
    EXPECT_TRUE(fs::exists(dir / line)) << line;
    ++n;
  }
  EXPECT_EQ(n, 2);
  EXPECT_TRUE(slurp(dir / "val.txt").empty());

  // Same config, same bytes.
  const fs::path again = fs::temp_directory_path() / "shark_camera_dataset_test2";
  fs::remove_all(again);
  scenarios::write_camera_dataset(tiny(), again.string());
  for (const auto& im : m["images"]) {
    EXPECT_EQ(slurp(dir / im["file"].get<std::string>()),
              slurp(again / im["file"].get<std::string>()));
    EXPECT_EQ(slurp(dir / im["labels"].get<std::string>()),
              slurp(again / im["labels"].get<std::string>()));
  }
  EXPECT_EQ(slurp(dir / "manifest.json"), slurp(again / "manifest.json"));
  fs::remove_all(dir);
  fs::remove_all(again);
}

TEST(CameraDataset, RejectsBadConfig) {
  auto c = tiny();
  c.frames_per_track = 0;
  EXPECT_THROW(scenarios::write_camera_dataset(c, "/tmp/unused"), std::invalid_argument);
  c = tiny();
  c.val_tracks = 2;
  EXPECT_THROW(scenarios::validate(c), std::invalid_argument);
}

TEST(CameraDataset, PosesStayOnTheTrack) {
  const tracks::Track t = tracks::generate_track(3);
  auto c = tiny();
  Rng rng(1);
  for (int i = 0; i < 200; ++i) {
    const scenarios::DatasetPose p = scenarios::draw_pose(t, c, rng);
    EXPECT_LE(std::abs(p.lateral_m), c.lateral_max_m + 1e-12);
    const auto proj =
        tracks::project(t.centerline, t.centerline_closed, Eigen::Vector2d(p.car.x_m, p.car.y_m));
    EXPECT_NEAR(std::abs(proj.lateral_m), std::abs(p.lateral_m), 0.05);
  }
}

// --near-start: every pose within that arc length before the start line;
// without it the poses spread over the lap.
TEST(CameraDataset, NearStartPosesFaceTheStartGate) {
  const tracks::Track t = tracks::generate_track(3);
  const double lap = t.centerline.back().s_m;
  auto c = tiny();
  c.near_start_m = 25.0;
  Rng rng(1);
  for (int i = 0; i < 200; ++i) {
    const scenarios::DatasetPose p = scenarios::draw_pose(t, c, rng);
    EXPECT_GE(p.s_m, lap - 25.0 - 1.0) << i;  // the centerline's spacing
  }
  c.near_start_m = 0.0;
  Rng rng2(1);
  double lowest = lap;
  for (int i = 0; i < 200; ++i) lowest = std::min(lowest, scenarios::draw_pose(t, c, rng2).s_m);
  EXPECT_LT(lowest, 0.25 * lap);
  c.near_start_m = -1.0;
  EXPECT_THROW(scenarios::validate(c), std::invalid_argument);
}

// The camera draws the cones the LiDAR casts against: same plate, radii, height.
TEST(RenderFrame, ConeSizesMatchTheLidar) {
  using tracks::ConeColor;
  using tracks::ConeRole;
  const std::pair<ConeRole, ConeColor> pairs[] = {{ConeRole::Left, ConeColor::Blue},
                                                  {ConeRole::Right, ConeColor::Yellow},
                                                  {ConeRole::SmallOrange, ConeColor::Orange},
                                                  {ConeRole::BigOrange, ConeColor::BigOrange}};
  for (const auto& [role, color] : pairs) {
    const sim::ConeShape& l = sim::cone_shape(role);
    const render::ConeDims& r = render::cone_dims(color);
    EXPECT_DOUBLE_EQ(l.base_half_m, r.plate_half_m);
    EXPECT_DOUBLE_EQ(l.base_height_m, r.plate_height_m);
    EXPECT_DOUBLE_EQ(l.bottom_radius_m, r.bottom_radius_m);
    EXPECT_DOUBLE_EQ(l.top_radius_m, r.top_radius_m);
    EXPECT_DOUBLE_EQ(l.height_m, r.height_m);
  }
  EXPECT_DOUBLE_EQ(render::cone_dims(ConeColor::Red).height_m,
                   sim::cone_shape(ConeRole::Left).height_m);
}

TEST(RenderFrame, DooConesLieDown) {
  std::vector<sim::ConeStatus> cones(2);
  cones[0] = {5.0, 1.0, 5.0, 1.0, tracks::ConeRole::Left, 0.0, false, -1.0};
  cones[1] = {6.3, 2.0, 6.0, 2.0, tracks::ConeRole::Right, 40.0, true, 3.0};
  const auto s = scenarios::scene_cones(cones, tracks::ColorScheme::FSG);
  ASSERT_EQ(s.size(), 2u);
  EXPECT_EQ(s[0].color, tracks::ConeColor::Blue);
  EXPECT_FALSE(s[0].knocked_over());
  EXPECT_EQ(s[1].color, tracks::ConeColor::Yellow);
  EXPECT_TRUE(s[1].knocked_over());
  EXPECT_NEAR(s[1].yaw_rad, 0.0, 1e-12);  // pushed along +x
  EXPECT_DOUBLE_EQ(s[1].x_m, 6.3);
}

TEST(RenderFrame, ScenarioFrameAtATime) {
  scenarios::Scenario sc =
      scenarios::load_scenario(std::string(SHARK_SOURCE_DIR) + "/scenarios/fsac_test_field.yaml");
  const tracks::Track track = scenarios::make_track(sc);
  render::CameraConfig cam;
  cam.width_px = 320;
  cam.height_px = 240;
  const auto f = scenarios::render_scenario_at(sc, track, 0.5, cam, true);
  EXPECT_GE(f.time_s, 0.5);
  EXPECT_LT(f.time_s, 0.52);
  EXPECT_EQ(f.image.width, 320);
  EXPECT_EQ(f.image.rgb.size(), 320u * 240u * 3u);
  EXPECT_EQ(f.scene.cones.size(), track.cones.size());
  EXPECT_FALSE(f.labels.empty());
  EXPECT_THROW(scenarios::render_scenario_at(sc, track, -1.0, cam, false), std::invalid_argument);
}

}  // namespace
