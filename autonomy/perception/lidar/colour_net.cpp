// The colour CNN (paper §II-B.2, Fig. 5) in libtorch: the only translation unit
// that includes torch (it is slow to compile).
#include "autonomy/perception/lidar/colour_net.h"

#include <torch/torch.h>

#include <Eigen/Core>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "common/rng.h"

namespace shark::autonomy {

namespace {

constexpr const char* kDatasetMagic = "shark-colour-dataset";
constexpr const char* kDatasetVersion = "v1";
// 30 float32 xy, 15 uint8 labels, 15 float32 ranges.
constexpr std::size_t kRecordBytes = 4 * 2 * kColourSlots + kColourSlots + 4 * kColourSlots;
constexpr std::int64_t kModelVersion = 1;
// Cone coordinates are metres up to ~20; scaling them to ~[-2, 2] keeps the
// first layer's pre-activations in a range Adam handles well from the start.
constexpr float kInputScale = 0.1f;

// Input layout: [batch, 2, 15], channel 0 the x and channel 1 the y of the
// 15 slots, so the convolutions slide along the nearest-first slot axis.
struct ColourModuleImpl : torch::nn::Module {
  ColourModuleImpl()
      : c1(register_module("c1", torch::nn::Conv1d(torch::nn::Conv1dOptions(2, 32, 3).padding(1)))),
        c2(register_module("c2",
                           torch::nn::Conv1d(torch::nn::Conv1dOptions(32, 64, 3).padding(1)))),
        c3(register_module("c3",
                           torch::nn::Conv1d(torch::nn::Conv1dOptions(64, 64, 3).padding(1)))),
        c4(register_module("c4",
                           torch::nn::Conv1d(torch::nn::Conv1dOptions(64, 64, 3).padding(1)))),
        fc(register_module("fc", torch::nn::Linear(64 * kColourSlots, 3 * kColourSlots))) {}

  // x: [batch, 2, 15] in metres -> scores [batch, 15, 3].
  torch::Tensor forward(torch::Tensor x) {
    x = x * kInputScale;
    x = torch::relu(c1->forward(x));
    x = torch::relu(c2->forward(x));
    x = torch::relu(c3->forward(x));
    x = torch::relu(c4->forward(x));
    x = fc->forward(x.flatten(1));
    return x.view({-1, kColourSlots, 3});
  }

