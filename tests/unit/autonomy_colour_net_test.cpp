// The colour CNN: dataset file round trip and strictness, a short training run
// on synthetic corridors that must learn, and the saved model reproducing the
// training figures through ColourNet.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "autonomy/perception/lidar/colour_net.h"
#include "common/rng.h"

namespace shark::autonomy {
namespace {

std::string temp_path(const std::string& name) {
  const auto dir = std::filesystem::temp_directory_path() / "shark_colour_net_test";
  std::filesystem::create_directories(dir);
  return (dir / name).string();
}

// A corridor in the car's body frame: the centerline is an arc of curvature
// k from the origin, cones every `spacing` metres at +-w/2, seen from a car
// offset laterally by dy and yawed by dpsi; small position noise, some misses.
ColourSample corridor_sample(Rng& rng) {
  const double k = rng.uniform(-0.08, 0.08);  // radius >= 12.5 m
  const double half_w = 0.5 * rng.uniform(3.0, 4.0);
  const double spacing = rng.uniform(3.0, 5.0);
  const double dy = rng.uniform(-0.8, 0.8);
  const double dpsi = rng.uniform(-0.3, 0.3);
  struct Cone {
    double x, y, r;
    std::uint8_t label;
  };
  std::vector<Cone> cones;
  for (double s = -6.0 + rng.uniform(0.0, spacing); s < 30.0; s += spacing) {
    const double cx = std::abs(k) < 1e-9 ? s : std::sin(k * s) / k;
    const double cy = std::abs(k) < 1e-9 ? 0.0 : (1.0 - std::cos(k * s)) / k;
    const double nx = -std::sin(k * s), ny = std::cos(k * s);
    for (int side = 0; side < 2; ++side) {
      if (rng.bernoulli(0.1)) continue;
      const double sign = side == 0 ? 1.0 : -1.0;
      const double wx = cx + sign * half_w * nx + rng.normal(0.0, 0.05);
      const double wy = cy + sign * half_w * ny + rng.normal(0.0, 0.05) - dy;
      const double bx = std::cos(dpsi) * wx + std::sin(dpsi) * wy;
      const double by = -std::sin(dpsi) * wx + std::cos(dpsi) * wy;
      const double r = std::hypot(bx, by);
      if (bx < -2.0 || r > 20.0) continue;
      cones.push_back({bx, by, r, static_cast<std::uint8_t>(side == 0 ? 1 : 2)});
    }
  }
  std::sort(cones.begin(), cones.end(), [](const Cone& a, const Cone& b) { return a.r < b.r; });
  ColourSample out;
  for (std::size_t i = 0; i < cones.size() && i < kColourSlots; ++i) {
    out.xy[2 * i] = static_cast<float>(cones[i].x);
    out.xy[2 * i + 1] = static_cast<float>(cones[i].y);
    out.label[i] = cones[i].label;
    out.range_m[i] = static_cast<float>(cones[i].r);
  }
  return out;
}

std::vector<ColourSample> corridor_set(int n, std::uint64_t seed) {
  Rng rng(seed);
  std::vector<ColourSample> out;
  for (int i = 0; i < n; ++i) out.push_back(corridor_sample(rng));
  return out;
}

std::vector<std::array<float, 2>> cones_of(const ColourSample& s) {
  std::vector<std::array<float, 2>> c;
  for (int k = 0; k < kColourSlots && s.label[k] != 0; ++k)
    c.push_back({s.xy[2 * k], s.xy[2 * k + 1]});
  return c;
}

int argmax(const std::array<float, 3>& p) {
  return static_cast<int>(std::max_element(p.begin(), p.end()) - p.begin());
}

TEST(ColourDataset, RoundTripIsBitExact) {
  std::vector<ColourSample> in = corridor_set(50, 7);
  in[3].xy[0] = -0.0f;  // sign of zero survives
  in[4].range_m[14] = 1e-30f;
  const std::string path = temp_path("roundtrip.bin");
  write_colour_dataset(path, in);
  EXPECT_EQ(std::filesystem::file_size(path),
            std::string("shark-colour-dataset v1 50\n").size() + 50u * 195u);
  const std::vector<ColourSample> out = read_colour_dataset(path);
  ASSERT_EQ(out.size(), in.size());
  for (std::size_t i = 0; i < in.size(); ++i) {
    EXPECT_EQ(std::memcmp(in[i].xy.data(), out[i].xy.data(), sizeof(in[i].xy)), 0) << i;
    EXPECT_EQ(in[i].label, out[i].label) << i;
    EXPECT_EQ(std::memcmp(in[i].range_m, out[i].range_m, sizeof(in[i].range_m)), 0) << i;
  }
  EXPECT_TRUE(std::signbit(out[3].xy[0]));
  // Little-endian on disk whatever the host: the first float of the first record.
  std::ifstream f(path, std::ios::binary);
  std::string header;
  std::getline(f, header);
  unsigned char b[4];
  f.read(reinterpret_cast<char*>(b), 4);
  const std::uint32_t bits = std::bit_cast<std::uint32_t>(in[0].xy[0]);
  EXPECT_EQ(b[0], bits & 0xFFu);
  EXPECT_EQ(b[3], bits >> 24);
}

TEST(ColourDataset, RejectsCorruptedFiles) {
  const std::vector<ColourSample> in = corridor_set(4, 8);
  const std::string good = temp_path("good.bin");
  write_colour_dataset(good, in);
  std::string bytes;
  {
    std::ifstream f(good, std::ios::binary);
    bytes.assign(std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>());
  }
  const auto write = [](const std::string& p, const std::string& b) {
    std::ofstream f(p, std::ios::binary);
    f.write(b.data(), static_cast<std::streamsize>(b.size()));
    return p;
  };
  const std::size_t hdr = bytes.find('\n') + 1;
  // Short file: the last record cut.
  EXPECT_THROW(
      read_colour_dataset(write(temp_path("short.bin"), bytes.substr(0, bytes.size() - 1))),
      std::runtime_error);
  // Trailing bytes.
  EXPECT_THROW(read_colour_dataset(write(temp_path("long.bin"), bytes + "x")), std::runtime_error);
  // Bad magic, bad version, bad count.
  EXPECT_THROW(read_colour_dataset(
                   write(temp_path("magic.bin"), "shark-color-dataset v1 4\n" + bytes.substr(hdr))),
               std::runtime_error);
  EXPECT_THROW(read_colour_dataset(
                   write(temp_path("ver.bin"), "shark-colour-dataset v2 4\n" + bytes.substr(hdr))),
               std::runtime_error);
  EXPECT_THROW(read_colour_dataset(write(temp_path("count.bin"),
                                         "shark-colour-dataset v1 -4\n" + bytes.substr(hdr))),
               std::runtime_error);
  // A label of 3 in the second record's first slot.
  std::string bad_label = bytes;
  bad_label[hdr + 195 + 120] = 3;
  EXPECT_THROW(read_colour_dataset(write(temp_path("label.bin"), bad_label)), std::runtime_error);
  EXPECT_THROW(read_colour_dataset(temp_path("does_not_exist.bin")), std::runtime_error);
  // The untouched file still reads.
  EXPECT_EQ(read_colour_dataset(good).size(), 4u);
}

TEST(ColourTrain, RejectsTooFewSamplesAndBadConfig) {
  const std::vector<ColourSample> s = corridor_set(10, 9);
  ColourTrainConfig cfg;
  cfg.train = 6;
  cfg.validation = 2;
  cfg.test = 3;  // 11 > 10
  EXPECT_THROW(train_colour_net(s, cfg, temp_path("never.pt")), std::runtime_error);
  cfg.test = 2;
  cfg.epochs = 0;
  EXPECT_THROW(train_colour_net(s, cfg, temp_path("never.pt")), std::runtime_error);
  cfg.epochs = 1;
  cfg.learning_rate = -1.0;
  EXPECT_THROW(train_colour_net(s, cfg, temp_path("never.pt")), std::runtime_error);
  EXPECT_THROW(ColourNet(temp_path("does_not_exist.pt")), std::runtime_error);
  const std::string junk = temp_path("junk.pt");
  std::ofstream(junk) << "not a model";
  EXPECT_THROW(ColourNet{junk}, std::runtime_error);
}

TEST(ColourTrain, ShortRunLearnsCorridorsAndTheSavedModelAgrees) {
  const std::vector<ColourSample> samples = corridor_set(2000, 11);
  ColourTrainConfig cfg;
  cfg.train = 1500;
  cfg.validation = 200;
  cfg.test = 300;
  cfg.epochs = 6;
  cfg.batch = 16;
  cfg.seed = 3;
  const std::string model = temp_path("corridor.pt");
  int calls = 0;
  const ColourTrainResult r =
      train_colour_net(samples, cfg, model, [&](int epoch, double loss, double acc) {
        ++calls;
        EXPECT_EQ(epoch, calls);
        EXPECT_TRUE(std::isfinite(loss));
        EXPECT_GE(acc, 0.0);
        EXPECT_LE(acc, 1.0);
      });
  EXPECT_EQ(calls, cfg.epochs);
  ASSERT_EQ(r.train_loss.size(), 6u);
  ASSERT_EQ(r.validation_acc.size(), 6u);
  // The loss falls well below the first epoch's mean (which already includes learning).
  EXPECT_LT(r.train_loss.back(), 0.5 * r.train_loss.front());
  // Chance among the two boundary classes is 50 %; this geometry is easy.
  EXPECT_GT(r.test_accuracy, 0.90);
  EXPECT_GT(r.test_accuracy_within_10m, 0.90);
  EXPECT_GT(r.validation_acc.back(), 0.90);
  EXPECT_TRUE(std::filesystem::exists(model + ".json"));

  // The saved model, loaded fresh, classifies the test split as training measured.
  const ColourNet net(model);
  long correct = 0, count = 0, correct_10 = 0, count_10 = 0;
  for (int i = cfg.train + cfg.validation; i < cfg.train + cfg.validation + cfg.test; ++i) {
    const ColourSample& s = samples[i];
    const auto p = net.classify(cones_of(s));
    ASSERT_EQ(p.size(), cones_of(s).size());
    for (std::size_t k = 0; k < p.size(); ++k) {
      const float sum = p[k][0] + p[k][1] + p[k][2];
      EXPECT_NEAR(sum, 1.0f, 1e-5f);
      const bool ok = argmax(p[k]) == s.label[k];
      ++count;
      correct += ok;
      if (s.range_m[k] <= 10.0f) {
        ++count_10;
        correct_10 += ok;
      }
    }
  }
  ASSERT_GT(count, 0);
  // Single-sample and batched inference may round differently; allow one slot.
  EXPECT_NEAR(static_cast<double>(correct) / count, r.test_accuracy, 1.0 / count + 1e-12);
  EXPECT_NEAR(static_cast<double>(correct_10) / count_10, r.test_accuracy_within_10m,
              1.0 / count_10 + 1e-12);

  // Padding and truncation: 5 cones equal those 5 followed by (0, 0) slots;
  // 20 cones give 15 entries, those of the first 15.
  const auto all1 = cones_of(samples[1]);
  ASSERT_GE(all1.size(), 5u);
  const std::vector<std::array<float, 2>> five(all1.begin(), all1.begin() + 5);
  std::vector<std::array<float, 2>> five_padded = five;
  five_padded.resize(kColourSlots, {0.0f, 0.0f});
  const auto p5 = net.classify(five);
  const auto p5p = net.classify(five_padded);
  ASSERT_EQ(p5.size(), 5u);
  ASSERT_EQ(p5p.size(), 15u);
  for (int k = 0; k < 5; ++k)
    for (int c = 0; c < 3; ++c) EXPECT_EQ(p5[k][c], p5p[k][c]);
  std::vector<std::array<float, 2>> twenty;
  for (int i = 0; i < 20; ++i)
    twenty.push_back({2.0f * static_cast<float>(i / 2), i % 2 == 0 ? 1.8f : -1.8f});
  const auto p20 = net.classify(twenty);
  const auto p15 = net.classify({twenty.begin(), twenty.begin() + 15});
  ASSERT_EQ(p20.size(), 15u);
  for (int k = 0; k < 15; ++k)
    for (int c = 0; c < 3; ++c) EXPECT_EQ(p20[k][c], p15[k][c]);
  // A straight corridor: left cones (y > 0) are class 1, right ones class 2.
  for (int k = 0; k < 15; ++k) EXPECT_EQ(argmax(p15[k]), k % 2 == 0 ? 1 : 2) << k;
  EXPECT_TRUE(net.classify({}).empty());
}

TEST(ColourTrain, SameSeedSameRun) {
  const std::vector<ColourSample> samples = corridor_set(300, 12);
  ColourTrainConfig cfg;
  cfg.train = 200;
  cfg.validation = 50;
  cfg.test = 50;
  cfg.epochs = 2;
  cfg.seed = 5;
  const ColourTrainResult a = train_colour_net(samples, cfg, temp_path("seed_a.pt"));
  const ColourTrainResult b = train_colour_net(samples, cfg, temp_path("seed_b.pt"));
  EXPECT_EQ(a.train_loss, b.train_loss);
  EXPECT_EQ(a.validation_acc, b.validation_acc);
  EXPECT_EQ(a.test_accuracy, b.test_accuracy);
  cfg.seed = 6;
  const ColourTrainResult c = train_colour_net(samples, cfg, temp_path("seed_c.pt"));
  EXPECT_NE(a.train_loss, c.train_loss);
}

}  // namespace
}  // namespace shark::autonomy

