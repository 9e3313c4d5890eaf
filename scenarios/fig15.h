// The paper's Fig. 15 (§III-B) in the closed loop: colour accuracy against
// range of the LiDAR colour CNN, of the camera detector and of the cone map
// after accumulation, measured while the whole stack drives held-out
// generated tracks (issue 7, "Seeing what the stack did"). The paper gives
// 76.7573 % for its CNN within 10 m on real data.
//
// How it is measured (per run, through the runner's StepObserver):
// - LiDAR: every new scan's cones (Stack::lidar_cones(), body frame at the
//   stack step that made them) go to the world with the TRUE pose of that
//   step and are matched one to one to the true cones (the world's cones as
//   they stand) within match_radius_m, nearest pairs first — the matching
//   and colour rule of the run report's perception figures
//   (runner/perception_eval.h), reused.
// - Camera: the same with Stack::camera_cones() at each new camera frame.
// - Map: at every new LiDAR scan, the map's cones (their colour belief's arg
//   max) within map_radius_m of the true car position, matched the same way.
// - Range: the distance from the car's reference point (its CoG) at that
//   step. A matched cone with colour Unknown counts in `uncoloured`, not in
//   the accuracy; a detection matching no true cone in `unmatched`.
// - Colour rule: Left/Right is right when the true cone stands on that side
//   (orange and big orange cones by their side of the centerline);
//   BigOrange / SmallOrange are right only on a cone of that kind.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "autonomy/stack.h"
#include "scenarios/eval.h"
#include "scenarios/runner/perception_eval.h"
#include "scenarios/scenario.h"
#include "sim/world.h"
#include "tracks/track.h"

namespace shark::scenarios {

enum class Fig15Source : std::uint8_t { Lidar, Camera, Map };
constexpr std::size_t kFig15Sources = 3;
const char* to_string(Fig15Source s);  // "lidar", "camera", "map"

struct Fig15Config {
  // The run for each track (default: scenarios/full_stack_test_field.yaml);
  // its track is replaced by {generate: {seed}} for seeds seed, seed + 1, ...
  Scenario scenario;
  bool replace_track = true;  // false: run the scenario's own track once (tests)
  int tracks = 5;
  std::uint64_t seed = kHeldOutSeed;  // first generated track seed
  double time_limit_s = 300.0;        // [s] per run (two FSAC laps of a generated track)
  double bin_m = 2.0;                 // [m] range bin width: 1 or 2 m bins
  double max_range_m = 20.0;          // [m] bins out to this range
  double match_radius_m = 0.5;        // [m] detection <-> true cone
  double map_radius_m = 20.0;         // [m] mapped cones this near the car are judged
  double near_m = 10.0;               // [m] the "within 10 m" total (the paper's figure)
  // Worker processes, each running every jobs-th track (run_track_workers):
  // the same figures and files for any count.
  int jobs = 1;
};

struct Fig15Bin {
  double lo_m = 0.0, hi_m = 0.0;  // [lo, hi) (the near total: [0, near_m])
  std::size_t matched = 0;        // detections matched to a true cone
  std::size_t coloured = 0;       // ... of those with a colour
  std::size_t correct = 0;        // ... and the colour right
  std::size_t unmatched = 0;      // detections with no true cone within the radius
  double accuracy() const { return coloured ? static_cast<double>(correct) / coloured : 0.0; }
  std::size_t uncoloured() const { return matched - coloured; }
};

struct Fig15Curve {
  Fig15Source source = Fig15Source::Lidar;
  std::size_t frames = 0;  // scans / camera frames / map snapshots judged
  std::vector<Fig15Bin> bins;
  Fig15Bin near;  // within near_m (inclusive, as the run report's 10 m figure)
  Fig15Bin all;   // 0 .. max_range_m
};

// One track's run.
struct Fig15Track {
  std::uint64_t seed = 0;  // generator seed (0 when the scenario's own track)
  std::string track;
  std::string result;  // the run's verdict: pass | fail | error
  std::string reason;
  std::size_t laps = 0;  // completed
  double sim_time_s = 0.0;
  std::array<std::size_t, kFig15Sources> frames{};
  // The run report's own perception figures (LiDAR and camera frames
  // together, the same matching), for cross-checks.
  PerceptionSummary perception;
};

struct Fig15Result {
  std::array<Fig15Curve, kFig15Sources> curves;  // indexed by Fig15Source
  std::vector<Fig15Track> tracks;
  const Fig15Curve& curve(Fig15Source s) const { return curves[static_cast<std::size_t>(s)]; }
};

// Accumulates the three curves from a run's steps; give it every StepView.
// The car's true pose is the one the previous view showed: the state the
// stack step of this physics step saw, so the frame transform is exact. The
// true cones are those of this view (they move only when hit).
class Fig15Probe {
 public:
  Fig15Probe(const Fig15Config& cfg, const tracks::Track& track, Fig15Result& into);
  void observe(const sim::World& world, const autonomy::Stack& stack);

 private:
  void add(Fig15Source s, const autonomy::ConeObservations& frame,
           const std::vector<sim::ConeStatus>& truth);
  const Fig15Config& cfg_;
  Fig15Result& out_;
  PerceptionProbe probes_[kFig15Sources];
  std::size_t lidar_scans_ = 0, camera_frames_ = 0;
  bool have_prev_ = false;
  autonomy::VehicleStateEstimate prev_;
  autonomy::ConeObservations map_frame_;
};

// An empty result with the bins of cfg (throws std::invalid_argument on a bin
// width not in (0, max_range_m] or radii <= 0).
Fig15Result make_fig15_result(const Fig15Config& cfg);

// Called after each track with the tracks done so far and that track's record.
using Fig15Progress = std::function<void(int done, int total, const Fig15Track& last)>;

// Runs the scenario on cfg.tracks generated tracks (or once on its own
// track) and accumulates the curves. Throws std::runtime_error on bad input
// (tracks < 1, a scenario the runner refuses).
Fig15Result run_fig15(const Fig15Config& cfg, const Fig15Progress& progress = {});

// The table as CSV: source,bin,range_lo_m,range_hi_m,matched,coloured,correct,
// uncoloured,unmatched,accuracy (bin: "range", "near" or "all"; accuracy
// empty when nothing was coloured). The same runs give the same bytes.
std::string fig15_csv(const Fig15Result& r);
// The same as JSON with the configuration, the tracks and the paper's figure.
std::string fig15_json(const Fig15Result& r, const Fig15Config& cfg);
// Writes DIR/fig15.csv, DIR/fig15.json and DIR/resolved.yaml (the scenario
// before its track was replaced; creating DIR) and, when plot,
// DIR/fig15.png by plots/fig15_plot.py; returns false (with a warning on
// stderr) when only the plot failed. Throws std::runtime_error on a file error.
bool write_fig15(const std::string& dir, const Fig15Result& r, const Fig15Config& cfg,
                 bool plot = true);

}  // namespace shark::scenarios
