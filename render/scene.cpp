#include "render/scene.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <stdexcept>
#include <string>

namespace shark::render {

namespace {

constexpr double kPi = std::numbers::pi;

// Same numbers as sim/lidar.cpp (kSmallCone, kBigCone); a scenarios test
// checks they agree. Stripe bands are the camera's (see scene.h).
constexpr ConeDims kSmallOneBand{0.114, 0.025, 0.095, 0.025, 0.325, 1, {0.40, 0.0}, {0.60, 0.0}};
constexpr ConeDims kSmallTwoBands{0.114, 0.025, 0.095, 0.025, 0.325, 2, {0.30, 0.58}, {0.42, 0.70}};
constexpr ConeDims kBig{0.1425, 0.030, 0.125, 0.030, 0.505, 2, {0.30, 0.60}, {0.45, 0.75}};

float clamp01(double v) { return static_cast<float>(std::clamp(v, 0.0, 1.0)); }

bool rgb_ok(const Rgb& c) {
  for (float v : c)
    if (!(v >= 0.0f && v <= 1.0f)) return false;
  return true;
}

}  // namespace

bool is_big(tracks::ConeColor c) { return c == tracks::ConeColor::BigOrange; }

const ConeDims& cone_dims(tracks::ConeColor c) {
  switch (c) {
    case tracks::ConeColor::BigOrange:
      return kBig;
    case tracks::ConeColor::Orange:
      return kSmallTwoBands;
    default:
      return kSmallOneBand;
  }
}

// Reflectances picked to look like the cones in FS photographs under the
// renderer's default light (not measured).
Rgb body_rgb(tracks::ConeColor c) {
  switch (c) {
    case tracks::ConeColor::Blue:
      return {0.04f, 0.20f, 0.70f};
    case tracks::ConeColor::Yellow:
      return {0.95f, 0.78f, 0.04f};
    case tracks::ConeColor::Red:
      return {0.78f, 0.06f, 0.05f};
    case tracks::ConeColor::Orange:
    case tracks::ConeColor::BigOrange:
      return {1.00f, 0.40f, 0.04f};
  }
  return {0.5f, 0.5f, 0.5f};
}

Rgb stripe_rgb(tracks::ConeColor c) {
  if (c == tracks::ConeColor::Yellow) return {0.05f, 0.05f, 0.05f};
  return {0.92f, 0.92f, 0.92f};
}

double lying_tilt_rad(tracks::ConeColor c) {
  const ConeDims& d = cone_dims(c);
  return 0.5 * kPi + std::atan((d.plate_half_m - d.top_radius_m) / (d.height_m - d.plate_height_m));
}

std::array<std::array<double, 2>, 4> marker_corners(const GroundMarker& m) {
  const double c = std::cos(m.yaw_rad), s = std::sin(m.yaw_rad);
  const double l = 0.5 * m.length_m, w = 0.5 * m.width_m;
  // Local (along, across) offsets, counter-clockwise seen from above.
  const double diamond[4][2] = {{l, 0.0}, {0.0, w}, {-l, 0.0}, {0.0, -w}};
  const double rect[4][2] = {{l, -w}, {l, w}, {-l, w}, {-l, -w}};
  std::array<std::array<double, 2>, 4> out{};
  for (int i = 0; i < 4; ++i) {
    const double* o = m.diamond ? diamond[i] : rect[i];
    out[static_cast<std::size_t>(i)] = {m.x_m + c * o[0] - s * o[1], m.y_m + s * o[0] + c * o[1]};
  }
  return out;
}

void validate(const Appearance& a) {
  auto bad = [](const std::string& what) { throw std::invalid_argument("Appearance: " + what); };
  if (!std::isfinite(a.sun_azimuth_rad)) bad("sun_azimuth_rad must be finite");
  if (!(a.sun_elevation_rad >= -0.5 * kPi && a.sun_elevation_rad <= 0.5 * kPi))
    bad("sun_elevation_rad must be in [-pi/2, pi/2]");
  if (!(a.sun_intensity >= 0.0 && a.sun_intensity <= 1.5)) bad("sun_intensity must be in [0, 1.5]");
  if (!(a.ambient >= 0.0 && a.ambient <= 1.0)) bad("ambient must be in [0, 1]");
  if (!rgb_ok(a.sun_rgb) || !rgb_ok(a.ground_rgb) || !rgb_ok(a.sky_horizon_rgb) ||
      !rgb_ok(a.sky_zenith_rgb))
    bad("colours must be in [0, 1]");
  if (!(a.ground_contrast >= 0.0 && a.ground_contrast <= 1.0))
    bad("ground_contrast must be in [0, 1]");
  if (!(a.ground_texture_m >= 0.5 && a.ground_texture_m <= 100.0))
    bad("ground_texture_m must be in [0.5, 100]");
  if (!(a.exposure > 0.0 && a.exposure <= 4.0)) bad("exposure must be in (0, 4]");
  if (!(a.noise_sigma_dn >= 0.0 && a.noise_sigma_dn <= 50.0))
    bad("noise_sigma_dn must be in [0, 50]");
}

void validate(const AppearanceRanges& r) {
  auto bad = [](const std::string& what) {
    throw std::invalid_argument("AppearanceRanges: " + what);
  };
  auto range = [&](double lo, double hi, double min, double max, const char* name) {
    if (!(lo >= min && hi <= max && lo <= hi))
      bad(std::string(name) + " needs " + std::to_string(min) +
          " <= min <= max <= " + std::to_string(max));
  };
  range(r.sun_elevation_min_rad, r.sun_elevation_max_rad, 0.0, 0.5 * kPi, "sun_elevation");
  range(r.sun_intensity_min, r.sun_intensity_max, 0.0, 1.5, "sun_intensity");
  range(r.ambient_min, r.ambient_max, 0.0, 1.0, "ambient");
  range(r.ground_grey_min, r.ground_grey_max, 0.0, 1.0, "ground_grey");
  range(r.ground_contrast_min, r.ground_contrast_max, 0.0, 1.0, "ground_contrast");
  range(r.ground_texture_min_m, r.ground_texture_max_m, 0.5, 100.0, "ground_texture");
  range(r.exposure_min, r.exposure_max, 1e-3, 4.0, "exposure");
  range(r.noise_min_dn, r.noise_max_dn, 0.0, 50.0, "noise");
  for (double s : {r.ground_tint_sigma, r.sky_tint_sigma, r.cone_tint_sigma})
    if (!(s >= 0.0 && s <= 0.5)) bad("tint sigmas must be in [0, 0.5]");
  if (!(r.knocked_probability >= 0.0 && r.knocked_probability <= 1.0 &&
        r.moved_probability >= 0.0 && r.moved_probability <= 1.0))
    bad("probabilities must be in [0, 1]");
  if (!(r.moved_max_m >= 0.0 && r.moved_max_m <= 5.0)) bad("moved_max_m must be in [0, 5]");
}

Appearance draw_appearance(const AppearanceRanges& r, Rng& rng) {
  validate(r);
  Appearance a;
  a.sun_azimuth_rad = rng.uniform(-kPi, kPi);
  a.sun_elevation_rad = rng.uniform(r.sun_elevation_min_rad, r.sun_elevation_max_rad);
  a.sun_intensity = rng.uniform(r.sun_intensity_min, r.sun_intensity_max);
  a.ambient = rng.uniform(r.ambient_min, r.ambient_max);
  // Low sun: warmer light.
  const double warm = 1.0 - a.sun_elevation_rad / (0.5 * kPi);
  a.sun_rgb = {1.0f, clamp01(1.0 - 0.12 * warm), clamp01(0.98 - 0.3 * warm)};
  const double grey = rng.uniform(r.ground_grey_min, r.ground_grey_max);
  for (int c = 0; c < 3; ++c)
    a.ground_rgb[c] = clamp01(grey * (1.0 + rng.normal(0.0, r.ground_tint_sigma)));
  a.ground_contrast = rng.uniform(r.ground_contrast_min, r.ground_contrast_max);
  a.ground_texture_m = rng.uniform(r.ground_texture_min_m, r.ground_texture_max_m);
  a.ground_seed = rng.next_u64();
  const Appearance def;
  for (int c = 0; c < 3; ++c) {
    a.sky_horizon_rgb[c] =
        clamp01(def.sky_horizon_rgb[c] * (1.0 + rng.normal(0.0, r.sky_tint_sigma)));
    a.sky_zenith_rgb[c] =
        clamp01(def.sky_zenith_rgb[c] * (1.0 + rng.normal(0.0, r.sky_tint_sigma)));
  }
  a.exposure = rng.uniform(r.exposure_min, r.exposure_max);
  a.noise_sigma_dn = rng.uniform(r.noise_min_dn, r.noise_max_dn);
  a.noise_seed = rng.next_u64();
  return a;
}

void vary_cones(std::vector<SceneCone>& cones, const AppearanceRanges& r, Rng& rng) {
  validate(r);
  for (SceneCone& c : cones) {
    // Every cone draws the same count, so one cone's fate does not shift the
    // next cone's numbers.
    const double t0 = rng.normal(), t1 = rng.normal(), t2 = rng.normal();
    const double u_knock = rng.uniform(), u_move = rng.uniform();
    const double dir = rng.uniform(-kPi, kPi), dist = rng.uniform(0.0, r.moved_max_m);
    auto jitter = [&](float v, double n) {
      return static_cast<float>(std::clamp(v * (1.0 + r.cone_tint_sigma * n), 0.0, 2.0));
    };
    c.tint = {jitter(c.tint[0], t0), jitter(c.tint[1], t1), jitter(c.tint[2], t2)};
    if (u_move < r.moved_probability || u_knock < r.knocked_probability) {
      c.x_m += dist * std::cos(dir);
      c.y_m += dist * std::sin(dir);
      c.yaw_rad = dir;
    }
    if (u_knock < r.knocked_probability) c.tilt_rad = lying_tilt_rad(c.color);
  }
}

std::vector<SceneCone> cones_from_track(const tracks::Track& track) {
  std::vector<SceneCone> out;
  out.reserve(track.cones.size());
  for (const tracks::Cone& c : track.cones) {
    SceneCone s;
    s.x_m = c.x_m;
    s.y_m = c.y_m;
    s.color = tracks::cone_color(c.role, track.scheme);
    out.push_back(s);
  }
  return out;
}

}  // namespace shark::render
