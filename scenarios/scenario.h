// A scenario: everything one run needs, as a plain struct of the modules'
// configs plus a seed. Loaded from YAML strictly (scenarios/config_io.h); the
// fully resolved scenario is written next to every run as resolved.yaml.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "autonomy/mission/mission.h"
#include "autonomy/stack.h"
#include "sim/cone_sensor.h"
#include "sim/vehicle.h"
#include "sim/world.h"
#include "tracks/generator.h"
#include "tracks/track.h"

namespace shark::scenarios {

// Where the track comes from: `track: {stock: NAME}`, `{file: PATH}` (relative
// to the scenario file) or `{generate: {seed: N, ...GeneratorConfig}}`.
enum class TrackSourceKind { Stock, File, Generate };

struct TrackSource {
  TrackSourceKind kind = TrackSourceKind::Stock;
  std::string stock = "test_field";  // stock track name (tracks/stock.h)
  std::string file;                  // resolved path (absolute or relative to the cwd)
  std::uint64_t generate_seed = 1;   // generator seed
  tracks::GeneratorConfig generator;
};

enum class EventKind { ResStop, ResGo };
const char* to_string(EventKind k);

struct Event {
  double t_s = 0.0;  // simulation time the event fires
  EventKind kind = EventKind::ResStop;
};

// Pass criteria. A run passes when none is violated.
struct Criteria {
  bool must_finish = true;           // all laps of the mission completed
  double max_lap_time_s = 0.0;       // s, every lap; 0 = no limit
  int max_doo = 0;                   // cones down or out
  int max_oc = 0;                    // off-course excursions
  double max_lateral_error_m = 0.0;  // m, max |e_y| while driving; 0 = no limit
  bool must_stop = true;             // standstill within scoring.stop_distance_m after the finish
};

// Scoring rules (FS Handbook DV: DOO 2 s, OC 10 s) and DNF detection.
struct ScoringConfig {
  double doo_penalty_s = 2.0;         // s per cone down or out
  double oc_penalty_s = 10.0;         // s per off-course excursion
  double stuck_speed_mps = 0.1;       // m/s, below this while Driving counts as stuck ...
  double stuck_time_s = 10.0;         // s, ... for longer than this -> DNF stuck
  double wrong_direction_m = 10.0;    // m, progress along s falling this far below its max -> DNF
  double stop_distance_m = 30.0;      // m, must reach standstill within this after the finish
  double standstill_speed_mps = 0.1;  // m/s
  double sample_rate_hz = 100.0;      // Hz, OC check and Table II metrics sampling
};

struct OutputConfig {
  bool plots = true;                // PNG plots via plots/run_plots.py
  double telemetry_rate_hz = 50.0;  // Hz, telemetry.csv rows
};

struct Scenario {
  std::string name = "scenario";
  TrackSource track;
  tracks::ColorScheme scheme = tracks::ColorScheme::FSAC;
  autonomy::MissionKind mission = autonomy::MissionKind::FSAC;  // overrides autonomy.mission.kind
  sim::VehicleParams vehicle;
  sim::WorldConfig world;
  sim::ConeSensorConfig sensor;  // ground-truth perception (range, fov, noise, misses)
  autonomy::StackConfig autonomy;
  std::vector<Event> events;
  std::uint64_t seed = 1;
  double time_limit_s = 120.0;  // s, simulation time; reaching it is DNF timeout
  double res_go_time_s = 5.5;   // s, RES "go" (after the 5 s ready wait); < 0: only by event
  Criteria criteria;
  ScoringConfig scoring;
  OutputConfig output;

  std::string source_file;  // the file it was loaded from (not a YAML field)
};

}  // namespace shark::scenarios
