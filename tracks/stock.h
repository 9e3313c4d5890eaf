// Stock tracks built from their geometry: the paper's test field, FS
// acceleration and skidpad, and autocross/trackdrive layouts.
#pragma once

#include <string>
#include <vector>

#include "tracks/track.h"

namespace shark::tracks {

// Names: "test_field" (paper Fig. 12: circle, 15 m centerline radius, 4 m wide,
// 5 m between cone pairs), "acceleration", "skidpad", "autocross_a",
// "autocross_b", "autocross_c".
std::vector<std::string> stock_track_names();
Track stock_track(const std::string& name,
                  ColorScheme scheme = ColorScheme::FSAC);  // throws on unknown name

}  // namespace shark::tracks
