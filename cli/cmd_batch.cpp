// shark batch SCENARIO --tracks SET [--seeds LIST] [--jobs N] [--out DIR] [--set k=v]...
//                      [--shard i/n] [--timeout S] [--no-plots]
// shark merge DIR... --out DIR
#include <signal.h>
#include <unistd.h>

#include <atomic>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <thread>
#include <vector>

#include "cli/args.h"
#include "cli/commands.h"
#include "scenarios/batch/batch.h"
#include "scenarios/batch/tuning.h"

namespace shark::cli {

namespace {

std::atomic<bool> g_stop{false};
extern "C" void on_sigint(int) { g_stop.store(true); }

void batch_usage(std::FILE* out) {
  std::fprintf(
      out,
      "usage: shark batch SCENARIO... --tracks SET [--seeds LIST] [--jobs N] [--out DIR]\n"
      "                   [--set KEY=VALUE]... [--shard I/N] [--timeout S] [--no-plots]\n"
      "\n"
      "Runs each scenario on every track of SET (x every seed), each run in its own\n"
      "process, and writes DIR/runs.csv, summary.txt, summary.json, summary.png and\n"
      "each run's folder under DIR/runs/.\n"
      "\n"
      "  --tracks SET   comma-separated: stock (every stock circuit), stock:NAME,\n"
      "                 gen:A-B (generated seeds A..B), file:PATH\n"
      "  --seeds LIST   run seeds, e.g. 1-5,9 (default: the scenario's seed)\n"
      "  --jobs N       runs at once (default: all cores)\n"
      "  --out DIR      default runs/batch-<scenario name>\n"
      "  --set K=V      override a scenario field for every run (repeatable)\n"
      "  --shard I/N    run only units I, I+N, ... (1-based); merge shards with shark merge\n"
      "  --timeout S    wall seconds per run before it is killed (default 600)\n"
      "\n"
      "exit code: 0 every run passed, 1 some run did not pass, 2 bad input, 130 interrupted\n");
}

void merge_usage(std::FILE* out) {
  std::fprintf(out,
               "usage: shark merge SHARD_DIR... --out DIR\n"
               "\n"
               "Merges the folders of `shark batch --shard i/n` (or `shark tune --shard i/n`)\n"
               "runs into DIR; every shard must be given once. A merged tuning is finished\n"
               "with `shark tune TUNING.yaml --resume --out DIR`.\n");
}

}  // namespace

int default_jobs() {
  const unsigned n = std::thread::hardware_concurrency();
  return n == 0 ? 1 : static_cast<int>(n);
}

const std::atomic<bool>* install_sigint() {
  g_stop.store(false);
  struct sigaction sa {};
  sa.sa_handler = on_sigint;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
  return &g_stop;
}

int cmd_batch(int argc, char** argv) {
  scenarios::batch::BatchSpec spec;
  std::string out_dir;
  bool have_tracks = false, plots = true;
  int jobs = default_jobs();
  double timeout = 600.0;
  for (ArgWalker w(argc, argv, "batch"); w.next();) {
    const std::string& a = w.arg();
    if (w.is_help()) {
      batch_usage(stdout);
      return 0;
    } else if (a == "--tracks") {
      spec.tracks = w.value();
      have_tracks = true;
    } else if (a == "--seeds") {
      spec.seeds = w.value();
    } else if (a == "--jobs") {
      jobs = job_count(a, w.value());
    } else if (a == "--out") {
      out_dir = w.value();
    } else if (a == "--set") {
      spec.sets.push_back(w.value());
    } else if (a == "--shard") {
      spec.shard = scenarios::batch::parse_shard(w.value());
    } else if (a == "--timeout") {
      timeout = to_double(a, w.value());
      if (timeout <= 0.0) throw std::runtime_error("--timeout: must be positive");
    } else if (a == "--no-plots") {
      plots = false;
    } else if (!a.empty() && a[0] == '-') {
      std::fprintf(stderr, "shark batch: unknown option '%s'\n", a.c_str());
      batch_usage(stderr);
      return 2;
    } else {
      spec.scenarios.push_back(a);
    }
  }
  if (spec.scenarios.empty() || !have_tracks) {
    batch_usage(stderr);
    return 2;
  }
  for (const auto& p : spec.scenarios)
    if (!std::filesystem::is_regular_file(p))
      throw std::runtime_error(p + ": no such scenario file");
  if (out_dir.empty())
    out_dir = "runs/batch-" + std::filesystem::path(spec.scenarios.front()).stem().string() +
              (spec.shard.count > 1 ? "-shard" + std::to_string(spec.shard.index) : "");
  // Check every unit's overrides before starting any process.
  const auto units = scenarios::batch::batch_units(spec, out_dir);
  std::size_t mine = 0;
  for (std::size_t i = 0; i < units.size(); ++i) mine += spec.shard.contains(i);
  std::printf("batch: %zu runs (%zu in this shard) with %d jobs -> %s\n", units.size(), mine, jobs,
              out_dir.c_str());
  std::fflush(stdout);
  scenarios::batch::PoolOptions pool;
  pool.jobs = jobs;
  pool.timeout_s = timeout;
  pool.stop = install_sigint();
  pool.in_process = run_in_forked_child;
  scenarios::batch::BatchProgress progress;
  progress.unit = [](std::size_t done, std::size_t total, const scenarios::batch::RunRecord& r,
                     double wall) {
    std::fprintf(
        stderr,
        "  [%zu/%zu] %s seed %llu: %s, %d/%d laps, total %.3f s, DOO %d, OC %d (%.1f s wall)%s%s\n",
        done, total, r.track.c_str(), static_cast<unsigned long long>(r.seed), r.result.c_str(),
        r.laps_done, r.laps_required, r.total_time_s, r.doo, r.oc, wall,
        r.result == "pass" ? "" : ": ", r.result == "pass" ? "" : r.reason.c_str());
  };
  const auto out = scenarios::batch::run_batch(spec, out_dir, pool, progress);
  std::fputs(scenarios::batch::summary_text("batch " + scenarios::batch::batch_fingerprint(spec),
                                            out.records)
                 .c_str(),
             stdout);
  std::printf("throughput: %zu runs in %.1f s wall with %d jobs = %.1f runs/min\n",
              out.records.size(), out.wall_s, jobs,
              out.wall_s > 0 ? 60.0 * static_cast<double>(out.records.size()) / out.wall_s : 0.0);
  if (plots && !out.records.empty()) scenarios::batch::make_batch_plots(out_dir);
  std::printf("output: %s (runs.csv, summary.txt, summary.json%s)\n", out_dir.c_str(),
              plots ? ", summary.png" : "");
  if (!out.complete) {
    std::fprintf(stderr, "shark batch: interrupted after %zu of %zu runs\n", out.records.size(),
                 mine);
    return 130;
  }
  for (const auto& r : out.records)
    if (r.result != "pass") return 1;
  return 0;
}

int run_in_forked_child(std::vector<std::string>& args) {
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  return cmd_run(static_cast<int>(args.size()), argv.data());
}

int cmd_merge(int argc, char** argv) {
  std::vector<std::string> dirs;
  std::string out_dir;
  for (int i = 0; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--help" || a == "-h") {
      merge_usage(stdout);
      return 0;
    } else if (a == "--out") {
      if (i + 1 >= argc) throw std::runtime_error("--out needs a value");
      out_dir = argv[++i];
    } else if (!a.empty() && a[0] == '-') {
      std::fprintf(stderr, "shark merge: unknown option '%s'\n", a.c_str());
      merge_usage(stderr);
      return 2;
    } else {
      dirs.push_back(a);
    }
  }
  if (dirs.empty() || out_dir.empty()) {
    merge_usage(stderr);
    return 2;
  }
  if (std::filesystem::exists(dirs.front() + "/tune.json")) {
    scenarios::batch::merge_tunings(dirs, out_dir);
    std::printf(
        "merged %zu tuning shards into %s; finish with: shark tune TUNING.yaml --resume --out %s\n",
        dirs.size(), out_dir.c_str(), out_dir.c_str());
    return 0;
  }
  const auto rs = scenarios::batch::merge_batches(dirs, out_dir);
  std::ifstream in(out_dir + "/summary.txt");
  std::printf("%s", std::string(std::istreambuf_iterator<char>(in), {}).c_str());
  scenarios::batch::make_batch_plots(out_dir);
  std::printf("output: %s (runs.csv, summary.txt, summary.json, summary.png)\n", out_dir.c_str());
  for (const auto& r : rs)
    if (r.result != "pass") return 1;
  return 0;
}

}  // namespace shark::cli
