#include "scenarios/runner/runner.h"

#include <Eigen/Cholesky>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <memory>
#include <numbers>
#include <optional>
#include <stdexcept>

#include "autonomy/perception/vision/ground_homography.h"
#include "autonomy/stack.h"
#include "common/math.h"
#include "common/rng.h"
#include "render/labels.h"
#include "render/renderer.h"
#include "scenarios/config_io.h"
#include "scenarios/render_frame.h"
#include "sim/cone_sensor.h"
#include "sim/lidar.h"
#include "sim/sensors.h"
#include "sim/world.h"
#include "tracks/formats.h"
#include "tracks/generator.h"
#include "tracks/stock.h"

namespace shark::scenarios {

namespace {

// Steps between two runs of a module at rate_hz (at least every step).
std::uint64_t every(double rate_hz, double dt_s) {
  return std::max<std::uint64_t>(1,
                                 static_cast<std::uint64_t>(std::llround(1.0 / (rate_hz * dt_s))));
}

std::vector<autonomy::PathPoint> known_route(const tracks::Track& t) {
  std::vector<autonomy::PathPoint> path;
  path.reserve(t.centerline.size());
  for (const auto& c : t.centerline)
    path.push_back({c.x_m, c.y_m, c.width_left_m, c.width_right_m});
  return path;
}

double wrap_angle(double a) {
  a = std::fmod(a + std::numbers::pi, 2.0 * std::numbers::pi);
  if (a < 0.0) a += 2.0 * std::numbers::pi;
  return a - std::numbers::pi;
}

// Calibration = truth: the stack knows exactly where its sensors sit and
// where the car is staged (a perfectly surveyed car; see scenario.h).
void calibrate_from_truth(autonomy::LocalizationConfig& l, const Scenario& sc,
                          const tracks::Track& track, const sim::World& world) {
  l.datum_lat_deg = track.origin.lat_deg;
  l.datum_lon_deg = track.origin.lon_deg;
  l.datum_alt_m = track.origin.alt_m;
  const sim::VehicleState& v = world.vehicle();
  l.initial_x_m = v.x_m;
  l.initial_y_m = v.y_m;
  l.initial_yaw_rad = v.yaw_rad;
  l.lidar_odometry.mount = sc.sensors.lidar.config.mount;
  l.gnss_antenna_x_m = sc.sensors.suite.gnss.antenna_x_m;
  l.gnss_antenna_y_m = sc.sensors.suite.gnss.antenna_y_m;
}

// sensors.camera.label_boxes: the camera frame's ground-truth label boxes as
// the stack's detections (class probability 1, score 1), so a run shows the
// camera pipeline without the learned detector's error. The runner labels
// each frame it renders (id pass) and hands the boxes over here; the stack
// asks with the frame, matched by its stamp.
struct LabelBoxes {
  double stamp_s = -1.0;
  std::vector<autonomy::ImageDetection> boxes;
};

class LabelBoxDetector final : public autonomy::ConeDetector {
 public:
  explicit LabelBoxDetector(std::shared_ptr<const LabelBoxes> frame) : frame_(std::move(frame)) {}
  std::vector<autonomy::ImageDetection> detect(const autonomy::CameraImage& image) override {
    if (image.stamp_s != frame_->stamp_s) return {};
    return frame_->boxes;
  }

