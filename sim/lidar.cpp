// Ray-cast LiDAR. Model (see sim/lidar.h for the scene):
//
// Sensor. Channel i has elevation e_i, column k (k = 0..N-1, N = round(2 pi /
// azimuth_resolution)) has azimuth a_k = pi - 2 pi k / N: the head spins
// clockwise seen from above (as Velodyne and Ouster units do) and a
// revolution starts and ends looking backwards, so the seam is behind the
// car. Column k of revolution r fires at t = (r N + k) / (N rate_hz). The
// sensor pose at a firing is the car's pose interpolated linearly between the
// last two physics steps, composed with the mount (R = Rz(yaw) Rz(mount yaw)
// Ry(mount pitch) Rx(mount roll), z from the ground under the CoG); the car
// body is flat (no pitch/roll from the ground slope). A point is the measured
// range along the beam, in the sensor frame at its own firing.
//
// Range: r = r_true + sigma n, n ~ N(0, 1) (a ziggurat draw on a SplitMix64
// stream per column, seeded by one draw of the passed Rng), sigma =
// range_noise_m (times the NoiseScaled fault factor); a ray is lost with
// dropout_probability; returns outside [min_range_m, max_range_m] are
// dropped.
//
// Beam divergence (simple footprint model): the beam is a cone of full angle
// beam_divergence_rad, so at range t its footprint radius is t * div / 2. A
// ray whose axis misses a cone body by less than that still returns from the
// cone's silhouette, at the range of the ray's closest horizontal approach to
// the cone axis, with the intensity scaled by the overlapping fraction
// (1 - miss / footprint) and a grazing incidence. The ground and boxes are
// large; no footprint is modelled for them.
//
// Intensity: I = 255 rho w (0.2 + 0.8 |cos theta|) / (1 + t / 50 m), rho the
// material reflectivity (cone body or stripe, ground, box), theta the angle
// between beam and surface normal, w the footprint fraction (1 for a direct
// hit): a Lambertian-like term with a floor (retro-reflective tape and
// diffuse paint both return at grazing angles) and a gentle range falloff
// (real units compensate most of the 1/r^2).
//
// Ground: z = sx x + sy y + A sin(2 pi x / L) cos(2 pi y / L). For A = 0 the
// plane is intersected analytically. Otherwise the ray's height above the
// plane bounds the hit to where it is within +-A of the plane; that interval
// is marched in steps of L / 16 of horizontal travel to the first sign change
// of (ray z - ground z), then refined by Newton steps safeguarded with
// bisection. (A ray grazing a bump between two samples can miss it: with
// gentle undulation the error is a few mm of height.)
//
// Cones live in a uniform 2-D grid (cells of 1 m, each cone listed in every
// cell its footprint plus the divergence margin overlaps). A ray walks the
// grid with Amanatides & Woo's DDA ("A Fast Voxel Traversal Algorithm for Ray
// Tracing", Eurographics 1987) only over the part of its path that is below
// the tallest cone and before the ground hit; it stops at the first cell whose
// exit lies beyond the nearest hit found. With a level mount the rays of a
// column share one pick of the cones near the column's line, found by
// azimuth (see Fan) instead of the grid. Both only choose which cones a ray
// is tested against (always a superset of those it can hit), and a cone's
// test gives the same result whatever was tested before it, so they change
// speed, not a bit of a scan. The grid and the fan are rebuilt when any
// cone's position differs from the stored one (checked once per step or
// cast).
#include "sim/lidar.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <deque>
#include <limits>
#include <numbers>
#include <stdexcept>
#include <utility>

namespace shark::sim {

namespace {

constexpr double kPi = std::numbers::pi;
constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kTEps = 1e-9;  // hits closer than this to the origin are self-hits
// Grid cell side: 0.5..3 m measured alike on the 300-cone ring (1 m fewest
// instructions); the cones' footprints span 1..4 cells.
constexpr double kCellM = 1.0;

// Small cone (blue / yellow / small orange): plate 228 x 228 x 25 mm, body
// diameter 190 mm at the plate to 50 mm at the top, 325 mm high; one stripe
// band at 40..60 % of the body height.
constexpr ConeShape kSmallCone{0.114, 0.025, 0.095, 0.025, 0.325, {0.40, 0.0}, {0.60, 0.0}};
// Big orange cone: plate 285 x 285 x 30 mm, body diameter 250 mm to 60 mm,
// 505 mm high; two stripe bands.
constexpr ConeShape kBigCone{0.1425, 0.030, 0.125, 0.030, 0.505, {0.30, 0.60}, {0.45, 0.75}};

double wrap(double a) {
  while (a > kPi) a -= 2.0 * kPi;
  while (a < -kPi) a += 2.0 * kPi;
  return a;
}

// A cone shape with the numbers the intersection needs.
struct ShapeK {
  double half = 0.0;     // plate half side
  double plate_h = 0.0;  // plate top
  double z0 = 0.0;       // body bottom (= plate top)
  double z1 = 0.0;       // body top
  double r0 = 0.0, r1 = 0.0;
  double k = 0.0, k2 = 0.0;  // radius decrease per metre of height, and its square
  double apex = 0.0;         // height where the body's cone would close
  double outer = 0.0;        // radius of the cone's footprint (plate corners or body)
  double bound2 = 0.0;       // squared footprint radius incl. the largest divergence margin
  double inv_body = 0.0;     // 1 / body height
  double stripe_lo[2] = {0.0, 0.0}, stripe_hi[2] = {0.0, 0.0};

