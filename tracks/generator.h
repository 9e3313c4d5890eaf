// Random smooth closed tracks that pass the rules check. Deterministic in the
// seed: same seed and options, same track (and file bytes).
#pragma once

#include <cstdint>

#include "tracks/rules.h"
#include "tracks/track.h"

namespace shark::tracks {

struct GeneratorConfig {
  double min_length_m = 200.0;
  double max_length_m = 400.0;
  double width_m = 3.5;
  double min_corner_radius_m = 5.0;  // centerline radius; outer hairpin diameter >= 2 (r + w/2)
  double cone_spacing_m = 4.5;       // along each boundary, <= rules gap
  ColorScheme scheme = ColorScheme::FSAC;
  RulesConfig rules;  // the check every generated track must pass
  int max_attempts = 200;
};

// Throws std::runtime_error if no valid track was found within max_attempts.
Track generate_track(std::uint64_t seed, const GeneratorConfig& cfg = {});

}  // namespace shark::tracks
