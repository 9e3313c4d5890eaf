#include "autonomy/planning/speed_profile.h"

#include <algorithm>
#include <cmath>
#include "common/math.h"

namespace shark::autonomy {

namespace {

double seg_len(const PathPoint& a, const PathPoint& b) {
  return norm2d(b.x_m - a.x_m, b.y_m - a.y_m);
}

}  // namespace

double circumcircle_curvature(const PathPoint& a, const PathPoint& b, const PathPoint& c) {
  const double abx = b.x_m - a.x_m, aby = b.y_m - a.y_m;
  const double bcx = c.x_m - b.x_m, bcy = c.y_m - b.y_m;
  const double denom = seg_len(a, b) * seg_len(b, c) * seg_len(a, c);
  if (denom < 1e-12) return 0.0;
  return 2.0 * (abx * bcy - aby * bcx) / denom;
}

void speed_profile(const std::vector<PathPoint>& path, const SpeedProfileConfig& cfg,
                   double current_speed_mps, bool closed, std::vector<double>& v) {
  const std::size_t n = path.size();
  v.assign(n, cfg.max_speed_mps);
  if (n == 0) return;
  // |kappa| per point, for the friction ellipse (reused buffer: the stack
  // calls this every control step).
  thread_local std::vector<double> kappa_abs;
  kappa_abs.assign(n, 0.0);
  // Stencil half-width in points: spans ~curvature_stencil_m so that a path
  // made of short noisy segments does not give spurious curvature spikes.
  std::size_t k = 1;
  if (n >= 3) {
    const double mean_ds = [&] {
      double len = 0.0;
      for (std::size_t i = 1; i < n; ++i) len += seg_len(path[i - 1], path[i]);
      return len / static_cast<double>(n - 1);
    }();
    if (mean_ds > 1e-9) {
      k = static_cast<std::size_t>(std::lround(cfg.curvature_stencil_m / mean_ds));
      k = std::clamp<std::size_t>(k, 1, std::max<std::size_t>(1, (n - 1) / 2));
    }
    for (std::size_t i = 0; i < n; ++i) {
      // Open paths: near the ends the stencil is shifted inwards.
      const std::size_t ib = closed ? i : std::clamp(i, k, n - 1 - k);
      const std::size_t ia = closed ? (i + n - k) % n : ib - k;
      const std::size_t ic = closed ? (i + k) % n : ib + k;
      const double kappa = std::abs(circumcircle_curvature(path[ia], path[ib], path[ic]));
      kappa_abs[i] = kappa;
      double a_lat = cfg.max_lat_accel_mps2;
      if (cfg.max_steer_rad > 0.0) {
        const double left = (cfg.max_steer_rad - std::atan(cfg.wheelbase_m * kappa)) /
                            (std::max(1e-6, cfg.steer_reserve) * cfg.max_steer_rad);
        a_lat *= std::clamp(left, 0.1, 1.0);
      }
      if (kappa > 1e-9) v[i] = std::min(v[i], std::sqrt(a_lat / kappa));
    }
  }

  auto ds = [&](std::size_t i, std::size_t j) { return seg_len(path[i], path[j]); };
  // The share of a longitudinal limit left at point i at speed u.
  const double grip = cfg.friction_accel_mps2;
  auto left = [&](std::size_t i, double u, double a_max) {
    if (!(grip > 0.0)) return a_max;
    const double lat = u * u * kappa_abs[i] / grip;
    return lat >= 1.0 ? 0.0 : a_max * std::sqrt(1.0 - lat * lat);
  };
  if (closed) {
    // Two sweeps round the loop so limits carry across the seam.
    for (int sweep = 0; sweep < 2; ++sweep)
      for (std::size_t m = 0; m < n; ++m) {
        const std::size_t i = m, j = (m + 1) % n;
        v[j] = std::min(
            v[j], std::sqrt(v[i] * v[i] + 2.0 * left(i, v[i], cfg.max_accel_mps2) * ds(i, j)));
      }
    for (int sweep = 0; sweep < 2; ++sweep)
      for (std::size_t m = n; m-- > 0;) {
        const std::size_t i = m, j = (m + 1) % n;
        v[i] = std::min(
            v[i], std::sqrt(v[j] * v[j] + 2.0 * left(j, v[j], cfg.max_decel_mps2) * ds(i, j)));
      }
    return;
  }
  v[0] = std::min(v[0], std::max(0.0, current_speed_mps));
  for (std::size_t i = 1; i < n; ++i)
    v[i] =
        std::min(v[i], std::sqrt(v[i - 1] * v[i - 1] +
                                 2.0 * left(i - 1, v[i - 1], cfg.max_accel_mps2) * ds(i - 1, i)));
  v[n - 1] = std::min(v[n - 1], std::max(0.0, cfg.end_speed_mps));
  for (std::size_t i = n - 1; i-- > 0;)
    v[i] =
        std::min(v[i], std::sqrt(v[i + 1] * v[i + 1] +
                                 2.0 * left(i + 1, v[i + 1], cfg.max_decel_mps2) * ds(i, i + 1)));
}

std::vector<double> speed_profile(const std::vector<PathPoint>& path, const SpeedProfileConfig& cfg,
                                  double current_speed_mps, bool closed) {
  std::vector<double> v;
  speed_profile(path, cfg, current_speed_mps, closed, v);
  return v;
}

}  // namespace shark::autonomy
