// shark train colour|detector: thin wrappers over autonomy::train_colour_net
// and autonomy::train_yolo_detector.
#include <unistd.h>

#include <cstdio>
#include <stdexcept>
#include <string>
#include <vector>

#include "autonomy/perception/lidar/colour_net.h"
#include "autonomy/perception/vision/yolo_detector.h"
#include "cli/args.h"
#include "cli/commands.h"

namespace shark::cli {

namespace {

const char* kUsage =
    "usage: shark train colour DATA --out MODEL [options]\n"
    "       shark train detector DATA --out MODEL [options]   (see train detector --help)\n"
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

// The options both trainings take (their configs share the field names);
// false when `a` is none of them.
template <class Config>
bool common_train_option(ArgWalker& a, Config& cfg, std::string& out) {
  const std::string& s = a.arg();
  if (s == "--out")
    out = a.value();
  else if (s == "--epochs")
    cfg.epochs = positive_int(s, a.value());
  else if (s == "--batch")
    cfg.batch = positive_int(s, a.value());
  else if (s == "--threads")
    cfg.threads = positive_int(s, a.value());
  else if (s == "--lr")
    cfg.learning_rate = positive_double(s, a.value());
  else if (s == "--seed")
    cfg.seed = to_seed(s, a.value());
  else
    return false;
  return true;
}

int train_colour(int argc, char** argv) {
  std::string data, out;
  autonomy::ColourTrainConfig cfg;
  for (ArgWalker a(argc, argv, "train colour"); a.next();) {
    const std::string& s = a.arg();
    if (a.is_help()) {
      std::printf("%s", kUsage);
      return 0;
    }
    if (!a.is_option()) {
      if (!data.empty())
        throw std::runtime_error("train colour: one DATA file expected, got '" + data + "' and '" +
                                 s + "'");
      data = s;
    } else if (common_train_option(a, cfg, out)) {  // --out --epochs --batch --threads --lr --seed
    } else if (s == "--train") {
      cfg.train = positive_int(s, a.value());
    } else if (s == "--validation") {
      cfg.validation = positive_int(s, a.value());
    } else if (s == "--test") {
      cfg.test = positive_int(s, a.value());
    } else {
      a.unknown();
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

const char* kDetectorUsage =
    "usage: shark train detector DATA --out MODEL [options]\n"
    "Trains the YOLO-style camera cone detector on a 'shark dataset camera' folder\n"
    "(DATA/train.txt, DATA/val.txt, DATA/labels/*.txt); validation mAP@0.5 on val.txt.\n"
    "  --out MODEL        model file to write (required); MODEL.json gets the config and figures\n"
    "  --epochs E         epochs (default 30)\n"
    "  --batch B          batch size (default 16)\n"
    "  --lr L             Adam peak learning rate (default 0.002; warm-up, cosine decay)\n"
    "  --seed S           seed of the initial weights, shuffling and flips (default 1)\n"
    "  --input WxH        network input size, multiples of 16 (default 320x240)\n"
    "  --channels C       base channel count of the backbone (default 16)\n"
    "  --max-images N     use only the first N training images (default all)\n"
    "  --val-images N     validation images for the mAP (default 300)\n"
    "  --val-every K      validation mAP every K epochs (default 5, and after the last)\n"
    "  --flip 0|1         random horizontal flips (default 1)\n"
    "  --crop WxH         train on a random WxH crop of each image (multiples of 16, within\n"
    "                     --input; default off): with --input 640x480 the network runs at\n"
    "                     the frame's full resolution for the training cost of a WxH input\n"
    "  --crop-top F       crops start at row F x input height or lower (default 0.2)\n"
    "  --zoom-crops P     with probability P a crop is a region half its size around the\n"
    "                     horizon (rows 0.3-0.667 of the input), upsampled 2x as the\n"
    "                     detector's zoomed far band is (default 0: none)\n"
    "  --threads T        libtorch threads (default 1)\n"
    "  --slots R          a target slot two truths' assignments meet in trains on both\n"
    "                     (shared, the default), on the smaller box (smallest), or on\n"
    "                     both unless one has no slot of its own, which then takes its\n"
    "                     best one (own)\n"
    "  --init MODEL       fine-tune: start from MODEL's weights and anchors (its input size\n"
    "                     and channels must match --input and --channels)\n"
    "  --extra DIR        also train on DIR/train.txt (another dataset folder; repeatable)\n"
    "Prints the loss parts and time per epoch and the validation mAP@0.5.\n";

// "WxH" of a size option (--input, --crop): two positive integers.
void size_option(const std::string& opt, const std::string& v, int& w, int& h) {
  const auto x = v.find('x');
  if (x == std::string::npos)
    throw std::runtime_error(opt + " must be WxH (e.g. 320x240), got " + v);
  w = positive_int(opt, v.substr(0, x));
  h = positive_int(opt, v.substr(x + 1));
}

int train_detector(int argc, char** argv, const std::string& command) {
  std::string data, out;
  autonomy::YoloTrainConfig cfg;
  cfg.command = command;
  for (ArgWalker a(argc, argv, "train detector"); a.next();) {
    const std::string& s = a.arg();
    if (a.is_help()) {
      std::printf("%s", kDetectorUsage);
      return 0;
    }
    if (!a.is_option()) {
      if (!data.empty())
        throw std::runtime_error("train detector: one DATA folder expected, got '" + data +
                                 "' and '" + s + "'");
      data = s;
    } else if (common_train_option(a, cfg, out)) {  // --out --epochs --batch --threads --lr --seed
    } else if (s == "--channels") {
      cfg.base_channels = positive_int(s, a.value());
    } else if (s == "--max-images") {
      cfg.max_images = positive_int(s, a.value());
    } else if (s == "--val-images") {
      const std::string v = a.value();
      const long long d = to_int(s, v);
      if (d < 0 || d > 1'000'000'000) throw std::runtime_error(s + " must be >= 0, got " + v);
      cfg.max_val_images = static_cast<int>(d);
    } else if (s == "--val-every") {
      cfg.val_every = positive_int(s, a.value());
    } else if (s == "--flip") {
      const std::string v = a.value();
      if (v != "0" && v != "1") throw std::runtime_error("--flip takes 0 or 1, got " + v);
      cfg.flip = v == "1";
    } else if (s == "--init") {
      cfg.init_model = a.value();
    } else if (s == "--extra") {
      cfg.extra_train_dirs.push_back(a.value());
    } else if (s == "--crop") {
      size_option(s, a.value(), cfg.crop_w, cfg.crop_h);
    } else if (s == "--crop-top") {
      const std::string v = a.value();
      const double f = to_double(s, v);
      if (!(f >= 0.0 && f <= 1.0))
        throw std::runtime_error("--crop-top must be in [0, 1], got " + v);
      cfg.crop_top_fraction = f;
    } else if (s == "--zoom-crops") {
      const std::string v = a.value();
      const double f = to_double(s, v);
      if (!(f >= 0.0 && f <= 1.0))
        throw std::runtime_error("--zoom-crops must be in [0, 1], got " + v);
      cfg.crop_zoom_probability = f;
    } else if (s == "--input") {
      size_option(s, a.value(), cfg.input_w, cfg.input_h);
    } else if (s == "--slots") {
      const std::string v = a.value();
      if (v == "shared")
        cfg.target_slots = autonomy::YoloTargetSlots::Shared;
      else if (v == "smallest")
        cfg.target_slots = autonomy::YoloTargetSlots::SmallestBox;
      else if (v == "own")
        cfg.target_slots = autonomy::YoloTargetSlots::OwnSlotEach;
      else
        throw std::runtime_error("--slots must be shared, smallest or own, got " + v);
    } else {
      a.unknown();
    }
  }
  if (data.empty()) throw std::runtime_error("train detector: DATA folder missing (see --help)");
  if (out.empty()) throw std::runtime_error("train detector: --out MODEL missing (see --help)");
  std::printf("training the cone detector on %s: %d epochs, batch %d, lr %g, seed %llu\n",
              data.c_str(), cfg.epochs, cfg.batch, cfg.learning_rate,
              static_cast<unsigned long long>(cfg.seed));
  std::fflush(stdout);
  const auto log = [](const std::string& s) {
    std::printf("%s\n", s.c_str());
    std::fflush(stdout);
  };
  const auto progress = [&](const autonomy::YoloEpochStats& e) {
    std::printf("epoch %3d/%d  loss %.5f (box %.5f obj %.5f cls %.5f)  %.1f s", e.epoch, cfg.epochs,
                e.total, e.box, e.obj, e.cls, e.seconds);
    if (e.val_map >= 0.0) std::printf("  val mAP@0.5 %.4f", e.val_map);
    std::printf("\n");
    std::fflush(stdout);
  };
  const autonomy::YoloTrainResult r = autonomy::train_yolo_detector(data, cfg, out, progress, log);
  std::printf("final validation mAP@0.5 %.4f (AP per class:", r.final_val_map);
  for (double ap : r.final_val_ap) std::printf(" %.4f", ap);
  std::printf("); %.1f s in all\nwrote %s and %s.json\n", r.wall_s, out.c_str(), out.c_str());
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
  if (what == "detector") {
    std::string command = "shark train";
    for (int i = 0; i < argc; ++i) command += std::string(" ") + argv[i];
    return train_detector(argc - 1, argv + 1, command);
  }
  std::fprintf(stderr, "shark train: unknown model '%s' (colour or detector)\n%s", what.c_str(),
               kUsage);
  return 2;
}

}  // namespace shark::cli
