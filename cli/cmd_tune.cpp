// shark tune TUNING.yaml [--out DIR] [--jobs N] [--resume] [--shard i/n] [--no-plots]
#include <atomic>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>

#include "cli/args.h"
#include "cli/commands.h"
#include "scenarios/batch/tuning.h"

namespace shark::cli {

namespace {

void tune_usage(std::FILE* out) {
  std::fprintf(
      out,
      "usage: shark tune TUNING.yaml [--out DIR] [--jobs N] [--resume] [--shard I/N] [--no-plots]\n"
      "\n"
      "Tunes scenario fields (e.g. MPC weights) over a track set with an NLopt optimiser\n"
      "(bobyqa, cobyla, neldermead, sbplx, crs2, isres) or a random/grid search; every\n"
      "candidate is scored on every track x seed, runs in parallel worker processes.\n"
      "The tuning file format is in docs/batch.md (example: tuning/mpc_weights.yaml).\n"
      "\n"
      "  --out DIR     default runs/tune-<name>\n"
      "  --jobs N      runs at once (default: all cores)\n"
      "  --resume      go on from DIR/evaluations.csv (after Ctrl-C, or a merge)\n"
      "  --shard I/N   random/grid search only: evaluate candidates I, I+N, ...;\n"
      "                merge with shark merge, then --resume to finish\n"
      "\n"
      "Writes DIR/evaluations.csv, runs.csv, best.yaml (for shark run --params),\n"
      "summary.txt, summary.json, holdout_runs.csv, convergence.png, parameters.png.\n"
      "exit code: 0 done, 2 bad input, 130 interrupted (resume with --resume)\n");
}

}  // namespace

int cmd_tune(int argc, char** argv) {
  std::string path;
  scenarios::batch::TuneOptions opt;
  opt.jobs = default_jobs();
  for (ArgWalker w(argc, argv, "tune"); w.next();) {
    const std::string& a = w.arg();
    if (w.is_help()) {
      tune_usage(stdout);
      return 0;
    } else if (a == "--out") {
      opt.out_dir = w.value();
    } else if (a == "--jobs") {
      opt.jobs = job_count(a, w.value());
    } else if (a == "--resume") {
      opt.resume = true;
    } else if (a == "--shard") {
      opt.shard = scenarios::batch::parse_shard(w.value());
    } else if (a == "--no-plots") {
      opt.plots = false;
    } else if (!a.empty() && a[0] == '-') {
      std::fprintf(stderr, "shark tune: unknown option '%s'\n", a.c_str());
      tune_usage(stderr);
      return 2;
    } else if (path.empty()) {
      path = a;
    } else {
      std::fprintf(stderr, "shark tune: more than one tuning file given ('%s')\n", a.c_str());
      return 2;
    }
  }
  if (path.empty()) {
    tune_usage(stderr);
    return 2;
  }
  const auto spec = scenarios::batch::load_tuning(path);
  if (opt.out_dir.empty())
    opt.out_dir = "runs/tune-" + spec.name +
                  (opt.shard.count > 1 ? "-shard" + std::to_string(opt.shard.index) : "");
  std::printf("tune %s: %zu parameters, %s, budget %d evaluations, tracks %s%s, %d jobs -> %s\n",
              spec.name.c_str(), spec.parameters.size(),
              scenarios::batch::to_string(spec.optimizer), spec.max_evaluations,
              spec.tracks.c_str(),
              spec.holdout.empty() ? "" : (", held out " + spec.holdout).c_str(), opt.jobs,
              opt.out_dir.c_str());
  std::fflush(stdout);
  opt.stop = install_sigint();
  opt.in_process = run_in_forked_child;
  scenarios::batch::TuneProgress progress;
  progress.note = [](const std::string& s) { std::fprintf(stderr, "  %s\n", s.c_str()); };
  progress.evaluation = [&spec](const scenarios::batch::Evaluation& e, double best, double wall) {
    std::string params;
    for (std::size_t i = 0; i < e.values.size(); ++i) {
      const std::string& key = spec.parameters[i].key;
      if (i) params += ' ';
      params.append(key, key.rfind('.') + 1);
      params += '=';
      params += scenarios::batch::format_value(spec.parameters[i], e.values[i]);
    }
    std::fprintf(stderr, "  eval %3d: %s -> %.4f (%d/%d pass)  best %.4f  [%.0f s]\n", e.index,
                 params.c_str(), e.objective, e.passed, e.runs, best, wall);
  };
  const auto o = scenarios::batch::run_tuning(spec, opt, progress);
  std::ifstream in(opt.out_dir + "/summary.txt");
  std::printf("%s", std::string(std::istreambuf_iterator<char>(in), {}).c_str());
  std::printf("wall %.1f s; output: %s (best.yaml: shark run %s --params %s/best.yaml)\n", o.wall_s,
              opt.out_dir.c_str(), spec.scenario_paths.front().c_str(), opt.out_dir.c_str());
  if (!o.complete) {
    std::fprintf(stderr, "shark tune: interrupted; %zu evaluations saved, go on with --resume\n",
                 o.evaluations.size());
    return 130;
  }
  return 0;
}

}  // namespace shark::cli
