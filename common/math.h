// Small numeric helpers shared by every module.
#pragma once

#include <algorithm>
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

// Centripetal Catmull-Rom (Barry-Goldman pyramid, alpha = 0.5; Barry &
// Goldman 1988, Yuksel et al. 2011) on the segment p1-p2 at u in [0, 1],
// through the points p[0..3]; it does not overshoot on uneven spacing.
inline void catmull_rom(const double p[4][2], double u, double out[2]) {
  double t[4] = {0.0, 0.0, 0.0, 0.0};
  for (int i = 1; i < 4; ++i)
    t[i] =
        t[i - 1] + std::max(1e-6, std::sqrt(norm2d(p[i][0] - p[i - 1][0], p[i][1] - p[i - 1][1])));
  const double tt = t[1] + u * (t[2] - t[1]);
  auto lerp = [](const double* a, const double* b, double ta, double tb, double x, double* r) {
    const double w = (x - ta) / (tb - ta);
    r[0] = a[0] + w * (b[0] - a[0]);
    r[1] = a[1] + w * (b[1] - a[1]);
  };
  double a1[2], a2[2], a3[2], b1[2], b2[2];
  lerp(p[0], p[1], t[0], t[1], tt, a1);
  lerp(p[1], p[2], t[1], t[2], tt, a2);
  lerp(p[2], p[3], t[2], t[3], tt, a3);
  lerp(a1, a2, t[0], t[2], tt, b1);
  lerp(a2, a3, t[1], t[3], tt, b2);
  lerp(b1, b2, t[1], t[2], tt, out);
}

}  // namespace shark
