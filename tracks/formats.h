// Reading and writing track files: the project's YAML, EUFS/FSSIM CSV and
// PacSim YAML. Errors are std::runtime_error naming file, line and what is wrong.
#pragma once

#include <string>

#include "tracks/track.h"

namespace shark::tracks {

enum class TrackFormat { Shark, EufsCsv, PacSim };

// By extension and content: .csv -> EufsCsv; .yaml/.yml with a top-level
// `track:` key -> PacSim, otherwise Shark.
TrackFormat detect_format(const std::string& path);

Track load_track(const std::string& path);  // any format, centerline derived when absent
void save_track(const Track& track, const std::string& path, TrackFormat format);

Track parse_shark_yaml(const std::string& text, const std::string& origin_name);
std::string write_shark_yaml(const Track& track);
Track parse_eufs_csv(const std::string& text, const std::string& origin_name);
std::string write_eufs_csv(const Track& track);
Track parse_pacsim_yaml(const std::string& text, const std::string& origin_name);
std::string write_pacsim_yaml(const Track& track);

}  // namespace shark::tracks

namespace shark::tracks {

// The track as JSON for the plotting scripts (plots/track_plot.py and the run
// plots): name, kind, scheme, length_m, closed, cones [{x, y, role, color}],
// centerline {s, x, y, width_left, width_right} as arrays, start {x, y, yaw},
// start_finish [[ax, ay], [bx, by]], sectors [[[ax, ay], [bx, by]], ...].
std::string track_to_json(const Track& track);

}  // namespace shark::tracks
