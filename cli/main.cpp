// shark: the command line. Thin: parses the verb and hands over.
#include <cstdio>
#include <cstring>
#include <exception>
#include <string>

#include "cli/commands.h"

namespace {

void usage(std::FILE* out) {
  std::fprintf(
      out,
      "usage: shark <verb> [args]\n"
      "\n"
      "verbs:\n"
      "  run SCENARIO [--out DIR] [--set k=v]... [--seed N]   run a scenario, write a report\n"
      "  compare RUN_DIR...                                   overlay runs, print a table\n"
      "  track generate|check|render|convert ...              track tools\n"
      "  dataset colour --tracks N --out DIR                  CNN training data from generated "
      "tracks\n"
      "  train colour DATA --out MODEL                        train the colour CNN\n"
      "  train detector DATA --out MODEL                      train the camera cone detector\n"
      "  eval colour|lidar ...                                accuracy, recall and precision vs "
      "range\n"
      "  eval detector MODEL --tracks N                       detector mAP@0.5, recall vs range\n"
      "  eval fig15 [SCENARIO] --tracks N                     colour vs range: CNN, camera, map "
      "(Fig. 15)\n"
      "  render SCENARIO --at T --out FILE.png [--labels]     one camera frame of a scenario\n"
      "  dataset camera --tracks N --frames-per-track K --out DIR   labelled camera frames\n"
      "  calibrate camera|eval [SCENARIO] ...                 camera ground homography (eq. "
      "10-11)\n"
      "  batch SCENARIO --tracks SET [--seeds L] [--jobs N]   run a scenario over a track set\n"
      "  tune TUNING.yaml [--jobs N] [--resume]               tune scenario fields (MPC weights)\n"
      "  merge SHARD_DIR... --out DIR                         merge batch/tune shards\n"
      "\n"
      "'shark <verb> --help' tells more.\n");
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    usage(stderr);
    return 2;
  }
  const std::string verb = argv[1];
  try {
    if (verb == "run") return shark::cli::cmd_run(argc - 2, argv + 2);
    if (verb == "compare") return shark::cli::cmd_compare(argc - 2, argv + 2);
    if (verb == "track") return shark::cli::cmd_track(argc - 2, argv + 2);
    if (verb == "dataset") return shark::cli::cmd_dataset(argc - 2, argv + 2);
    if (verb == "train") return shark::cli::cmd_train(argc - 2, argv + 2);
    if (verb == "eval") return shark::cli::cmd_eval(argc - 2, argv + 2);
    if (verb == "batch") return shark::cli::cmd_batch(argc - 2, argv + 2);
    if (verb == "tune") return shark::cli::cmd_tune(argc - 2, argv + 2);
    if (verb == "merge") return shark::cli::cmd_merge(argc - 2, argv + 2);
    if (verb == "render") return shark::cli::cmd_render_scenario(argc - 2, argv + 2);
    if (verb == "calibrate") return shark::cli::cmd_calibrate(argc - 2, argv + 2);
    if (verb == "--help" || verb == "-h" || verb == "help") {
      usage(stdout);
      return 0;
    }
    std::fprintf(stderr, "shark: unknown verb '%s'\n", verb.c_str());
    usage(stderr);
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "shark %s: error: %s\n", verb.c_str(), e.what());
    return 2;
  }
}
