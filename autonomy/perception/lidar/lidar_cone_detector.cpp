// LiDAR cone detection: Himmelsbach ground removal, PCL Euclidean clustering,
// cone envelope filter and near-side correction (see the header).
#include "autonomy/perception/lidar/lidar_cone_detector.h"

#include "autonomy/motion.h"
#include "autonomy/point_search.h"

#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/search/search.h>
#include <pcl/segmentation/extract_clusters.h>

#include <Eigen/Dense>
#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numbers>
#include <stdexcept>
#include <string>

namespace shark::autonomy {

namespace {

// Every point's radius neighbours, worked out in one batch (PointSearch: the
// lists pcl::search::KdTree(false) gives, in its order), handed to PCL's
// Euclidean cluster extraction, which asks for them by point index.
class NeighbourLists : public pcl::search::Search<pcl::PointXYZ> {
 public:
  NeighbourLists() : pcl::search::Search<pcl::PointXYZ>("NeighbourLists", false) {}
  std::vector<std::vector<int>> lists;

  using pcl::search::Search<pcl::PointXYZ>::radiusSearch;
  int radiusSearch(pcl::index_t index, double /*radius*/, pcl::Indices& k_indices,
                   std::vector<float>& k_sqr_distances, unsigned int /*max_nn*/) const override {
    k_indices = lists[static_cast<std::size_t>(index)];
    k_sqr_distances.clear();  // extractEuclideanClusters reads only the indices
    return static_cast<int>(k_indices.size());
  }
  int radiusSearch(const pcl::PointXYZ&, double, pcl::Indices&, std::vector<float>&,
                   unsigned int) const override {
    throw std::logic_error("NeighbourLists: neighbours are asked for by point index");
  }
  int nearestKSearch(const pcl::PointXYZ&, int, pcl::Indices&, std::vector<float>&) const override {
    throw std::logic_error("NeighbourLists: no nearest-k search");
  }
};

void validate(const LidarConeDetectorConfig& c) {
  auto require = [](bool ok, const char* what) {
    if (!ok) throw std::invalid_argument(std::string("LidarConeDetectorConfig: ") + what);
  };
  const auto& g = c.ground;
  require(g.sectors >= 1 && g.sectors <= 3600, "ground.sectors must be in [1, 3600]");
  require(g.bin_m > 0.0 && g.max_range_m > 0.0, "ground.bin_m and max_range_m must be > 0");
  require(g.max_range_m / g.bin_m <= 4000.0, "ground.bin_m too small for ground.max_range_m");
  require(g.max_slope > 0.0 && g.max_fit_error_m >= 0.0 && g.ground_threshold_m > 0.0 &&
              g.max_line_gap_m > 0.0 && g.max_slope_change >= 0.0,
          "ground thresholds must be positive");
  require(std::isfinite(g.sensor_height_m), "ground.sensor_height_m must be finite");
  require(g.min_line_span_m >= 0.0, "ground.min_line_span_m must be >= 0");
  require(g.max_new_line_slope_change >= 0.0, "ground.max_new_line_slope_change must be >= 0");
  require(g.plane_fit_range_m > 0.0 && g.plane_band_slope >= 0.0 && g.plane_min_bins >= 3 &&
              g.prior_slope_tolerance >= 0.0,
          "need ground.plane_fit_range_m > 0, plane_band_slope >= 0, plane_min_bins >= 3 and "
          "prior_slope_tolerance >= 0");
  const auto& k = c.cluster;
  require(k.tolerance_m > 0.0, "cluster.tolerance_m must be > 0");
  require(k.min_points >= 1 && k.max_points >= k.min_points,
          "need 1 <= cluster.min_points <= cluster.max_points");
  require(k.max_width_m > 0.0 && k.max_height_m > k.min_height_m,
          "need cluster.max_width_m > 0 and max_height_m > min_height_m");
  require(c.max_range_m > 0.0, "max_range_m must be > 0");
  require(c.base_std_m >= 0.0 && c.std_per_m >= 0.0, "position stds must be >= 0");
  for (double v : {c.mount.x_m, c.mount.y_m, c.mount.z_m, c.mount.roll_rad, c.mount.pitch_rad,
                   c.mount.yaw_rad, c.near_side_correction_m}) {
    require(std::isfinite(v), "mount and near_side_correction_m must be finite");
  }
}

// A ground line z = a + b r over [r0, r1] of one sector (levelled sensor frame).
// ze: the last prototype's own height, where the next line continues from.
struct Line {
  double r0, r1, a, b, ze;
  double at(double r) const { return a + b * r; }
};

// Incremental least squares of z on r.
struct Fit {
  int n = 0;
  double sr = 0, sz = 0, srr = 0, srz = 0, szz = 0, r_first = 0, r_last = 0, z_last = 0;
  void add(double r, double z) {
    if (n == 0) r_first = r;
    ++n;
    sr += r;
    sz += z;
    srr += r * r;
    srz += r * z;
    szz += z * z;
    r_last = r;
    z_last = z;
  }
  // Slope, intercept and rms residual; false when degenerate (one point, or
  // all at one range). Spanning less than min_span the slope of a fit is
  // noise (two bins of one ring): the line then has the slope `fallback`
  // (the ground plane's) through the points' centroid.
  bool solve(double& a, double& b, double& rms, double fallback = 0.0,
             double min_span = 0.0) const {
    if (n < 2) return false;
    if (r_last - r_first < min_span) {
      b = fallback;
      a = (sz - b * sr) / n;
      // sum (z - a - b r)^2 expanded
      const double rss =
          szz + n * a * a + b * b * srr - 2.0 * a * sz - 2.0 * b * srz + 2.0 * a * b * sr;
      rms = std::sqrt(std::max(0.0, rss) / n);
      return true;
    }
    const double den = n * srr - sr * sr;
    if (den <= 1e-12 * std::max(1.0, n * srr)) return false;
    b = (n * srz - sr * sz) / den;
    a = (sz - b * sr) / n;
    const double rss = szz - a * sz - b * srz;
    rms = std::sqrt(std::max(0.0, rss) / n);
    return true;
  }
};

// atan2 to ~1e-5 rad (odd minimax polynomial for atan on [0, 1], then the
// octant folds): only used to pick a polar sector (2 deg wide by default), so
// a point within 1e-5 rad of a sector edge may fall in the neighbour, which
// is as good. libm's atan2f was a tenth of the detector's time.
inline float sector_angle(float y, float x) {
  const float ax = std::abs(x), ay = std::abs(y);
  const float a = std::min(ax, ay) / std::max(ax, ay);  // callers ensure (x, y) != 0
  const float q = a * a;
  float t = ((-0.0464964749f * q + 0.15931422f) * q - 0.327622764f) * q * a + a;
  if (ay > ax) t = 1.57079637f - t;
  if (x < 0.0f) t = 3.14159274f - t;
  return y < 0.0f ? -t : t;
}

// a where mask is all ones, else b (mask is 0 or ~0), bit for bit.
inline float select_bits(std::uint32_t mask, float a, float b) {
  return std::bit_cast<float>((std::bit_cast<std::uint32_t>(a) & mask) |
                              (std::bit_cast<std::uint32_t>(b) & ~mask));
}

}  // namespace

struct LidarConeDetector::Impl {
  LidarConeDetectorConfig cfg;
  Eigen::Matrix3f mount_r;
  bool level_mount = false;  // mount_r is the identity: levelling is a copy
  Eigen::Vector3f mount_t;
  int bins = 0;
  std::vector<double> sector_cos, sector_sin;  // of each sector's middle azimuth

