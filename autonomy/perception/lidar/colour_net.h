// Cone colour from geometry: the paper's CNN (§II-B.2, Fig. 5). Input: the
// (x, y) of up to 15 cones as a 30-value vector, zero-padded; four 1-D
// convolution layers, each followed by ReLU; a fully connected layer giving,
// for each of the 15 slots, scores for padding (0), left/red (1) and
// right/blue (2). libtorch stays inside colour_net.cpp.
//
// Layout chosen here: the input tensor is [batch, 2, 15] (channel 0 the x,
// channel 1 the y of the 15 nearest-first slots, metres, scaled by 0.1 inside
// the net); Conv1d 2->32->64->64->64, kernel 3, padding 1 (the slot axis keeps
// its 15), each followed by ReLU; Linear 64*15 -> 15*3 scores. Loss: cross-
// entropy over all 15 slots, padding included (the paper labels (0, 0) as 0).
#pragma once

#include <array>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

namespace shark::autonomy {

constexpr int kColourSlots = 15;

// One training sample: cones in the car's body frame, nearest first, and
// their labels (0 padding, 1 left boundary, 2 right boundary).
struct ColourSample {
  std::array<float, 2 * kColourSlots> xy{};
  std::array<std::uint8_t, kColourSlots> label{};
  float range_m[kColourSlots] =
      {};  // distance of each slot's cone from the car (for accuracy vs range)
};

// Dataset file: the text header line "shark-colour-dataset v1 <count>"
// followed by `count` binary records of ColourSample's fields in order
// (30 float32 little-endian, 15 uint8, 15 float32). Throws on a bad file.
void write_colour_dataset(const std::string& path, const std::vector<ColourSample>& samples);
std::vector<ColourSample> read_colour_dataset(const std::string& path);

struct ColourTrainConfig {
  int train = 6000;  // the paper's split
  int validation = 2000;
  int test = 2000;
  double learning_rate = 0.001;  // Adam
  int batch = 16;
  int epochs = 200;
  std::uint64_t seed = 1;  // shuffling and initial weights
  int threads = 1;         // libtorch intra-op threads (1 was fastest here for this net)
};

struct ColourTrainResult {
  std::vector<double> train_loss;      // per epoch
  std::vector<double> validation_acc;  // per epoch, over non-padding slots
  double test_accuracy = 0.0;          // non-padding slots of the test split
  double test_accuracy_within_10m = 0.0;
};

// Trains on samples (split in order: train, validation, test) and writes the
// model to out_path. progress(epoch, loss, val_acc) after each epoch.
ColourTrainResult train_colour_net(
    const std::vector<ColourSample>& samples, const ColourTrainConfig& cfg,
    const std::string& out_path,
    const std::function<void(int, double, double)>& progress = nullptr);

class ColourNet {
 public:
  // Loads a model written by train_colour_net. Throws on a missing/bad file.
  explicit ColourNet(const std::string& path);
  ~ColourNet();
  // Per slot probabilities (padding, left, right) for cones (x, y) in the
  // body frame, nearest first: one entry per cone used, i.e. the first
  // min(cones.size(), 15); the input is zero-padded to 15 slots as in training.
  // Direct: the forward pass on the module's weights with Eigen (the
  // default: one sample at a time without libtorch's per-operator cost);
  // Libtorch: the module itself (no autograd, one intra-op thread, set
  // process-wide when the model loads). The two agree to float rounding.
  // Never throws for finite input. The direct pass keeps its activations in
  // the object: one object serves one thread at a time.
  enum class Inference { Direct, Libtorch };
  std::vector<std::array<float, 3>> classify(const std::vector<std::array<float, 2>>& cones,
                                             Inference how = Inference::Direct) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace shark::autonomy
