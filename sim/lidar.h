// Ray-cast LiDAR against the 3-D scene: cones with their real shapes (FS small
// cone 228 x 228 x 325 mm, big cone 285 x 285 x 505 mm, white/black stripes of
// other reflectivity), the ground (flat, sloped and gently undulating) and
// boxes a scenario places. A spinning multi-channel sensor: each azimuth
// column fires at its own time, from where the car is at that time (motion
// distortion), so the simulator steps it with the physics.
#pragma once

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "autonomy/io.h"
#include "common/rng.h"
#include "sim/faults.h"
#include "sim/world.h"

namespace shark::sim {

// A box obstacle standing on the ground (a barrier, a marshal post).
struct SceneBox {
  double x_m = 0.0, y_m = 0.0, yaw_rad = 0.0;
  double length_m = 1.0, width_m = 1.0, height_m = 1.0;
  double reflectivity = 0.5;  // 0..1
};

// The ground height z(x, y) = slope_x * x + slope_y * y
//   + undulation_amplitude_m * sin(2 pi x / L) * cos(2 pi y / L).
struct GroundConfig {
  double slope_x = 0.0;  // dz/dx (rise over run)
  double slope_y = 0.0;
  double undulation_amplitude_m = 0.0;
  double undulation_wavelength_m = 25.0;
  double reflectivity = 0.15;  // asphalt
  double height(double x, double y) const;
};

struct SceneConfig {
  GroundConfig ground;
  std::vector<SceneBox> boxes;
  double cone_reflectivity = 0.6;         // coloured body
  double cone_stripe_reflectivity = 0.9;  // white/black stripe band (retro-reflective tape)
};

struct LidarConfig {
  int channels = 16;
  std::vector<double> elevations_rad;  // per channel, low to high; empty: uniform min..max
  double min_elevation_rad = -0.2617993877991494;        // -15 deg
  double max_elevation_rad = 0.2617993877991494;         // +15 deg
  double azimuth_resolution_rad = 0.003490658503988659;  // 0.2 deg
  double rate_hz = 10.0;                                 // revolutions per second
  double max_range_m = 100.0;
  double min_range_m = 0.5;
  autonomy::SensorMount mount{1.0, 0.0, 0.75, 0.0, 0.0, 0.0};  // on the main hoop / nose
  double range_noise_m = 0.02;                                 // 1-sigma
  double dropout_probability = 0.0;                            // per ray, returns lost at random
  double beam_divergence_rad = 0.003;  // full angle; widens the footprint (edge hits)
  bool motion_distortion = true;       // false: the whole scan from the pose at its start
  FaultSchedule faults;
};

// The cone shapes the ray caster uses, after the FS cone specification
// (FSG Competition Handbook, "Cones": small cone 228 x 228 mm base, 325 mm
// high; big cone 285 x 285 mm base, 505 mm high). Modelled as a square base
// plate (aligned with the world axes: cones carry no yaw) under a right
// circular frustum; the body radii and the plate thickness are our reading of
// the pictured cones, not rule text. Stripe bands are fractions of the body
// height above the plate: one band on small cones, two on big cones.
struct ConeShape {
  double base_half_m;      // half side of the square base plate
  double base_height_m;    // plate thickness
  double bottom_radius_m;  // frustum radius at the plate top
  double top_radius_m;     // frustum radius at the top (flat cap)
  double height_m;         // ground to top
  double stripe_lo[2];     // stripe bands (fraction of the body height), lo < hi
  double stripe_hi[2];     // a band with lo == hi is absent
};
const ConeShape& cone_shape(tracks::ConeRole role);

// "vlp16" (16 ch, +-15 deg, 0.2 deg at 10 Hz, 100 m), "hdl32" (32 ch,
// -30.67..+10.67 deg), "os64" (64 ch, +-22.5 deg). Throws on an unknown name.
LidarConfig lidar_preset(const std::string& name);

class LidarSim {
 public:
  LidarSim(const LidarConfig& cfg, const SceneConfig& scene);
  ~LidarSim();
  // Fires the columns whose time falls in the physics step that just ended
  // (world.time_s() - dt, world.time_s()]; returns a scan when a revolution
  // completes (and the faults let it through). Column k of revolution r fires
  // at (r N + k) / (N rate_hz), N = columns(), from the car's pose
  // interpolated between the last two steps; revolutions start at t = 0
  // looking backwards and sweep clockwise. Faults are judged at the time a
  // revolution completes; a delayed scan comes out of a later step().
  std::optional<autonomy::LidarScan> step(const World& world, Rng& rng);
  // Back to the state of a new LidarSim (no revolution begun, no scan
  // queued), keeping what depends only on the config and the cones (the
  // direction tables and the cone grid): the same scans as a new one, built
  // cheaper. For tools that take one revolution now and then.
  void restart();
  // One ray in world frame against the scene (cones as placed in `world`;
  // compares them with the stored grid first, O(cones)): distance to the
  // first hit within max_range_m, or nullopt. For tests and tools.
  struct Hit {
    double range_m;
    double intensity;
  };
  std::optional<Hit> cast(const World& world, const double origin[3], const double dir[3]) const;
  // A whole revolution at once from the car's current pose (a car at rest:
  // no motion distortion, no faults), stamped world.time_s(). For tests,
  // tools and the benchmark; noise and dropouts as configured.
  autonomy::LidarScan scan_now(const World& world, Rng& rng) const;
  int columns() const;  // azimuth columns per revolution
  const LidarConfig& config() const { return cfg_; }

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  LidarConfig cfg_;
};

}  // namespace shark::sim