  // Result of the ground segmentation of one scan, for the valid points.
  struct Segmentation {
    std::vector<Eigen::Vector3f> lev;  // levelled sensor frame (R * s)
    std::vector<int> src;              // index into the scan
    std::vector<int> sector;
    std::vector<float> range;
    std::vector<float> ground_z;  // the closest line's height there
    std::vector<std::uint8_t> ground;
    std::vector<float> bin_z;  // lowest z per (sector, bin), +inf when empty
    std::vector<float> bin_r;
    double c0 = 0.0, cx = 0.0, cy = 0.0;  // the near ground plane z = c0 + cx x + cy y
    std::vector<double> plane_b;          // per sector: the plane's slope along it
    struct PlanePoint {
      double x, y, z, r;  // a bin's lowest point (z from a float), levelled sensor frame
    };
    std::vector<PlanePoint> plane_pts;  // fit_plane's input
    std::vector<Line> lines;            // all sectors, each sector's sorted by range
    std::vector<int> sector_first;      // lines of sector s: [sector_first[s], sector_first[s+1])
  };
  Segmentation seg;
  mutable std::vector<std::pair<double, double>> sector_bins;  // segment()'s scratch

  pcl::PointCloud<pcl::PointXYZ>::Ptr cloud{new pcl::PointCloud<pcl::PointXYZ>};
  // Unsorted neighbours: the clusters are the same (PCL sorts each cluster's
  // indices and orders the clusters by size), without sorting every radius
  // search's result by distance.
  PointSearch search;
  std::shared_ptr<NeighbourLists> neighbours = std::make_shared<NeighbourLists>();
  std::vector<pcl::PointIndices> clusters;
  std::vector<int> cloud_of;  // cloud point -> index into seg

