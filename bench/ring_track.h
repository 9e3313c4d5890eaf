// The benchmarks' scene: two rings of cones around a 15 m circle (the paper's
// test field shape), `cones` in all, the car on the centreline.
#pragma once

#include <cmath>
#include <numbers>

#include "tracks/track.h"

namespace shark::bench {

// big_every > 0: every big_every-th inner cone is a big one (both shapes in the scene).
inline tracks::Track ring_track(int cones, int big_every = 0) {
  tracks::Track t;
  t.name = "bench-ring";
  const double r = 15.0;
  t.start = {r, 0.0, std::numbers::pi / 2};
  const int per_side = cones / 2;
  for (int i = 0; i < per_side; ++i) {
    const double a = 2.0 * std::numbers::pi * i / per_side;
    const auto inner =
        big_every > 0 && i % big_every == 0 ? tracks::ConeRole::BigOrange : tracks::ConeRole::Left;
    t.cones.push_back({(r - 2.0) * std::cos(a), (r - 2.0) * std::sin(a), inner});
    t.cones.push_back({(r + 2.0) * std::cos(a), (r + 2.0) * std::sin(a), tracks::ConeRole::Right});
  }
  return t;
}

}  // namespace shark::bench
