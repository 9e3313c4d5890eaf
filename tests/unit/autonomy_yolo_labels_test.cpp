// The strict YOLO label reader of the detector's training data.
#include <gtest/gtest.h>

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "autonomy/perception/vision/detector_data.h"

namespace shark::autonomy {
namespace {

std::string write(const std::string& name, const std::string& text) {
  const auto dir = std::filesystem::temp_directory_path() / "shark_yolo_labels_test";
  std::filesystem::create_directories(dir);
  const std::string p = (dir / name).string();
  std::ofstream(p) << text;
  return p;
}

TEST(YoloLabels, ReadsValidFile) {
  const std::string p =
      write("ok.txt", "0 0.5 0.5 0.1 0.2\n\n4 0.950000 0.100000 0.100000 0.2\r\n");
  const auto l = read_yolo_labels(p, 5);
  ASSERT_EQ(l.size(), 2u);
  EXPECT_EQ(l[0].cls, 0);
  EXPECT_DOUBLE_EQ(l[0].h, 0.2);
  EXPECT_EQ(l[1].cls, 4);
  EXPECT_DOUBLE_EQ(l[1].cx, 0.95);
  EXPECT_TRUE(read_yolo_labels(write("empty.txt", ""), 5).empty());
}

// The error names the file and the line.
void expect_bad(const std::string& text, int line, const std::string& what) {
  const std::string p = write("bad.txt", text);
  try {
    read_yolo_labels(p, 5);
    FAIL() << "accepted: " << text;
  } catch (const std::runtime_error& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find(p + ":" + std::to_string(line) + ":"), std::string::npos) << m;
    EXPECT_NE(m.find(what), std::string::npos) << m;
  }
}

TEST(YoloLabels, RejectsBadLines) {
  const std::string ok = "1 0.5 0.5 0.1 0.1\n";
  expect_bad(ok + "1 0.5 0.5 0.1\n", 2, "5 fields");
  expect_bad(ok + ok + "1 0.5 0.5 0.1 0.1 7\n", 3, "5 fields");
  expect_bad("5 0.5 0.5 0.1 0.1\n", 1, "out of range");
  expect_bad("-1 0.5 0.5 0.1 0.1\n", 1, "class");
  expect_bad("1.0 0.5 0.5 0.1 0.1\n", 1, "class");
  expect_bad("1 0.5x 0.5 0.1 0.1\n", 1, "not a number");
  expect_bad("1 nan 0.5 0.1 0.1\n", 1, "not a number");
  expect_bad("1 0.5 1.5 0.1 0.1\n", 1, "outside [0, 1]");
  expect_bad("1 0.5 0.5 0 0.1\n", 1, "empty box");
  expect_bad("1 0.98 0.5 0.1 0.1\n", 1, "past the image edge");
}

TEST(YoloLabels, MissingFileAndPaths) {
  EXPECT_THROW(read_yolo_labels("/nonexistent/x.txt", 5), std::runtime_error);
  EXPECT_EQ(label_path_for("images/t000001_f0000.png"), "labels/t000001_f0000.txt");
  EXPECT_EQ(label_path_for("/d/images/a.b.png"), "/d/labels/a.b.txt");
  EXPECT_THROW(label_path_for("pictures/a.png"), std::runtime_error);
  const auto list = read_image_list(write("list.txt", "images/a.png\n\n  images/b.png \n"));
  ASSERT_EQ(list.size(), 2u);
  EXPECT_EQ(list[1], "images/b.png");
}

TEST(YoloLabels, CropClipsAndRenormalises) {
  // A 640 x 480 image: box A (pixels x 100..140, y 200..260) inside the crop,
  // B (x 300..340) cut by the crop's right edge at 320, C (x 316..356) keeps
  // only a 4 x 20 px sliver (80 px^2), D outside the crop altogether.
  auto box = [](int cls, double x0, double y0, double x1, double y1) {
    return YoloLabel{cls, 0.5 * (x0 + x1) / 640.0, 0.5 * (y0 + y1) / 480.0, (x1 - x0) / 640.0,
                     (y1 - y0) / 480.0};
  };
  const std::vector<YoloLabel> in = {box(0, 100, 200, 140, 260), box(2, 300, 200, 340, 240),
                                     box(4, 316, 220, 356, 240), box(0, 500, 10, 520, 40)};
  const auto out = crop_yolo_labels(in, 640, 480, 0, 120, 320, 240, 100.0);
  ASSERT_EQ(out.size(), 2u);
  // A: x 100..140 of 320, y 80..140 of 240.
  EXPECT_EQ(out[0].cls, 0);
  EXPECT_NEAR(out[0].cx, 120.0 / 320.0, 1e-12);
  EXPECT_NEAR(out[0].cy, 110.0 / 240.0, 1e-12);
  EXPECT_NEAR(out[0].w, 40.0 / 320.0, 1e-12);
  EXPECT_NEAR(out[0].h, 60.0 / 240.0, 1e-12);
  // B clipped to x 300..320: its visible part's box, as a frame edge clips.
  EXPECT_EQ(out[1].cls, 2);
  EXPECT_NEAR(out[1].cx, 310.0 / 320.0, 1e-12);
  EXPECT_NEAR(out[1].w, 20.0 / 320.0, 1e-12);
  EXPECT_NEAR(out[1].cy, 100.0 / 240.0, 1e-12);
  // The sliver comes back with a smaller floor.
  EXPECT_EQ(crop_yolo_labels(in, 640, 480, 0, 120, 320, 240, 50.0).size(), 3u);
  // The whole image as the crop changes nothing.
  const auto same = crop_yolo_labels(in, 640, 480, 0, 0, 640, 480, 1.0);
  ASSERT_EQ(same.size(), in.size());
  for (std::size_t i = 0; i < in.size(); ++i) {
    EXPECT_NEAR(same[i].cx, in[i].cx, 1e-12);
    EXPECT_NEAR(same[i].h, in[i].h, 1e-12);
  }
  EXPECT_THROW(crop_yolo_labels(in, 640, 480, 400, 0, 320, 240, 1.0), std::invalid_argument);
  EXPECT_THROW(crop_yolo_labels(in, 640, 480, 0, -1, 320, 240, 1.0), std::invalid_argument);
  EXPECT_THROW(crop_yolo_labels(in, 640, 480, 0, 0, 0, 240, 1.0), std::invalid_argument);
}

// A zoomed crop (zoom_rgb + crop_yolo_labels, as the trainer's zoomed crops
// and the detector's zoomed band): a white 6 x 10 px box in a dark 640 x 480
// image, the 160 x 120 region around it upsampled 2x to 320 x 240. The box's
// label, normalised to the crop, lands on its white pixels in the zoomed
// image: white inside the label's box (a pixel in from its edges, where the
// bilinear blend is), dark a pixel and a half outside it.
TEST(YoloLabels, ZoomedCropKeepsTheBoxOnItsPixels) {
  const int w = 640, h = 480;
  std::vector<std::uint8_t> img(static_cast<std::size_t>(w) * h * 3, 20);
  const int bx0 = 301, by0 = 215, bx1 = 307, by1 = 225;  // pixels [bx0, bx1) x [by0, by1)
  for (int y = by0; y < by1; ++y)
    for (int x = bx0; x < bx1; ++x)
      for (int c = 0; c < 3; ++c) img[(static_cast<std::size_t>(y) * w + x) * 3 + c] = 250;
  const YoloLabel label{1, 0.5 * (bx0 + bx1) / w, 0.5 * (by0 + by1) / h,
                        static_cast<double>(bx1 - bx0) / w, static_cast<double>(by1 - by0) / h};
  const int x0 = 250, y0 = 160, cw = 160, ch = 120, zw = 320, zh = 240;
  std::vector<std::uint8_t> out(static_cast<std::size_t>(zw) * zh * 3, 0);
  zoom_rgb(img.data(), w, h, x0, y0, cw, ch, zw, zh, out.data());
  const auto labels = crop_yolo_labels({label}, w, h, x0, y0, cw, ch, 12.0);
  ASSERT_EQ(labels.size(), 1u);
  const double l = (labels[0].cx - 0.5 * labels[0].w) * zw,
               r = (labels[0].cx + 0.5 * labels[0].w) * zw;
  const double t = (labels[0].cy - 0.5 * labels[0].h) * zh,
               b = (labels[0].cy + 0.5 * labels[0].h) * zh;
  EXPECT_NEAR(r - l, 2.0 * (bx1 - bx0), 1e-9);
  EXPECT_NEAR(b - t, 2.0 * (by1 - by0), 1e-9);
  auto px = [&](int x, int y) { return out[(static_cast<std::size_t>(y) * zw + x) * 3]; };
  int inside = 0, outside = 0;
  for (int y = 0; y < zh; ++y)
    for (int x = 0; x < zw; ++x) {
      const double cx = x + 0.5, cy = y + 0.5;  // the pixel's centre, edges at integers
      if (cx > l + 1.0 && cx < r - 1.0 && cy > t + 1.0 && cy < b - 1.0) {
        EXPECT_EQ(px(x, y), 250) << x << ", " << y;
        ++inside;
      } else if (cx < l - 1.5 || cx > r + 1.5 || cy < t - 1.5 || cy > b + 1.5) {
        EXPECT_EQ(px(x, y), 20) << x << ", " << y;
        ++outside;
      }
    }
  EXPECT_EQ(inside, (2 * (bx1 - bx0) - 2) * (2 * (by1 - by0) - 2));
  EXPECT_GT(outside, zw * zh - 400);
  EXPECT_THROW(zoom_rgb(img.data(), w, h, 600, 0, 160, 120, zw, zh, out.data()),
               std::invalid_argument);
  EXPECT_THROW(zoom_rgb(img.data(), w, h, 0, 0, 0, 120, zw, zh, out.data()), std::invalid_argument);
  EXPECT_THROW(zoom_rgb(img.data(), w, h, 0, 400, 160, 120, zw, zh, out.data()),
               std::invalid_argument);
}

}  // namespace
}  // namespace shark::autonomy