  ShapeK() = default;
  ShapeK(const ConeShape& s, double margin) {
    half = s.base_half_m;
    plate_h = s.base_height_m;
    z0 = s.base_height_m;
    z1 = s.height_m;
    r0 = s.bottom_radius_m;
    r1 = s.top_radius_m;
    k = (r0 - r1) / (z1 - z0);
    k2 = k * k;
    apex = z0 + r0 / k;
    outer = std::max(half * std::numbers::sqrt2, r0);
    bound2 = (outer + margin) * (outer + margin);
    inv_body = 1.0 / (z1 - z0);
    for (int i = 0; i < 2; ++i) {
      stripe_lo[i] = s.stripe_lo[i];
      stripe_hi[i] = s.stripe_hi[i];
    }
  }
  bool on_stripe(double z) const {
    const double f = (z - z0) * inv_body;
    return (f >= stripe_lo[0] && f < stripe_hi[0]) || (f >= stripe_lo[1] && f < stripe_hi[1]);
  }
};

struct ConeRec {
  double x, y, zg;  // centre and the ground height under it
  int shape;        // 0 small, 1 big
};

struct BoxRec {
  double x, y, zg, c, s, hl, hw, h, refl;
};

struct Ray {
  double o[3];
  double d[3];  // unit
  double d2;    // dx^2 + dy^2
  double inv_d2;
  double inv_len2;  // 1 / sqrt(d2)
  double inv_d[3];  // 1 / d (inf where d = 0)
};

// What a ray hit: range, cosine of incidence, reflectivity, footprint fraction.
struct HitInfo {
  double t = kInf;
  double cos_inc = 1.0;
  double refl = 0.0;
  double weight = 1.0;
};

bool is_big(tracks::ConeRole role) { return role == tracks::ConeRole::BigOrange; }

void validate(const LidarConfig& c) {
  auto bad = [](const std::string& what) { throw std::invalid_argument("LidarConfig: " + what); };
  if (c.channels < 1 || c.channels > 1024) bad("channels must be in 1..1024");
  if (!c.elevations_rad.empty()) {
    if (static_cast<int>(c.elevations_rad.size()) != c.channels)
      bad("elevations_rad has " + std::to_string(c.elevations_rad.size()) +
          " entries for channels = " + std::to_string(c.channels));
    for (std::size_t i = 0; i < c.elevations_rad.size(); ++i) {
      const double e = c.elevations_rad[i];
      if (!std::isfinite(e) || std::abs(e) >= 0.5 * kPi) bad("elevation out of (-pi/2, pi/2)");
      if (i > 0 && e <= c.elevations_rad[i - 1]) bad("elevations_rad must increase (low to high)");
    }
  } else {
    if (!(c.min_elevation_rad > -0.5 * kPi && c.max_elevation_rad < 0.5 * kPi))
      bad("min/max elevation out of (-pi/2, pi/2)");
    if (c.channels > 1 && !(c.max_elevation_rad > c.min_elevation_rad))
      bad("max_elevation_rad must exceed min_elevation_rad");
  }
  if (!(c.azimuth_resolution_rad > 1e-5 && c.azimuth_resolution_rad <= 2.0 * kPi))
    bad("azimuth_resolution_rad must be in (1e-5, 2 pi]");
  if (!(c.rate_hz > 0.0 && c.rate_hz <= 100.0)) bad("rate_hz must be in (0, 100]");
  if (!(c.min_range_m >= 0.0 && c.max_range_m > c.min_range_m && std::isfinite(c.max_range_m)))
    bad("need 0 <= min_range_m < max_range_m (finite)");
  if (!(c.range_noise_m >= 0.0)) bad("range_noise_m must be >= 0");
  if (!(c.dropout_probability >= 0.0 && c.dropout_probability <= 1.0))
    bad("dropout_probability must be in [0, 1]");
  if (!(c.beam_divergence_rad >= 0.0 && c.beam_divergence_rad < 0.1))
    bad("beam_divergence_rad must be in [0, 0.1)");
  for (const FaultWindow& w : c.faults.windows) {
    if (w.kind == FaultKind::Jump) bad("the Jump fault does not apply to a LiDAR");
    if (w.kind == FaultKind::Delayed && !(w.delay_s >= 0.0)) bad("Delayed needs delay_s >= 0");
    if (w.kind == FaultKind::RateReduced && !(w.factor >= 1.0))
      bad("RateReduced needs factor >= 1");
    if (w.kind == FaultKind::NoiseScaled && !(w.factor >= 0.0))
      bad("NoiseScaled needs factor >= 0");
  }
}

void validate(const SceneConfig& s) {
  auto bad = [](const std::string& what) { throw std::invalid_argument("SceneConfig: " + what); };
  if (!(s.ground.undulation_amplitude_m >= 0.0)) bad("ground undulation_amplitude_m must be >= 0");
  if (!(s.ground.undulation_wavelength_m > 0.0)) bad("ground undulation_wavelength_m must be > 0");
  for (const SceneBox& b : s.boxes)
    if (!(b.length_m > 0.0 && b.width_m > 0.0 && b.height_m > 0.0))
      bad("a box needs positive length, width and height");
}

}  // namespace

const ConeShape& cone_shape(tracks::ConeRole role) { return is_big(role) ? kBigCone : kSmallCone; }

double GroundConfig::height(double x, double y) const {
  double z = slope_x * x + slope_y * y;
  if (undulation_amplitude_m != 0.0) {
    const double w = 2.0 * kPi / undulation_wavelength_m;
    z += undulation_amplitude_m * std::sin(w * x) * std::cos(w * y);
  }
  return z;
}

LidarConfig lidar_preset(const std::string& name) {
  LidarConfig c;
  constexpr double deg = kPi / 180.0;
  if (name == "vlp16") {
    // Velodyne VLP-16 datasheet (63-9229): 16 channels, +15..-15 deg (2 deg
    // apart), 0.2 deg azimuth at 10 Hz, 100 m, +-3 cm typical accuracy (taken
    // as 2 sigma); user manual: divergence 3.0 mrad horizontal.
    c.channels = 16;
    c.min_elevation_rad = -15.0 * deg;
    c.max_elevation_rad = 15.0 * deg;
    c.azimuth_resolution_rad = 0.2 * deg;
    c.rate_hz = 10.0;
    c.max_range_m = 100.0;
    c.range_noise_m = 0.015;
    c.beam_divergence_rad = 0.003;
  } else if (name == "hdl32") {
    // Velodyne HDL-32E datasheet (97-0038): 32 channels, +10.67..-30.67 deg
    // (1.33 deg apart), 0.16 deg azimuth at 10 Hz, 100 m, < 2 cm accuracy.
    c.channels = 32;
    c.min_elevation_rad = -30.67 * deg;
    c.max_elevation_rad = 10.67 * deg;
    c.azimuth_resolution_rad = 0.16 * deg;
    c.rate_hz = 10.0;
    c.max_range_m = 100.0;
    c.range_noise_m = 0.01;
    c.beam_divergence_rad = 0.003;
  } else if (name == "os64") {
    // Ouster OS1-64 datasheet (rev. C): 64 channels over 45 deg (+-22.5),
    // 1024 columns at 10 Hz (0.35 deg), 120 m, +-3 cm precision at short
    // range, 0.18 deg (3.1 mrad) divergence, 0.5 m minimum range.
    c.channels = 64;
    c.min_elevation_rad = -22.5 * deg;
    c.max_elevation_rad = 22.5 * deg;
    c.azimuth_resolution_rad = 2.0 * kPi / 1024.0;
    c.rate_hz = 10.0;
    c.max_range_m = 120.0;
    c.range_noise_m = 0.015;
    c.beam_divergence_rad = 0.0031;
  } else {
    throw std::invalid_argument("unknown LiDAR preset '" + name + "' (known: vlp16, hdl32, os64)");
  }
  return c;
}

struct LidarSim::Impl {
  LidarConfig cfg;
  SceneConfig scene;

  // Sensor geometry.
  int channels = 0;
  int columns = 0;
  double period = 0.1;
  double col_dt = 0.0;
  std::vector<double> ch_cos, ch_sin;    // per channel
  std::vector<double> col_cos, col_sin;  // per column
  std::vector<double> col_az;            // per column: its azimuth a_k
  double mount_r[9] = {};                // mount attitude, row-major
  double half_div = 0.0;

  // Scene.
  ShapeK shapes[2];
  double und_a = 0.0, und_w = 0.0;
  double plane_inv_norm = 1.0;  // 1 / |(-slope_x, -slope_y, 1)|
  double cone_env = 0.0;        // max height of a cone top above the ground plane
  std::vector<BoxRec> boxes;

  // Cone grid, rebuilt when a cone moved.
  std::vector<double> cache_xy;
  std::vector<tracks::ConeRole> cache_role;
  double gx0 = 0.0, gy0 = 0.0, gx1 = 0.0, gy1 = 0.0, cs = 1.0, inv_cs = 1.0;
  int nx = 0, ny = 0;
  std::vector<std::uint32_t> cell_start;
  std::vector<ConeRec> cell_cones;
  std::vector<ConeRec> recs;

  // The cones a column's rays can reach. With a level mount every channel
  // of a column has the same horizontal direction u, so the cones whose
  // footprint bound comes within reach of the column's line are picked once
  // per column, not once per ray. They are found through the fan: the cones
  // within the sensor's range, listed by the azimuth buckets their bound
  // covers as seen from the fan's origin widened by the origin's slack (the
  // car moves during a revolution; the fan is rebuilt when the sensor has
  // moved farther than that, or a cone moved). A column's candidates are
  // the bucket's cones whose bound the column's line passes through, ahead
  // of the origin, sorted by where the line enters the bound; a ray tests
  // them in that order and stops at the first that starts beyond its end or
  // its nearest hit. The picking only chooses which cones a ray is tested
  // against (a superset of those it can hit), and cone_hit's result does
  // not depend on the order of the tests, so the rays' results are those of
  // the ray-by-ray grid walk (cone_hits; the tests
  // LidarScan.ColumnPickFindsWhatEachRayFinds and
  // LidarScan.FanKeptOrRebuiltGivesTheScanOfANewSensor).
  static constexpr int kFanBuckets = 1024;
  static constexpr double kFanSlackM = 1.5;
  struct Fan {
    bool valid = false;
    double ox = 0.0, oy = 0.0;         // the origin it was built for
    std::vector<std::uint32_t> start;  // bucket b's cones: idx[start[b] .. start[b + 1])
    std::vector<std::uint32_t> idx;    // into recs
    std::vector<std::int32_t> span;    // scratch: each rec's first and last bucket
    std::vector<std::uint32_t> fill;   // scratch: each bucket's next free slot in idx
  };
  mutable Fan fan;
  struct Candidate {
    double rho_in, rho_out;  // where the column's line enters and leaves the cone's bound
    std::uint32_t rec;
  };
  mutable std::vector<Candidate> column;  // the current column's, by rho_in
  double bound[2] = {0.0, 0.0};           // sqrt(shapes[i].bound2)
  // The plane hit per channel (plane_hit) for the last (h0, hd) it saw.
  // With it the ray's entry below the cone tops (below_cone_tops' ta) and
  // the intensity of that ground hit, as emitted when nothing nearer is hit.
  struct PlaneMemo {
    double h0 = std::numeric_limits<double>::quiet_NaN(), hd = 0.0, t = 0.0, cos_inc = 0.0;
    double ta = 0.0;
    float intensity = 0.0f;
  };
  mutable std::vector<PlaneMemo> plane_memo;
  mutable double reach_h0 = std::numeric_limits<double>::quiet_NaN();  // plane_reach's last h0
  mutable double reach_rho = 0.0;                                      // ... and its result
  bool level_mount = false;  // mount without roll and pitch
  // Level mount on level ground (no slope): a channel's world direction has
  // the z component mount_r[8] sin(e) whatever the column (the mount's zero
  // terms add signed zeros), and so has its height rate hd. rises[ch]: that
  // value is > 0, so the channel's rays rise from the start; fire_column
  // skips them before working out their direction, as the hd test would.
  std::vector<std::uint8_t> rises;
  std::vector<int> low_channels;  // those with rises[ch] == 0, in order
  // ... and when that value is non-zero for every channel, it is the ray's
  // dw[2] and hd exactly: flat_dz[ch] (empty otherwise).
  std::vector<double> flat_dz;

