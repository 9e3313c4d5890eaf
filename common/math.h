// Small numeric helpers shared by every module.
#pragma once

#include <cmath>
#include <numbers>

namespace shark {

// Euclidean length of (x, y). std::hypot guards against overflow we never
// meet at track scale and is several times slower; it showed as 13% of a lap.
inline double norm2d(double x, double y) { return std::sqrt(x * x + y * y); }

// An angle in (-pi, pi].
inline double wrap_angle(double a) {
  a = std::remainder(a, 2.0 * std::numbers::pi);
  return a <= -std::numbers::pi ? a + 2.0 * std::numbers::pi : a;
}

}  // namespace shark
