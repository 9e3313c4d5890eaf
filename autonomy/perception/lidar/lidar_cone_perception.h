// The LiDAR cone perception the stack runs on each scan (paper §II-B): the
// LidarConeDetector (ground removal, clustering, cone positions; motion
// distortion undone with the body velocity) and the colour CNN on the
// geometry of the detected cones (ColourNet). The CNN sees what it was
// trained on (scenarios/dataset.h): the cones in front of the car (body
// x > colour_min_forward_m) within colour_max_range_m, nearest first, at
// most 15 (colour_slots()), leaving out the cones the detector already knows
// as big orange by their height. Each of those gets p_left/p_right and the colour
// of the larger one when it reaches min_colour_probability; the rest of the
// detections are reported with colour Unknown.
#pragma once

#include <Eigen/Core>
#include <memory>
#include <string>
#include <vector>

#include "autonomy/io.h"
#include "autonomy/perception/lidar/lidar_cone_detector.h"

namespace shark::autonomy {

struct LidarPerceptionConfig {
  LidarConeDetectorConfig detector;
  std::string colour_model;             // the ColourNet weights (.pt); required
  double colour_max_range_m = 20.0;     // the CNN's input: cones up to this range [m]
  double colour_min_forward_m = 0.0;    // ... and ahead of this body x [m]
  double min_colour_probability = 0.5;  // below: colour Unknown
};

// The indices of the cones the CNN takes, nearest first (ties by x then y),
// at most kColourSlots (15); non-finite positions and BigOrange cones are
// skipped.
std::vector<std::size_t> colour_slots(const std::vector<ConeObservation>& cones, double max_range_m,
                                      double min_forward_m);

class ColourNet;

class LidarConePerception {
 public:
  // Throws std::runtime_error when the colour model cannot be loaded.
  explicit LidarConePerception(const LidarPerceptionConfig& cfg);
  ~LidarConePerception();
  // Cones in the body frame at scan.stamp_s, coloured. body_velocity:
  // (vx, vy, yaw rate) during the scan. Never throws.
  ConeObservations process(const LidarScan& scan, const Eigen::Vector3d& body_velocity);
  const LidarDetectionDebug& last_debug() const { return debug_; }
  const LidarPerceptionConfig& config() const { return cfg_; }

 private:
  LidarPerceptionConfig cfg_;
  LidarConeDetector detector_;
  std::unique_ptr<ColourNet> net_;
  LidarDetectionDebug debug_;
  std::vector<std::array<float, 2>> input_;
};

}  // namespace shark::autonomy
