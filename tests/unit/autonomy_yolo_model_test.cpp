// The shipped detector model: it loads and rebuilds its architecture from
// the file, a save/load round trip gives identical outputs, bad files are
// refused with an error naming them.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <string>

#include "autonomy/perception/vision/yolo_detector.h"
#include "common/rng.h"

namespace shark::autonomy {
namespace {

const std::string kModel = SHARK_TEST_DATA "/../../autonomy/models/cone_detector.pt";

std::string temp_path(const std::string& name) {
  const auto dir = std::filesystem::temp_directory_path() / "shark_yolo_model_test";
  std::filesystem::create_directories(dir);
  return (dir / name).string();
}

CameraImage noise_image(int w, int h, std::uint64_t seed) {
  CameraImage img;
  img.width = w;
  img.height = h;
  img.rgb.resize(static_cast<std::size_t>(w) * h * 3);
  Rng rng(seed);
  for (auto& v : img.rgb) v = static_cast<std::uint8_t>(rng.uniform_int(0, 255));
  return img;
}

TEST(YoloModel, ShippedModelCarriesItsArchitecture) {
  YoloConeDetector det(kModel);
  const YoloArch& a = det.arch();
  EXPECT_EQ(a.classes, kConeClasses);
  EXPECT_EQ(a.input_w % 16, 0);
  EXPECT_EQ(a.input_h % 16, 0);
  for (int l = 0; l < kYoloHeads; ++l)
    for (const auto& wh : a.anchors[static_cast<std::size_t>(l)]) {
      EXPECT_GT(wh[0], 0.5);
      EXPECT_GT(wh[1], wh[0] * 0.8);  // cones are taller than wide
    }
  // Anchors sorted by area: the small ones at stride 8.
  EXPECT_LT(a.anchors[0][2][0] * a.anchors[0][2][1], a.anchors[1][0][0] * a.anchors[1][0][1]);
}

TEST(YoloModel, RoundTripGivesIdenticalOutputs) {
  YoloConeDetector det(kModel);
  const std::string copy = temp_path("copy.pt");
  det.save(copy);
  YoloConeDetector again(copy);
  EXPECT_EQ(again.arch().input_w, det.arch().input_w);
  EXPECT_EQ(again.arch().anchors, det.arch().anchors);
  const CameraImage img = noise_image(640, 480, 3);
  const std::vector<float> a = det.raw_output(img), b = again.raw_output(img);
  ASSERT_FALSE(a.empty());
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) ASSERT_EQ(a[i], b[i]) << i;
  // Inference is a pure function of the frame.
  EXPECT_EQ(det.raw_output(img), a);
}

TEST(YoloModel, EmptyOrMalformedImageGivesNoBoxes) {
  YoloConeDetector det(kModel);
  EXPECT_TRUE(det.detect(CameraImage{}).empty());
  CameraImage short_img = noise_image(64, 48, 1);
  short_img.rgb.pop_back();
  EXPECT_TRUE(det.detect(short_img).empty());
}

void expect_refused(const std::string& path, const std::string& what) {
  try {
    YoloConeDetector det(path);
    FAIL() << "loaded " << path;
  } catch (const std::runtime_error& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find(path), std::string::npos) << m;
    EXPECT_NE(m.find(what), std::string::npos) << m;
  }
}

TEST(YoloModel, BadFilesAreRefusedByName) {
  expect_refused(temp_path("missing.pt"), "not found");
  const std::string junk = temp_path("junk.pt");
  std::ofstream(junk) << "not a model";
  expect_refused(junk, "unreadable");
  // A libtorch archive of another model (the colour CNN).
  expect_refused(SHARK_TEST_DATA "/../../autonomy/models/colour_fsac.pt",
                 "not a shark YOLO cone detector");
  YoloDetectorConfig bad;
  bad.nms_iou = 0.0;
  EXPECT_THROW(YoloConeDetector(kModel, bad), std::runtime_error);
}

}  // namespace
}  // namespace shark::autonomy
