#include "scenarios/eval.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace shark::scenarios {

namespace {

int bin_of(const std::vector<RangeBin>& bins, double r) {
  for (std::size_t i = 0; i < bins.size(); ++i)
    if (r >= bins[i].lo_m && r < bins[i].hi_m) return static_cast<int>(i);
  return -1;
}

}  // namespace

std::vector<RangeBin> default_range_bins() {
  return {{0.0, 5.0}, {5.0, 10.0}, {10.0, 15.0}, {15.0, 20.0}};
}

ColourEvalResult eval_colour(const autonomy::ColourNet& net,
                             const std::vector<autonomy::ColourSample>& samples,
                             const std::vector<RangeBin>& bins) {
  ColourEvalResult res;
  for (const auto& b : bins) res.bins.push_back({b});
  res.samples = samples.size();
  std::vector<std::array<float, 2>> cones;
  for (const auto& s : samples) {
    cones.clear();
    for (int i = 0; i < autonomy::kColourSlots && s.label[i] != 0; ++i)
      cones.push_back({s.xy[2 * i], s.xy[2 * i + 1]});
    if (cones.empty()) continue;
    const std::vector<std::array<float, 3>> p = net.classify(cones);
    for (std::size_t i = 0; i < cones.size(); ++i) {
      int best = 0;
      if (i < p.size())
        for (int c = 1; c < 3; ++c)
          if (p[i][c] > p[i][best]) best = c;
      const bool ok = i < p.size() && best == s.label[i];
      const double r = s.range_m[i];
      ++res.all.cones;
      res.all.correct += ok;
      if (r < 10.0) {
        ++res.within_10m.cones;
        res.within_10m.correct += ok;
      }
      const int b = bin_of(bins, r);
      if (b >= 0) {
        ++res.bins[b].cones;
        res.bins[b].correct += ok;
      }
    }
  }
  return res;
}

LidarEvalResult eval_lidar(const LidarEvalConfig& cfg, const DatasetProgress& progress) {
  if (cfg.tracks < 1) throw std::invalid_argument("eval lidar: tracks must be >= 1");
  if (cfg.bins.empty()) throw std::invalid_argument("eval lidar: no range bins");
  if (!(cfg.match_radius_m > 0.0))
    throw std::invalid_argument("eval lidar: match_radius_m must be > 0");
  const sim::LidarConfig lcfg = sim::lidar_preset(cfg.drive.lidar_preset);
  autonomy::LidarConeDetectorConfig det_cfg = cfg.detector;
  det_cfg.mount = lcfg.mount;
  const double lowest = lcfg.elevations_rad.empty() ? lcfg.min_elevation_rad
                                                    : *std::min_element(lcfg.elevations_rad.begin(),
                                                                        lcfg.elevations_rad.end());
  LidarEvalResult res;
  for (const auto& b : cfg.bins) res.bins.push_back({b});
  double err_sum = 0.0, err2_sum = 0.0, bx = 0.0, by = 0.0;
  struct Pair {
    double e2;
    std::size_t t, d;
  };
  std::vector<Pair> pairs;
  for (int i = 0; i < cfg.tracks; ++i) {
    const std::uint64_t seed = cfg.seed + static_cast<std::uint64_t>(i);
    const tracks::Track track = tracks::generate_track(seed, cfg.generator);
    Rng rng(seed ^ 0xE7A1u);
    autonomy::LidarConeDetector detector(det_cfg);
    drive_track(
        track, cfg.drive, rng,
        [&](const autonomy::LidarScan& scan, const PoseAt& pose, const sim::World& w) {
          ++res.scans;
          const sim::VehicleState& v = w.vehicle();  // one revolution after the stamp
          // Against the truth at the stamp the detector undoes the motion
          // distortion, with the car's velocity (as the EKF would give it).
          const autonomy::ConeObservations obs =
              cfg.truth_at_firing_time
                  ? detector.detect(scan)
                  : detector.detect(scan, Eigen::Vector3d(v.vx_mps, v.vy_mps, v.yaw_rate_radps));
          std::vector<BodyPoint> truth;
          const PoseAt end{v.x_m, v.y_m, v.yaw_rad};
          for (const auto& c : w.cones()) {
            BodyPoint p = to_body(pose, c.x_m, c.y_m);
            if (cfg.truth_at_firing_time)  // twice: the firing azimuth from the first guess
              for (int it = 0; it < 2; ++it)
                p = to_body(pose_at_firing(pose, end, lcfg.mount, p.x_m, p.y_m), c.x_m, c.y_m);
            const double r = std::hypot(p.x_m, p.y_m);
            if (bin_of(cfg.bins, r) < 0) continue;
            const double ds = std::hypot(p.x_m - lcfg.mount.x_m, p.y_m - lcfg.mount.y_m);
            if (ds < lcfg.min_range_m) continue;
            const double top = sim::cone_shape(c.role).height_m;
            if (std::atan2(top - lcfg.mount.z_m, ds) < lowest) continue;
            truth.push_back(p);
          }
          // One-to-one matching, closest pairs first.
          pairs.clear();
          const double r2 = cfg.match_radius_m * cfg.match_radius_m;
          for (std::size_t t = 0; t < truth.size(); ++t)
            for (std::size_t d = 0; d < obs.cones.size(); ++d) {
              const double dx = obs.cones[d].x_m - truth[t].x_m;
              const double dy = obs.cones[d].y_m - truth[t].y_m;
              const double e2 = dx * dx + dy * dy;
              if (e2 <= r2) pairs.push_back({e2, t, d});
            }
          std::sort(pairs.begin(), pairs.end(), [](const Pair& a, const Pair& b) {
            if (a.e2 != b.e2) return a.e2 < b.e2;
            return a.t != b.t ? a.t < b.t : a.d < b.d;
          });
          std::vector<char> t_used(truth.size(), 0), d_used(obs.cones.size(), 0);
          for (const Pair& p : pairs) {
            if (t_used[p.t] || d_used[p.d]) continue;
            t_used[p.t] = d_used[p.d] = 1;
            const double e = std::sqrt(p.e2);
            err_sum += e;
            err2_sum += p.e2;
            bx += obs.cones[p.d].x_m - truth[p.t].x_m;
            by += obs.cones[p.d].y_m - truth[p.t].y_m;
            ++res.matched;
          }
          for (std::size_t t = 0; t < truth.size(); ++t) {
            const int b = bin_of(cfg.bins, std::hypot(truth[t].x_m, truth[t].y_m));
            ++res.bins[b].truth;
            res.bins[b].found += t_used[t];
          }
          for (std::size_t d = 0; d < obs.cones.size(); ++d) {
            const int b = bin_of(cfg.bins, std::hypot(obs.cones[d].x_m, obs.cones[d].y_m));
            if (b < 0) continue;
            ++res.bins[b].detected;
            res.bins[b].correct += d_used[d];
          }
          return true;
        });
    if (progress) progress(i + 1, cfg.tracks, res.scans);
  }
  if (res.matched) {
    res.mean_error_m = err_sum / static_cast<double>(res.matched);
    res.rms_error_m = std::sqrt(err2_sum / static_cast<double>(res.matched));
    res.bias_x_m = bx / static_cast<double>(res.matched);
    res.bias_y_m = by / static_cast<double>(res.matched);
  }
  return res;
}

}  // namespace shark::scenarios
