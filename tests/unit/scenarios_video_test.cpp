// `shark run --video`: the recorder's videos read back with cv::VideoCapture
// (through scenarios::read_video): frame count = sim time x fps, frame size,
// the car drawn where the view puts it, the true cone colours, the camera
// video one frame per camera frame with the image's content and the boxes of
// that frame; and clear errors.
#include "scenarios/video.h"

#include <gtest/gtest.h>

#include <unistd.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <stdexcept>
#include <string>
#include <vector>

#include "scenarios/config_io.h"
#include "scenarios/runner/runner.h"
#include "sim/world.h"

namespace sc = shark::scenarios;
namespace fs = std::filesystem;

namespace {

sc::Scenario scenario(const std::string& name) {
  return sc::load_scenario(std::string(SHARK_SOURCE_DIR) + "/scenarios/" + name + ".yaml");
}

fs::path fresh_dir(const std::string& name) {
  const fs::path d =
      fs::temp_directory_path() / ("shark_video_test_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

std::array<int, 3> px(const shark::autonomy::CameraImage& im, int u, int v) {
  const std::size_t i = 3 * (static_cast<std::size_t>(v) * im.width + u);
  return {im.rgb[i], im.rgb[i + 1], im.rgb[i + 2]};
}

// Pixels close to an RGB colour (each channel within tol).
int count_near(const shark::autonomy::CameraImage& im, std::array<int, 3> c, int tol) {
  int n = 0;
  for (std::size_t i = 0; i + 2 < im.rgb.size(); i += 3)
    if (std::abs(im.rgb[i] - c[0]) <= tol && std::abs(im.rgb[i + 1] - c[1]) <= tol &&
        std::abs(im.rgb[i + 2] - c[2]) <= tol)
      ++n;
  return n;
}

}  // namespace

TEST(Video, ConfigAndCodecErrorsAreClear) {
  sc::VideoConfig c;
  EXPECT_NO_THROW(sc::validate(c));
  c.fps = 0.0;
  EXPECT_THROW(sc::validate(c), std::invalid_argument);
  c = {};
  c.width_px = 961;  // odd: the encoders need even sizes
  EXPECT_THROW(sc::validate(c), std::invalid_argument);
  EXPECT_EQ(sc::parse_video_codec("avc1"), sc::VideoCodec::Avc1);
  try {
    sc::parse_video_codec("xvid");
    FAIL() << "no exception";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("mp4v"), std::string::npos) << e.what();
  }
}

TEST(Video, WriterThatCannotOpenNamesTheFile) {
  const sc::Scenario s = scenario("fsac_test_field");
  const std::string bad = "/nonexistent_shark_dir/run";
  try {
    sc::VideoRecorder rec({}, s, sc::make_track(s), bad);
    FAIL() << "no exception";
  } catch (const std::runtime_error& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("cannot open video"), std::string::npos) << what;
    EXPECT_NE(what.find(bad + "/video_topdown.mp4"), std::string::npos) << what;
  }
}

// Every codec on a quick ground-truth run (no camera): frames at the sim-time
// rate, the frame size, the car white at its place in the view, the track's
// true colours (FSAC: red left, blue right) on the frame.
class VideoCodecs : public ::testing::TestWithParam<sc::VideoCodec> {};

