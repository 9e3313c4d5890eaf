// What the stack does with the cone map (paper Fig. 1, §II-D): every LiDAR
// and camera cone frame goes into the grid in the world frame (EKF pose);
// the planner gets the mapped cones near the car instead of one sensor
// frame; once the car has driven a lap's length the mapper tries to close
// the lap (planning/map_centerline.h) and from then on offers the whole
// track's centerline.
#pragma once

#include <numbers>
#include <optional>

#include "autonomy/io.h"
#include "autonomy/mapping/cone_grid_map.h"
#include "autonomy/planning/map_centerline.h"

namespace shark::autonomy {

struct MappingConfig {
  bool enabled = false;
  ConeMapConfig grid;
  // Where each sensor reliably detects cones (the miss update's view).
  double lidar_min_range_m = 1.0;     // [m]
  double lidar_max_range_m = 12.0;    // [m] VLP-16 recall is ~95 % to 10 m
  double camera_min_range_m = 3.0;    // [m] the nose hides the nearest ground
  double camera_max_range_m = 15.0;   // [m]
  double camera_half_fov_rad = 0.55;  // [rad] a little inside the 70 deg lens
  // The simulator's ground-truth cone frame (perception.cones: ground_truth)
  // reports every cone within its range and field of view: the runner copies
  // them from the scenario's `sensor:` block (a little inside), so the map
  // clears only where that sensor looks. With the LiDAR's view instead (all
  // round) every cone beside and behind the car was cleared, as the sensor
  // looks ahead only: the test field's map kept 9 of 40 cones.
  double truth_min_range_m = 0.0;                      // [m]
  double truth_max_range_m = 19.5;                     // [m] the sensor's default 20 m
  double truth_half_fov_rad = 0.5 * std::numbers::pi;  // [rad] the sensor's default 180 deg
  // Evidence per detection, relative to the LiDAR's (camera positions come from the
  // ground homography: ~0.5-0.7 % of range, several cm at 10 m).
  double camera_weight = 0.3;
  // A camera frame goes into the map once the car has moved this far or
  // turned this much since the last one that did. Frames from one viewpoint
  // show a cone on the same pixels, so a box whose bottom edge is a pixel or
  // two off is off the same way in each (two: 0.7 m at 14 m): not independent
  // evidence. A car crawling to its stop 14 m short of a cone (generated
  // track 16, autocross) mapped five such frames 0.74 m short of it, inside
  // the camera's view but beyond the LiDAR's 12 m: a ghost. 0.3 m moves the
  // box's bottom edge of a cone 14 m ahead by about a pixel; at 10 Hz every
  // frame counts from 3 m/s up (at 0.5 m, i.e. below 5 m/s, generated track
  // 13 touched a cone in FSAC lap 1).
  double camera_keyframe_m = 0.3;     // [m]
  double camera_keyframe_rad = 0.05;  // [rad]
  double planner_range_m = 25.0;      // [m] mapped cones this near go to the planner
  MapCenterlineConfig centerline;
  double closure_every_m = 5.0;  // [m] after a lap's length, try closing every this far
};

enum class MapSensor { Lidar, Camera, GroundTruth };

class ConeMapper {
 public:
  explicit ConeMapper(const MappingConfig& cfg);

  // A cone frame in the body frame of `pose` (the step it arrived in). A
  // camera frame from (nearly) the last mapped camera frame's pose is left
  // out (camera_keyframe_m).
  void add(const ConeObservations& body_frame, const VehicleStateEstimate& pose, MapSensor sensor);
  // The mapped cones within planner_range_m, in the body frame of `pose`.
  const ConeObservations& planner_cones(const VehicleStateEstimate& pose);
  // Distance bookkeeping and lap closure; call once per stack step.
  void update(const VehicleStateEstimate& pose);

  bool lap_closed() const { return centerline_.has_value(); }
  const MapCenterline* centerline() const { return centerline_ ? &*centerline_ : nullptr; }
  const ConeGridMap& grid() const { return grid_; }
  double driven_m() const { return driven_m_; }
  std::size_t frames() const { return frames_; }

 private:
  MappingConfig cfg_;
  ConeGridMap grid_;
  ConeObservations out_;
  std::vector<ConeObservation> world_;
  std::optional<MapCenterline> centerline_;
  bool have_start_ = false;
  double start_x_ = 0.0, start_y_ = 0.0, start_yaw_ = 0.0;
  double last_x_ = 0.0, last_y_ = 0.0, driven_m_ = 0.0, next_try_m_ = 0.0;
  std::size_t frames_ = 0;
  bool have_camera_pose_ = false;
  double camera_x_ = 0.0, camera_y_ = 0.0, camera_yaw_ = 0.0;  // the last camera frame mapped
};

}  // namespace shark::autonomy
