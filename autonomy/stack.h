// The autonomy stack as the car runs it: mission logic and the AS state
// machine on top of planning (local centerline from cones, speed profile) and
// control (pure pursuit + speed control). Built from a StackConfig; step() is
// called at the stack's rate and never throws.
// Mission end: loops count laps when the car passes its Driving start point
// again (within lap_gate_radius_m, after lap_min_distance_m); after the last
// lap it drives finish_run_out_m on, then brakes with finish_brake.
// Acceleration ends acceleration_length_m (+ run-out) along the known path from
// the start; skidpad skidpad_stop_m before the route's end.
// Localization (autonomy/localization/localizer.h) gives the pose the stack
// drives on; its health not ok for localization_fault_s while Driving is a
// fault (AS Emergency, EBS). With the MPC, its failure policy's emergency
// request is a fault too. The MPC follows the same path the pure pursuit
// would (local midline on unknown tracks, the known route otherwise).
#pragma once

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "autonomy/control/mpc.h"
#include "autonomy/control/pure_pursuit.h"
#include "autonomy/io.h"
#include "autonomy/localization/localizer.h"
#include "autonomy/mapping/cone_mapper.h"
#include "autonomy/mission/mission.h"
#include "autonomy/perception/lidar/lidar_cone_perception.h"
#include "autonomy/perception/vision/camera_cone_perception.h"
#include "autonomy/planning/local_planner.h"
#include "autonomy/planning/speed_profile.h"

namespace shark::autonomy {

// Where the cones the planner sees come from.
enum class ConeSource : std::uint8_t {
  GroundTruth,  // the simulator's cone frame (SensorInputs::cones)
  Lidar,        // LiDAR cone detection + colour CNN on each scan; SensorInputs::cones ignored
  Camera,       // camera detector + ground homography on each frame; SensorInputs::cones ignored
  LidarCamera,  // both pipelines, fused in the cone map (needs mapping.enabled)
};

struct PerceptionConfig {
  ConeSource cones = ConeSource::GroundTruth;
  LidarPerceptionConfig lidar;    // used when cones == Lidar
  CameraPerceptionConfig camera;  // used when cones == Camera (detector + ground homography);
                                  // its calibration and detector_model paths must be set
};

// Which controller follows the path (with the speed profile on it).
enum class ControllerKind : std::uint8_t {
  PurePursuit,  // autonomy/control/pure_pursuit.h (the baseline)
  Mpc,          // autonomy/control/mpc.h (paper §II-E); its own pure pursuit as fallback
};

struct StackConfig {
  double rate_hz = 50.0;  // control loop
  PlannerConfig planner;
  SpeedProfileConfig speed;
  PurePursuitConfig pure_pursuit;
  ControllerKind controller = ControllerKind::PurePursuit;
  MpcConfig mpc;  // used when controller == Mpc (its fallback = pure_pursuit above)
  MissionConfig mission;
  LocalizationConfig localization;  // EKF (default) or ground truth
  PerceptionConfig perception;      // ground-truth cones (default) or LiDAR cones
  // The cone map (paper §II-D): when enabled every cone frame goes into the
  // log-odds grid and the planner plans on the mapped cones; after the first
  // lap closes the map's centerline (through lat/lon and back, as the paper)
  // is followed as a known route when use_map_centerline.
  MappingConfig mapping;
  bool use_map_centerline = true;
  double no_path_fault_s = 2.0;  // Driving without a valid path this long -> fault (EBS) [s]
  double known_path_window_m =
      50.0;  // known route: length of the window ahead that is followed [m]
  double localization_fault_s = 0.5;  // Driving with localization not ok this long -> fault [s]
};

// Where the stack's time goes, summed over all steps so far (wall-clock
// seconds, steady clock; measured only, never read by the stack itself, so
// behaviour stays deterministic): localization (EKF + LiDAR odometry), LiDAR
// cone perception (ground removal, clustering, colour CNN), camera perception
// (detector + homography), the cone map (integration, extraction, lap
// closure, centerline), planning (local path, speed profile) and control
// (MPC or pure pursuit).
struct StackTiming {
  double localization_s = 0.0;
  double lidar_perception_s = 0.0;
  double camera_perception_s = 0.0;
  double mapping_s = 0.0;
  double planning_s = 0.0;
  double control_s = 0.0;
};

// What the stack shows of itself for telemetry and plots.
struct StackDiagnostics {
  AsState as_state = AsState::Off;
  int laps_counted = 0;  // by the stack's own lap counter
  double target_speed_mps = 0.0;
  double lookahead_m = 0.0;
  std::size_t path_points = 0;
  bool path_valid = false;
  std::string status;  // short text: "ok", "no path", "finished", ...
  // Localization: "ok", "ground truth", "degraded: lidar timeout", "lost: ..."
  // (empty when the ground-truth step() shortcut is used).
  std::string localization;
  // LiDAR perception (cones == Lidar): the last scan's detections and how
  // many of them the colour CNN coloured.
  std::size_t lidar_cones = 0;
  std::size_t lidar_coloured = 0;
  std::size_t lidar_scans = 0;  // scans processed so far
  // Camera perception (cones == Camera): the last frame's cones, how many of
  // them have a colour, the detector's boxes before the score/range cuts,
  // and the frames processed so far.
  std::size_t camera_cones = 0;
  std::size_t camera_coloured = 0;
  std::size_t camera_detections = 0;
  std::size_t camera_frames = 0;
  // Mapping (mapping.enabled): cones in the map, frames integrated, and
  // whether the lap closed (the map's centerline is followed from then on).
  std::size_t map_cones = 0;
  std::size_t map_frames = 0;
  bool map_lap_closed = false;
  double map_centerline_m = 0.0;
  // MPC (controller == Mpc): the controller's own counters and last solve.
  const MpcDiagnostics* mpc = nullptr;
  StackTiming timing;
};

class Stack {
 public:
  // known_path: for skidpad/acceleration the rules fix the layout, so the
  // mission follows it (in world frame); empty for unknown tracks.
  // Throws std::runtime_error when LiDAR perception's colour model, or the
  // camera perception's calibration file or detector weights, cannot be
  // loaded (camera paths "" are an error here: the caller resolves defaults).
  // camera_detector: with cones == Camera, the detector to use instead of
  // loading perception.camera.detector_model (e.g. a test oracle).
  Stack(const StackConfig& cfg, std::vector<PathPoint> known_path = {},
        std::unique_ptr<ConeDetector> camera_detector = nullptr);
  ~Stack();

