// The lockstep loop: one thread, fixed physics step; the cone sensor and the
// autonomy stack run every N physics steps (N from their rates); RES go and
// events at their times. After every physics step the sensor suite (GNSS,
// IMU, wheels, steering) and the LiDAR are stepped; at each stack step what
// they delivered goes to Stack::step with the ground-truth cone frame (cone
// perception is still ground truth: cones relative to the TRUE pose; the
// stack maps them with its ESTIMATED pose). In ground_truth localization mode
// no sensor is simulated (the stack would not read them), and the LiDAR only
// runs when the localization uses LiDAR odometry. One Rng per run, forked in
// a fixed order: cone sensor, sensor suite, LiDAR. A run ends when the AS is Finished, in Emergency
// at standstill, on a DNF, or at the time limit.
#pragma once

#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "autonomy/io.h"
#include "autonomy/stack.h"
#include "scenarios/runner/localization_eval.h"
#include "scenarios/runner/map_eval.h"
#include "scenarios/runner/perception_eval.h"
#include "scenarios/runner/scoring.h"
#include "scenarios/scenario.h"
#include "tracks/track.h"

namespace shark::sim {
class World;
}

namespace shark::scenarios {

struct TelemetryRow {
  double t_s, x_m, y_m, yaw_rad, vx_mps, vy_mps, yaw_rate_radps, steer_rad;
  double ax_mps2, ay_mps2, e_y_m, e_psi_rad, sideslip_rad;
  double rear_slip_rad;  // alpha_r, paper eq. 20
  double steer_cmd_rad, throttle, brake;
  autonomy::AsState as_state;
  double s_m;  // progress along the centerline from the start (unwrapped on loops)
  // Localization: the estimate of the last stack step and its error against
  // the truth at that step's time (so pos_err is not smeared by the lag).
  double est_x_m, est_y_m, est_yaw_rad, est_vx_mps, pos_err_m, yaw_err_rad;
  double gnss_x_m, gnss_y_m;  // last GNSS fix in the world frame; NaN (empty) when none yet
  double lo_x_m, lo_y_m;      // integrated LiDAR odometry; NaN when none
  std::uint8_t health;        // bits: 1 imu, 2 gnss, 4 wheels, 8 lidar healthy, 16 loc ok,
                              // 32 imu frozen
};

struct RunOutcome {
  std::string result;  // "pass" | "fail" | "error"
  std::string reason;
  std::string scenario_name;
  std::string track_name;
  std::string mission;
  std::uint64_t seed = 0;
  int laps_required = 0;
  std::vector<LapTime> laps;
  std::vector<Penalty> penalties;
  Metrics metrics;
  double lap_total_s = 0.0;   // sum of lap times
  double penalty_s = 0.0;     // DOO and OC penalties
  double total_time_s = 0.0;  // laps + penalties
  double sim_time_s = 0.0;
  double wall_time_s = 0.0;  // measured outside the loop; the only non-deterministic fields
  double realtime_factor = 0.0;
  // Where the wall time went (seconds; measured like wall_time_s, so not
  // reproducible): physics, GNSS/IMU/wheel sensors, the LiDAR cast, camera
  // rendering, the autonomy stack's steps, and the rest (scoring, logging).
  struct Timing {
    double physics_s = 0.0, sensors_s = 0.0, lidar_s = 0.0, camera_s = 0.0, stack_s = 0.0;
    double other_s = 0.0;
    autonomy::StackTiming stack_parts;  // stack_s by module (autonomy/stack.h)
  } timing;
  // The MPC's solver record (controller: mpc; empty for pure pursuit):
  // solves, iterations, failures and the failure policy's steps.
  std::optional<autonomy::MpcDiagnostics> mpc;
  std::uint64_t state_hash = 0;  // sim::World::state_hash() at the end
  std::uint64_t physics_steps = 0;
  std::string final_as_state;
  LocalizationSummary localization;
  PerceptionSummary perception;
  // The cone map (autonomy.mapping.enabled): its score against the true
  // cones the car had within the sensors' range, and the map itself.
  struct MapOutcome {
    bool enabled = false;
    MapScore score;
    std::size_t frames = 0;
    bool lap_closed = false;
    double lap_closed_at_s = -1.0;  // simulation time the stack closed the lap
    double centerline_m = 0.0;
    std::size_t tiles = 0;
    std::size_t memory_bytes = 0;
    std::vector<autonomy::MappedCone> cones;
    std::vector<autonomy::PathPoint> centerline;  // the map's, once the lap closed
    std::optional<autonomy::ConeGridMap> grid;
  } map;
  std::vector<LocSample> loc_samples;  // every stack step
  std::vector<TelemetryRow> telemetry;
};

// The colour CNN the stack loads when autonomy.perception.lidar.colour_model
// is "": the shipped weights in autonomy/models/.
std::string default_colour_model();
// The camera perception's ground homography and detector weights when
// autonomy.perception.camera.calibration / detector_model are "": the shipped
// files in autonomy/models/ (the default camera's calibration).
std::string default_camera_calibration();
std::string default_detector_model();

// The track a scenario names (stock, file or generated), in its colour scheme.
tracks::Track make_track(const Scenario& scenario);

// Progress callback: simulation time so far and the time limit; called about
// once per simulated second.
using Progress = std::function<void(double sim_time_s, double time_limit_s)>;

// What an observer sees after a physics step: the world, the stack (its map,
// path, MPC plan, detections) and the camera frame rendered in this step
// (nullptr when none was; the stack gets it at its next step).
struct StepView {
  const sim::World& world;
  const autonomy::Stack& stack;
  const autonomy::CameraImage* camera_image = nullptr;
};

// Observer called after every physics step (e.g. `shark run --video` draws
// frames, `shark render --at T` grabs the scene at T); returning false ends
// the run there (result and reason then say "stopped by observer").
using StepObserver = std::function<bool(const StepView& view)>;

// Runs the closed loop. Throws only on bad input before the loop starts
// (e.g. a track without a finish gate); the loop itself does not throw.
RunOutcome simulate(const Scenario& scenario, const tracks::Track& track,
                    const Progress& progress = {}, const StepObserver& observe = {});

}  // namespace shark::scenarios