 private:
  std::shared_ptr<const LabelBoxes> frame_;
};

void label_frame(render::OsMesaRenderer& camera, const render::Scene& scene,
                 const tracks::Pose2& car, double stamp_s, render::IdImage& ids, LabelBoxes& out) {
  out.stamp_s = stamp_s;
  out.boxes.clear();
  camera.render_ids(scene, car, ids);
  for (const render::ConeLabel& l : render::label_cones(scene, camera.camera(), car, ids)) {
    autonomy::ImageDetection d;
    d.left_px = l.box.left;
    d.top_px = l.box.top;
    d.right_px = l.box.right;
    d.bottom_px = l.box.bottom;
    d.cls = l.cls;
    d.score = 1.0;
    d.class_prob[static_cast<std::size_t>(l.cls)] = 1.0;
    out.boxes.push_back(d);
  }
}

double wheel_reach(const sim::VehicleParams& p) {
  const double lon = std::max(p.cg_to_front_m, p.lr());
  return norm2d(lon, 0.5 * p.track_width_m);
}

}  // namespace

std::string default_colour_model() { return SHARK_SOURCE_DIR "/autonomy/models/colour_fsac.pt"; }
std::string default_camera_calibration() {
  return SHARK_SOURCE_DIR "/autonomy/models/camera_default_calibration.yaml";
}
std::string default_detector_model() {
  return SHARK_SOURCE_DIR "/autonomy/models/cone_detector.pt";
}

tracks::Track make_track(const Scenario& s) {
  tracks::Track t;
  switch (s.track.kind) {
    case TrackSourceKind::Stock:
      t = tracks::stock_track(s.track.stock, s.scheme);
      break;
    case TrackSourceKind::File:
      t = tracks::load_track(s.track.file);
      break;
    case TrackSourceKind::Generate: {
      tracks::GeneratorConfig g = s.track.generator;
      g.scheme = s.scheme;
      t = tracks::generate_track(s.track.generate_seed, g);
      break;
    }
  }
  t.scheme = s.scheme;
  const bool open_route = s.mission == autonomy::MissionKind::Acceleration ||
                          s.mission == autonomy::MissionKind::Skidpad;
  const bool open_track = t.kind != tracks::TrackKind::Loop;
  if (open_route != open_track)
    throw std::runtime_error("scenario '" + s.name + "': mission '" + mission_name(s.mission) +
                             "' does not fit track '" + t.name + "' (a " +
                             tracks::to_string(t.kind) + " layout)");
  return t;
}

namespace {

constexpr int kChannels = static_cast<int>(autonomy::SensorChannel::Count);
static_assert(kChannels == 5, "channel names below follow autonomy::SensorChannel");

// Watches the stack's localization at each stack step: its error against the
// truth at that time, the pose NEES, when each channel first timed out or
// froze, and what the telemetry shows of it.
class LocalizationProbe {
 public:
  explicit LocalizationProbe(bool use_sensors) : use_sensors_(use_sensors) {
    std::fill(first_timeout_, first_timeout_ + kChannels, -1.0);
    std::fill(first_frozen_, first_frozen_ + kChannels, -1.0);
  }

  LocSample sample(double t, const autonomy::VehicleStateEstimate& truth,
                   const autonomy::Stack& stack, bool driving) {
    const autonomy::VehicleStateEstimate& est = stack.estimate();
    const autonomy::Localizer& loc = stack.localizer();
    const Eigen::Vector3d e(est.x_m - truth.x_m, est.y_m - truth.y_m,
                            wrap_angle(est.yaw_rad - truth.yaw_rad));
    last_ = {t, norm2d(e.x(), e.y()), e.z(), kNaN, driving};
    if (use_sensors_) {
      const Eigen::Matrix3d P = loc.covariance().topLeftCorner<3, 3>();
      const Eigen::LDLT<Eigen::Matrix3d> ldlt(P);
      if (ldlt.info() == Eigen::Success && ldlt.isPositive()) last_.nees = e.dot(ldlt.solve(e));
    }
    est_vx_ = est.vx_mps;
    const autonomy::LocalizationHealth& h = loc.health();
    for (int c = 0; c < kChannels; ++c) {
      if (h.channel[c].timed_out && first_timeout_[c] < 0.0) first_timeout_[c] = t;
      if (h.channel[c].frozen && first_frozen_[c] < 0.0) first_frozen_[c] = t;
    }
    using SC = autonomy::SensorChannel;
    health_bits_ = static_cast<std::uint8_t>(
        (h.of(SC::Imu).healthy ? 1 : 0) | (h.of(SC::Gnss).healthy ? 2 : 0) |
        (h.of(SC::Wheels).healthy ? 4 : 0) | (h.of(SC::Lidar).healthy ? 8 : 0) | (h.ok ? 16 : 0) |
        (h.of(SC::Imu).frozen ? 32 : 0));
    if (loc.has_gnss()) gnss_ = loc.last_gnss_position();
    if (loc.has_lidar_odometry()) lo_ = loc.lidar_odometry_pose().head<2>();
    return last_;
  }