  explicit Impl(const LidarConeDetectorConfig& c) : cfg(c) {
    validate(cfg);
    const auto& m = cfg.mount;
    mount_r = mount_rotation(m);
    level_mount = mount_r == Eigen::Matrix3f::Identity();
    mount_t = mount_translation(m);
    bins = static_cast<int>(std::ceil(cfg.ground.max_range_m / cfg.ground.bin_m));
    const int ns = cfg.ground.sectors;
    for (int sec = 0; sec < ns; ++sec) {
      const double az = (sec + 0.5) * 2.0 * std::numbers::pi / ns - std::numbers::pi;
      sector_cos.push_back(std::cos(az));
      sector_sin.push_back(std::sin(az));
    }
  }

  // vel: the car's body velocity (vx, vy, r) during the scan; non-zero undoes
  // the motion distortion (each point moved to the scan-start body frame).
  void segment(const LidarScan& scan, Segmentation& s,
               const Eigen::Vector3d& vel = Eigen::Vector3d::Zero()) const {
    const bool deskew = vel.allFinite() && !vel.isZero();
    const GroundRemovalConfig& g = cfg.ground;
    const int ns = g.sectors;
    // Sized for every point and trimmed after the loop: stores by index,
    // without push_back's capacity test per point.
    const std::size_t np = scan.points.size();
    s.lev.resize(np);
    s.src.resize(np);
    s.sector.resize(np);
    s.range.resize(np);
    std::size_t nv = 0;
    s.bin_z.assign(static_cast<std::size_t>(ns) * bins, std::numeric_limits<float>::infinity());
    s.bin_r.assign(s.bin_z.size(), 0.0f);
    const auto rmax = static_cast<float>(g.max_range_m);
    const auto inv_bin = static_cast<float>(1.0 / g.bin_m);
    const auto sector_scale = static_cast<float>(ns / (2.0 * std::numbers::pi));
    // Points of one column share their time offset: the motion at that
    // offset is computed once per run of equal offsets.
    float motion_t = std::numeric_limits<float>::quiet_NaN();
    float mc = 1.0f, ms = 0.0f, mx = 0.0f, my = 0.0f;
    for (std::size_t i = 0; i < scan.points.size(); ++i) {
      const LidarPoint& p = scan.points[i];
      const Eigen::Vector3f q(p.x_m, p.y_m, p.z_m);
      if (!q.allFinite()) continue;
      // (1 x + 0 y + 0 z is x: the same numbers without the product.)
      Eigen::Vector3f l = level_mount ? q : Eigen::Vector3f(mount_r * q);
      // motion_t only ever holds an offset that is finite and > 0, so a
      // point of the same column skips those tests.
      const float to = p.time_offset_s;
      if (deskew && !(to == motion_t) && std::isfinite(to) && to > 0.0f) {
        motion_t = to;
        double c = 1.0, sn = 0.0;
        const Eigen::Vector3d m = integrate_body_motion(vel.x(), vel.y(), vel.z(), motion_t, c, sn);
        mc = static_cast<float>(c);
        ms = static_cast<float>(sn);
        mx = static_cast<float>(m.x());
        my = static_cast<float>(m.y());
      }
      if (deskew && to == motion_t) {
        const Eigen::Vector3f b = l + mount_t;
        l = Eigen::Vector3f(mc * b.x() - ms * b.y() + mx, ms * b.x() + mc * b.y() + my, b.z()) -
            mount_t;
      }
      const float r2 = l.x() * l.x() + l.y() * l.y();
      if (!(r2 < rmax * rmax) || r2 < 1e-6f) continue;
      const float r = std::sqrt(r2);
      int sec =
          static_cast<int>((sector_angle(l.y(), l.x()) + std::numbers::pi_v<float>)*sector_scale);
      sec = std::clamp(sec, 0, ns - 1);
      const int bin = std::min(static_cast<int>(r * inv_bin), bins - 1);
      const std::size_t cell = static_cast<std::size_t>(sec) * bins + bin;
      // The bin's lowest point, without a branch: on flat ground which point
      // of a bin is lowest is the range noise's draw, and GCC compiled two
      // conditional stores to a jump the CPU mispredicted (segment() was
      // 17.7 % of `shark dataset colour`'s profile with it, 14.7 % with this
      // select by bit mask; the same numbers).
      const float bz = s.bin_z[cell], br = s.bin_r[cell];
      const std::uint32_t lower = 0u - static_cast<std::uint32_t>(l.z() < bz);
      s.bin_r[cell] = select_bits(lower, r, br);
      s.bin_z[cell] = select_bits(lower, l.z(), bz);
      s.lev[nv] = l;
      s.src[nv] = static_cast<int>(i);
      s.sector[nv] = sec;
      s.range[nv] = r;
      ++nv;
    }
    s.lev.resize(nv);
    s.src.resize(nv);
    s.sector.resize(nv);
    s.range.resize(nv);

    fit_plane(s);

    // The plane's slope along each sector (for its lines and the labels).
    s.plane_b.resize(static_cast<std::size_t>(ns));
    for (int sec = 0; sec < ns; ++sec)
      s.plane_b[sec] = s.cx * sector_cos[sec] + s.cy * sector_sin[sec];

    // Lines per sector through the bins' lowest points, nearest bin first.
    s.lines.clear();
    s.sector_first.assign(ns + 1, 0);
    for (int sec = 0; sec < ns; ++sec) {
      s.sector_first[sec] = static_cast<int>(s.lines.size());
      // The previous line: first the near ground plane along this sector.
      const double pa = s.c0, pb = s.plane_b[sec];
      Line prev{0.0, 0.0, pa, pb, pa};
      bool prev_is_prior = true;
      Fit cur;
      auto close = [&]() {
        double a, b, rms;
        if (cur.solve(a, b, rms, pb, g.min_line_span_m)) {
          s.lines.push_back({cur.r_first, cur.r_last, a, b, cur.z_last});
          prev = s.lines.back();
          prev_is_prior = false;
        } else if (cur.n == 1 && !prev_is_prior &&
                   std::abs(cur.z_last - (prev.ze + pb * std::max(0.0, cur.r_last - prev.r1))) <=
                       g.ground_threshold_m) {
          // A lone bin past a line, on the ground continued from the line's
          // end along the plane's slope (the next ring, seen in one bin),
          // marks the ground where it is, and the points near it are
          // labelled against it. Without it they were labelled against the
          // line continued over the gap between two rings: a line of three
          // bins, one a cone's foot, sloped 0.01 off and put the -3 deg
          // ring's ground 6.5 cm low at 14.7 m, and a piece of that ring
          // became a cone. (Before a sector's first line the lone bin may be
          // a near cone's foot where the lowest ring meets the ground: an
          // OS1-64 cone 1.9 m away was lost so.) `prev` stays: the lines
          // after it are built as before, only the labels use it.
          s.lines.push_back(
              {cur.r_first, cur.r_last, cur.z_last - pb * cur.r_last, pb, cur.z_last});
        }
        cur = Fit{};
      };
      // Can (r, z) join `cur` (or start a line when cur is empty)? next: the
      // sector's next bin with points (nullptr: none).
      auto accepts = [&](double r, double z, const std::pair<double, double>* next) {
        // Prediction: the growing line's fit, else the end of the previous
        // line continued along its slope (a curved ground leaves a long
        // line's fit off at its end; its last prototype is not).
        double ra, rb, rrms, gap, pred;
        double bend = prev_is_prior ? g.prior_slope_tolerance : g.max_slope_change;
        if (cur.solve(ra, rb, rrms, pb, g.min_line_span_m)) {
          gap = std::max(0.0, r - cur.r_last);
          pred = ra + rb * r;
          bend = g.max_slope_change;
        } else {
          gap = std::max(0.0, r - prev.r1);
          pred = prev.ze + prev.b * gap;
        }
        if (std::abs(z - pred) > g.ground_threshold_m + bend * gap) return false;
        if (cur.n > 0 && r - cur.r_last > g.max_line_gap_m) return false;
        // Off the prediction by more than the threshold, let in by the gap's
        // allowance alone, while the next bin is back within the threshold
        // of the same prediction: a bump between two rings' ground (a cone's
        // foot that one ring sees 6-7 cm up, alone in its bin), not the
        // ground rising. It stays out of the line, so its points stay above
        // it (without this a test-field cone 8.6 m away was lost in 25 of
        // 80 scans: its foot bin bent the line up under its points).
        if (next && std::abs(z - pred) > g.ground_threshold_m &&
            next->first - r <= g.max_line_gap_m) {
          const double pred_next = cur.n > 0 && cur.solve(ra, rb, rrms, pb, g.min_line_span_m)
                                       ? ra + rb * next->first
                                       : prev.ze + prev.b * std::max(0.0, next->first - prev.r1);
          if (std::abs(next->second - pred_next) <= g.ground_threshold_m) return false;
        }
        Fit t = cur;
        t.add(r, z);
        double a, b, rms;
        if (!t.solve(a, b, rms, pb, g.min_line_span_m))
          return t.n == 1 || std::abs(z - pred) <= g.ground_threshold_m;
        if (std::abs(b) > g.max_slope || rms > g.max_fit_error_m) return false;
        // Two bins alone set the slope: within max_new_line_slope_change of
        // the previous line's (a far cone's foot and the next ring's ground
        // are not one line).
        if (t.n == 2 && t.r_last - t.r_first >= g.min_line_span_m &&
            std::abs(b - prev.b) > g.max_new_line_slope_change)
          return false;
        // The sector's first line passes under the sensor near the plane
        // (Himmelsbach's intercept test): a flat run of cone flanks does not.
        if (prev_is_prior && std::abs(a - pa) > g.ground_threshold_m + g.max_fit_error_m)
          return false;
        return true;
      };
      // The sector's bins with points, nearest first.
      std::vector<std::pair<double, double>>& pts = sector_bins;
      pts.clear();
      for (int bin = 0; bin < bins; ++bin) {
        const std::size_t cell = static_cast<std::size_t>(sec) * bins + bin;
        const float z = s.bin_z[cell];
        if (std::isfinite(z)) pts.emplace_back(s.bin_r[cell], z);
      }
      for (std::size_t j = 0; j < pts.size(); ++j) {
        const auto [r, z] = pts[j];
        const std::pair<double, double>* next = j + 1 < pts.size() ? &pts[j + 1] : nullptr;
        if (accepts(r, z, next)) {
          cur.add(r, z);
          continue;
        }
        if (cur.n == 0) continue;
        close();  // a one-point run is dropped: a lone prototype is not a line
        if (accepts(r, z, next)) cur.add(r, z);
      }
      close();
    }
    s.sector_first[ns] = static_cast<int>(s.lines.size());

    // Label: within the threshold of the line of its sector nearest in range.
    const std::size_t n = s.lev.size();
    s.ground.assign(n, 0);
    s.ground_z.assign(n, 0.0f);
    for (std::size_t i = 0; i < n; ++i) {
      const double r = s.range[i];
      const int sec = s.sector[i];
      const int b0 = s.sector_first[sec], b1 = s.sector_first[sec + 1];
      // No line in the sector: the plane.
      double gz = s.c0 + r * s.plane_b[sec];
      double best = std::numeric_limits<double>::infinity();
      for (int k = b0; k < b1; ++k) {
        const Line& L = s.lines[k];
        const double d = r < L.r0 ? L.r0 - r : (r > L.r1 ? r - L.r1 : 0.0);
        if (d < best) {
          best = d;
          gz = L.at(r);
        }
      }
      s.ground_z[i] = static_cast<float>(gz);
      s.ground[i] = std::abs(s.lev[i].z() - gz) <= g.ground_threshold_m ? 1 : 0;
    }
  }

