// shark compare RUN_DIR... [--out DIR]
#include <cstdio>
#include <exception>
#include <string>
#include <vector>

#include "cli/commands.h"
#include "scenarios/compare.h"
#include "scenarios/runner/report.h"

namespace shark::cli {

namespace {

void compare_usage(std::FILE* out) {
  std::fprintf(out,
               "usage: shark compare RUN_DIR... [--out DIR] [--no-plots]\n"
               "\n"
               "Reads report.json and telemetry.csv of each run folder (from 'shark run'),\n"
               "prints a Table II-style table (one column per run) and writes overlay plots\n"
               "of speed, steering, lateral acceleration, lateral error and sideslip over\n"
               "distance and the trajectories into DIR (default runs/compare).\n"
               "\n"
               "exit code: 0 ok, 2 bad input or error\n");
}

}  // namespace

int cmd_compare(int argc, char** argv) {
  std::vector<std::string> dirs;
  std::string out_dir = "runs/compare";
  bool plots = true;
  for (int i = 0; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--help" || a == "-h") {
      compare_usage(stdout);
      return 0;
    } else if (a == "--out") {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "shark compare: --out needs a value\n");
        return 2;
      }
      out_dir = argv[++i];
    } else if (a == "--no-plots") {
      plots = false;
    } else if (!a.empty() && a[0] == '-') {
      std::fprintf(stderr, "shark compare: unknown option '%s'\n", a.c_str());
      compare_usage(stderr);
      return 2;
    } else {
      dirs.push_back(a);
    }
  }
  if (dirs.empty()) {
    compare_usage(stderr);
    return 2;
  }
  std::vector<scenarios::RunSummary> runs;
  try {
    for (const auto& d : dirs) runs.push_back(scenarios::read_report(d));
  } catch (const std::exception& e) {
    std::fprintf(stderr, "shark compare: %s\n", e.what());
    return 2;
  }
  std::fputs(scenarios::comparison_table(runs).c_str(), stdout);
  if (plots) {
    if (scenarios::make_compare_plots(dirs, out_dir)) std::printf("plots: %s\n", out_dir.c_str());
  }
  return 0;
}

}  // namespace shark::cli
