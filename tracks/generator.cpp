// Random closed tracks: K control points at random angles and radii around a
// circle, a periodic uniform cubic B-spline through their polygon (C2, so
// curvature is continuous), scaled to a random lap length. Candidates with a
// corner tighter than min_corner_radius, or with two parts of the track
// closer than a track width plus clearance, are rejected; every accepted
// track is re-checked against the rules before it is returned.
#include "tracks/generator.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <stdexcept>
#include <string>

#include "common/math.h"
#include "common/rng.h"
#include "tracks/geometry.h"

namespace shark::tracks {

using geom::Vec2;

namespace {

constexpr double kPi = std::numbers::pi;
constexpr double kSpacing = 0.5;  // centerline sample spacing [m]

void validate(const GeneratorConfig& c) {
  auto bad = [](const std::string& m) { throw std::invalid_argument("generator: " + m); };
  if (!(c.width_m > 0.0)) bad("width_m must be > 0");
  if (c.width_m < c.rules.min_width_m)
    bad("width_m " + std::to_string(c.width_m) + " is below the rules' min width " +
        std::to_string(c.rules.min_width_m));
  if (!(c.cone_spacing_m > 0.0) || c.cone_spacing_m > c.rules.max_cone_gap_m)
    bad("cone_spacing_m must be in (0, rules max cone gap " +
        std::to_string(c.rules.max_cone_gap_m) + "]");
  if (!(c.min_length_m > 0.0) || c.max_length_m < c.min_length_m)
    bad("need 0 < min_length_m <= max_length_m");
  if (!(c.min_corner_radius_m > c.width_m / 2.0 + 0.5))
    bad("min_corner_radius_m must exceed half the width plus 0.5 m");
  if (2.0 * (c.min_corner_radius_m + c.width_m / 2.0) < c.rules.min_hairpin_outer_diameter_m)
    bad("min_corner_radius_m too small for the rules' hairpin outer diameter");
  if (c.max_attempts < 1) bad("max_attempts must be >= 1");
}

// Periodic uniform cubic B-spline of the control polygon, `per` samples per span.
std::vector<Vec2> bspline(const std::vector<Vec2>& P, int per) {
  const std::size_t K = P.size();
  std::vector<Vec2> out;
  out.reserve(K * static_cast<std::size_t>(per));
  for (std::size_t i = 0; i < K; ++i) {
    const Vec2& p0 = P[(i + K - 1) % K];
    const Vec2& p1 = P[i];
    const Vec2& p2 = P[(i + 1) % K];
    const Vec2& p3 = P[(i + 2) % K];
    for (int k = 0; k < per; ++k) {
      const double t = static_cast<double>(k) / per;
      const double t2 = t * t, t3 = t2 * t;
      const double b0 = (1 - t) * (1 - t) * (1 - t) / 6.0;
      const double b1 = (3 * t3 - 6 * t2 + 4) / 6.0;
      const double b2 = (-3 * t3 + 3 * t2 + 3 * t + 1) / 6.0;
      const double b3 = t3 / 6.0;
      out.push_back(b0 * p0 + b1 * p1 + b2 * p2 + b3 * p3);
    }
  }
  return out;
}

// Two parts of the loop far apart along s but close in the plane would put
// their cones next to each other.
bool too_close(const std::vector<CenterlinePoint>& cl, double min_dist, double min_sep_s,
               double L) {
  const std::size_t n = cl.size();
  const std::size_t step = 4;
  for (std::size_t i = 0; i < n; i += step)
    for (std::size_t j = i + step; j < n; j += step) {
      double sep = cl[j].s_m - cl[i].s_m;
      sep = std::min(sep, L - sep);
      if (sep < min_sep_s) continue;
      if (norm2d(cl[i].x_m - cl[j].x_m, cl[i].y_m - cl[j].y_m) < min_dist) return true;
    }
  return false;
}

}  // namespace

Track generate_track(std::uint64_t seed, const GeneratorConfig& cfg) {
  validate(cfg);
  double lo = cfg.min_length_m, hi = cfg.max_length_m;
  if (cfg.rules.check_lap_length) {
    lo = std::max(lo, cfg.rules.min_lap_length_m + 1.0);
    hi = std::min(hi, cfg.rules.max_lap_length_m - 1.0);
    if (hi < lo)
      throw std::invalid_argument(
          "generator: length range does not overlap the rules' lap length range");
  }
  const double half = cfg.width_m / 2.0;
  Rng master(seed);
  for (int attempt = 0; attempt < cfg.max_attempts; ++attempt) {
    Rng rng = master.fork();
    const double target = rng.uniform(lo, hi);
    const auto K = static_cast<std::size_t>(rng.uniform_int(6, 12));
    std::vector<Vec2> ctrl(K);
    for (std::size_t k = 0; k < K; ++k) {
      const double a =
          2.0 * kPi * (static_cast<double>(k) + rng.uniform(-0.35, 0.35)) / static_cast<double>(K);
      const double r = rng.uniform(0.35, 1.0);
      ctrl[k] = r * Vec2(std::cos(a), std::sin(a));
    }
    const bool clockwise = rng.bernoulli(0.5);
    std::vector<Vec2> curve = bspline(ctrl, 80);
    const double scale = target / geom::polyline_length(curve, true);
    std::vector<CenterlinePoint> raw(curve.size());
    for (std::size_t i = 0; i < curve.size(); ++i) {
      raw[i].x_m = scale * curve[i].x();
      raw[i].y_m = scale * curve[i].y();
      raw[i].width_left_m = raw[i].width_right_m = half;
    }
    if (clockwise) std::reverse(raw.begin(), raw.end());
    auto cl = resample_centerline(raw, true, kSpacing);
    double kmax = 0.0;
    for (const auto& p : cl) kmax = std::max(kmax, std::abs(p.curvature_1pm));
    if (kmax * cfg.min_corner_radius_m > 1.0) continue;
    const double L = static_cast<double>(cl.size()) * (cl[1].s_m - cl[0].s_m);
    const double clear = cfg.width_m + 3.0;
    if (too_close(cl, clear, 3.0 * clear, L)) continue;
    // Start line on the straightest 20 m of the lap.
    const std::size_t n = cl.size();
    const std::size_t w = 20;
    std::size_t best = 0;
    double best_k = 1e18;
    for (std::size_t i = 0; i < n; ++i) {
      double sum = 0.0;
      for (std::size_t j = 0; j <= 2 * w; ++j)
        sum += std::abs(cl[(i + n - w + j) % n].curvature_1pm);
      if (sum < best_k) {
        best_k = sum;
        best = i;
      }
    }
    std::rotate(cl.begin(), cl.begin() + static_cast<long>(best), cl.end());
    cl = resample_centerline(cl, true, kSpacing);
    Track t = geom::track_from_loop("generated_" + std::to_string(seed), cl, cfg.cone_spacing_m,
                                    cfg.scheme, 6.0);
    if (check_rules(t, cfg.rules).empty()) return t;
  }
  throw std::runtime_error("generator: no valid track for seed " + std::to_string(seed) +
                           " within " + std::to_string(cfg.max_attempts) + " attempts");
}

}  // namespace shark::tracks