  bool keep_last = false;  // a Frozen window exists: remember the last good scan
  // Revolution state: what a new sensor starts with and restart() restores.
  struct Revolution {
    bool started = false;
    double t_prev = 0.0;
    double prev_pose[3] = {0.0, 0.0, 0.0};
    std::int64_t next_col = 0;
    std::int64_t cur_rev = -1;
    bool cur_full = false;  // the current revolution began at column 0
    double rev_pose[3] = {0.0, 0.0, 0.0};
    double rev_cos = 1.0, rev_sin = 0.0;  // of rev_pose's yaw
    autonomy::LidarScan cur;
    bool have_last = false;
    autonomy::LidarScan last_good;
    std::deque<std::pair<double, autonomy::LidarScan>> queue;  // (delivery time, scan)
  };
  Revolution rv;

  Impl(const LidarConfig& c, const SceneConfig& s) : cfg(c), scene(s) {
    validate(cfg);
    validate(scene);
    channels = cfg.channels;
    columns = std::max(1, static_cast<int>(std::lround(2.0 * kPi / cfg.azimuth_resolution_rad)));
    period = 1.0 / cfg.rate_hz;
    col_dt = period / columns;
    for (int i = 0; i < channels; ++i) {
      double e = cfg.min_elevation_rad;
      if (!cfg.elevations_rad.empty())
        e = cfg.elevations_rad[static_cast<std::size_t>(i)];
      else if (channels > 1)
        e = cfg.min_elevation_rad +
            (cfg.max_elevation_rad - cfg.min_elevation_rad) * i / static_cast<double>(channels - 1);
      ch_cos.push_back(std::cos(e));
      ch_sin.push_back(std::sin(e));
    }
    plane_memo.resize(static_cast<std::size_t>(channels));
    for (int k = 0; k < columns; ++k) {
      const double a = kPi - 2.0 * kPi * k / static_cast<double>(columns);
      col_az.push_back(a);
      col_cos.push_back(std::cos(a));
      col_sin.push_back(std::sin(a));
    }
    const auto& m = cfg.mount;
    const double cr = std::cos(m.roll_rad), sr = std::sin(m.roll_rad);
    const double cp = std::cos(m.pitch_rad), sp = std::sin(m.pitch_rad);
    const double cy = std::cos(m.yaw_rad), sy = std::sin(m.yaw_rad);
    const double r[9] = {cy * cp,
                         cy * sp * sr - sy * cr,
                         cy * sp * cr + sy * sr,
                         sy * cp,
                         sy * sp * sr + cy * cr,
                         sy * sp * cr - cy * sr,
                         -sp,
                         cp * sr,
                         cp * cr};
    std::copy(r, r + 9, mount_r);
    level_mount = cfg.mount.roll_rad == 0.0 && cfg.mount.pitch_rad == 0.0;
    rises.assign(static_cast<std::size_t>(channels), 0);
    if (level_mount && mount_r[6] == 0.0 && mount_r[7] == 0.0 && scene.ground.slope_x == 0.0 &&
        scene.ground.slope_y == 0.0) {
      for (int i = 0; i < channels; ++i) {
        const double dz = mount_r[8] * ch_sin[static_cast<std::size_t>(i)];
        rises[static_cast<std::size_t>(i)] = dz > 0.0;
        flat_dz.push_back(dz);
      }
      if (std::find(flat_dz.begin(), flat_dz.end(), 0.0) != flat_dz.end()) flat_dz.clear();
    }
    for (int i = 0; i < channels; ++i)
      if (!rises[static_cast<std::size_t>(i)]) low_channels.push_back(i);
    half_div = 0.5 * cfg.beam_divergence_rad;
    const double margin = half_div * cfg.max_range_m;
    shapes[0] = ShapeK(kSmallCone, margin);
    shapes[1] = ShapeK(kBigCone, margin);
    for (int i = 0; i < 2; ++i) bound[i] = std::sqrt(shapes[i].bound2);
    und_a = scene.ground.undulation_amplitude_m;
    und_w = 2.0 * kPi / scene.ground.undulation_wavelength_m;
    plane_inv_norm = 1.0 / std::sqrt(scene.ground.slope_x * scene.ground.slope_x +
                                     scene.ground.slope_y * scene.ground.slope_y + 1.0);
    cone_env = und_a + std::max(kSmallCone.height_m, kBigCone.height_m);
    for (const SceneBox& b : scene.boxes)
      boxes.push_back({b.x_m, b.y_m, scene.ground.height(b.x_m, b.y_m), std::cos(b.yaw_rad),
                       std::sin(b.yaw_rad), 0.5 * b.length_m, 0.5 * b.width_m, b.height_m,
                       b.reflectivity});
    for (const FaultWindow& w : cfg.faults.windows)
      if (w.kind == FaultKind::Frozen) keep_last = true;
  }

  // ---- Scene -------------------------------------------------------------

  void sync(const World& world) {
    const auto& cones = world.cones();
    bool changed = cones.size() != cache_role.size();
    for (std::size_t i = 0; !changed && i < cones.size(); ++i)
      changed = cones[i].x_m != cache_xy[2 * i] || cones[i].y_m != cache_xy[2 * i + 1] ||
                cones[i].role != cache_role[i];
    if (changed) rebuild(cones);
  }

