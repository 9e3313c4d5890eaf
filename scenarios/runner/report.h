// The run folder: report.json, telemetry.csv, resolved.yaml, track.json and
// PNG plots (plots/run_plots.py). Doubles are written with fixed precision so
// the same scenario gives the same bytes; only wall_time_s,
// realtime_factor and wall_time_by_part_s in report.json differ between runs.
#pragma once

#include <string>
#include <vector>

#include "scenarios/runner/runner.h"
#include "scenarios/scenario.h"

namespace shark::scenarios {

std::string report_json(const RunOutcome& outcome);
std::string telemetry_csv(const std::vector<TelemetryRow>& rows);
std::string hash_hex(std::uint64_t h);  // 16 lowercase hex digits

struct RunOptions {
  std::string out_dir;   // created if missing
  bool plots = true;     // and the scenario's output.plots
  Progress progress;     // optional
  StepObserver observe;  // optional, after every physics step (e.g. the video writer)
};

// Loads the track, simulates, writes the run folder. Exceptions while
// building or running become result "error" with the message as reason (the
// report is still written when the folder can be). Plot failure only warns
// (on stderr) and never loses the report.
RunOutcome run_scenario(const Scenario& scenario, const RunOptions& options);

// Runs plots/run_plots.py on a folder; false (and a warning on stderr) when it fails.
bool make_run_plots(const std::string& run_dir);
// Overlay plots and the Table II table of several runs into out_dir.
bool make_compare_plots(const std::vector<std::string>& run_dirs, const std::string& out_dir);

// The default run folder: runs/<scenario-name>-<seed>.
std::string default_out_dir(const Scenario& scenario);

}  // namespace shark::scenarios
