// What the camera sees: cones (real FS sizes, colours and stripes of both
// schemes), a textured ground, the sky and the sun; and the variations that
// make training data varied, drawn from a shark::Rng.
//
// Cone geometry (same dimensions as the LiDAR's, sim/lidar.cpp, after the FSG
// Competition Handbook "Cones"; the body radii and plate thickness are our
// reading of pictured cones): a square base plate under a frustum with a flat
// cap. Small cone: plate 228 x 228 x 25 mm, body diameter 190 mm at the plate
// to 50 mm at the top, 325 mm high. Big cone: plate 285 x 285 x 30 mm, body
// 250 mm to 60 mm, 505 mm high. Stripes (fractions of the body height above
// the plate): blue and yellow one band at 40..60 % (white on blue, black on
// yellow); FSAC red one white band at 40..60 % (our choice: the FSAC rules
// picture red cones with a white band); small orange two white bands at
// 30..42 % and 58..70 %; big orange two white bands at 30..45 % and 60..75 %.
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include "common/rng.h"
#include "tracks/track.h"

namespace shark::render {

using Rgb = std::array<float, 3>;  // linear 0..1 reflectance / light colour

struct ConeDims {
  double plate_half_m;     // half side of the square base plate
  double plate_height_m;   // plate thickness
  double bottom_radius_m;  // body radius at the plate top
  double top_radius_m;     // body radius at the cap
  double height_m;         // ground to cap
  int bands;               // stripe bands (1 or 2)
  double band_lo[2];       // fraction of the body height above the plate
  double band_hi[2];
};
bool is_big(tracks::ConeColor c);
const ConeDims& cone_dims(tracks::ConeColor c);
Rgb body_rgb(tracks::ConeColor c);
Rgb stripe_rgb(tracks::ConeColor c);
// The tilt at which a cone lies on its side (plate edge and cap rim on the
// ground): pi/2 + atan((plate_half - top_radius) / (height - plate_height)).
double lying_tilt_rad(tracks::ConeColor c);

struct SceneCone {
  double x_m = 0.0, y_m = 0.0;  // world position of the base centre
  double yaw_rad = 0.0;         // plate orientation; the direction a tilted cone falls
  double tilt_rad = 0.0;        // 0 upright; lying_tilt_rad(): knocked over
  tracks::ConeColor color = tracks::ConeColor::Blue;
  Rgb tint{1.0f, 1.0f, 1.0f};  // multiplies the cone's colours (slight variation)
  bool knocked_over() const { return tilt_rad > 0.5; }
};

// Lighting, ground, sky and sensor settings of one frame.
struct Appearance {
  double sun_azimuth_rad = 0.8;    // world frame, counter-clockwise from +x (east)
  double sun_elevation_rad = 0.9;  // above the horizon
  double sun_intensity = 0.75;     // direct light on a surface facing the sun (0..1.5)
  double ambient = 0.45;           // sky light on every surface (0..1)
  Rgb sun_rgb{1.0f, 0.97f, 0.92f};
  Rgb ground_rgb{0.40f, 0.40f, 0.41f};  // asphalt reflectance, texture mean
  double ground_contrast = 0.35;        // texture amplitude relative to the mean (0..1)
  double ground_texture_m = 6.0;        // [m] side of one texture tile on the ground
  std::uint64_t ground_seed = 1;        // texture placement (offset, rotation)
  Rgb sky_horizon_rgb{0.80f, 0.86f, 0.93f};
  Rgb sky_zenith_rgb{0.30f, 0.50f, 0.85f};
  double exposure = 1.0;        // multiplies every light (auto-exposure error)
  double noise_sigma_dn = 1.0;  // [DN] shot/read noise on top of the camera's own
  std::uint64_t noise_seed = 1;
};

// A flat mark painted on the ground (calibration targets, `shark calibrate
// camera`): a diamond (rhombus) or rectangle centred at (x_m, y_m) in the
// world, length_m along its yaw direction and width_m across it, lit like
// the ground (Lambert, same light) in its own reflectance. Drawn on the
// ground under the cones; not in the id pass (it hides no cone).
struct GroundMarker {
  double x_m = 0.0, y_m = 0.0;  // world position of the centre
  double yaw_rad = 0.0;         // direction of length_m
  double length_m = 1.0;        // [m] diagonal (diamond) or side (rectangle) along yaw
  double width_m = 0.4;         // [m] across yaw
  bool diamond = true;          // false: rectangle
  Rgb rgb{1.0f, 1.0f, 1.0f};    // reflectance (white paint)
};

struct Scene {
  std::vector<SceneCone> cones;  // the label pass names cones by index here
  Appearance look;
  std::vector<GroundMarker> markers;  // usually none
};

// The four ground corners of a marker (world, counter-clockwise from the
// front tip / front-left corner).
std::array<std::array<double, 2>, 4> marker_corners(const GroundMarker& m);

// Throws std::invalid_argument naming the field.
void validate(const Appearance& a);

// Ranges the dataset draws from (uniform unless said).
struct AppearanceRanges {
  double sun_elevation_min_rad = 0.25, sun_elevation_max_rad = 1.35;
  double sun_intensity_min = 0.35, sun_intensity_max = 1.0;
  double ambient_min = 0.25, ambient_max = 0.6;
  double ground_grey_min = 0.22, ground_grey_max = 0.55;  // asphalt to concrete
  double ground_tint_sigma = 0.04;                        // per channel, relative (N(0, s))
  double ground_contrast_min = 0.15, ground_contrast_max = 0.6;
  double ground_texture_min_m = 3.0, ground_texture_max_m = 10.0;  // [m]
  double sky_tint_sigma = 0.06;  // per channel, relative, on the default sky
  double exposure_min = 0.7, exposure_max = 1.35;
  double noise_min_dn = 0.0, noise_max_dn = 4.0;  // [DN]
  double cone_tint_sigma = 0.05;                  // per cone and channel, relative (N(0, s))
  double knocked_probability = 0.02;              // per cone: lying on its side
  double moved_probability = 0.03;                // per cone: pushed a little
  double moved_max_m = 0.4;                       // [m] largest push
};
void validate(const AppearanceRanges& r);

Appearance draw_appearance(const AppearanceRanges& r, Rng& rng);
// Cone colour variation, knocked over and moved cones, in place.
void vary_cones(std::vector<SceneCone>& cones, const AppearanceRanges& r, Rng& rng);

// The track's cones upright where they were placed, coloured by its scheme.
std::vector<SceneCone> cones_from_track(const tracks::Track& track);

}  // namespace shark::render