  void rebuild(const std::vector<ConeStatus>& cones) {
    fan.valid = false;
    cache_xy.resize(2 * cones.size());
    cache_role.resize(cones.size());
    recs.clear();
    for (std::size_t i = 0; i < cones.size(); ++i) {
      cache_xy[2 * i] = cones[i].x_m;
      cache_xy[2 * i + 1] = cones[i].y_m;
      cache_role[i] = cones[i].role;
      recs.push_back({cones[i].x_m, cones[i].y_m, scene.ground.height(cones[i].x_m, cones[i].y_m),
                      is_big(cones[i].role) ? 1 : 0});
    }
    nx = ny = 0;
    cell_cones.clear();
    if (recs.empty()) return;
    const double pad = std::sqrt(std::max(shapes[0].bound2, shapes[1].bound2));
    double x0 = kInf, y0 = kInf, x1 = -kInf, y1 = -kInf;
    for (const ConeRec& c : recs) {
      x0 = std::min(x0, c.x);
      y0 = std::min(y0, c.y);
      x1 = std::max(x1, c.x);
      y1 = std::max(y1, c.y);
    }
    x0 -= pad;
    y0 -= pad;
    x1 += pad;
    y1 += pad;
    // 1 m cells; coarser when the cones spread over a very large area.
    cs = std::max(kCellM, std::sqrt((x1 - x0) * (y1 - y0) / double(1 << 22)));
    inv_cs = 1.0 / cs;
    nx = std::max(1, static_cast<int>(std::ceil((x1 - x0) * inv_cs)));
    ny = std::max(1, static_cast<int>(std::ceil((y1 - y0) * inv_cs)));
    gx0 = x0;
    gy0 = y0;
    gx1 = x0 + nx * cs;
    gy1 = y0 + ny * cs;
    const std::size_t ncell = static_cast<std::size_t>(nx) * static_cast<std::size_t>(ny);
    cell_start.assign(ncell + 1, 0);
    auto cell_range = [&](const ConeRec& c, int& ix0, int& ix1, int& iy0, int& iy1) {
      const double r = std::sqrt(shapes[c.shape].bound2);
      ix0 = std::clamp(static_cast<int>(std::floor((c.x - r - gx0) * inv_cs)), 0, nx - 1);
      ix1 = std::clamp(static_cast<int>(std::floor((c.x + r - gx0) * inv_cs)), 0, nx - 1);
      iy0 = std::clamp(static_cast<int>(std::floor((c.y - r - gy0) * inv_cs)), 0, ny - 1);
      iy1 = std::clamp(static_cast<int>(std::floor((c.y + r - gy0) * inv_cs)), 0, ny - 1);
    };
    int ix0, ix1, iy0, iy1;
    for (const ConeRec& c : recs) {
      cell_range(c, ix0, ix1, iy0, iy1);
      for (int iy = iy0; iy <= iy1; ++iy)
        for (int ix = ix0; ix <= ix1; ++ix)
          ++cell_start[static_cast<std::size_t>(iy) * nx + ix + 1];
    }
    for (std::size_t i = 0; i < ncell; ++i) cell_start[i + 1] += cell_start[i];
    cell_cones.resize(cell_start[ncell]);
    std::vector<std::uint32_t> fill(cell_start.begin(), cell_start.end() - 1);
    for (const ConeRec& c : recs) {
      cell_range(c, ix0, ix1, iy0, iy1);
      for (int iy = iy0; iy <= iy1; ++iy)
        for (int ix = ix0; ix <= ix1; ++ix)
          cell_cones[fill[static_cast<std::size_t>(iy) * nx + ix]++] = c;
    }
  }

  // ---- Ray casting -------------------------------------------------------

  // z of the ray minus z of the ground at parameter t, its derivative, and
  // the ground's gradient there.
  void ground_gap(const Ray& r, double t, double& f, double& df, double& gdx, double& gdy) const {
    const GroundConfig& g = scene.ground;
    const double x = r.o[0] + t * r.d[0], y = r.o[1] + t * r.d[1];
    const double sx = std::sin(und_w * x), cx = std::cos(und_w * x);
    const double sy = std::sin(und_w * y), cy = std::cos(und_w * y);
    const double gz = g.slope_x * x + g.slope_y * y + und_a * sx * cy;
    gdx = g.slope_x + und_a * und_w * cx * cy;
    gdy = g.slope_y - und_a * und_w * sx * sy;
    f = r.o[2] + t * r.d[2] - gz;
    df = r.d[2] - (gdx * r.d[0] + gdy * r.d[1]);
  }

  // The ground hit before tmax (into best), given the ray's height above the
  // ground plane h0 + t hd.
  void ground_hit(const Ray& r, double h0, double hd, HitInfo& best) const {
    if (und_a == 0.0) {
      if (h0 < 0.0 || hd >= 0.0) return;
      const double t = h0 / -hd;
      if (t >= best.t) return;
      best = {t, std::abs(hd) * plane_inv_norm, scene.ground.reflectivity, 1.0};
      return;
    }
    wavy_ground_hit(r, h0, hd, best);
  }

  [[gnu::noinline]] void wavy_ground_hit(const Ray& r, double h0, double hd, HitInfo& best) const {
    const GroundConfig& g = scene.ground;
    const double tmax = best.t;
    // The part of the ray within +-A of the plane.
    double t_in = 0.0, t_out = tmax;
    if (h0 > und_a) {
      if (hd >= 0.0) return;
      t_in = (h0 - und_a) / -hd;
    }
    if (hd < 0.0)
      t_out = std::min(t_out, (h0 + und_a) / -hd);
    else if (hd > 0.0)
      t_out = std::min(t_out, (und_a - h0) / hd);
    if (!(t_in < t_out)) return;
    double f0, df0, gx, gy;
    ground_gap(r, t_in, f0, df0, gx, gy);
    if (f0 < 0.0) return;  // starts below the ground
    const double step_t = r.d2 > 1e-18 ? (0.0625 / und_w * 2.0 * kPi) / std::sqrt(r.d2) : kInf;
    const int n = std::clamp(static_cast<int>(std::ceil((t_out - t_in) / step_t)), 1, 512);
    const double h = (t_out - t_in) / n;
    double a = t_in, fa = f0;
    for (int i = 1; i <= n; ++i) {
      const double b = i == n ? t_out : t_in + i * h;
      double fb, dfb;
      ground_gap(r, b, fb, dfb, gx, gy);
      if (fb <= 0.0) {
        // Root in [a, b]: Newton from the secant point, kept inside the
        // bracket, until the height residual is below a nanometre.
        double lo = a, hi = b, t = fa > fb ? a + fa * (b - a) / (fa - fb) : 0.5 * (a + b);
        double ft = 0.0, dft = 0.0, gdx = 0.0, gdy = 0.0;
        for (int it = 0; it < 40; ++it) {
          ground_gap(r, t, ft, dft, gdx, gdy);
          if (std::abs(ft) < 1e-9 || hi - lo < 1e-9) break;
          if (ft > 0.0)
            lo = t;
          else
            hi = t;
          double tn = dft != 0.0 ? t - ft / dft : 0.5 * (lo + hi);
          if (!(tn > lo && tn < hi)) tn = 0.5 * (lo + hi);
          t = tn;
        }
        // Normal (-gdx, -gdy, 1): d . n_unnormalised is the derivative dft.
        const double nn = std::sqrt(gdx * gdx + gdy * gdy + 1.0);
        if (t < tmax) best = {t, std::abs(dft) / nn, g.reflectivity, 1.0};
        return;
      }
      a = b;
      fa = fb;
    }
  }

  [[gnu::noinline]] void box_hits(const Ray& r, HitInfo& best) const {
    for (const BoxRec& b : boxes) {
      const double px = r.o[0] - b.x, py = r.o[1] - b.y;
      const double p[3] = {b.c * px + b.s * py, -b.s * px + b.c * py, r.o[2] - b.zg};
      const double d[3] = {b.c * r.d[0] + b.s * r.d[1], -b.s * r.d[0] + b.c * r.d[1], r.d[2]};
      const double lo[3] = {-b.hl, -b.hw, 0.0}, hi[3] = {b.hl, b.hw, b.h};
      double tn = -kInf, tf = kInf;
      int axis = -1;
      bool miss = false;
      for (int i = 0; i < 3 && !miss; ++i) {
        if (std::abs(d[i]) < 1e-300) {
          miss = p[i] < lo[i] || p[i] > hi[i];
          continue;
        }
        const double inv = 1.0 / d[i];
        double t0 = (lo[i] - p[i]) * inv, t1 = (hi[i] - p[i]) * inv;
        if (t0 > t1) std::swap(t0, t1);
        if (t0 > tn) {
          tn = t0;
          axis = i;
        }
        tf = std::min(tf, t1);
        miss = tn > tf;
      }
      if (miss || axis < 0 || tn <= kTEps || tn >= best.t) continue;
      best = {tn, std::abs(d[axis]), b.refl, 1.0};
    }
  }

