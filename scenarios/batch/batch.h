// Batch runs of one scenario over a track set and seeds (issue 8): the work
// units, the isolated worker processes that run them, the per-run records,
// their CSV, the summary table, and shards that merge.
//
// A work unit is one `shark run` of the scenario with a few `--set`
// overrides (the track, the seed, a tuning candidate's parameters). Each runs
// in its own process (the shark binary itself, or SHARK_BATCH_WORKER), with
// its own run folder and log, so a crash or a timeout of one unit is recorded
// and the batch goes on. Runs are deterministic, so a unit's record depends
// only on its overrides: the CSV and the summary hold no wall-clock figures,
// and a rerun of a lost shard gives the same bytes.
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

namespace shark::scenarios::batch {

// ---- files (shared by batch and tuning) ---------------------------------------

// A whole file as bytes / a file written whole; throw std::runtime_error naming it.
std::string read_file(const std::string& path);
void write_file(const std::string& path, const std::string& text);
// FNV-1a 64-bit hash of bytes (fingerprints of scenario and tuning files).
std::uint64_t fnv1a(const std::string& bytes);

// ---- track sets ------------------------------------------------------------

// One track of a set: a file-name-safe label and the override that selects it.
struct TrackItem {
  std::string label;     // e.g. "test_field", "gen-17", "FSO20"
  std::string override;  // e.g. "track.stock=test_field", "track.generate.seed=17"
};

// A comma-separated track set:
//   stock            every stock circuit (test_field, autocross_a, autocross_b, autocross_c)
//   stock:NAME       one stock track (also acceleration, skidpad)
//   gen:A-B | gen:N  generated tracks with seeds A..B (the scenario's generator settings)
//   file:PATH        a track file (relative to base_dir)
// Throws std::runtime_error naming the bad item; labels must be unique.
std::vector<TrackItem> parse_track_set(const std::string& spec, const std::string& base_dir);

// "1-5,8" -> {1,2,3,4,5,8}; throws naming the bad part.
std::vector<std::uint64_t> parse_seed_list(const std::string& spec);

// "i/n" with 1 <= i <= n.
struct Shard {
  int index = 1;
  int count = 1;
  bool contains(std::size_t unit) const {
    return static_cast<int>(unit % static_cast<std::size_t>(count)) == index - 1;
  }
};
Shard parse_shard(const std::string& spec);

// ---- work units and worker processes ----------------------------------------

struct WorkUnit {
  std::string scenario;   // the scenario file; "" = PoolOptions::scenario_path
  std::string candidate;  // tuning candidate id ("" in a plain batch)
  std::string track;      // TrackItem::label
  std::uint64_t seed = 0;
  std::vector<std::string> sets;  // every --set, in order
  std::string run_dir;            // the unit's run folder
};

// What one run gave, read from its report.json (or the failure of its process).
struct RunRecord {
  std::string candidate;
  std::string track;
  std::uint64_t seed = 0;
  std::string result;  // pass | fail | error (from the report) | crash | timeout
  std::string reason;
  int laps_done = 0;
  int laps_required = 0;
  double total_time_s = 0.0;  // laps + penalties
  double lap_total_s = 0.0;
  double best_lap_s = 0.0;  // 0: no lap
  double penalty_s = 0.0;
  int doo = 0;
  int oc = 0;
  double avg_speed_mps = 0.0;
  double lateral_error_rms_m = 0.0;
  double lat_accel_std_mps2 = 0.0;
  double avg_sideslip_rad = 0.0;   // the body's |beta|
  double avg_rear_slip_rad = 0.0;  // the rear tyre's |alpha_r| (the paper's Table II); NaN: unknown
  double objective = 0.0;          // run_objective, filled in by the caller
  bool ran() const { return result == "pass" || result == "fail"; }
  bool finished() const { return ran() && laps_required > 0 && laps_done >= laps_required; }
};

// Runs one unit inside a process forked from the batch (its arguments:
// SCENARIO --out DIR --no-plots [--set K=V]..., as after `shark run`);
// returns the exit code. The CLI passes `shark run` itself.
using InProcessRun = std::function<int(std::vector<std::string>& args)>;

struct PoolOptions {
  std::string scenario_path;  // the scenario file of units that name none
  std::string worker;         // program run as `worker run SCENARIO ...`; "" = this shark binary
  // With worker "" and SHARK_BATCH_WORKER unset: each unit runs in a child
  // forked from this process instead of a new shark process, which skips
  // loading the program and its ~300 libraries again (~1 s of CPU a run on
  // the development VM). The child is isolated the same way: own process
  // group, its output in run.log, the same exit codes, crashes and timeouts.
  InProcessRun in_process;
  int jobs = 1;              // processes at once
  double timeout_s = 600.0;  // wall seconds per unit; then SIGKILL, recorded as timeout
  // Set (e.g. by a SIGINT handler) to stop: running units are killed and not recorded.
  const std::atomic<bool>* stop = nullptr;
};

// Runs the units, at most jobs at a time, each in its own process group
// (so a terminal Ctrl-C reaches only the parent). done(i, record, wall_s) is
// called in the parent as unit i finishes, in completion order. Returns false
// when stopped before all units ran.
using UnitDone = std::function<void(std::size_t, const RunRecord&, double)>;
bool run_units(const std::vector<WorkUnit>& units, const PoolOptions& options,
               const UnitDone& done);

// The record of a finished run folder (report.json), or an error record
// naming what is missing. exit_status is the wait status of the process.
RunRecord read_run_record(const WorkUnit& unit, int wait_status);

// The shark binary running now (/proc/self/exe); SHARK_BATCH_WORKER overrides it.
std::string default_worker();

// ---- objective ----------------------------------------------------------------

// How a run is scored for tuning (lower is better): weighted total time
// (laps + the rules' penalties) plus extra per-cone/per-excursion seconds, a
// seconds-per-missing-lap penalty for a run that did not finish, a fixed
// score for a run that did not run at all (error, crash, timeout) and a
// secondary lateral-error term.
struct ObjectiveConfig {
  double time_weight = 1.0;          // [-] x total_time_s
  double doo_s = 0.0;                // [s] extra per cone down or out (the rules' 2 s are in total)
  double oc_s = 0.0;                 // [s] extra per off-course (the rules' 10 s are in total)
  double dnf_lap_s = 100.0;          // [s] per lap not completed
  double failed_s = 1000.0;          // [s] error, crash or timeout
  double lateral_rms_s_per_m = 0.0;  // [s/m] x lateral error RMS
};
double run_objective(const RunRecord& r, const ObjectiveConfig& cfg);

// ---- records: CSV and summary ---------------------------------------------

// runs.csv: a header then one row per record, in the order given. Doubles with
// 9 significant digits except objective (17, so a resumed tuning replays exactly).
std::string runs_csv(const std::vector<RunRecord>& records);
// Strict reader; throws naming the file and line.
std::vector<RunRecord> read_runs_csv(const std::string& path);

// The summary table of a batch: runs, pass rate, lap and total times, penalties,
// metrics (mean and spread) and the failing runs with their reasons. Only
// from the records, so shards merged give the same text as one run.
std::string summary_text(const std::string& title, const std::vector<RunRecord>& records);
std::string summary_json(const std::string& title, const std::vector<RunRecord>& records);

// ---- plain batch --------------------------------------------------------------

struct BatchSpec {
  std::vector<std::string> scenarios;       // one or more scenario files
  std::string tracks = "stock:test_field";  // track set (parse_track_set)
  std::string seeds;                        // "" = the scenario's own seed
  std::vector<std::string> sets;            // extra overrides for every unit
  Shard shard;
};

// Every unit of the batch in canonical order (scenario, then track, then
// seed), shard or not; unit i's run folder is out_dir/runs/<track>-s<seed>
// (with several scenarios: <scenario stem>-<track>-s<seed>).
std::vector<WorkUnit> batch_units(const BatchSpec& spec, const std::string& out_dir);

// A stable text naming what the batch is (scenario files' bytes, tracks,
// seeds, sets): shards of one batch share it; merge refuses a mix.
std::string batch_fingerprint(const BatchSpec& spec);

struct BatchProgress {
  std::function<void(std::size_t done, std::size_t total, const RunRecord&, double wall_s)> unit;
};

struct BatchOutcome {
  std::vector<RunRecord> records;  // of this shard, canonical order
  std::size_t units_total = 0;     // in the whole batch
  bool complete = true;            // false when stopped
  double wall_s = 0.0;
};

// Runs the shard's units and writes out_dir/{runs.csv, summary.txt,
// summary.json, batch.json} (batch.json: fingerprint, shard, units).
BatchOutcome run_batch(const BatchSpec& spec, const std::string& out_dir, const PoolOptions& pool,
                       const BatchProgress& progress = {});

// Merges shard folders of one batch (all shards, each once) into out_dir:
// runs.csv, summary.txt, summary.json. Throws naming a missing or foreign shard.
std::vector<RunRecord> merge_batches(const std::vector<std::string>& shard_dirs,
                                     const std::string& out_dir);

// Runs plots/batch_plots.py (or tune_plots.py) on a folder; false + warning on failure.
bool make_batch_plots(const std::string& dir);

}  // namespace shark::scenarios::batch