TEST_P(VideoCodecs, TopDownFramesAtSimTimeRate) {
  sc::Scenario s = scenario("fsac_test_field");
  sc::apply_override(s, "time_limit_s=2.0");
  sc::apply_override(s, "res_go_time_s=0.5");
  sc::apply_override(s, "autonomy.mission.ready_wait_s=0.2");  // drive from 0.5 s
  const fs::path dir = fresh_dir(sc::to_string(GetParam()));
  sc::VideoConfig cfg;
  cfg.codec = GetParam();
  cfg.fps = 25.0;
  sc::RunOutcome o;
  std::string path;
  {
    sc::VideoRecorder rec(cfg, s, sc::make_track(s), dir.string());
    EXPECT_TRUE(rec.camera_path().empty());  // the scenario has no camera
    o = sc::simulate(s, sc::make_track(s), {}, rec.observer());
    rec.finish();
    EXPECT_TRUE(rec.error().empty()) << rec.error();
    path = rec.topdown_path();
    EXPECT_EQ(fs::path(path).extension(), std::string(".") + sc::video_extension(GetParam()));
  }
  ASSERT_GT(o.sim_time_s, 1.9);
  shark::autonomy::CameraImage last;
  const sc::VideoInfo info = sc::read_video(path, [&](int, const auto& im) { last = im; });
  EXPECT_NEAR(info.frames, o.sim_time_s * cfg.fps, 1.0);
  EXPECT_EQ(info.width, cfg.width_px);
  EXPECT_EQ(info.height, cfg.height_px);
  EXPECT_NEAR(info.fps, cfg.fps, 0.01);
  ASSERT_EQ(last.width, cfg.width_px);
  // Heading up: the car's CoG at the centre column, a third from the bottom;
  // its body (1.4 m wide, ~27 px) is white there.
  const int u = cfg.width_px / 2, v = static_cast<int>(cfg.height_px * (2.0 / 3.0));
  for (int dv = -4; dv <= 4; dv += 4)
    for (int du = -4; du <= 4; du += 4) {
      const auto c = px(last, u + du, v + dv);
      EXPECT_GT(c[0], 200);
      EXPECT_GT(c[1], 200);
      EXPECT_GT(c[2], 200);
    }
  // The background is dark asphalt, not white, away from the car.
  EXPECT_LT(px(last, u + 150, v)[1], 120);
  // True cone rings in the scheme's colours (2 px rings, smeared by the codec).
  EXPECT_GT(count_near(last, {235, 40, 40}, 70), 40);   // FSAC left: red
  EXPECT_GT(count_near(last, {40, 110, 255}, 70), 40);  // FSAC right: blue
  EXPECT_LT(count_near(last, {255, 220, 0}, 40), 5);    // no yellow cone on an FSAC track
  fs::remove_all(dir);
}

INSTANTIATE_TEST_SUITE_P(AllCodecs, VideoCodecs,
                         ::testing::Values(sc::VideoCodec::Mp4v, sc::VideoCodec::Avc1,
                                           sc::VideoCodec::Mjpg),
                         [](const auto& i) { return std::string(sc::to_string(i.param)); });

