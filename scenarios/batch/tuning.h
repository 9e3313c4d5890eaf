// Offline tuning of scenario fields (MPC weights, the horizon, speed
// settings…) over a track set (issue 8, `shark tune`).
//
// A candidate is one value per tuned parameter; it is scored by running the
// scenario on every track × seed of the tuning set (batch.h work units, in
// parallel worker processes) and taking the mean run objective
// (batch::ObjectiveConfig). The optimiser is NLopt's (BOBYQA, COBYLA,
// Nelder–Mead, Sbplx, CRS2, ISRES) on the parameters mapped to [0, 1]
// (linearly or logarithmically), or a random or grid search. Each distinct
// candidate is evaluated once (runs are deterministic) and recorded in
// evaluations.csv as it completes; --resume replays the optimiser against
// that file, so the same seed and evaluation budget give the same result
// whether or not the tuning was interrupted. Afterwards the start and the best
// candidates are run on a held-out track set the optimiser never saw.
//
// Tuning file (YAML, read strictly; paths relative to the file):
//   name: mpc_weights
//   scenario: ../scenarios/mpc_test_field.yaml      # or a list: every run on each
//   set: {autonomy.speed.max_speed_mps: 14}      # fixed overrides (optional)
//   tracks: stock:test_field,gen:1-3             # the tuning set
//   holdout: gen:1001-1003                       # optional, never seen by the optimiser
//   seeds: "1"                                   # optional; default: the scenario's seed
//   parameters:
//     autonomy.mpc.problem.weight_lateral_error: {min: 1, max: 1000, scale: log}
//     autonomy.mpc.problem.horizon_steps: {min: 15, max: 40, integer: true, start: 30}
//   objective: {time_weight: 1, doo_s: 0, oc_s: 0, dnf_lap_s: 100, failed_s: 1000,
//               lateral_rms_s_per_m: 0}
//   budget: {evaluations: 30, wall_time_s: 0}
//   optimizer: bobyqa      # bobyqa|cobyla|neldermead|sbplx|crs2|isres|random|grid
//   grid_points: 3         # grid: points per parameter
//   initial_step: 0.2      # NLopt local methods: first step, fraction of each range
//   seed: 1                # random, crs2, isres
//   run_timeout_s: 600     # wall seconds per run before it is killed (recorded as timeout)
//   keep_runs: false       # keep the run folders of passing runs too
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "scenarios/batch/batch.h"

namespace shark::scenarios::batch {

struct TuneParameter {
  std::string key;  // a scenario field, dotted
  double min = 0.0;
  double max = 1.0;
  bool log_scale = false;
  bool integer = false;
  std::optional<double> start;  // default: the scenario's value
};

enum class Optimizer { Bobyqa, Cobyla, NelderMead, Sbplx, Crs2, Isres, Random, Grid };
const char* to_string(Optimizer o);

struct TuningSpec {
  std::string source_file;
  std::string name = "tuning";
  std::vector<std::string> scenario_paths;  // absolute; `scenario:` one file or a list
  std::vector<std::string> sets;            // fixed overrides, "key=value"
  std::string tracks;                       // track set, paths resolved against the tuning file
  std::string holdout;                      // "" = none
  std::string seeds;                        // "" = the scenario's seed
  std::vector<TuneParameter> parameters;
  ObjectiveConfig objective;
  int max_evaluations = 30;  // distinct candidates evaluated
  double max_wall_s = 0.0;   // 0 = no wall-time budget (a wall budget is not deterministic)
  Optimizer optimizer = Optimizer::Bobyqa;
  int grid_points = 3;
  double initial_step = 0.2;
  std::uint64_t seed = 1;
  double run_timeout_s = 600.0;
  bool keep_runs = false;
};

// Strict loader: unknown keys, wrong types, bad ranges, unknown scenario
// fields (each parameter's min and max are tried on the scenario) are errors
// naming the file, line and key.
TuningSpec load_tuning(const std::string& path);

// Parameter value <-> [0, 1]; integers rounded; values formatted for --set.
double to_unit(const TuneParameter& p, double value);
double from_unit(const TuneParameter& p, double u);
std::string format_value(const TuneParameter& p, double value);

struct Evaluation {
  int index = 0;
  std::vector<double> values;  // as run (rounded, parsed back from their text)
  double objective = 0.0;      // mean of the runs' objectives
  int runs = 0, passed = 0, failed_to_run = 0;
  std::vector<RunRecord> records;  // empty when read back from a CSV
};

struct TuneProgress {
  std::function<void(const Evaluation& e, double best, double wall_s)> evaluation;
  std::function<void(const std::string& line)> note;
};

struct TuneOptions {
  std::string out_dir;
  int jobs = 1;
  bool resume = false;
  Shard shard;                              // random and grid only
  const std::atomic<bool>* stop = nullptr;  // Ctrl-C
  std::string worker;                       // "" = this shark binary
  InProcessRun in_process;                  // PoolOptions::in_process
  bool plots = true;
};

struct TuneOutcome {
  std::vector<Evaluation> evaluations;  // by index
  int best = -1;                        // index into evaluations
  std::vector<double> start_values;
  std::string stop_reason;  // why the optimiser ended
  bool complete = true;     // false: interrupted (resume with --resume)
  bool holdout_ran = false;
  double holdout_start = 0.0, holdout_best = 0.0;
  std::vector<RunRecord> holdout_start_runs, holdout_best_runs;
  double wall_s = 0.0;
};

// Runs the tuning and writes out_dir: evaluations.csv, runs.csv, best.yaml,
// summary.txt, summary.json, holdout_runs.csv, tune.json and the plots.
TuneOutcome run_tuning(const TuningSpec& spec, const TuneOptions& options,
                       const TuneProgress& progress = {});

// Merges the folders of `shark tune --shard i/n` runs (random or grid search)
// into out_dir; `shark tune --resume --out out_dir` then finishes (held-out runs).
void merge_tunings(const std::vector<std::string>& shard_dirs, const std::string& out_dir);

// A parameter overlay (best.yaml): nested YAML that `shark run --params` reads.
std::string overlay_yaml(const std::vector<std::string>& keys,
                         const std::vector<std::string>& values,
                         const std::vector<std::string>& fixed_sets, const std::string& comment);
// The overlay file as "key=value" assignments for apply_override, in file order.
std::vector<std::string> read_overlay(const std::string& path);

}  // namespace shark::scenarios::batch