  // One cone against the ray; improves best when it is nearer.
  [[gnu::noinline]] void cone_hit(const ConeRec& c, const Ray& r, HitInfo& best) const {
    const ShapeK& s = shapes[c.shape];
    const double dx = r.d[0], dy = r.d[1], dz = r.d[2];
    const double px = r.o[0] - c.x, py = r.o[1] - c.y, pz = r.o[2] - c.zg;
    const double b = px * dx + py * dy;
    const double cc = px * px + py * py;
    const double dist2 = r.d2 > 1e-18 ? cc - b * b * r.inv_d2 : cc;
    if (dist2 > s.bound2) return;
    // Where the ray passes within the footprint (plus the beam's footprint
    // at that range): skip the cone when that stretch is behind the origin,
    // beyond the best hit, or entirely above or below the cone.
    bool body = true, cap = dz != 0.0, plate = true;
    if (r.d2 > 1e-18) {
      const double tc = -b * r.inv_d2;
      const double rr = s.outer + half_div * std::max(tc, 0.0);
      const double rr2 = rr * rr;
      if (dist2 > rr2) return;
      const double dt = std::sqrt(rr2 - dist2) * r.inv_len2;
      if (tc + dt <= kTEps || tc - dt >= best.t) return;
      const double za = pz + (tc - dt) * dz, zb = pz + (tc + dt) * dz;
      const double zlo = std::min(za, zb), zhi = std::max(za, zb);
      if (zlo > s.z1 || zhi < 0.0) return;
      body = zhi >= s.z0;
      cap = cap && zlo <= s.z1 && zhi >= s.z1;
      plate = zlo <= s.plate_h;
    }
    // The ray meets the cone itself (whether nearer than best or not): then
    // it has no silhouette return from it. So a cone's effect on best does
    // not depend on which cones were tested before it.
    bool solid = false;

    // Body: (px + t dx)^2 + (py + t dy)^2 = k^2 (apex - pz - t dz)^2, z0 <= z <= z1.
    const double w = s.apex - pz;
    const double qa = r.d2 - s.k2 * dz * dz;
    const double qb = 2.0 * (b + s.k2 * w * dz);
    const double qc = cc - s.k2 * w * w;
    double roots[2] = {kInf, kInf};
    if (!body) {
    } else if (std::abs(qa) > 1e-12) {
      const double disc = qb * qb - 4.0 * qa * qc;
      if (disc >= 0.0) {
        const double q = -0.5 * (qb + std::copysign(std::sqrt(disc), qb));
        roots[0] = q / qa;
        roots[1] = q != 0.0 ? qc / q : kInf;
        if (roots[0] > roots[1]) std::swap(roots[0], roots[1]);
      }
    } else if (qb != 0.0) {
      roots[0] = -qc / qb;
    }
    for (double t : roots) {
      if (!(t > kTEps && t < kInf)) continue;  // (kInf: no root)
      const double z = pz + t * dz;
      if (z < s.z0 || z > s.z1) continue;
      solid = true;
      if (!(t < best.t)) break;
      const double hx = px + t * dx, hy = py + t * dy;
      const double rho = std::sqrt(hx * hx + hy * hy);
      const double cosi =
          rho > 0.0 ? std::abs((hx * dx + hy * dy) / rho + s.k * dz) / std::sqrt(1.0 + s.k2)
                    : std::abs(dz);
      best = {t, cosi, s.on_stripe(z) ? scene.cone_stripe_reflectivity : scene.cone_reflectivity,
              1.0};
      break;
    }
    // Flat top.
    if (cap) {
      const double t = (s.z1 - pz) / dz;
      if (t > kTEps) {
        const double hx = px + t * dx, hy = py + t * dy;
        if (hx * hx + hy * hy <= s.r1 * s.r1) {
          solid = true;
          if (t < best.t) best = {t, std::abs(dz), scene.cone_reflectivity, 1.0};
        }
      }
    }
    // Base plate: slab test on [-half, half]^2 x [0, plate_h].
    if (plate) {
      const double p[3] = {px, py, pz};
      const double lo[3] = {-s.half, -s.half, 0.0}, hi[3] = {s.half, s.half, s.plate_h};
      double tn = -kInf, tf = kInf;
      int axis = -1;
      bool miss = false;
      for (int i = 0; i < 3 && !miss; ++i) {
        if (std::abs(r.d[i]) < 1e-300) {
          miss = p[i] < lo[i] || p[i] > hi[i];
          continue;
        }
        const double inv = r.inv_d[i];
        double t0 = (lo[i] - p[i]) * inv, t1 = (hi[i] - p[i]) * inv;
        if (t0 > t1) std::swap(t0, t1);
        if (t0 > tn) {
          tn = t0;
          axis = i;
        }
        tf = std::min(tf, t1);
        miss = tn > tf;
      }
      if (!miss && axis >= 0 && tn > kTEps) {
        solid = true;
        if (tn < best.t) best = {tn, std::abs(r.d[axis]), scene.cone_reflectivity, 1.0};
      }
    }
    if (solid || half_div == 0.0 || r.d2 <= 1e-18) return;
    // Near miss inside the beam footprint: a return from the silhouette.
    const double tc = -b * r.inv_d2;
    if (!(tc > kTEps && tc < best.t)) return;
    const double z = pz + tc * dz;
    if (z < 0.0 || z > s.z1) return;
    const double rad = z < s.z0 ? s.half : s.r0 - s.k * (z - s.z0);
    const double miss = std::sqrt(std::max(dist2, 0.0)) - rad;
    const double allow = half_div * tc;
    if (miss <= 0.0 || miss >= allow) return;
    const double refl =
        z >= s.z0 && s.on_stripe(z) ? scene.cone_stripe_reflectivity : scene.cone_reflectivity;
    best = {tc, 0.0, refl, 1.0 - miss / allow};
  }

  // The part [ta, tb] of a ray (height h0 + hd t above the ground plane)
  // below the tallest cone top; false when there is none. tb comes in as the
  // ray's end.
  bool below_cone_tops(double h0, double hd, double& ta, double& tb) const {
    if (hd < 0.0) {
      if (h0 > cone_env) ta = (h0 - cone_env) / -hd;
    } else {
      if (h0 > cone_env) return false;
      if (hd > 0.0) tb = std::min(tb, (cone_env - h0) / hd);
    }
    return true;
  }

  // cone_hits over the current column's candidates (level mount), for the
  // part [ta, tb] of the ray below the cone tops.
  void column_cone_hits_in(Ray& r, double ta, double tb, HitInfo& best) const {
    if (column.empty()) return;
    const double len = std::sqrt(r.d2);
    const double rho_a = ta * len, rho_b = tb * len;
    bool ready = false;
    for (const Candidate& c : column) {
      if (c.rho_in >= rho_b || c.rho_in >= best.t * len) break;
      if (c.rho_out <= rho_a) continue;
      if (!ready) {
        // The inverses once a cone is in reach (most rays pass none).
        r.inv_d[0] = 1.0 / r.d[0];
        r.inv_d[1] = 1.0 / r.d[1];
        r.inv_d2 = r.d2 > 1e-18 ? 1.0 / r.d2 : 0.0;
        r.inv_len2 = std::sqrt(r.inv_d2);
        r.inv_d[2] = 1.0 / r.d[2];
        ready = true;
      }
      cone_hit(recs[c.rec], r, best);
    }
  }

  void column_cone_hits(Ray& r, double h0, double hd, HitInfo& best) const {
    double ta = 0.0, tb = best.t;
    if (!below_cone_tops(h0, hd, ta, tb)) return;
    column_cone_hits_in(r, ta, tb, best);
  }