  // The telemetry row of the physics state v at t, with the last sample.
  TelemetryRow row(double t, const sim::VehicleState& v, const Scorer& scorer,
                   const autonomy::ControlCommand& cmd, autonomy::AsState as,
                   const autonomy::VehicleStateEstimate& est) const {
    return {t,
            v.x_m,
            v.y_m,
            v.yaw_rad,
            v.vx_mps,
            v.vy_mps,
            v.yaw_rate_radps,
            v.steer_rad,
            v.ax_mps2,
            v.ay_mps2,
            scorer.last_e_y(),
            scorer.last_e_psi(),
            v.sideslip_rad(),
            v.alpha_rear_rad,
            cmd.steer_rad,
            cmd.throttle,
            cmd.brake,
            as,
            scorer.last_progress_m(),
            est.x_m,
            est.y_m,
            est.yaw_rad,
            est_vx_,
            last_.pos_err_m,
            last_.yaw_err_rad,
            gnss_.x(),
            gnss_.y(),
            lo_.x(),
            lo_.y(),
            health_bits_};
  }

  // Per-channel counters at the end, with the first time-out/frozen times.
  std::vector<ChannelReport> channels(const autonomy::LocalizationHealth& h) const {
    static const char* const names[kChannels] = {"imu", "gnss", "wheels", "steering", "lidar"};
    std::vector<ChannelReport> out;
    for (int c = 0; c < kChannels; ++c) {
      const autonomy::ChannelHealth& ch = h.channel[c];
      ChannelReport r;
      r.name = names[c];
      r.accepted = ch.accepted;
      r.rejected_gate = ch.rejected_gate;
      r.rejected_nan = ch.rejected_nan;
      r.healthy_at_end = ch.healthy;
      r.first_timeout_s = first_timeout_[c];
      r.first_frozen_s = first_frozen_[c];
      out.push_back(r);
    }
    return out;
  }

