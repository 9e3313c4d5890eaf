// A scenario: everything one run needs, as a plain struct of the modules'
// configs plus a seed. Loaded from YAML strictly (scenarios/config_io.h); the
// fully resolved scenario is written next to every run as resolved.yaml.
#pragma once

#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "autonomy/mission/mission.h"
#include "autonomy/stack.h"
#include "render/camera.h"
#include "sim/cone_sensor.h"
#include "sim/lidar.h"
#include "sim/sensors.h"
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
  // Localization over the driving part (runner/localization_eval.h); 0 = no limit.
  double max_localization_rmse_m = 0.0;   // m, CoG position RMSE of the estimate
  double max_localization_error_m = 0.0;  // m, largest position error
  double max_heading_rmse_rad = 0.0;      // rad
  bool nees_in_band = false;              // true: the mean pose NEES must lie in its 95 % band
};

// A time window of the run judged on its own (e.g. a sensor fault): RMSE in
// [from_s, to_s], the error at to_s, and how long after to_s the error takes
// to fall below recover_error_m. Each limit 0 = not checked.
struct LocalizationCheck {
  std::string name = "check";
  double from_s = 0.0;                                    // s
  double to_s = std::numeric_limits<double>::infinity();  // s; inf (null in YAML): end of run
  double max_rmse_m = 0.0;                                // m
  double max_end_error_m = 0.0;                           // m, error at the last sample <= to_s
  double recover_within_s = 0.0;  // s, error < recover_error_m within this after to_s
  double recover_error_m = 0.1;   // m
};

// What the localization's health must show by the end of the run. Counts
// are of the whole run; "detected" flags must have been raised at least once.
struct HealthExpectations {
  int gnss_gate_rejections_min = 0;   // GNSS updates refused by the Mahalanobis gate
  int gnss_gate_rejections_max = -1;  // -1 = no limit
  int nan_rejections_min = 0;         // over all channels
  bool imu_frozen_detected = false;
  bool imu_timeout_detected = false;
  bool gnss_timeout_detected = false;
  bool lidar_timeout_detected = false;
  bool wheels_timeout_detected = false;
  double max_detection_delay_s = 0.0;  // s, flag raised at most this after the fault
                                       // window starts (0 = no limit)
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
  // NEES: one pose sample every this many seconds enters the mean, so the
  // samples are roughly independent and K*mean ~ chi2(3K) gives the band.
  double nees_sample_interval_s = 1.0;  // s
};

// The LiDAR of the car: a preset ("vlp16", "hdl32", "os64") applied first,
// then the fields given in the file.
struct LidarSetup {
  bool enabled = true;
  std::string preset = "vlp16";
  sim::LidarConfig config;
};

// The car's monocular camera (render/camera.h: intrinsics, distortion,
// mount, rate, sensor noise); off by default.
struct CameraSetup {
  bool enabled = false;
  render::CameraConfig config;
  // true: with autonomy.perception.cones = camera the stack's detector is
  // replaced by each frame's ground-truth label boxes (render/labels.h, id
  // pass): the camera pipeline (homography, planner) without the learned
  // detector's error, for experiments and tests.
  bool label_boxes = false;
  // The camera fails (delivers no more frames) from this simulation time on;
  // < 0: never. The redundancy scenarios of the map (issue 7) use it.
  double fail_at_s = -1.0;
};

struct SensorsSetup {
  LidarSetup lidar;
  CameraSetup camera;
  std::string gnss_preset = "rtk";  // "rtk" | "standard", applied before the gnss fields
  sim::SensorsConfig suite;         // gnss, imu, wheels, steering
};

// Where the stack's calibration comes from. Truth: the runner copies it from
// the simulated car and track (datum = track origin, initial pose = start
// pose, LiDAR mount, GNSS antenna offset), i.e. a perfectly calibrated car.
// AsConfigured: the autonomy.localization fields as written (calibration
// error experiments).
enum class Calibration { Truth, AsConfigured };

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
  SensorsSetup sensors;          // LiDAR, GNSS, IMU, wheel speeds, steering (with faults)
  sim::SceneConfig scene;        // what the LiDAR sees besides the cones
  autonomy::StackConfig autonomy;
  Calibration calibration = Calibration::Truth;
  std::vector<Event> events;
  std::uint64_t seed = 1;
  double time_limit_s = 120.0;  // s, simulation time; reaching it is DNF timeout
  double res_go_time_s = 5.5;   // s, RES "go" (after the 5 s ready wait); < 0: only by event
  Criteria criteria;
  std::vector<LocalizationCheck> localization_checks;
  HealthExpectations expect;
  ScoringConfig scoring;
  OutputConfig output;

  std::string source_file;  // the file it was loaded from (not a YAML field)
};

}  // namespace shark::scenarios
