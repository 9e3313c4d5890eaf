// LiDAR cone detection (paper §II-B.1, Fig. 3-4): ground removal after
// Himmelsbach et al. 2010 (the paper's [6]: polar sectors and range bins,
// lines fitted through the lowest points of each bin, points within a
// threshold of the closest line are ground), Euclidean clustering of the rest
// (PCL's FLANN k-d tree, searched in one batch, and PCL's Euclidean cluster
// extraction, as EuclideanClusterExtraction runs them), clusters filtered by
// a cone's envelope, and each cone's position from its cluster corrected for
// seeing only the near side. PCL stays inside the .cpp files.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <vector>

#include "autonomy/io.h"

namespace shark::autonomy {

struct GroundRemovalConfig {
  int sectors = 180;   // polar sectors over 360 deg
  double bin_m = 0.5;  // range bin length
  double max_range_m = 40.0;
  double max_slope = 0.15;           // a line steeper than this (rise/run) is not ground
  double max_fit_error_m = 0.02;     // rms of a line through the bins' lowest points
  double ground_threshold_m = 0.05;  // within this of the closest line: ground
  double max_line_gap_m =
      3.0;  // a bin further than this from the line's last bin starts a new line
  double sensor_height_m =
      0.75;  // prior: ground at -sensor height in the sensor frame (first line)
  // A bin's lowest point continues the ground (joins or starts a line) only
  // within ground_threshold_m + max_slope_change * (distance from the end of
  // the previous line) of that line's extrapolation: the ground bends
  // gently, a cone's flank seen by a lone ring in a bin does not.
  double max_slope_change = 0.01;  // rise/run per metre of gap
  // A lone bin past a line, within ground_threshold_m of that line's end
  // continued along the plane's slope (the next ring seen in one bin), is a
  // one-bin line with the plane's slope: the points near it are labelled
  // against it, not against the line continued over the gap (no setting).
  // A line spanning less than this (one ring falling in two bins) takes the
  // ground plane's slope along its sector: its own fitted slope is noise.
  double min_line_span_m = 1.0;
  // A line's first two bins (at least min_line_span_m apart) set its slope
  // alone: it must be within this of the previous line's slope. A far cone
  // seen by one ring a few cm up, then the next ring's ground, made a line
  // sloping 0.056 down that took the cone for ground.
  double max_new_line_slope_change = 0.03;  // rise/run
  // The local ground plane z = c0 + cx x + cy y (levelled sensor frame) is
  // fitted first through the bins' lowest points within plane_fit_range_m,
  // robustly (least squares in a band around the current plane that narrows
  // from plane_band_slope * r + ground_threshold_m to ground_threshold_m),
  // starting from the prior (flat at -sensor_height_m). Each sector's first
  // line starts from it: within ground_threshold_m + prior_slope_tolerance * r
  // of the plane, and passing under the sensor near the plane's c0. With too
  // few bins (< plane_min_bins) or a plane steeper than max_slope, the prior
  // is used. On a slope the flat prior alone would reject the near ground.
  double plane_fit_range_m = 10.0;
  double plane_band_slope = 0.15;  // rise/run: the first band, around the prior
  int plane_min_bins = 30;
  double prior_slope_tolerance = 0.03;  // rise/run between the plane and a sector's first bins
};

struct ClusterConfig {
  double tolerance_m = 0.25;  // Euclidean cluster tolerance
  int min_points = 2;
  int max_points = 2000;
  double max_width_m = 0.45;   // envelope of a cone (big cone 285 mm + margins)
  double max_height_m = 0.65;  // above ground
  double min_height_m = 0.06;
};

struct LidarConeDetectorConfig {
  SensorMount mount{1.0, 0.0, 0.75, 0.0, 0.0, 0.0};  // the stack's calibration of the LiDAR
  GroundRemovalConfig ground;
  ClusterConfig cluster;
  double max_range_m = 25.0;             // cones reported up to this range from the car
  double near_side_correction_m = 0.07;  // cluster centroid pushed away from the sensor by this
  // A cluster whose highest point stands this far above the ground is a big
  // cone (505 mm; a small one is 325 mm), which the rules make orange: it is
  // reported BigOrange. Far away the rings pass over a big cone's top, so it
  // may look small there.
  double big_cone_min_top_m = 0.40;
  double big_cone_max_range_m = 10.0;  // ... told apart only this near (ground fit, ring spacing)
  double base_std_m = 0.03;            // position std at 0 m, grows with range
  double std_per_m = 0.004;
};

// What one scan gave, for tests, plots and benchmarks.
struct LidarDetectionDebug {
  std::size_t input_points = 0;
  std::size_t ground_points = 0;
  std::size_t clusters = 0;
  std::vector<std::uint8_t> is_ground;  // per input point (same order as the scan), when asked
};

class LidarConeDetector {
 public:
  explicit LidarConeDetector(const LidarConeDetectorConfig& cfg);
  ~LidarConeDetector();
  // Cones in the body frame at the scan's stamp (colour Unknown, or
  // BigOrange by height; the colour classifier fills the rest). Never throws.
  ConeObservations detect(const LidarScan& scan, LidarDetectionDebug* debug = nullptr);
  // The same with the motion distortion undone: body_velocity (vx, vy, r)
  // during the scan, e.g. the EKF's; each point is moved to the body frame
  // at the scan's stamp before detection.
  ConeObservations detect(const LidarScan& scan, const Eigen::Vector3d& body_velocity,
                          LidarDetectionDebug* debug = nullptr);
  // Ground removal alone: a flag per point of the scan, in its order (1 =
  // ground; NaN/inf and out-of-range points are 0). Levelled by the mount
  // rotation, sectors around the sensor origin.
  std::vector<std::uint8_t> ground_mask(const LidarScan& scan) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace shark::autonomy
