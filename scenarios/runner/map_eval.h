// Scoring the stack's cone map against the true track (issue 7's map
// metrics): cone position RMSE, missed and ghost cones (fractions) and the
// colour accuracy of the mapped cones; and the map as a track file and a
// picture like the paper's Fig. 9.
#pragma once

#include <string>
#include <vector>

#include "autonomy/mapping/cone_grid_map.h"
#include "tracks/track.h"

namespace shark::scenarios {

struct MapScore {
  std::size_t true_cones = 0;  // the cones the map is judged on (in_view, or all)
  std::size_t mapped = 0;
  std::size_t matched = 0;
  std::size_t missed = 0;  // true cones with no mapped cone within match_radius_m
  std::size_t ghosts = 0;  // mapped cones with no true cone
  std::size_t colour_correct = 0;
  double position_rmse_m = 0.0;  // over the matched pairs
  double missed_fraction() const { return true_cones ? double(missed) / true_cones : 0.0; }
  double ghost_fraction() const { return mapped ? double(ghosts) / mapped : 0.0; }
  double colour_accuracy() const { return matched ? double(colour_correct) / matched : 0.0; }
};

// Matches mapped to true cones one to one, nearest pairs first (ties by
// index), within match_radius_m. in_view (optional, one flag per track cone):
// only those cones count as missable; mapped cones near the others are
// neither matched nor ghosts.
MapScore score_map(const std::vector<autonomy::MappedCone>& mapped, const tracks::Track& truth,
                   double match_radius_m = 0.5, const std::vector<bool>* in_view = nullptr);

// The mapped cones as a track (cones with colour Unknown left out; the
// truth's start, gates and origin copied so the file loads as a track) with
// the map's centerline when given (else the truth's).
tracks::Track map_as_track(const std::vector<autonomy::MappedCone>& mapped,
                           const tracks::Track& truth, const std::string& name,
                           const std::vector<autonomy::PathPoint>& centerline = {});

// The grid as a PNG like the paper's Fig. 9: white background; occupied
// cells red (left, FSAC) / black (right) as the paper, blue/yellow for FSG,
// orange for orange cones, grey for occupied cells without a colour; fainter
// with lower log-odds. Throws std::runtime_error if the file cannot be written.
void write_map_png(const autonomy::ConeGridMap& map, tracks::ColorScheme scheme,
                   const std::string& path);

}  // namespace shark::scenarios
