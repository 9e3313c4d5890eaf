// The FS rules check on a track layout (FS Rules 2024 D 8 / DV handbook
// track limits), each limit configurable.
#pragma once

#include <string>
#include <vector>

#include "tracks/track.h"

namespace shark::tracks {

struct RulesConfig {
  double min_width_m = 3.0;     // track width
  double max_cone_gap_m = 5.0;  // consecutive cones of one boundary
  double min_hairpin_outer_diameter_m = 9.0;
  double max_straight_m = 80.0;
  double min_lap_length_m = 200.0;  // autocross / trackdrive loops
  double max_lap_length_m = 500.0;
  double straight_curvature_1pm = 1.0 / 200.0;  // below this |kappa| a piece counts as straight
  bool check_lap_length = true;                 // loops only; off for the paper's small test field
};

struct Violation {
  std::string rule;  // "min_width", "max_cone_gap", "hairpin", "max_straight", "lap_length",
                     // "self_intersection"
  double s_m = 0.0;
  double x_m = 0.0;
  double y_m = 0.0;
  double value = 0.0;   // measured
  double limit = 0.0;   // allowed
  std::string message;  // human readable, with by how much
};

std::vector<Violation> check_rules(const Track& track, const RulesConfig& cfg = {});

}  // namespace shark::tracks
