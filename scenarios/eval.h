// The figures issue 4 asks to be measured on held-out generated tracks:
// colour accuracy of the CNN against range (the paper's Fig. 15: 76.7573 %
// within 10 m; our target >= 97 %), and the LiDAR cone detector's recall,
// precision and position error against range.
#pragma once

#include <cstddef>
#include <string>
#include <vector>

#include "autonomy/perception/lidar/colour_net.h"
#include "scenarios/dataset.h"

namespace shark::scenarios {

// Far from the training seeds (`shark dataset colour` defaults to 1).
constexpr std::uint64_t kHeldOutSeed = 1000000;

struct RangeBin {
  double lo_m = 0.0, hi_m = 0.0;  // [lo, hi)
};
std::vector<RangeBin> default_range_bins();  // 0-5, 5-10, 10-15, 15-20 m

struct ColourEvalBin {
  RangeBin range;
  std::size_t cones = 0;  // non-padding slots
  std::size_t correct = 0;
  double accuracy() const { return cones ? static_cast<double>(correct) / cones : 0.0; }
};

struct ColourEvalResult {
  std::vector<ColourEvalBin> bins;
  ColourEvalBin within_10m{{0.0, 10.0}};
  ColourEvalBin all{{0.0, 0.0}};  // every non-padding slot
  std::size_t samples = 0;
};

// A slot is correct when the arg max of the net's (padding, left, right)
// probabilities equals its label; padding slots are not counted.
ColourEvalResult eval_colour(const autonomy::ColourNet& net,
                             const std::vector<autonomy::ColourSample>& samples,
                             const std::vector<RangeBin>& bins = default_range_bins());

struct LidarEvalConfig {
  int tracks = 5;
  std::uint64_t seed = kHeldOutSeed;
  tracks::GeneratorConfig generator;
  DriveConfig drive;                           // drive.lidar_preset picks the sensor
  autonomy::LidarConeDetectorConfig detector;  // its mount is set from the preset
  double match_radius_m = 0.5;                 // detection <-> true cone, one to one
  std::vector<RangeBin> bins = default_range_bins();
  // false: true cones in the body frame at the scan's stamp (the detector's
  // contract); true: each from the pose at its azimuth's firing time, which
  // takes the motion distortion the detector leaves in out of the figures.
  bool truth_at_firing_time = false;
};

struct LidarEvalBin {
  RangeBin range;
  std::size_t truth = 0;     // true cones in the sensor's field, by their range
  std::size_t found = 0;     // of those, matched
  std::size_t detected = 0;  // detections, by their range
  std::size_t correct = 0;   // of those, matched
  double recall() const { return truth ? static_cast<double>(found) / truth : 0.0; }
  double precision() const { return detected ? static_cast<double>(correct) / detected : 0.0; }
};

struct LidarEvalResult {
  std::vector<LidarEvalBin> bins;
  std::size_t scans = 0;
  std::size_t matched = 0;
  double mean_error_m = 0.0;  // matched detections, horizontal distance to the true cone
  double rms_error_m = 0.0;
  double bias_x_m = 0.0;  // mean (detected - true) in the body frame
  double bias_y_m = 0.0;
};

// A true cone is "in the sensor's field" when it lies in a range bin, beyond
// the sensor's min range, and its top is above the lowest beam at its
// distance (closer cones pass under the field of view); occluded cones count
// (a miss is a miss). Ranges are from the car's reference point.
LidarEvalResult eval_lidar(const LidarEvalConfig& cfg, const DatasetProgress& progress = {});

}  // namespace shark::scenarios