namespace shark::autonomy {
namespace {

TEST(ColourNetInference, DirectPassIsLibtorchsToFloatRounding) {
  // The shipped weights, on random corridor-like layouts of 1..15 cones:
  // the Eigen forward pass against the module's own, probability by
  // probability, and the same side wherever the two sides are not within
  // rounding of each other.
  const ColourNet net(SHARK_TEST_DATA "/../../autonomy/models/colour_fsac.pt");
  Rng rng(11);
  double worst = 0.0;
  int slots = 0, decided = 0;
  for (int trial = 0; trial < 300; ++trial) {
    const int n = 1 + static_cast<int>(rng.uniform() * 15.0) % 15;
    std::vector<std::array<float, 2>> cones;
    for (int k = 0; k < n; ++k)
      cones.push_back({static_cast<float>(rng.uniform(0.5, 20.0)),
                       static_cast<float>((k % 2 ? -1.0 : 1.0) * rng.uniform(0.5, 3.0))});
    const auto a = net.classify(cones, ColourNet::Inference::Direct);
    const auto b = net.classify(cones, ColourNet::Inference::Libtorch);
    ASSERT_EQ(a.size(), b.size());
    for (std::size_t k = 0; k < a.size(); ++k) {
      for (int c = 0; c < 3; ++c) worst = std::max(worst, double(std::abs(a[k][c] - b[k][c])));
      if (std::abs(b[k][1] - b[k][2]) > 1e-4f) {
        EXPECT_EQ(a[k][1] > a[k][2], b[k][1] > b[k][2]) << trial << " " << k;
        ++decided;
      }
      ++slots;
    }
  }
  EXPECT_LT(worst, 1e-5) << "largest probability difference";
  EXPECT_GT(decided, slots / 2);
}

}  // namespace
}  // namespace shark::autonomy