  // The near ground plane through the bins' lowest points (see the config):
  // least squares in a band around the current plane, narrowing step by step,
  // from the flat prior. Cone and box bins stand above the ground, are few
  // against the ground bins, and fall out of the band as it narrows.
  void fit_plane(Segmentation& s) const {
    const GroundRemovalConfig& g = cfg.ground;
    const double h = g.sensor_height_m;
    double c0 = -h, cx = 0.0, cy = 0.0;
    s.c0 = c0;
    s.cx = s.cy = 0.0;
    const int nb = std::min(bins, static_cast<int>(std::ceil(g.plane_fit_range_m / g.bin_m)));
    // The bins' lowest points within the fit range, once for the four passes
    // (the same numbers in the same order as reading the bins every pass).
    s.plane_pts.clear();
    for (int sec = 0; sec < g.sectors; ++sec) {
      const double cs = sector_cos[sec], sn = sector_sin[sec];
      const std::size_t row = static_cast<std::size_t>(sec) * bins;
      for (int bin = 0; bin < nb; ++bin) {
        const float z = s.bin_z[row + bin];
        if (!std::isfinite(z)) continue;
        const double r = s.bin_r[row + bin];
        if (r > g.plane_fit_range_m) continue;
        s.plane_pts.push_back({r * cs, r * sn, z, r});
      }
    }
    for (const double band_slope :
         {g.plane_band_slope, 0.4 * g.plane_band_slope, 0.15 * g.plane_band_slope, 0.0}) {
      // Normal equations of z = c0 + cx x + cy y, summed by hand (a rank
      // update per bin through Eigen cost more than the rest of the fit).
      double n1 = 0, sx = 0, sy = 0, sxx = 0, sxy = 0, syy = 0, sz = 0, sxz = 0, syz = 0;
      for (const Segmentation::PlanePoint& pt : s.plane_pts) {
        const double x = pt.x, y = pt.y, z = pt.z, r = pt.r;
        if (std::abs(z - (c0 + cx * x + cy * y)) > g.ground_threshold_m + band_slope * r) continue;
        n1 += 1.0;
        sx += x;
        sy += y;
        sxx += x * x;
        sxy += x * y;
        syy += y * y;
        sz += z;
        sxz += x * z;
        syz += y * z;
      }
      if (n1 < g.plane_min_bins) return;  // keep the last good plane (first: the prior)
      Eigen::Matrix3d full;
      full << n1, sx, sy, sx, sxx, sxy, sy, sxy, syy;
      const Eigen::Vector3d atz(sz, sxz, syz);
      const Eigen::LDLT<Eigen::Matrix3d> ldlt(full);
      if (ldlt.info() != Eigen::Success || !(ldlt.rcond() > 1e-9)) return;
      const Eigen::Vector3d c = ldlt.solve(atz);
      if (!c.allFinite() || std::hypot(c.y(), c.z()) > g.max_slope) return;
      c0 = c.x();
      cx = c.y();
      cy = c.z();
      s.c0 = c0;
      s.cx = cx;
      s.cy = cy;
    }
  }