  void cone_hits(Ray& r, double h0, double hd, HitInfo& best) const {
    if (nx == 0) return;
    // Only where the ray is below the tallest cone top.
    double ta = 0.0, tb = best.t;
    if (!below_cone_tops(h0, hd, ta, tb)) return;
    // The horizontal inverses now (the grid clip); the rest once a cone is
    // in reach (most rays pass none: a divide and a root saved).
    r.inv_d[0] = 1.0 / r.d[0];
    r.inv_d[1] = 1.0 / r.d[1];
    bool ready = false;
    auto prepare = [&r, &ready]() {
      r.inv_d2 = r.d2 > 1e-18 ? 1.0 / r.d2 : 0.0;
      r.inv_len2 = std::sqrt(r.inv_d2);
      r.inv_d[2] = 1.0 / r.d[2];
      ready = true;
    };
    const double ox = r.o[0], oy = r.o[1], dx = r.d[0], dy = r.d[1];
    // Clip to the grid's box.
    const double g0[2] = {gx0, gy0}, g1[2] = {gx1, gy1}, o[2] = {ox, oy}, d[2] = {dx, dy};
    for (int i = 0; i < 2; ++i) {
      if (std::abs(d[i]) < 1e-15) {
        if (o[i] < g0[i] || o[i] >= g1[i]) return;
        continue;
      }
      double t0 = (g0[i] - o[i]) * r.inv_d[i], t1 = (g1[i] - o[i]) * r.inv_d[i];
      if (t0 > t1) std::swap(t0, t1);
      ta = std::max(ta, t0);
      tb = std::min(tb, t1);
    }
    if (!(ta <= tb)) return;
    prepare();
    int ix = std::clamp(static_cast<int>(std::floor((ox + ta * dx - gx0) * inv_cs)), 0, nx - 1);
    int iy = std::clamp(static_cast<int>(std::floor((oy + ta * dy - gy0) * inv_cs)), 0, ny - 1);
    int step_x = 0, step_y = 0;
    double tmx = kInf, tmy = kInf, tdx = kInf, tdy = kInf;
    if (std::abs(dx) >= 1e-15) {
      step_x = dx > 0.0 ? 1 : -1;
      tmx = (gx0 + (ix + (dx > 0.0 ? 1 : 0)) * cs - ox) * r.inv_d[0];
      tdx = cs * std::abs(r.inv_d[0]);
    }
    if (std::abs(dy) >= 1e-15) {
      step_y = dy > 0.0 ? 1 : -1;
      tmy = (gy0 + (iy + (dy > 0.0 ? 1 : 0)) * cs - oy) * r.inv_d[1];
      tdy = cs * std::abs(r.inv_d[1]);
    }
    for (;;) {
      const std::size_t cell = static_cast<std::size_t>(iy) * nx + ix;
      for (std::uint32_t j = cell_start[cell], e = cell_start[cell + 1]; j < e; ++j)
        cone_hit(cell_cones[j], r, best);
      const double t_exit = std::min(tmx, tmy);
      if (best.t <= t_exit || t_exit >= tb) break;
      if (tmx < tmy) {
        ix += step_x;
        if (ix < 0 || ix >= nx) break;
        tmx += tdx;
      } else {
        iy += step_y;
        if (iy < 0 || iy >= ny) break;
        tmy += tdy;
      }
    }
  }

  // The fan for the origin (ox, oy): each cone within the sensor's range
  // (plus its bound and the slack) in the azimuth buckets that its bound,
  // widened by the slack, covers as seen from there.
  void build_fan(double ox, double oy) const {
    Fan& f = fan;
    f.valid = true;
    f.ox = ox;
    f.oy = oy;
    f.start.assign(kFanBuckets + 1, 0);
    f.span.assign(2 * recs.size(), 0);
    const double reach = cfg.max_range_m + kFanSlackM;
    const double per_rad = kFanBuckets / (2.0 * kPi);
    for (std::size_t i = 0; i < recs.size(); ++i) {
      const ConeRec& c = recs[i];
      const double dx = c.x - ox, dy = c.y - oy;
      const double d = std::sqrt(dx * dx + dy * dy);
      const double w = bound[c.shape] + kFanSlackM;
      std::int32_t b0 = 0, b1 = kFanBuckets - 1;
      if (d > reach + w) {
        b0 = 1, b1 = 0;  // out of range: no bucket
      } else if (d > w) {
        // 1e-6 rad covers the rounding of the column's azimuth.
        const double th = std::atan2(dy, dx), half = std::asin(w / d) + 1e-6;
        b0 = static_cast<std::int32_t>(std::floor((th - half + kPi) * per_rad));
        b1 = static_cast<std::int32_t>(std::floor((th + half + kPi) * per_rad));
        if (b1 - b0 >= kFanBuckets) b0 = 0, b1 = kFanBuckets - 1;
      }
      f.span[2 * i] = b0;
      f.span[2 * i + 1] = b1;
      for (std::int32_t b = b0; b <= b1; ++b)
        ++f.start[static_cast<std::size_t>((b % kFanBuckets + kFanBuckets) % kFanBuckets) + 1];
    }
    for (int b = 0; b < kFanBuckets; ++b) f.start[b + 1] += f.start[b];
    f.idx.resize(f.start[kFanBuckets]);
    f.fill.assign(f.start.begin(), f.start.end() - 1);
    for (std::size_t i = 0; i < recs.size(); ++i)
      for (std::int32_t b = f.span[2 * i]; b <= f.span[2 * i + 1]; ++b)
        f.idx[f.fill[static_cast<std::size_t>((b % kFanBuckets + kFanBuckets) % kFanBuckets)]++] =
            static_cast<std::uint32_t>(i);
  }

  // The candidates of the column from (ox, oy) along the unit horizontal
  // direction (ux, uy) at azimuth az (the same direction as an angle) that
  // the line enters before rho_limit.
  void pick_column(double ox, double oy, double ux, double uy, double az, double rho_limit) const {
    column.clear();
    if (recs.empty()) return;
    if (!fan.valid ||
        (ox - fan.ox) * (ox - fan.ox) + (oy - fan.oy) * (oy - fan.oy) > kFanSlackM * kFanSlackM)
      build_fan(ox, oy);
    const int b =
        std::clamp(static_cast<int>(std::floor((wrap(az) + kPi) * (kFanBuckets / (2.0 * kPi)))), 0,
                   kFanBuckets - 1);
    for (std::uint32_t j = fan.start[b], e = fan.start[b + 1]; j < e; ++j) {
      const std::uint32_t i = fan.idx[j];
      const ConeRec& c = recs[i];
      const double px = ox - c.x, py = oy - c.y;
      const double bb = px * ux + py * uy;
      const double cc = px * px + py * py;
      // The line's distance from the centre within the bound (as cone_hit's
      // first test, with room for the rounding of the per-ray direction).
      if (cc - bb * bb > shapes[c.shape].bound2 + 1e-9 * (1.0 + cc)) continue;
      const double s = -bb, rb = bound[c.shape] + 1e-9 * (1.0 + std::abs(s));
      if (s + rb <= 0.0 || s - rb >= rho_limit) continue;  // behind the origin or out of reach
      Candidate cand{s - rb, s + rb, i};
      auto it = column.end();
      while (it != column.begin() && std::prev(it)->rho_in > cand.rho_in) --it;
      column.insert(it, cand);
    }
  }

  // First hit of a unit-direction ray before tmax.
  bool cast_ray(const double o[3], const double d[3], double tmax, HitInfo& hit) const {
    const GroundConfig& g = scene.ground;
    const double h0 = o[2] - (g.slope_x * o[0] + g.slope_y * o[1]);
    const double hd = d[2] - (g.slope_x * d[0] + g.slope_y * d[1]);
    // Rising above every cone (and the undulation): only boxes can be hit.
    if (hd >= 0.0 && h0 > cone_env && boxes.empty()) return false;
    // The inverses are filled by cone_hits once the ray can reach a cone.
    Ray r{{o[0], o[1], o[2]}, {d[0], d[1], d[2]}, d[0] * d[0] + d[1] * d[1], 0.0, 0.0, {}};
    hit = HitInfo{};
    hit.t = tmax;
    ground_hit(r, h0, hd, hit);
    if (!boxes.empty()) box_hits(r, hit);
    cone_hits(r, h0, hd, hit);
    return hit.t < tmax;
  }

  static double intensity(const HitInfo& h) {
    const double v = 255.0 * h.refl * h.weight * (0.2 + 0.8 * h.cos_inc) / (1.0 + h.t / 50.0);
    return std::clamp(v, 0.0, 255.0);
  }

  // ---- Firing ------------------------------------------------------------

  // How far (horizontally) the low channels reach on the plane from height
  // h0 above it, their memos filled (level mount on a flat plane, flat_dz
  // set); with room for the rounding of a ray's horizontal length.
  double plane_reach(double h0) const {
    if (reach_h0 == h0) return reach_rho;
    double rho = 0.0;
    for (const int ch : low_channels) {
      const PlaneMemo& mm = plane_hit(ch, h0, flat_dz[static_cast<std::size_t>(ch)]);
      rho = std::max(rho, std::min(mm.t, cfg.max_range_m) * ch_cos[static_cast<std::size_t>(ch)]);
    }
    reach_h0 = h0;
    reach_rho = rho * (1.0 + 1e-9) + 1e-9;
    return reach_rho;
  }