  torch::nn::Conv1d c1, c2, c3, c4;
  torch::nn::Linear fc;
};
TORCH_MODULE(ColourModule);

void put_u32(std::string& out, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) out.push_back(static_cast<char>((v >> (8 * i)) & 0xFFu));
}

std::uint32_t get_u32(const unsigned char* p) {
  return static_cast<std::uint32_t>(p[0]) | (static_cast<std::uint32_t>(p[1]) << 8) |
         (static_cast<std::uint32_t>(p[2]) << 16) | (static_cast<std::uint32_t>(p[3]) << 24);
}

// Samples [begin, end) as tensors: inputs [n, 2, 15], labels [n, 15] (int64).
void to_tensors(const std::vector<ColourSample>& s, std::size_t begin, std::size_t end,
                torch::Tensor& x, torch::Tensor& y) {
  const auto n = static_cast<std::int64_t>(end - begin);
  x = torch::empty({n, 2, kColourSlots}, torch::kFloat32);
  y = torch::empty({n, kColourSlots}, torch::kInt64);
  auto xa = x.accessor<float, 3>();
  auto ya = y.accessor<std::int64_t, 2>();
  for (std::int64_t i = 0; i < n; ++i) {
    const ColourSample& c = s[begin + static_cast<std::size_t>(i)];
    for (int k = 0; k < kColourSlots; ++k) {
      xa[i][0][k] = c.xy[2 * k];
      xa[i][1][k] = c.xy[2 * k + 1];
      ya[i][k] = c.label[k];
    }
  }
}

// Correct / counted non-padding slots of a split, in total and within 10 m.
struct Accuracy {
  std::int64_t correct = 0, count = 0, correct_10 = 0, count_10 = 0;
  double all() const { return count > 0 ? static_cast<double>(correct) / count : 0.0; }
  double within_10() const {
    return count_10 > 0 ? static_cast<double>(correct_10) / count_10 : 0.0;
  }
};

Accuracy evaluate(ColourModule& net, const std::vector<ColourSample>& s, std::size_t begin,
                  std::size_t end) {
  torch::NoGradGuard no_grad;
  net->eval();
  torch::Tensor x, y;
  to_tensors(s, begin, end, x, y);
  const torch::Tensor pred = net->forward(x).argmax(2);
  auto pa = pred.accessor<std::int64_t, 2>();
  Accuracy acc;
  for (std::size_t i = begin; i < end; ++i) {
    const auto row = static_cast<std::int64_t>(i - begin);
    for (int k = 0; k < kColourSlots; ++k) {
      const int label = s[i].label[k];
      if (label == 0) continue;
      const bool ok = pa[row][k] == label;
      acc.count += 1;
      acc.correct += ok ? 1 : 0;
      if (s[i].range_m[k] <= 10.0f) {
        acc.count_10 += 1;
        acc.correct_10 += ok ? 1 : 0;
      }
    }
  }
  return acc;
}

void write_sidecar(const std::string& path, const ColourTrainConfig& cfg,
                   const ColourTrainResult& r, std::size_t samples) {
  std::ofstream f(path);
  if (!f) throw std::runtime_error("cannot write " + path);
  f.precision(10);
  f << "{\n"
    << "  \"model\": \"shark colour CNN v" << kModelVersion
    << " (Conv1d 2-32-64-64-64 k3, ReLU, FC 960-45)\",\n"
    << "  \"samples\": " << samples << ",\n"
    << "  \"train\": " << cfg.train << ",\n"
    << "  \"validation\": " << cfg.validation << ",\n"
    << "  \"test\": " << cfg.test << ",\n"
    << "  \"learning_rate\": " << cfg.learning_rate << ",\n"
    << "  \"batch\": " << cfg.batch << ",\n"
    << "  \"epochs\": " << cfg.epochs << ",\n"
    << "  \"seed\": " << cfg.seed << ",\n"
    << "  \"threads\": " << cfg.threads << ",\n"
    << "  \"final_train_loss\": " << (r.train_loss.empty() ? 0.0 : r.train_loss.back()) << ",\n"
    << "  \"final_validation_accuracy\": "
    << (r.validation_acc.empty() ? 0.0 : r.validation_acc.back()) << ",\n"
    << "  \"test_accuracy\": " << r.test_accuracy << ",\n"
    << "  \"test_accuracy_within_10m\": " << r.test_accuracy_within_10m << "\n"
    << "}\n";
  if (!f) throw std::runtime_error("cannot write " + path);
}

}  // namespace

void write_colour_dataset(const std::string& path, const std::vector<ColourSample>& samples) {
  std::string out = std::string(kDatasetMagic) + " " + kDatasetVersion + " " +
                    std::to_string(samples.size()) + "\n";
  out.reserve(out.size() + samples.size() * kRecordBytes);
  for (const ColourSample& s : samples) {
    for (float v : s.xy) put_u32(out, std::bit_cast<std::uint32_t>(v));
    for (std::uint8_t l : s.label) out.push_back(static_cast<char>(l));
    for (float v : s.range_m) put_u32(out, std::bit_cast<std::uint32_t>(v));
  }
  std::ofstream f(path, std::ios::binary);
  if (!f) throw std::runtime_error("cannot write colour dataset " + path);
  f.write(out.data(), static_cast<std::streamsize>(out.size()));
  if (!f) throw std::runtime_error("cannot write colour dataset " + path);
}