  ConeObservations detect(const LidarScan& scan, const Eigen::Vector3d& vel,
                          LidarDetectionDebug* debug) {
    segment(scan, seg, vel);
    ConeObservations out;
    out.stamp_s = scan.stamp_s;
    const ClusterConfig& k = cfg.cluster;
    // Points near enough to matter, flattened: cones stand upright, so their
    // rings stack in (x, y) and a 2-D tolerance joins them.
    const float reach =
        static_cast<float>(cfg.max_range_m + std::hypot(cfg.mount.x_m, cfg.mount.y_m) + 1.0);
    cloud->clear();
    cloud_of.clear();
    std::size_t ground_points = 0;
    for (std::size_t i = 0; i < seg.lev.size(); ++i) {
      if (seg.ground[i]) {
        ++ground_points;
        continue;
      }
      if (seg.range[i] > reach) continue;
      const Eigen::Vector3f b = seg.lev[i] + mount_t;
      cloud->push_back(pcl::PointXYZ(b.x(), b.y(), 0.0f));
      cloud_of.push_back(static_cast<int>(i));
    }
    clusters.clear();
    if (!cloud->empty()) {
      // What pcl::EuclideanClusterExtraction::extract does with a k-d tree
      // (the tolerance through a float, the clusters largest first), each
      // point's neighbours from one batch of searches instead of a search
      // per point.
      const float tolerance = static_cast<float>(cfg.cluster.tolerance_m);
      search.build(&(*cloud)[0].x, cloud->size(), sizeof(pcl::PointXYZ) / sizeof(float));
      search.neighbours_of_each(tolerance, neighbours->lists);
      neighbours->setInputCloud(cloud);
      pcl::extractEuclideanClusters<pcl::PointXYZ>(*cloud, neighbours, tolerance, clusters,
                                                   static_cast<unsigned>(cfg.cluster.min_points),
                                                   static_cast<unsigned>(cfg.cluster.max_points));
      std::sort(clusters.rbegin(), clusters.rend(), pcl::comparePointClusters);
    }
    const double sx = cfg.mount.x_m, sy = cfg.mount.y_m;
    for (const pcl::PointIndices& c : clusters) {
      double cx = 0.0, cy = 0.0, top = -std::numeric_limits<double>::infinity();
      for (int j : c.indices) {
        cx += (*cloud)[j].x;
        cy += (*cloud)[j].y;
        const int i = cloud_of[j];
        top = std::max(top, static_cast<double>(seg.lev[i].z() - seg.ground_z[i]));
      }
      const double n = static_cast<double>(c.indices.size());
      cx /= n;
      cy /= n;
      double half = 0.0;
      for (int j : c.indices)
        half = std::max(half, std::hypot((*cloud)[j].x - cx, (*cloud)[j].y - cy));
      if (2.0 * half > k.max_width_m || top > k.max_height_m || top < k.min_height_m) continue;
      // Push the centroid of the visible (near) half away from the sensor.
      const double dx = cx - sx, dy = cy - sy, d = std::hypot(dx, dy);
      if (d > 1e-6) {
        cx += cfg.near_side_correction_m * dx / d;
        cy += cfg.near_side_correction_m * dy / d;
      }
      const double range = std::hypot(cx, cy);
      if (range > cfg.max_range_m) continue;
      ConeObservation o;
      o.x_m = cx;
      o.y_m = cy;
      // Taller than any small cone can look: a big (orange) cone.
      o.color = top >= cfg.big_cone_min_top_m && range <= cfg.big_cone_max_range_m
                    ? ObservedColor::BigOrange
                    : ObservedColor::Unknown;
      o.size_known = range <= cfg.big_cone_max_range_m;
      o.confidence = 1.0 - std::exp(-n / 4.0);
      const double sd = cfg.base_std_m + cfg.std_per_m * range;
      o.var_x_m2 = o.var_y_m2 = sd * sd;
      out.cones.push_back(o);
    }
    if (debug) {
      debug->input_points = scan.points.size();
      debug->ground_points = ground_points;
      debug->clusters = clusters.size();
      debug->is_ground.assign(scan.points.size(), 0);
      for (std::size_t i = 0; i < seg.src.size(); ++i) debug->is_ground[seg.src[i]] = seg.ground[i];
    }
    return out;
  }
};

LidarConeDetector::LidarConeDetector(const LidarConeDetectorConfig& cfg)
    : impl_(std::make_unique<Impl>(cfg)) {}
LidarConeDetector::~LidarConeDetector() = default;

ConeObservations LidarConeDetector::detect(const LidarScan& scan, LidarDetectionDebug* debug) {
  return impl_->detect(scan, Eigen::Vector3d::Zero(), debug);
}

ConeObservations LidarConeDetector::detect(const LidarScan& scan,
                                           const Eigen::Vector3d& body_velocity,
                                           LidarDetectionDebug* debug) {
  return impl_->detect(scan, body_velocity, debug);
}

std::vector<std::uint8_t> LidarConeDetector::ground_mask(const LidarScan& scan) const {
  Impl::Segmentation& s = impl_->seg;  // reuses the buffers: no allocation per scan
  impl_->segment(scan, s);
  std::vector<std::uint8_t> mask(scan.points.size(), 0);
  for (std::size_t i = 0; i < s.src.size(); ++i) mask[s.src[i]] = s.ground[i];
  return mask;
}

}  // namespace shark::autonomy