  // Channel ch's memo of the plane hit of a ray from height h0 above the
  // plane at height rate hd < 0 (h0 >= 0), filled when it holds another.
  const PlaneMemo& plane_hit(int ch, double h0, double hd) const {
    PlaneMemo& mm = plane_memo[static_cast<std::size_t>(ch)];
    if (mm.h0 == h0 && mm.hd == hd) return mm;
    mm = {h0, hd, h0 / -hd, std::abs(hd) * plane_inv_norm, 0.0, 0.0f};
    double tb = kInf;
    below_cone_tops(h0, hd, mm.ta, tb);  // hd < 0: sets ta only
    mm.intensity =
        static_cast<float>(intensity(HitInfo{mm.t, mm.cos_inc, scene.ground.reflectivity, 1.0}));
    return mm;
  }

  // Fires column k from car pose (x, y, yaw) into scan; c and s are cos and
  // sin of the yaw.
  void fire_column(int k, const double pose[3], double c, double s, float time_offset, double sigma,
                   Rng& rng, autonomy::LidarScan& scan) const {
    const auto& m = cfg.mount;
    const double o[3] = {pose[0] + c * m.x_m - s * m.y_m, pose[1] + s * m.x_m + c * m.y_m,
                         scene.ground.height(pose[0], pose[1]) + m.z_m};
    // R = Rz(yaw) * mount.
    const double* mr = mount_r;
    const double rw[9] = {c * mr[0] - s * mr[3],
                          c * mr[1] - s * mr[4],
                          c * mr[2] - s * mr[5],
                          s * mr[0] + c * mr[3],
                          s * mr[1] + c * mr[4],
                          s * mr[2] + c * mr[5],
                          mr[6],
                          mr[7],
                          mr[8]};
    const double ca = col_cos[static_cast<std::size_t>(k)];
    const double sa = col_sin[static_cast<std::size_t>(k)];
    const double p_drop = cfg.dropout_probability;
    // The column's range noise: its own short stream, seeded by one draw.
    SplitMix64 noise(sigma > 0.0 ? rng.next_u64() : 0);
    HitInfo hit;
    // One ray's return into scan (after the hit: noise, range gate).
    auto emit = [&](int ch, const double ds[3], float inten) {
      double range = hit.t;
      if (sigma > 0.0) range += sigma * noise.normal();
      if (range < cfg.min_range_m || range > cfg.max_range_m) return;
      autonomy::LidarPoint p;
      p.x_m = static_cast<float>(range * ds[0]);
      p.y_m = static_cast<float>(range * ds[1]);
      p.z_m = static_cast<float>(range * ds[2]);
      p.intensity = inten;
      p.ring = static_cast<std::uint16_t>(ch);
      p.time_offset_s = time_offset;
      scan.points.push_back(p);
    };
    // Channel ch's direction in the sensor frame (ds) and the world (dw).
    auto directions = [&](int ch, double* ds, double* dw) {
      ds[0] = ch_cos[static_cast<std::size_t>(ch)] * ca;
      ds[1] = ch_cos[static_cast<std::size_t>(ch)] * sa;
      ds[2] = ch_sin[static_cast<std::size_t>(ch)];
      dw[0] = rw[0] * ds[0] + rw[1] * ds[1] + rw[2] * ds[2];
      dw[1] = rw[3] * ds[0] + rw[4] * ds[1] + rw[5] * ds[2];
      dw[2] = rw[6] * ds[0] + rw[7] * ds[1] + rw[8] * ds[2];
    };
    if (!level_mount) {
      for (int ch = 0; ch < channels; ++ch) {
        if (p_drop > 0.0 && rng.bernoulli(p_drop)) continue;
        double ds[3], dw[3];
        directions(ch, ds, dw);
        if (cast_ray(o, dw, cfg.max_range_m, hit)) emit(ch, ds, static_cast<float>(intensity(hit)));
      }
      return;
    }
    // Level mount: the world direction of every channel is cos(e) * (ux,
    // uy, 0) + (0, 0, sin e), so the column shares one pick of cones, and the
    // ray's height above the ground plane starts at the same h0. The numbers
    // are those of cast_ray (same expressions, same order).
    const double ux = rw[0] * ca + rw[1] * sa, uy = rw[3] * ca + rw[4] * sa;
    const double n = std::sqrt(ux * ux + uy * uy);
    const GroundConfig& g = scene.ground;
    const double h0 = o[2] - (g.slope_x * o[0] + g.slope_y * o[1]);
    const bool no_boxes = boxes.empty();
    const double tmax = cfg.max_range_m;
    const bool skip_rising = h0 > cone_env && no_boxes;
    // With no draws to make and the rising channels skipped, only the
    // others are visited.
    const bool only_low = !(p_drop > 0.0) && skip_rising;
    // Only the low channels on the plane: none goes farther (horizontally)
    // than the farthest of their plane hits, so the cones starting beyond
    // it are no candidates (a ray tests none past its end); plane_reach
    // fills the channels' memos.
    const bool plane_only = only_low && und_a == 0.0 && !flat_dz.empty();
    pick_column(o[0], o[1], ux / n, uy / n, pose[2] + cfg.mount.yaw_rad + col_az[k],
                plane_only ? plane_reach(h0) : kInf);
    if (plane_only && column.empty()) {
      // Nothing but the plane within reach of the column, which every low
      // channel hits (hd < 0 below a sensor above the cones): the return of
      // each is its memo's, as the loop below would find it.
      for (const int ch : low_channels) {
        const PlaneMemo& mm = plane_hit(ch, h0, flat_dz[static_cast<std::size_t>(ch)]);
        if (!(mm.t < tmax)) continue;
        const double ds[3] = {ch_cos[static_cast<std::size_t>(ch)] * ca,
                              ch_cos[static_cast<std::size_t>(ch)] * sa,
                              ch_sin[static_cast<std::size_t>(ch)]};
        hit.t = mm.t;
        emit(ch, ds, mm.intensity);
      }
      return;
    }
    const int n_list = only_low ? static_cast<int>(low_channels.size()) : channels;
    for (int li = 0; li < n_list; ++li) {
      const int ch = only_low ? low_channels[static_cast<std::size_t>(li)] : li;
      if (!only_low) {
        if (p_drop > 0.0 && rng.bernoulli(p_drop)) continue;
        if (skip_rising && rises[static_cast<std::size_t>(ch)]) continue;
      }
      double ds[3], dw[3], hd;
      if (!flat_dz.empty()) {
        // directions() and hd without the terms that add signed zeros.
        ds[0] = ch_cos[static_cast<std::size_t>(ch)] * ca;
        ds[1] = ch_cos[static_cast<std::size_t>(ch)] * sa;
        ds[2] = ch_sin[static_cast<std::size_t>(ch)];
        dw[0] = rw[0] * ds[0] + rw[1] * ds[1] + rw[2] * ds[2];
        dw[1] = rw[3] * ds[0] + rw[4] * ds[1] + rw[5] * ds[2];
        dw[2] = hd = flat_dz[static_cast<std::size_t>(ch)];
      } else {
        directions(ch, ds, dw);
        hd = dw[2] - (g.slope_x * dw[0] + g.slope_y * dw[1]);
      }
      // Rising above every cone (and the undulation): only boxes can be hit.
      if (hd >= 0.0 && h0 > cone_env && no_boxes) continue;
      Ray r{{o[0], o[1], o[2]}, {dw[0], dw[1], dw[2]}, dw[0] * dw[0] + dw[1] * dw[1], 0.0, 0.0, {}};
      hit = HitInfo{};
      hit.t = tmax;
      const PlaneMemo* plane = nullptr;
      if (und_a == 0.0) {
        // The plane: on flat ground h0 and hd repeat column after column,
        // so the last divisions of the channel are reused when they do.
        if (!(h0 < 0.0 || hd >= 0.0)) {
          const PlaneMemo& mm = plane_hit(ch, h0, hd);
          if (mm.t < hit.t) hit = {mm.t, mm.cos_inc, g.reflectivity, 1.0};
          plane = &mm;
        }
      } else {
        wavy_ground_hit(r, h0, hd, hit);
      }
      if (!no_boxes) box_hits(r, hit);
      if (plane)
        column_cone_hits_in(r, plane->ta, hit.t, hit);
      else
        column_cone_hits(r, h0, hd, hit);
      if (!(hit.t < tmax)) continue;
      // Every hit replaces a farther one: still at the plane's range, the
      // hit is the plane's.
      emit(ch, ds,
           plane && hit.t == plane->t ? plane->intensity : static_cast<float>(intensity(hit)));
    }
  }