 private:
  static constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  bool use_sensors_;
  double first_timeout_[kChannels], first_frozen_[kChannels];
  LocSample last_;
  double est_vx_ = 0.0;
  Eigen::Vector2d gnss_{kNaN, kNaN};  // NaN (an empty CSV cell) until the first fix
  Eigen::Vector2d lo_{kNaN, kNaN};
  std::uint8_t health_bits_ = 0;
};

}  // namespace

RunOutcome simulate(const Scenario& sc, const tracks::Track& track, const Progress& progress,
                    const StepObserver& observe) {
  RunOutcome out;
  out.scenario_name = sc.name;
  out.track_name = track.name;
  out.mission = mission_name(sc.mission);
  out.seed = sc.seed;

  autonomy::StackConfig stack_cfg = sc.autonomy;
  stack_cfg.mission.kind = sc.mission;
  const bool route_known = sc.mission == autonomy::MissionKind::Acceleration ||
                           sc.mission == autonomy::MissionKind::Skidpad;

  sim::World world(track, sc.vehicle, sc.world);
  if (sc.calibration == Calibration::Truth) {
    calibrate_from_truth(stack_cfg.localization, sc, track, world);
    stack_cfg.perception.lidar.detector.mount = sc.sensors.lidar.config.mount;
  }
  const autonomy::ConeSource cone_source = stack_cfg.perception.cones;
  if (cone_source == autonomy::ConeSource::GroundTruth) {
    // The map clears cells only where the ground-truth sensor looks: its range
    // and field of view, a little inside (a cone at the edge comes and goes).
    autonomy::MappingConfig& mc = stack_cfg.mapping;
    mc.truth_min_range_m = 0.0;
    mc.truth_max_range_m = std::max(0.0, sc.sensor.range_m - 0.5);
    mc.truth_half_fov_rad = std::max(0.0, 0.5 * sc.sensor.fov_rad - 0.05);
  }
  const bool lidar_cones = cone_source == autonomy::ConeSource::Lidar ||
                           cone_source == autonomy::ConeSource::LidarCamera;
  if (lidar_cones && stack_cfg.perception.lidar.colour_model.empty())
    stack_cfg.perception.lidar.colour_model = default_colour_model();
  const bool camera_cones = cone_source == autonomy::ConeSource::Camera ||
                            cone_source == autonomy::ConeSource::LidarCamera;
  if (camera_cones) {
    autonomy::CameraPerceptionConfig& cc = stack_cfg.perception.camera;
    if (cc.calibration.empty()) cc.calibration = default_camera_calibration();
    if (cc.detector_model.empty()) cc.detector_model = default_detector_model();
    // The class -> side map follows the track's colours.
    cc.scheme = sc.scheme == tracks::ColorScheme::FSG ? autonomy::ConeColourScheme::Fsg
                                                      : autonomy::ConeColourScheme::Fsac;
    // A homography made for another image size would silently see nothing.
    const autonomy::GroundHomography h = autonomy::GroundHomography::load(cc.calibration);
    const render::CameraConfig& cam = sc.sensors.camera.config;
    if (h.camera().width_px != cam.width_px || h.camera().height_px != cam.height_px)
      throw std::runtime_error("scenario '" + sc.name + "': calibration '" + cc.calibration +
                               "' is for " + std::to_string(h.camera().width_px) + " x " +
                               std::to_string(h.camera().height_px) +
                               " px frames, sensors.camera gives " + std::to_string(cam.width_px) +
                               " x " + std::to_string(cam.height_px));
  }
  const autonomy::LocalizationConfig& loc_cfg = stack_cfg.localization;
  const bool use_sensors = loc_cfg.mode == autonomy::LocalizationMode::Ekf;
  const bool use_lidar =
      sc.sensors.lidar.enabled && ((use_sensors && loc_cfg.use_lidar_odometry) || lidar_cones);
  std::shared_ptr<LabelBoxes> label_boxes;
  std::unique_ptr<autonomy::ConeDetector> camera_detector;
  if (camera_cones && sc.sensors.camera.label_boxes) {
    label_boxes = std::make_shared<LabelBoxes>();
    camera_detector = std::make_unique<LabelBoxDetector>(label_boxes);
  }
  autonomy::Stack stack(stack_cfg,
                        route_known ? known_route(track) : std::vector<autonomy::PathPoint>{},
                        std::move(camera_detector));
  Rng rng(sc.seed);
  Rng sensor_rng = rng.fork();
  Rng suite_rng = rng.fork();
  Rng lidar_rng = rng.fork();
  std::optional<sim::SensorSuite> suite;
  std::optional<sim::LidarSim> lidar;
  if (use_sensors) suite.emplace(sc.sensors.suite, track.origin, suite_rng);
  if (use_lidar) lidar.emplace(sc.sensors.lidar.config, sc.scene);
  // The camera: an OSMesa renderer only when it is on (runs without it pay
  // nothing). Same seed, same pixels: the noise is seeded from the scenario's
  // seed as `shark render` does (render_frame.cpp), so its frame at T is the
  // one the stack saw.
  std::unique_ptr<render::OsMesaRenderer> camera;
  render::Appearance camera_look;
  if (sc.sensors.camera.enabled) {
    camera = std::make_unique<render::OsMesaRenderer>(sc.sensors.camera.config);
    camera_look.noise_seed = sc.seed ^ 0xCA3E7A5EEDull;
  }
  const int laps = autonomy::mission_laps(sc.mission);
  Scorer scorer(track, sc.scoring, laps, wheel_reach(sc.vehicle));
  out.laps_required =
      track.kind == tracks::TrackKind::Loop
          ? laps
          : std::max(1, scorer.crossings_needed() - (scorer.crossings_needed() > 1));
  out.localization.mode = use_sensors ? "ekf" : "ground_truth";

  const double dt = sc.world.dt_s;
  const std::uint64_t sensor_every = every(sc.sensor.rate_hz, dt);
  const std::uint64_t camera_every = every(sc.sensors.camera.config.rate_hz, dt);
  const std::uint64_t stack_every = every(sc.autonomy.rate_hz, dt);
  const std::uint64_t sample_every = every(sc.scoring.sample_rate_hz, dt);
  const std::uint64_t log_every = every(sc.output.telemetry_rate_hz, dt);
  const std::uint64_t progress_every = every(1.0, dt);
  const std::uint64_t max_steps = static_cast<std::uint64_t>(std::ceil(sc.time_limit_s / dt));
  out.telemetry.reserve(static_cast<std::size_t>(sc.time_limit_s * sc.output.telemetry_rate_hz) +
                        2);
  out.loc_samples.reserve(static_cast<std::size_t>(sc.time_limit_s * sc.autonomy.rate_hz) + 2);

  autonomy::AsSignals signals;
  autonomy::ConeObservations frame;
  bool fresh_frame = false;
  autonomy::SensorInputs inputs;
  autonomy::LidarScan scan;
  bool fresh_scan = false;
  autonomy::CameraImage image;
  bool fresh_image = false;
  render::IdImage ids;  // label_boxes only
  autonomy::ControlCommand cmd;
  std::size_t next_event = 0;
  bool driving_started = false;
  std::string dnf;
  LocalizationProbe probe(use_sensors);
  PerceptionProbe perception(track);
  std::vector<bool> map_in_view(track.cones.size(), false);
  std::size_t lidar_frames = 0;
  std::size_t camera_frames = 0;

  const double standstill2 = sc.scoring.standstill_speed_mps * sc.scoring.standstill_speed_mps;
  const auto wall0 = std::chrono::steady_clock::now();
  Eigen::Vector2d pos(world.vehicle().x_m, world.vehicle().y_m);
  for (std::uint64_t k = 0;; ++k) {
    const double t = world.time_s();
    // Events and RES: latched signals from their times on.
    if (sc.res_go_time_s >= 0.0 && t + 0.5 * dt >= sc.res_go_time_s) signals.res_go = true;
    while (next_event < sc.events.size() && t + 0.5 * dt >= sc.events[next_event].t_s) {
      if (sc.events[next_event].kind == EventKind::ResStop) {
        signals.res_emergency = true;
        scorer.on_res_stop();
      } else {
        signals.res_go = true;
      }
      ++next_event;
    }
    // sense -> autonomy -> step -> score/log
    if (k % sensor_every == 0 && !lidar_cones && !camera_cones) {
      frame = sim::sense_cones(world, sc.sensor, sensor_rng);
      fresh_frame = true;
    }
    if (k % stack_every == 0) {
      const autonomy::VehicleStateEstimate truth = sim::true_state(world);
      inputs.imu.clear();
      inputs.gnss.clear();
      inputs.wheels.clear();
      inputs.steering.clear();
      if (suite) suite->take(inputs);
      inputs.ground_truth = &truth;
      inputs.cones = fresh_frame ? &frame : nullptr;
      inputs.lidar = fresh_scan ? &scan : nullptr;
      inputs.camera = fresh_image ? &image : nullptr;
      const auto s0 = std::chrono::steady_clock::now();
      cmd = stack.step(t, inputs, signals);
      out.timing.stack_s +=
          std::chrono::duration<double>(std::chrono::steady_clock::now() - s0).count();
      inputs.ground_truth = nullptr;
      fresh_frame = false;
      fresh_scan = false;
      fresh_image = false;
      world.command(cmd);
      const autonomy::AsState as_now = stack.state();
      if (!driving_started && as_now == autonomy::AsState::Driving) {
        driving_started = true;
        scorer.on_go(t);
      }
      if (stack.diagnostics().lidar_scans != lidar_frames) {
        lidar_frames = stack.diagnostics().lidar_scans;
        perception.on_frame(stack.lidar_cones(), truth.x_m, truth.y_m, truth.yaw_rad,
                            world.cones());
      }
      if (stack.diagnostics().camera_frames != camera_frames) {
        camera_frames = stack.diagnostics().camera_frames;
        perception.on_frame(stack.camera_cones(), truth.x_m, truth.y_m, truth.yaw_rad,
                            world.cones());
      }
      // The cones the map is judged on: those the car came within the sensors' range of.
      if (stack.mapper()) {
        const double r = std::max(stack_cfg.mapping.lidar_max_range_m,
                                  camera_cones ? stack_cfg.mapping.camera_max_range_m : 0.0);
        const double r2 = r * r;
        for (std::size_t i = 0; i < track.cones.size(); ++i) {
          const double dx = track.cones[i].x_m - truth.x_m, dy = track.cones[i].y_m - truth.y_m;
          if (dx * dx + dy * dy <= r2) map_in_view[i] = true;
        }
        if (out.map.lap_closed_at_s < 0.0 && stack.diagnostics().map_lap_closed)
          out.map.lap_closed_at_s = t;
      }
      // Localization against the truth at this step's time.
      out.loc_samples.push_back(probe.sample(
          t, truth, stack, as_now == autonomy::AsState::Driving && !scorer.finished()));
    }
    auto lap = [](std::chrono::steady_clock::time_point& since) {
      const auto now = std::chrono::steady_clock::now();
      const double d = std::chrono::duration<double>(now - since).count();
      since = now;
      return d;
    };
    auto since = std::chrono::steady_clock::now();
    world.step();
    out.timing.physics_s += lap(since);
    if (suite) suite->step(world);
    out.timing.sensors_s += lap(since);
    if (lidar) {
      if (auto s = lidar->step(world, lidar_rng)) {
        scan = std::move(*s);
        fresh_scan = true;
      }
    }
    out.timing.lidar_s += lap(since);
    // A camera frame of the world after this step, at its rate (like a scan,
    // it reaches the stack at its next step).
    const bool camera_failed =
        sc.sensors.camera.fail_at_s >= 0.0 && world.time_s() >= sc.sensors.camera.fail_at_s;
    bool image_this_step = false;
    if (camera && !camera_failed && (k + 1) % camera_every == 0) {
      const render::Scene scene = scene_from_world(world, track.scheme, camera_look);
      const tracks::Pose2 car = car_pose(world);
      image = camera->render(scene, car, world.time_s());
      if (label_boxes) label_frame(*camera, scene, car, world.time_s(), ids, *label_boxes);
      fresh_image = true;
      image_this_step = true;
      out.timing.camera_s += lap(since);
    }
    const double t1 = world.time_s();
    const sim::VehicleState& v = world.vehicle();
    const Eigen::Vector2d pos1(v.x_m, v.y_m);
    scorer.on_step(t, pos, t1, pos1);
    pos = pos1;
    for (const std::size_t i : world.new_doo()) {
      const auto& c = world.cones()[i];
      scorer.on_doo(c.doo_time_s >= 0.0 ? c.doo_time_s : t1, c.x_m, c.y_m);
    }
    const autonomy::AsState as = stack.state();
    const std::uint64_t k1 = k + 1;
    if (k1 % sample_every == 0) scorer.on_sample({t1, v, v.wheel_positions(sc.vehicle), as});
    if (k1 % log_every == 0)
      out.telemetry.push_back(probe.row(t1, v, scorer, cmd, as, stack.estimate()));
    if (progress && k1 % progress_every == 0) progress(t1, sc.time_limit_s);

    const bool standstill = v.vx_mps * v.vx_mps + v.vy_mps * v.vy_mps < standstill2;
    if (as == autonomy::AsState::Finished) break;
    if (as == autonomy::AsState::Emergency && standstill) {
      dnf = scorer.res_stop() ? "res_stop" : "ebs";
      break;
    }
    if (!scorer.dnf().empty()) {
      dnf = scorer.dnf();
      break;
    }
    if (scorer.overran_stop()) break;
    if (observe && !observe(StepView{world, stack, image_this_step ? &image : nullptr})) {
      dnf = "stopped by observer";
      break;
    }
    if (k1 >= max_steps) {
      dnf = "timeout";
      break;
    }
  }
  const auto wall1 = std::chrono::steady_clock::now();

  // Localization: summary, health, checks; failures join the verdict.
  summarize(out.loc_samples, sc, out.localization);
  out.localization.channels = probe.channels(stack.localizer().health());
  out.perception = perception.summary(
      lidar_cones && camera_cones
          ? "lidar_camera"
          : (lidar_cones ? "lidar" : (camera_cones ? "camera" : "ground_truth")));
  out.perception.detector_precision = stack.camera_detector_precision();
  if (const autonomy::ConeMapper* mp = stack.mapper()) {
    out.map.enabled = true;
    out.map.cones = mp->grid().cones();
    out.map.score = score_map(out.map.cones, track, 0.5, &map_in_view);
    out.map.frames = mp->frames();
    out.map.lap_closed = mp->lap_closed();
    out.map.centerline_m = mp->lap_closed() ? mp->centerline()->length_m : 0.0;
    if (mp->lap_closed()) out.map.centerline = mp->centerline()->points;
    out.map.tiles = mp->grid().tiles();
    out.map.memory_bytes = mp->grid().memory_bytes();
    out.map.grid = mp->grid();
  }
  Verdict verdict = judge(scorer, sc.criteria, dnf);
  const std::vector<std::string> loc_why = localization_failures(out.localization, sc);
  if (!loc_why.empty()) {
    std::string r = verdict.result == "pass" ? std::string() : verdict.reason;
    for (const auto& w : loc_why) r += (r.empty() ? "" : "; ") + w;
    verdict.result = "fail";
    verdict.reason = r;
  }
  out.result = verdict.result;
  out.reason = verdict.reason;
  out.laps = scorer.laps();
  out.penalties = scorer.penalties();
  out.metrics = scorer.metrics();
  for (const auto& l : out.laps) out.lap_total_s += l.time_s;
  out.penalty_s = scorer.penalty_time_s();
  out.total_time_s = out.lap_total_s + out.penalty_s;
  out.sim_time_s = world.time_s();
  out.physics_steps = world.steps();
  out.wall_time_s = std::chrono::duration<double>(wall1 - wall0).count();
  out.realtime_factor = out.wall_time_s > 0.0 ? out.sim_time_s / out.wall_time_s : 0.0;
  out.timing.other_s =
      std::max(0.0, out.wall_time_s - out.timing.physics_s - out.timing.sensors_s -
                        out.timing.lidar_s - out.timing.camera_s - out.timing.stack_s);
  out.timing.stack_parts = stack.diagnostics().timing;
  if (const autonomy::MpcDiagnostics* m = stack.diagnostics().mpc) out.mpc = *m;
  out.state_hash = world.state_hash();
  out.final_as_state = autonomy::to_string(stack.state());
  return out;
}

}  // namespace shark::scenarios
