// Local centerline from observed cones: pairs left/right boundary cones seen
// in the body frame, takes their midpoints, orders them ahead of the car and
// smooths them into a path in world frame.
#pragma once

#include <vector>

#include "autonomy/io.h"

namespace shark::autonomy {

struct PlannerConfig {
  double max_pair_distance_m = 6.5;   // left-right cone pairing limit
  double min_pair_distance_m = 2.0;
  double single_side_offset_m = 1.6;  // when only one boundary is seen: offset from it
  double max_step_m = 6.0;            // max gap between successive path points
  double path_spacing_m = 0.5;        // resampled path spacing
  double memory_s = 1.0;              // keep cones seen this recently (world frame)
};

class LocalPlanner {
 public:
  explicit LocalPlanner(const PlannerConfig& cfg) : cfg_(cfg) {}
  // Updates the path from a new cone frame; returns false when no path could be made.
  bool update(const VehicleStateEstimate& state, const ConeObservations& cones);
  const std::vector<PathPoint>& path() const { return path_; }  // world frame, starts near the car

 private:
  PlannerConfig cfg_;
  std::vector<PathPoint> path_;
  struct Remembered {
    double x_m, y_m, stamp_s;
    ObservedColor color;
  };
  std::vector<Remembered> memory_;
};

}  // namespace shark::autonomy