// The whole stack with the camera: one video frame per camera frame, in
// order and with the frame's own pixels; the detector's boxes on the frame
// the stack found them in; the map's cones and the paths on the top-down view.
TEST(Video, CameraVideoHasEveryFrameWithItsBoxes) {
  sc::Scenario s = scenario("full_stack_test_field");
  sc::apply_override(s, "time_limit_s=3.5");
  sc::apply_override(s, "res_go_time_s=0.5");
  sc::apply_override(s, "autonomy.mission.ready_wait_s=0.2");  // drive from 0.5 s
  const fs::path dir = fresh_dir("camera");
  sc::VideoConfig cfg;  // mp4v, 20 fps
  struct Seen {
    std::array<double, 3> sky{};  // mean RGB of the top rows below the overlay bar
    std::vector<shark::autonomy::ImageDetection> boxes;
    bool processed = false;
  };
  std::vector<Seen> frames;
  std::size_t stack_frames = 0;
  std::size_t path_points = 0, plan_points = 0;
  sc::RunOutcome o;
  std::string cam_path, top_path;
  {
    sc::VideoRecorder rec(cfg, s, sc::make_track(s), dir.string());
    ASSERT_FALSE(rec.camera_path().empty());
    const sc::StepObserver inner = rec.observer();
    // What the video should show, recorded independently: each frame's
    // content, and the boxes the stack reports when it has processed it.
    o = sc::simulate(s, sc::make_track(s), {}, [&](const sc::StepView& v) {
      const std::size_t n = v.stack.diagnostics().camera_frames;
      if (n != stack_frames && !frames.empty() && !frames.back().processed) {
        frames.back().boxes = v.stack.camera_detections();
        frames.back().processed = true;
      }
      stack_frames = n;
      if (v.camera_image) {
        Seen f;
        const auto& im = *v.camera_image;
        for (int r = 30; r < 60; ++r)
          for (int u = 0; u < im.width; ++u)
            for (int k = 0; k < 3; ++k) f.sky[k] += px(im, u, r)[k];
        for (double& c : f.sky) c /= 30.0 * im.width;
        frames.push_back(f);
      }
      path_points = std::max(path_points, v.stack.local_path().size());
      plan_points = std::max(plan_points, v.stack.mpc_plan().size());
      return inner(v);
    });
    rec.finish();
    EXPECT_TRUE(rec.error().empty()) << rec.error();
    EXPECT_EQ(rec.camera_frames(), frames.size());
    cam_path = rec.camera_path();
    top_path = rec.topdown_path();
  }
  ASSERT_GE(frames.size(), 25u);  // 10 Hz for ~3 s
  EXPECT_GT(path_points, 2u);
  EXPECT_GT(plan_points, 2u);

  int frames_with_strong_boxes = 0, boxes_drawn = 0, boxes_checked = 0;
  const sc::VideoInfo info = sc::read_video(cam_path, [&](int i, const auto& im) {
    ASSERT_LT(static_cast<std::size_t>(i), frames.size());
    const Seen& f = frames[static_cast<std::size_t>(i)];
    // The frame's own content (order and RGB channel order): the sky's mean.
    std::array<double, 3> sky{};
    for (int r = 30; r < 60; ++r)
      for (int u = 0; u < im.width; ++u)
        for (int k = 0; k < 3; ++k) sky[k] += px(im, u, r)[k];
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(sky[k] / (30.0 * im.width), f.sky[k], 4.0) << i;
    // Boxes of at least min score: 2 px edges in the class colour. The top
    // edge's middle third, where no label text sits on it.
    bool strong = false;
    for (const auto& d : f.boxes) {
      if (d.score < 0.5 || d.right_px - d.left_px < 12.0 || d.top_px < 30.0) continue;
      strong = true;
      ++boxes_checked;
      const int v = static_cast<int>(std::lround(d.top_px + 0.5));
      const std::array<std::array<int, 3>, 5> cls = {
          {{40, 110, 255}, {255, 220, 0}, {255, 40, 40}, {255, 140, 0}, {255, 0, 255}}};
      const auto& want = cls[static_cast<std::size_t>(std::clamp(d.cls, 0, 4))];
      double dist = 0.0;
      int n = 0;
      const int u0 = static_cast<int>(d.left_px + (d.right_px - d.left_px) / 3.0);
      const int u1 = static_cast<int>(d.right_px - (d.right_px - d.left_px) / 3.0);
      for (int u = u0; u <= u1; ++u, ++n) {
        const auto c = px(im, u, v);
        for (int k = 0; k < 3; ++k) dist += std::abs(c[k] - want[k]);
      }
      if (n > 0 && dist / n < 150.0) ++boxes_drawn;  // the ground is grey: ~250+ from any class
    }
    if (strong) ++frames_with_strong_boxes;
  });
  EXPECT_EQ(static_cast<std::size_t>(info.frames), frames.size());
  EXPECT_EQ(info.width, s.sensors.camera.config.width_px);
  EXPECT_EQ(info.height, s.sensors.camera.config.height_px);
  RecordProperty("boxes_checked", boxes_checked);
  RecordProperty("boxes_drawn", boxes_drawn);
  RecordProperty("frames_with_strong_boxes", frames_with_strong_boxes);
  EXPECT_GE(frames_with_strong_boxes, 10);
  EXPECT_GE(boxes_drawn, 0.8 * boxes_checked) << boxes_drawn << " of " << boxes_checked;

  // Top-down: sim time x fps frames.
  shark::autonomy::CameraImage last;
  const sc::VideoInfo top = sc::read_video(top_path, [&](int, const auto& im) { last = im; });
  EXPECT_NEAR(top.frames, o.sim_time_s * cfg.fps, 1.0);
  // Planned path (cyan, 5 px) and MPC prediction (green) ahead of the car.
  EXPECT_GT(count_near(last, {0, 220, 255}, 60) + count_near(last, {120, 255, 60}, 60), 150);
  fs::remove_all(dir);
}
