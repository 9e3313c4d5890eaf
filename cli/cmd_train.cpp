// shark train colour: a thin wrapper over autonomy::train_colour_net.
#include <unistd.h>

#include <cstdio>
#include <stdexcept>
#include <string>
#include <vector>

#include "autonomy/perception/lidar/colour_net.h"
#include "cli/args.h"
#include "cli/commands.h"

namespace shark::cli {

namespace {

const char* kUsage =
    "usage: shark train colour DATA --out MODEL [options]\n"
    "Trains the colour CNN (paper Fig. 5) on a 'shark dataset colour' file. The samples\n"
    "are split in file order: the first N train, the next N validation, the next N test.\n"
    "  --out MODEL        model file to write (required); MODEL.json gets the config and figures\n"
    "  --train N          training samples (default 6000)\n"
    "  --validation N     validation samples (default 2000)\n"
    "  --test N           test samples (default 2000)\n"
    "  --epochs E         epochs (default 200)\n"
    "  --batch B          batch size (default 16)\n"
    "  --lr L             Adam learning rate (default 0.001)\n"
    "  --seed S           seed of the initial weights and the shuffling (default 1)\n"
    "  --threads T        libtorch threads (default 1)\n"
    "Prints the mean train loss and validation accuracy per epoch (every 10th epoch when\n"
    "stdout is not a terminal), then the test accuracy over cones and within 10 m.\n";

int positive_int(const std::string& opt, const std::string& v) {
  const long long d = to_int(opt, v);
  if (d < 1 || d > 1'000'000'000) throw std::runtime_error(opt + " must be >= 1, got " + v);
  return static_cast<int>(d);
}

int train_colour(int argc, char** argv) {
  std::string data, out;
  autonomy::ColourTrainConfig cfg;
  for (int i = 0; i < argc; ++i) {
    const std::string s = argv[i];
    if (s == "--help" || s == "-h") {
      std::printf("%s", kUsage);
      return 0;
    }
    if (s.rfind("--", 0) == 0) {
      if (i + 1 >= argc) throw std::runtime_error("option " + s + " needs a value");
      const std::string v = argv[++i];
      if (s == "--out") {
        out = v;
      } else if (s == "--train") {
        cfg.train = positive_int(s, v);
      } else if (s == "--validation") {
        cfg.validation = positive_int(s, v);
      } else if (s == "--test") {
        cfg.test = positive_int(s, v);
      } else if (s == "--epochs") {
        cfg.epochs = positive_int(s, v);
      } else if (s == "--batch") {
        cfg.batch = positive_int(s, v);
      } else if (s == "--threads") {
        cfg.threads = positive_int(s, v);
      } else if (s == "--lr") {
        cfg.learning_rate = to_double(s, v);
        if (!(cfg.learning_rate > 0.0)) throw std::runtime_error("--lr must be > 0, got " + v);
      } else if (s == "--seed") {
        const long long seed = to_int(s, v);
        if (seed < 0) throw std::runtime_error("--seed must be >= 0, got " + v);
        cfg.seed = static_cast<std::uint64_t>(seed);
      } else {
        throw std::runtime_error("train colour: unknown option " + s +
                                 " (see shark train colour --help)");
      }
    } else if (data.empty()) {
      data = s;
    } else {
      throw std::runtime_error("train colour: one DATA file expected, got '" + data + "' and '" +
                               s + "'");
    }
  }
  if (data.empty()) throw std::runtime_error("train colour: DATA file missing (see --help)");
  if (out.empty()) throw std::runtime_error("train colour: --out MODEL missing (see --help)");

  const std::vector<autonomy::ColourSample> samples = autonomy::read_colour_dataset(data);
  std::printf("%zu samples from %s: train %d, validation %d, test %d; %d epochs, batch %d, lr %g\n",
              samples.size(), data.c_str(), cfg.train, cfg.validation, cfg.test, cfg.epochs,
              cfg.batch, cfg.learning_rate);
  std::fflush(stdout);
  const bool tty = isatty(STDOUT_FILENO) != 0;
  const auto progress = [&](int epoch, double loss, double val_acc) {
    if (tty || epoch % 10 == 0 || epoch == 1 || epoch == cfg.epochs) {
      std::printf("epoch %4d/%d  train loss %.5f  validation accuracy %.4f %%\n", epoch, cfg.epochs,
                  loss, 100.0 * val_acc);
      std::fflush(stdout);
    }
  };
  const autonomy::ColourTrainResult r = autonomy::train_colour_net(samples, cfg, out, progress);
  std::printf("test accuracy %.4f %% (within 10 m: %.4f %%)\nwrote %s and %s.json\n",
              100.0 * r.test_accuracy, 100.0 * r.test_accuracy_within_10m, out.c_str(),
              out.c_str());
  return 0;
}

}  // namespace

int cmd_train(int argc, char** argv) {
  if (argc < 1) {
    std::fprintf(stderr, "%s", kUsage);
    return 2;
  }
  const std::string what = argv[0];
  if (what == "--help" || what == "-h") {
    std::printf("%s", kUsage);
    return 0;
  }
  if (what == "colour" || what == "color") return train_colour(argc - 1, argv + 1);
  std::fprintf(stderr, "shark train: unknown model '%s' (only 'colour')\n%s", what.c_str(), kUsage);
  return 2;
}

}  // namespace shark::cli