  // One control step: localization consumes the sensor inputs (or takes
  // in.ground_truth in GroundTruth mode); with LiDAR perception a new scan
  // goes through the cone detector and colour CNN (deskewed with the
  // estimate's velocity, then moved from the scan's stamp to t_s with the
  // same motion); with camera perception a new frame goes through the
  // detector and the ground homography (moved from the image's stamp to t_s
  // likewise); then planning and control.
  ControlCommand step(double t_s, const SensorInputs& in, const AsSignals& signals);
  // Shortcut with a given state (ground truth) and cone frame, for tests and
  // experiments that bypass localization.
  ControlCommand step(double t_s, const VehicleStateEstimate& state,
                      const ConeObservations* cones,  // nullptr when no new frame
                      const AsSignals& signals);
  // The state estimate the stack drove on in its last step.
  const VehicleStateEstimate& estimate() const;
  const Localizer& localizer() const;

  AsState state() const;
  const StackDiagnostics& diagnostics() const;
  // The last LiDAR cone frame (body frame at its arrival step; empty with
  // ground-truth cones), for plots and tests.
  const ConeObservations& lidar_cones() const;
  // The last camera cone frame (body frame at its arrival step; empty unless
  // cones == Camera), for plots and tests.
  const ConeObservations& camera_cones() const;
  // The camera detector's boxes of the last frame (before the score and range
  // cuts; empty without camera perception), for videos.
  const std::vector<ImageDetection>& camera_detections() const;
  // The camera detector's arithmetic (ConeDetector::precision; "" without
  // camera perception).
  const char* camera_detector_precision() const;
  // The MPC's plan in use (its predicted trajectory; empty without the MPC
  // or before its first solve), for videos and plots.
  const std::vector<MpcPlanPoint>& mpc_plan() const;
  // The cone map (nullptr unless mapping.enabled).
  const ConeMapper* mapper() const;
  // The stack's current local path in world frame (for plots).
  const std::vector<PathPoint>& local_path() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace shark::autonomy