  void finish_revolution(double t_done, std::int64_t rev) {
    autonomy::LidarScan scan = std::move(rv.cur);
    rv.cur = autonomy::LidarScan{};
    scan.duration_s = period;
    const FaultSchedule& f = cfg.faults;
    if (f.active(t_done, FaultKind::Off)) return;
    if (f.active(t_done, FaultKind::Frozen)) {
      if (!rv.have_last) return;
      scan.points = rv.last_good.points;
    } else if (keep_last && !f.active(t_done, FaultKind::BadValues)) {
      rv.last_good = scan;
      rv.have_last = true;
    }
    if (f.active(t_done, FaultKind::BadValues)) {
      const float nan = std::numeric_limits<float>::quiet_NaN();
      for (auto& p : scan.points) p.x_m = p.y_m = p.z_m = nan;
    }
    if (const FaultWindow* w = f.active(t_done, FaultKind::RateReduced)) {
      const std::int64_t n = std::max<std::int64_t>(1, std::llround(w->factor));
      if (rev % n != 0) return;
    }
    double deliver = t_done;
    if (const FaultWindow* w = f.active(t_done, FaultKind::Delayed)) deliver += w->delay_s;
    // Keep the queue in delivery order (a delay window can end mid-queue).
    auto it = rv.queue.end();
    while (it != rv.queue.begin() && std::prev(it)->first > deliver) --it;
    rv.queue.emplace(it, deliver, std::move(scan));
  }

  void restart() { rv = Revolution{}; }

  std::optional<autonomy::LidarScan> step(const World& world, Rng& rng) {
    const double t = world.time_s();
    const VehicleState& v = world.vehicle();
    const double pose[3] = {v.x_m, v.y_m, v.yaw_rad};
    if (!rv.started) {
      rv.started = true;
      rv.t_prev = t - world.config().dt_s;
      std::copy(pose, pose + 3, rv.prev_pose);
      // The first step also fires a column exactly at its start.
      rv.next_col = std::max<std::int64_t>(
          0, static_cast<std::int64_t>(std::ceil(rv.t_prev / col_dt - 1e-9)));
    }
    sync(world);
    const double span = t - rv.t_prev;
    // The yaw's change over the step, and cos and sin of the yaw at its
    // start (once the step fires a column): a column's yaw is the start's
    // turned by its share of the change, whose cos and sin are short series
    // (a step turns the car by far less than 0.01 rad; one sincos a step
    // instead of one a column).
    const double dyaw = wrap(pose[2] - rv.prev_pose[2]);
    const bool small_turn = std::abs(dyaw) <= 0.01;
    double cy0 = 1.0, sy0 = 0.0;
    bool have_cs0 = false;
    while (span > 0.0) {
      const double tg = static_cast<double>(rv.next_col) * col_dt;
      if (tg > t + 1e-12) break;
      const std::int64_t rev = rv.next_col / columns;
      const int k = static_cast<int>(rv.next_col % columns);
      const double a = std::clamp((tg - rv.t_prev) / span, 0.0, 1.0);
      const double p[3] = {rv.prev_pose[0] + a * (pose[0] - rv.prev_pose[0]),
                           rv.prev_pose[1] + a * (pose[1] - rv.prev_pose[1]),
                           rv.prev_pose[2] + a * dyaw};
      if (rev != rv.cur_rev) {
        rv.cur_rev = rev;
        rv.cur_full = k == 0;
        rv.cur.points.clear();
        rv.cur.points.reserve(static_cast<std::size_t>(columns) *
                              static_cast<std::size_t>(channels));
        rv.cur.stamp_s = static_cast<double>(rev * columns) * col_dt;
        std::copy(p, p + 3, rv.rev_pose);
        rv.rev_cos = std::cos(p[2]);
        rv.rev_sin = std::sin(p[2]);
      }
      double c = rv.rev_cos, sn = rv.rev_sin;
      if (cfg.motion_distortion) {
        if (small_turn) {
          if (!have_cs0) {
            cy0 = std::cos(rv.prev_pose[2]);
            sy0 = std::sin(rv.prev_pose[2]);
            have_cs0 = true;
          }
          // Taylor series to d^6 and d^7: the first terms left out are below
          // 1e-20 for |d| <= 0.01.
          const double d = a * dyaw, d2 = d * d;
          const double cd = 1.0 - d2 * (0.5 - d2 * (1.0 / 24.0 - d2 * (1.0 / 720.0)));
          const double sd = d * (1.0 - d2 * (1.0 / 6.0 - d2 * (1.0 / 120.0 - d2 * (1.0 / 5040.0))));
          c = cy0 * cd - sy0 * sd;
          sn = sy0 * cd + cy0 * sd;
        } else {
          c = std::cos(p[2]);
          sn = std::sin(p[2]);
        }
      }
      const double sigma = cfg.range_noise_m * cfg.faults.noise_scale(tg);
      fire_column(k, cfg.motion_distortion ? p : rv.rev_pose, c, sn,
                  static_cast<float>(tg - rv.cur.stamp_s), sigma, rng, rv.cur);
      ++rv.next_col;
      if (k == columns - 1) {
        if (rv.cur_full) finish_revolution(t, rev);
        rv.cur_rev = -1;
      }
    }
    rv.t_prev = t;
    std::copy(pose, pose + 3, rv.prev_pose);
    if (!rv.queue.empty() && rv.queue.front().first <= t + 1e-12) {
      std::optional<autonomy::LidarScan> out(std::move(rv.queue.front().second));
      rv.queue.pop_front();
      return out;
    }
    return std::nullopt;
  }
};

LidarSim::LidarSim(const LidarConfig& cfg, const SceneConfig& scene)
    : impl_(std::make_unique<Impl>(cfg, scene)), cfg_(cfg) {}

LidarSim::~LidarSim() = default;

void LidarSim::restart() { impl_->restart(); }

std::optional<autonomy::LidarScan> LidarSim::step(const World& world, Rng& rng) {
  return impl_->step(world, rng);
}

std::optional<LidarSim::Hit> LidarSim::cast(const World& world, const double origin[3],
                                            const double dir[3]) const {
  const double n = std::sqrt(dir[0] * dir[0] + dir[1] * dir[1] + dir[2] * dir[2]);
  if (!(n > 0.0) || !std::isfinite(n)) return std::nullopt;
  impl_->sync(world);
  const double d[3] = {dir[0] / n, dir[1] / n, dir[2] / n};
  HitInfo h;
  if (!impl_->cast_ray(origin, d, cfg_.max_range_m, h)) return std::nullopt;
  return Hit{h.t, Impl::intensity(h)};
}

autonomy::LidarScan LidarSim::scan_now(const World& world, Rng& rng) const {
  impl_->sync(world);
  autonomy::LidarScan scan;
  scan.stamp_s = world.time_s();
  scan.duration_s = impl_->period;
  scan.points.reserve(static_cast<std::size_t>(impl_->columns) *
                      static_cast<std::size_t>(impl_->channels));
  const VehicleState& v = world.vehicle();
  const double pose[3] = {v.x_m, v.y_m, v.yaw_rad};
  const double c = std::cos(pose[2]), s = std::sin(pose[2]);
  for (int k = 0; k < impl_->columns; ++k)
    impl_->fire_column(k, pose, c, s, static_cast<float>(k * impl_->col_dt), cfg_.range_noise_m,
                       rng, scan);
  return scan;
}

int LidarSim::columns() const { return impl_->columns; }

}  // namespace shark::sim