std::vector<ColourSample> read_colour_dataset(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) throw std::runtime_error("cannot open colour dataset " + path);
  std::string header;
  if (!std::getline(f, header) || header.size() > 128)
    throw std::runtime_error(path + ": not a shark colour dataset (no header line)");
  std::istringstream hs(header);
  std::string magic, version, count_s, extra;
  hs >> magic >> version >> count_s;
  if (magic != kDatasetMagic || hs.fail() || (hs >> extra))
    throw std::runtime_error(path + ": bad header '" + header + "', expected '" + kDatasetMagic +
                             " " + kDatasetVersion + " <count>'");
  if (version != kDatasetVersion)
    throw std::runtime_error(path + ": unsupported dataset version '" + version + "'");
  if (count_s.empty() ||
      !std::all_of(count_s.begin(), count_s.end(), [](char c) { return c >= '0' && c <= '9'; }) ||
      count_s.size() > 12)
    throw std::runtime_error(path + ": bad sample count '" + count_s + "'");
  const std::size_t count = std::stoull(count_s);

  const std::string body((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  if (body.size() != count * kRecordBytes)
    throw std::runtime_error(path + ": header says " + std::to_string(count) + " samples (" +
                             std::to_string(count * kRecordBytes) + " bytes) but the file has " +
                             std::to_string(body.size()) + " bytes of records");
  std::vector<ColourSample> out(count);
  const auto* p = reinterpret_cast<const unsigned char*>(body.data());
  for (std::size_t i = 0; i < count; ++i) {
    ColourSample& s = out[i];
    for (float& v : s.xy) {
      v = std::bit_cast<float>(get_u32(p));
      p += 4;
    }
    for (std::uint8_t& l : s.label) l = *p++;
    for (float& v : s.range_m) {
      v = std::bit_cast<float>(get_u32(p));
      p += 4;
    }
    for (int k = 0; k < kColourSlots; ++k) {
      if (s.label[k] > 2)
        throw std::runtime_error(path + ": sample " + std::to_string(i) + " slot " +
                                 std::to_string(k) + " has label " + std::to_string(s.label[k]) +
                                 " (must be 0, 1 or 2)");
      if (!std::isfinite(s.xy[2 * k]) || !std::isfinite(s.xy[2 * k + 1]) ||
          !std::isfinite(s.range_m[k]))
        throw std::runtime_error(path + ": sample " + std::to_string(i) + " slot " +
                                 std::to_string(k) + " has a non-finite value");
    }
  }
  return out;
}

ColourTrainResult train_colour_net(const std::vector<ColourSample>& samples,
                                   const ColourTrainConfig& cfg, const std::string& out_path,
                                   const std::function<void(int, double, double)>& progress) {
  if (cfg.train < 1 || cfg.validation < 1 || cfg.test < 1)
    throw std::runtime_error("colour training: train, validation and test counts must be >= 1");
  const std::size_t needed = static_cast<std::size_t>(cfg.train) +
                             static_cast<std::size_t>(cfg.validation) +
                             static_cast<std::size_t>(cfg.test);
  if (samples.size() < needed)
    throw std::runtime_error("colour training: " + std::to_string(samples.size()) +
                             " samples, but train + validation + test = " + std::to_string(needed));
  if (cfg.epochs < 1) throw std::runtime_error("colour training: epochs must be >= 1");
  if (cfg.batch < 1) throw std::runtime_error("colour training: batch must be >= 1");
  if (!(cfg.learning_rate > 0.0) || !std::isfinite(cfg.learning_rate))
    throw std::runtime_error("colour training: learning rate must be > 0");
  if (cfg.threads < 1) throw std::runtime_error("colour training: threads must be >= 1");
  if (out_path.empty()) throw std::runtime_error("colour training: no output path");

  torch::set_num_threads(cfg.threads);
  torch::manual_seed(cfg.seed);
  ColourModule net;
  torch::optim::Adam opt(net->parameters(), torch::optim::AdamOptions(cfg.learning_rate));
  Rng rng(cfg.seed);

  const auto n_train = static_cast<std::size_t>(cfg.train);
  const auto val_end = n_train + static_cast<std::size_t>(cfg.validation);
  torch::Tensor x_train, y_train;
  to_tensors(samples, 0, n_train, x_train, y_train);

  ColourTrainResult result;
  std::vector<std::int64_t> order(n_train);
  for (std::size_t i = 0; i < n_train; ++i) order[i] = static_cast<std::int64_t>(i);
  for (int epoch = 0; epoch < cfg.epochs; ++epoch) {
    // Fisher-Yates with the run's generator: the same seed, the same batches.
    for (std::size_t i = n_train - 1; i > 0; --i) {
      const auto j = static_cast<std::size_t>(rng.uniform_int(0, static_cast<std::int64_t>(i)));
      std::swap(order[i], order[j]);
    }
    const torch::Tensor perm =
        torch::from_blob(order.data(), {static_cast<std::int64_t>(n_train)}, torch::kInt64).clone();
    net->train();
    double loss_sum = 0.0;
    for (std::size_t b = 0; b < n_train; b += static_cast<std::size_t>(cfg.batch)) {
      const auto len =
          static_cast<std::int64_t>(std::min(static_cast<std::size_t>(cfg.batch), n_train - b));
      const torch::Tensor idx = perm.narrow(0, static_cast<std::int64_t>(b), len);
      const torch::Tensor xb = x_train.index_select(0, idx);
      const torch::Tensor yb = y_train.index_select(0, idx);
      opt.zero_grad();
      // Every slot counts, padding too: the paper labels (0, 0) slots as class 0.
      const torch::Tensor loss =
          torch::nn::functional::cross_entropy(net->forward(xb).reshape({-1, 3}), yb.reshape({-1}));
      loss.backward();
      opt.step();
      loss_sum += loss.item<double>() * static_cast<double>(len);
    }
    result.train_loss.push_back(loss_sum / static_cast<double>(n_train));
    result.validation_acc.push_back(evaluate(net, samples, n_train, val_end).all());
    if (progress) progress(epoch + 1, result.train_loss.back(), result.validation_acc.back());
  }
  const Accuracy test = evaluate(net, samples, val_end, needed);
  result.test_accuracy = test.all();
  result.test_accuracy_within_10m = test.within_10();

  try {
    torch::serialize::OutputArchive archive;
    net->save(archive);
    archive.write("shark_colour_net_version", torch::tensor(kModelVersion));
    archive.save_to(out_path);
  } catch (const c10::Error& e) {
    throw std::runtime_error("cannot write colour model " + out_path + ": " +
                             e.what_without_backtrace());
  }
  write_sidecar(out_path + ".json", cfg, result, samples.size());
  return result;
}

namespace {

void softmax_rows(const float* z, int n, std::vector<std::array<float, 3>>& out) {
  for (int k = 0; k < n; ++k) {
    const float* r = z + 3 * k;
    const float m = std::max({r[0], r[1], r[2]});
    const float e0 = std::exp(r[0] - m), e1 = std::exp(r[1] - m), e2 = std::exp(r[2] - m);
    const float sum = e0 + e1 + e2;
    out[static_cast<std::size_t>(k)] = {e0 / sum, e1 / sum, e2 / sum};
  }
}

}  // namespace

// The network's forward pass on its weights copied out of the module, with
// Eigen instead of libtorch: each convolution as one product of its weights
// (Cout x 3 Cin) with the input's three shifted copies (3 Cin x 15, zero
// padded), then the fully connected layer. For one sample at a time it
// skips libtorch's per-operator dispatch and Debian's reference sgemm
// (~0.4 ms a scan); the scores are libtorch's to float rounding (tested).
struct DirectColourNet {
  using Mat = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  struct Conv {
    Mat w;  // Cout x (3 Cin): column k * Cin + ci is tap k of input channel ci
    Eigen::VectorXf b;
  };
  Conv conv[4];
  Mat fc_w;  // 45 x 960, torch's flatten order (channel-major)
  Eigen::VectorXf fc_b;
  mutable Mat x, cols, y;  // activations (C x 15), the shifted copies, a layer's product

  explicit DirectColourNet(ColourModule& m) {
    torch::nn::Conv1d* c[4] = {&m->c1, &m->c2, &m->c3, &m->c4};
    for (int l = 0; l < 4; ++l) {
      const torch::Tensor w = (*c[l])->weight.detach().contiguous();  // [Cout, Cin, 3]
      const auto cout = w.size(0), cin = w.size(1), taps = w.size(2);
      const float* wp = w.data_ptr<float>();
      conv[l].w.resize(cout, taps * cin);
      for (std::int64_t o = 0; o < cout; ++o)
        for (std::int64_t i = 0; i < cin; ++i)
          for (std::int64_t k = 0; k < taps; ++k)
            conv[l].w(o, k * cin + i) = wp[(o * cin + i) * taps + k];
      const torch::Tensor b = (*c[l])->bias.detach().contiguous();
      conv[l].b = Eigen::Map<const Eigen::VectorXf>(b.data_ptr<float>(), b.numel());
    }
    const torch::Tensor fw = m->fc->weight.detach().contiguous();
    fc_w = Eigen::Map<const Mat>(fw.data_ptr<float>(), fw.size(0), fw.size(1));
    const torch::Tensor fb = m->fc->bias.detach().contiguous();
    fc_b = Eigen::Map<const Eigen::VectorXf>(fb.data_ptr<float>(), fb.numel());
  }

  // in: channel 0 the 15 x, channel 1 the 15 y [m]; scores: 15 x 3.
  void forward(const std::array<float, 2 * kColourSlots>& in, float* scores) const {
    constexpr int T = kColourSlots;
    x.resize(2, T);
    for (int c = 0; c < 2; ++c)
      for (int t = 0; t < T; ++t) x(c, t) = in[static_cast<std::size_t>(c * T + t)] * kInputScale;
    for (const Conv& l : conv) {
      const auto cin = x.rows();
      cols.setZero(3 * cin, T);
      // Tap k reads input position t + k - 1 (padding 1).
      for (int k = 0; k < 3; ++k)
        for (int t = 0; t < T; ++t) {
          const int src = t + k - 1;
          if (src >= 0 && src < T) cols.block(k * cin, t, cin, 1) = x.col(src);
        }
      y.noalias() = l.w * cols;
      y.colwise() += l.b;
      x = y.cwiseMax(0.0f);
    }
    // flatten(1) of [1, 64, 15]: channel-major, as x is row-major.
    const Eigen::Map<const Eigen::VectorXf> flat(x.data(), x.size());
    Eigen::Map<Eigen::VectorXf>(scores, fc_b.size()) = fc_w * flat + fc_b;
  }
};

struct ColourNet::Impl {
  ColourModule net;
  std::unique_ptr<DirectColourNet> direct;
};

ColourNet::ColourNet(const std::string& path) : impl_(std::make_unique<Impl>()) {
  if (!std::filesystem::is_regular_file(path))
    throw std::runtime_error("colour model " + path + " not found");
  try {
    torch::serialize::InputArchive archive;
    archive.load_from(path);
    torch::Tensor version;
    if (!archive.try_read("shark_colour_net_version", version) || version.numel() != 1 ||
        version.item<std::int64_t>() != kModelVersion)
      throw std::runtime_error("colour model " + path + ": not a shark colour CNN v" +
                               std::to_string(kModelVersion));
    impl_->net->load(archive);
  } catch (const c10::Error& e) {
    throw std::runtime_error("colour model " + path + " unreadable: " + e.what_without_backtrace());
  }
  impl_->net->eval();
  // One intra-op thread: fastest for this small net here, and the run stays
  // deterministic whatever the machine's core count.
  torch::set_num_threads(1);
  impl_->direct = std::make_unique<DirectColourNet>(impl_->net);
}

ColourNet::~ColourNet() = default;

std::vector<std::array<float, 3>> ColourNet::classify(
    const std::vector<std::array<float, 2>>& cones, Inference how) const {
  const int n = static_cast<int>(std::min<std::size_t>(cones.size(), kColourSlots));
  std::vector<std::array<float, 3>> out(static_cast<std::size_t>(n));
  if (n == 0) return out;
  // [1, 2, 15] in metres (the module scales); slots past the cones stay (0, 0).
  std::array<float, 2 * kColourSlots> in{};
  for (int k = 0; k < n; ++k) {
    in[k] = cones[k][0];
    in[kColourSlots + k] = cones[k][1];
  }
  if (how == Inference::Direct) {
    std::array<float, 3 * kColourSlots> scores{};
    impl_->direct->forward(in, scores.data());
    softmax_rows(scores.data(), n, out);
    return out;
  }
  const c10::InferenceMode inference;
  const torch::Tensor x = torch::from_blob(in.data(), {1, 2, kColourSlots}, torch::kFloat32);
  const torch::Tensor scores = impl_->net->forward(x).contiguous();
  softmax_rows(scores.data_ptr<float>(), n, out);
  return out;
}

}  // namespace shark::autonomy
