#include "scenarios/dataset.h"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <limits>
#include <optional>
#include <stdexcept>
#include <string>

#include "scenarios/track_workers.h"

namespace shark::scenarios {

namespace {

std::uint64_t every(double rate_hz, double dt_s) {
  return std::max<std::uint64_t>(1,
                                 static_cast<std::uint64_t>(std::llround(1.0 / (rate_hz * dt_s))));
}

double wrap(double a) { return std::remainder(a, 2.0 * 3.14159265358979323846); }

// 1 = left, 2 = right of the centerline (lateral >= 0 counts as left).
std::uint8_t side_label(const tracks::Track& track, double wx, double wy) {
  const tracks::PathProjection p =
      tracks::project(track.centerline, track.centerline_closed, Eigen::Vector2d(wx, wy));
  return p.lateral_m >= 0.0 ? 1 : 2;
}

}  // namespace

BodyPoint to_body(const PoseAt& pose, double wx, double wy) {
  const double c = std::cos(pose.yaw_rad), s = std::sin(pose.yaw_rad);
  const double dx = wx - pose.x_m, dy = wy - pose.y_m;
  return {c * dx + s * dy, -s * dx + c * dy};
}

PoseAt pose_at_firing(const PoseAt& pose0, const PoseAt& pose1, const autonomy::SensorMount& mount,
                      double x_m, double y_m) {
  constexpr double kTwoPi = 2.0 * 3.14159265358979323846;
  const double az = std::atan2(y_m - mount.y_m, x_m - mount.x_m) - mount.yaw_rad;
  double f = std::fmod(3.14159265358979323846 - az, kTwoPi) / kTwoPi;  // 0 at the back
  if (f < 0.0) f += 1.0;
  return {pose0.x_m + f * (pose1.x_m - pose0.x_m), pose0.y_m + f * (pose1.y_m - pose0.y_m),
          pose0.yaw_rad + f * wrap(pose1.yaw_rad - pose0.yaw_rad)};
}

int drive_track(const tracks::Track& track, const DriveConfig& cfg, Rng& rng,
                const ScanCallback& on_scan) {
  if (cfg.scan_every < 1) throw std::invalid_argument("drive: scan_every must be >= 1");
  if (!(cfg.world.dt_s > 0.0)) throw std::invalid_argument("drive: world dt_s must be > 0");
  if (!(cfg.time_limit_s > 0.0)) throw std::invalid_argument("drive: time_limit_s must be > 0");
  const sim::LidarConfig lcfg = sim::lidar_preset(cfg.lidar_preset);
  const double dt = cfg.world.dt_s;
  const double period_s = 1.0 / lcfg.rate_hz;
  const auto rev_steps = static_cast<std::int64_t>(std::llround(period_s / dt));
  if (rev_steps < 4 || std::abs(static_cast<double>(rev_steps) * dt - period_s) > 1e-9)
    throw std::invalid_argument("drive: the LiDAR period must be a whole number (>= 4) of steps");

  sim::World world(track, cfg.vehicle, cfg.world);
  autonomy::StackConfig sc = cfg.stack;
  sc.mission.kind = autonomy::MissionKind::Autocross;
  sc.mission.ready_wait_s = cfg.ready_wait_s;
  sc.localization.mode = autonomy::LocalizationMode::GroundTruth;
  autonomy::Stack stack(sc);
  Rng sensor_rng = rng.fork();
  Rng lidar_rng = rng.fork();

  const std::uint64_t sensor_every = every(cfg.cone_sensor.rate_hz, dt);
  const std::uint64_t stack_every = every(sc.rate_hz, dt);
  const auto max_steps = static_cast<std::uint64_t>(std::ceil(cfg.time_limit_s / dt));
  // Poses of the last steps, by step index, to know where the car was at a
  // scan's stamp (the revolution's first firing, up to one period back).
  const std::size_t hist_n = static_cast<std::size_t>(2 * rev_steps + 8);
  std::vector<PoseAt> hist(hist_n);
  auto record = [&](std::uint64_t step) {
    const sim::VehicleState& v = world.vehicle();
    hist[step % hist_n] = {v.x_m, v.y_m, v.yaw_rad};
  };
  record(0);

  // Built once, restarted for each revolution taken (as good as a new one,
  // without rebuilding its tables and cone grid every time).
  std::optional<sim::LidarSim> lidar;
  bool lidar_on = false;
  std::int64_t next_rev = -1;  // revolution index to take next (-1: not driving yet)
  autonomy::ConeObservations frame;
  bool fresh = false;
  autonomy::AsSignals signals;
  signals.res_go = true;
  int taken = 0;
  for (std::uint64_t k = 0; k < max_steps; ++k) {
    const double t = world.time_s();
    if (k % sensor_every == 0) {
      frame = sim::sense_cones(world, cfg.cone_sensor, sensor_rng);
      fresh = true;
    }
    if (k % stack_every == 0) {
      const autonomy::VehicleStateEstimate truth = sim::true_state(world);
      world.command(stack.step(t, truth, fresh ? &frame : nullptr, signals));
      fresh = false;
    }
    world.step();
    const std::uint64_t k1 = k + 1;
    record(k1);
    const autonomy::AsState as = stack.state();
    if (as == autonomy::AsState::Finished || as == autonomy::AsState::Emergency) break;
    if (as != autonomy::AsState::Driving) continue;
    if (next_rev < 0) next_rev = static_cast<std::int64_t>(k1) / rev_steps + 1;
    if (!lidar_on && static_cast<std::int64_t>(k1) + 2 >= next_rev * rev_steps) {
      if (lidar)
        lidar->restart();
      else
        lidar.emplace(lcfg, cfg.scene);
      lidar_on = true;
    }
    if (!lidar_on) continue;
    std::optional<autonomy::LidarScan> scan = lidar->step(world, lidar_rng);
    if (!scan) continue;
    // The pose at the stamp, interpolated between the two steps around it.
    const double f = scan->stamp_s / dt;
    const auto s0 = static_cast<std::uint64_t>(std::floor(f));
    if (s0 + hist_n <= k1 + 1) continue;  // older than the history (cannot happen unfaulted)
    const double a = f - static_cast<double>(s0);
    const PoseAt& p0 = hist[s0 % hist_n];
    const PoseAt& p1 = hist[std::min<std::uint64_t>(s0 + 1, k1) % hist_n];
    const PoseAt pose{p0.x_m + a * (p1.x_m - p0.x_m), p0.y_m + a * (p1.y_m - p0.y_m),
                      p0.yaw_rad + a * wrap(p1.yaw_rad - p0.yaw_rad)};
    ++taken;
    if (!on_scan(*scan, pose, world)) break;
    const auto rev = static_cast<std::int64_t>(std::llround(scan->stamp_s / period_s));
    next_rev = rev + cfg.scan_every;
    if (cfg.scan_every > 1) lidar_on = false;
  }
  return taken;
}

bool make_colour_sample(const std::vector<autonomy::ConeObservation>& detections,
                        const PoseAt& pose, const tracks::Track& track,
                        const std::vector<sim::ConeStatus>& true_cones,
                        const ColourDatasetConfig& cfg, autonomy::ColourSample& out,
                        std::size_t* unmatched) {
  const std::vector<std::size_t> slots =
      autonomy::colour_slots(detections, cfg.max_range_m, cfg.min_forward_m);
  if (slots.empty()) return false;
  out = autonomy::ColourSample{};
  const std::size_t n = slots.size();
  const double r2 = cfg.match_radius_m * cfg.match_radius_m;
  for (std::size_t i = 0; i < n; ++i) {
    const autonomy::ConeObservation& d = detections[slots[i]];
    const double c = std::cos(pose.yaw_rad), s = std::sin(pose.yaw_rad);
    const double wx = pose.x_m + c * d.x_m - s * d.y_m;
    const double wy = pose.y_m + s * d.x_m + c * d.y_m;
    double best = std::numeric_limits<double>::infinity();
    const sim::ConeStatus* nearest = nullptr;
    for (const auto& tc : true_cones) {
      const double e2 = (tc.x_m - wx) * (tc.x_m - wx) + (tc.y_m - wy) * (tc.y_m - wy);
      if (e2 < best) best = e2, nearest = &tc;
    }
    std::uint8_t label = 0;
    if (nearest && best <= r2) {
      if (nearest->role == tracks::ConeRole::Left)
        label = 1;
      else if (nearest->role == tracks::ConeRole::Right)
        label = 2;
      else
        label = side_label(track, nearest->x_m, nearest->y_m);
    } else {
      label = side_label(track, wx, wy);
      if (unmatched) ++*unmatched;
    }
    out.xy[2 * i] = static_cast<float>(d.x_m);
    out.xy[2 * i + 1] = static_cast<float>(d.y_m);
    out.label[i] = label;
    out.range_m[i] = static_cast<float>(std::sqrt(d.x_m * d.x_m + d.y_m * d.y_m));
  }
  return true;
}

tracks::GeneratorConfig dataset_track_generator(const ColourDatasetConfig& cfg,
                                                std::uint64_t seed) {
  auto check = [](double lo, double hi, const char* what) {
    if (!(lo > 0.0) || !(hi >= lo) || !std::isfinite(hi))
      throw std::invalid_argument(std::string("dataset: ") + what +
                                  " range must be 0 < min <= max, got " + std::to_string(lo) +
                                  " .. " + std::to_string(hi));
  };
  check(cfg.width_min_m, cfg.width_max_m, "track width");
  check(cfg.spacing_min_m, cfg.spacing_max_m, "cone spacing");
  tracks::GeneratorConfig g = cfg.generator;
  g.scheme = cfg.scheme;
  // Its own stream: the layout does not shift the track's noise draws.
  Rng layout(seed ^ 0x1A7047D5EEDull);
  g.width_m = layout.uniform(cfg.width_min_m, cfg.width_max_m);
  g.cone_spacing_m = layout.uniform(cfg.spacing_min_m, cfg.spacing_max_m);
  return g;
}

std::vector<autonomy::ColourSample> generate_colour_dataset(const ColourDatasetConfig& cfg,
                                                            const DatasetProgress& progress,
                                                            ColourDatasetStats* stats) {
  if (cfg.tracks < 1) throw std::invalid_argument("dataset: tracks must be >= 1");
  if (cfg.samples_per_track < 0)
    throw std::invalid_argument("dataset: samples_per_track must be >= 0");
  if (!(cfg.max_range_m > 0.0)) throw std::invalid_argument("dataset: max_range_m must be > 0");
  if (!(cfg.match_radius_m > 0.0))
    throw std::invalid_argument("dataset: match_radius_m must be > 0");
  if (cfg.jobs < 1) throw std::invalid_argument("dataset: jobs must be >= 1");
  dataset_track_generator(cfg, cfg.seed);  // checks the layout ranges before any work
  const auto wall0 = std::chrono::steady_clock::now();
  ColourDatasetStats st;
  std::vector<autonomy::ColourSample> samples;
  ColourDatasetConfig lcfg = cfg;  // the detector's calibration = the preset's mount
  lcfg.detector.mount = sim::lidar_preset(cfg.drive.lidar_preset).mount;
  // One track's two counters, then its samples, as a worker's result.
  auto one_track = [&lcfg, &cfg](int i) {
    const autonomy::LidarConeDetectorConfig& det_cfg = lcfg.detector;
    const std::uint64_t seed = cfg.seed + static_cast<std::uint64_t>(i);
    const tracks::Track track = tracks::generate_track(seed, dataset_track_generator(cfg, seed));
    // The noise of a track depends on its seed only, so a track's samples do
    // not change with how many tracks come before it (or which worker made
    // them).
    Rng rng(seed ^ 0xC0105DA7A5E7ull);
    autonomy::LidarConeDetector detector(det_cfg);
    std::vector<autonomy::ColourSample> mine;
    std::array<std::uint64_t, 2> counts{};  // unmatched, empty scans
    drive_track(track, cfg.drive, rng,
                [&](const autonomy::LidarScan& scan, const PoseAt& pose, const sim::World& w) {
                  // Deskewed with the car's velocity, as the stack does with the
                  // EKF's: the cones are then in the body frame at the stamp.
                  const sim::VehicleState& v = w.vehicle();  // one revolution after the stamp
                  const autonomy::ConeObservations obs =
                      detector.detect(scan, Eigen::Vector3d(v.vx_mps, v.vy_mps, v.yaw_rate_radps));
                  autonomy::ColourSample smp;
                  std::size_t unmatched = 0;
                  if (make_colour_sample(obs.cones, pose, track, w.cones(), lcfg, smp, &unmatched))
                    mine.push_back(smp);
                  else
                    ++counts[1];
                  counts[0] += unmatched;
                  return cfg.samples_per_track == 0 ||
                         static_cast<int>(mine.size()) < cfg.samples_per_track;
                });
    ResultWriter out;
    out.pod(counts);
    out.pods(mine);
    return out.take();
  };
  run_track_workers(cfg.tracks, cfg.jobs, one_track, [&](int i, std::string&& r) {
    ResultReader in(r, "dataset: track " + std::to_string(i));
    const auto counts = in.pod<std::array<std::uint64_t, 2>>();
    in.pods(samples);
    in.done();
    st.unmatched += counts[0];
    st.empty_scans += counts[1];
    if (progress) progress(i + 1, cfg.tracks, samples.size());
  });
  st.samples = samples.size();
  for (const auto& smp : samples)
    for (const std::uint8_t l : smp.label) {
      st.cones += l != 0;
      st.left += l == 1;
      st.right += l == 2;
    }
  st.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  if (stats) *stats = st;
  return samples;
}

}  // namespace shark::scenarios
