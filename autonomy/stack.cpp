#include "autonomy/stack.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "autonomy/motion.h"
#include "autonomy/perception/vision/yolo_detector.h"
#include "common/math.h"

namespace shark::autonomy {

namespace {

// Seconds since `since`, which moves on to now (the stack's time budget;
// measured, never acted on).
double lap(std::chrono::steady_clock::time_point& since) {
  const auto now = std::chrono::steady_clock::now();
  const double d = std::chrono::duration<double>(now - since).count();
  since = now;
  return d;
}

// Linear resampling of a polyline at even spacing (the known route may come
// at any spacing; the controller and the profile want it even).
std::vector<PathPoint> resample(const std::vector<PathPoint>& in, double spacing) {
  std::vector<PathPoint> out;
  if (in.empty()) return out;
  out.push_back(in.front());
  double carry = 0.0;  // distance since the last emitted point
  for (std::size_t i = 0; i + 1 < in.size(); ++i) {
    const PathPoint& a = in[i];
    const PathPoint& b = in[i + 1];
    const double len = norm2d(b.x_m - a.x_m, b.y_m - a.y_m);
    double pos = spacing - carry;
    for (; pos <= len; pos += spacing) {
      const double w = pos / len;
      out.push_back({a.x_m + w * (b.x_m - a.x_m), a.y_m + w * (b.y_m - a.y_m),
                     a.width_left_m + w * (b.width_left_m - a.width_left_m),
                     a.width_right_m + w * (b.width_right_m - a.width_right_m)});
    }
    carry = len - (pos - spacing);
  }
  if (carry > 1e-6) out.push_back(in.back());
  return out;
}

// "ok", or the channels that are not healthy ("gnss timeout, imu frozen").
std::string localization_status(LocalizationMode mode, const LocalizationHealth& h) {
  if (mode == LocalizationMode::GroundTruth) return h.ok ? "ground truth" : "no ground truth";
  std::string s;
  for (int c = 0; c < static_cast<int>(SensorChannel::Count); ++c) {
    const ChannelHealth& ch = h.channel[c];
    if (ch.healthy) continue;
    if (!s.empty()) s += ", ";
    s += to_string(static_cast<SensorChannel>(c));
    s += ch.frozen ? " frozen" : (ch.timed_out ? " timeout" : " bad");
  }
  if (s.empty()) return "ok";
  return (h.ok ? "degraded: " : "lost: ") + s;
}

// Cones seen in the body frame at some stamp, moved into the body frame dt_s
// later: the car's motion meanwhile at velocity (vx, vy, r) (the planner maps
// a frame with the pose of the step it arrives in). Returns how many cones
// have a colour.
std::size_t move_frame(ConeObservations& frame, const Eigen::Vector3d& vel, double dt_s) {
  const Eigen::Vector3d d = integrate_body_motion(vel.x(), vel.y(), vel.z(), std::max(0.0, dt_s));
  const double c = std::cos(d.z()), s = std::sin(d.z());
  std::size_t coloured = 0;
  for (ConeObservation& o : frame.cones) {
    const double x = o.x_m - d.x(), y = o.y_m - d.y();
    o.x_m = c * x + s * y;
    o.y_m = -s * x + c * y;
    // The covariance turns with the frame.
    const double vxx = o.var_x_m2, vyy = o.var_y_m2, vxy = o.cov_xy_m2;
    o.var_x_m2 = c * c * vxx + 2.0 * c * s * vxy + s * s * vyy;
    o.var_y_m2 = s * s * vxx - 2.0 * c * s * vxy + c * c * vyy;
    o.cov_xy_m2 = (c * c - s * s) * vxy + c * s * (vyy - vxx);
    coloured += o.color != ObservedColor::Unknown;
  }
  return coloured;
}

// The camera pipeline: the calibration file's ground homography and the
// YOLO-style detector's weights (paths resolved by the caller), or the given
// detector instead of the weights.
std::unique_ptr<CameraConePerception> make_camera_perception(
    const CameraPerceptionConfig& c, std::unique_ptr<ConeDetector> detector) {
  if (c.calibration.empty())
    throw std::runtime_error(
        "camera perception: no calibration file given (autonomy.perception.camera.calibration)");
  if (!detector && c.detector_model.empty())
    throw std::runtime_error(
        "camera perception: no detector model given (autonomy.perception.camera.detector_model)");
  GroundHomography h = GroundHomography::load(c.calibration);
  if (!detector) {
    YoloDetectorConfig dc;
    dc.precision = c.detector_precision;
    dc.flip_tta = c.detector_flip_tta;
    dc.far_band_rows = c.detector_far_band_rows;
    dc.far_band_zoom = c.detector_far_band_zoom;
    dc.far_band_context_px = c.detector_far_band_context_px;
    dc.far_band_blur_sigma_px = c.detector_far_band_blur_px;
    dc.far_band_score_scale = c.detector_far_band_score_scale;
    detector = std::make_unique<YoloConeDetector>(c.detector_model, dc);
  }
  try {
    return std::make_unique<CameraConePerception>(c, std::move(h), std::move(detector));
  } catch (const std::invalid_argument& e) {
    throw std::runtime_error(std::string("camera perception: ") + e.what());
  }
}

// The planner plans on the map's fused cones when the map is on.
PlannerConfig planner_config(const StackConfig& c) {
  PlannerConfig p = c.planner;
  p.fused_input = p.fused_input || c.mapping.enabled;
  return p;
}

// Pure pursuit's feed-forward mode uses the stack's one model of the car.
PurePursuitConfig with_model(PurePursuitConfig c, const MpcVehicleModel& m) {
  c.model = m;
  return c;
}

}  // namespace

struct Stack::Impl {
  StackConfig cfg;
  LocalPlanner planner;
  PurePursuit pp;
  AsStateMachine as;
  std::vector<PathPoint> known;  // resampled known route (may be empty)
  std::vector<double> known_s;   // arc length at each known point
  std::size_t known_idx = 0;
  std::vector<PathPoint> path;  // what is being followed (local path or known window)
  std::vector<double> speeds;
  StackDiagnostics diag;
  Localizer loc;
  std::unique_ptr<LidarConePerception> lidar_perception;    // cones == Lidar
  std::unique_ptr<CameraConePerception> camera_perception;  // cones == Camera
  std::unique_ptr<MpcController> mpc;                       // controller == Mpc
  std::unique_ptr<ConeMapper> mapper;                       // mapping.enabled
  bool on_map_route = false;                                // following the map's centerline
  ConeObservations lidar_frame;                             // in the body frame at its arrival step
  ConeObservations camera_frame;                            // likewise
  VehicleStateEstimate est;
  double loc_bad_since = std::numeric_limits<double>::quiet_NaN();
  bool loc_fault_seen = false;  // the emergency came from localization

  double last_t = std::numeric_limits<double>::quiet_NaN();
  double last_path_t = 0.0;
  bool started = false;  // Driving has begun
  double start_x = 0.0, start_y = 0.0, last_x = 0.0, last_y = 0.0;
  double start_s = 0.0;  // known route arc length at the start
  double since_lap_m = 0.0, since_final_m = 0.0;
  int laps = 0;
  bool mission_done = false;
  double done_t = std::numeric_limits<double>::quiet_NaN();  // when the mission was done
  double done_v = 0.0;                                       // speed then

  Impl(const StackConfig& c, std::vector<PathPoint> route,
       std::unique_ptr<ConeDetector> camera_detector)
      : cfg(c),
        planner(planner_config(c)),
        pp(with_model(c.pure_pursuit, c.mpc.problem.model)),
        as(c.mission),
        loc(c.localization) {
    est.x_m = c.localization.initial_x_m;
    est.y_m = c.localization.initial_y_m;
    est.yaw_rad = c.localization.initial_yaw_rad;
    const ConeSource src = c.perception.cones;
    if (src == ConeSource::Lidar || src == ConeSource::LidarCamera)
      lidar_perception = std::make_unique<LidarConePerception>(c.perception.lidar);
    if (src == ConeSource::Camera || src == ConeSource::LidarCamera)
      camera_perception = make_camera_perception(c.perception.camera, std::move(camera_detector));
    if (src == ConeSource::LidarCamera && !c.mapping.enabled)
      throw std::runtime_error(
          "perception.cones lidar_camera needs mapping.enabled (the map fuses them)");
    if (c.mapping.enabled) mapper = std::make_unique<ConeMapper>(c.mapping);
    if (c.controller == ControllerKind::Mpc) {
      MpcConfig mc = c.mpc;
      mc.fallback = with_model(c.pure_pursuit, c.mpc.problem.model);
      mpc = std::make_unique<MpcController>(mc);
      diag.mpc = &mpc->diagnostics();
    }
    known = resample(route, std::max(0.05, c.planner.path_spacing_m));
    known_s.resize(known.size(), 0.0);
    for (std::size_t i = 1; i < known.size(); ++i)
      known_s[i] =
          known_s[i - 1] + norm2d(known[i].x_m - known[i - 1].x_m, known[i].y_m - known[i - 1].y_m);
    const std::size_t window =
        static_cast<std::size_t>(c.known_path_window_m / std::max(0.05, c.planner.path_spacing_m));
    path.reserve(std::max<std::size_t>(256, window + 16));
    speeds.reserve(path.capacity());
  }

  // Nearest known point, searching only forwards (the skidpad route crosses itself).
  double track_known(const VehicleStateEstimate& st) {
    std::size_t best_i = known_idx;
    double best = std::numeric_limits<double>::infinity();
    for (std::size_t i = known_idx; i < known.size() && known_s[i] <= known_s[known_idx] + 10.0;
         ++i) {
      const double d = norm2d(known[i].x_m - st.x_m, known[i].y_m - st.y_m);
      if (d < best) best = d, best_i = i;
    }
    known_idx = best_i;
    return known_s[known_idx];
  }

  // The lap counter and the known-route progress start where Driving begins.
  void begin_driving(double t, const VehicleStateEstimate& st) {
    started = true;
    start_x = last_x = st.x_m;
    start_y = last_y = st.y_m;
    last_path_t = t;
    pp.reset();
    if (mpc) mpc->reset();
    if (!known.empty()) start_s = track_known(st);
  }

  void update_laps(const VehicleStateEstimate& st) {
    const double step = norm2d(st.x_m - last_x, st.y_m - last_y);
    last_x = st.x_m;
    last_y = st.y_m;
    since_lap_m += step;
    if (laps >= mission_laps(cfg.mission.kind)) since_final_m += step;
    const double ex = start_x - st.x_m, ey = start_y - st.y_m;
    const bool passed = ex * std::cos(st.yaw_rad) + ey * std::sin(st.yaw_rad) < 0.0;
    if (since_lap_m >= cfg.mission.lap_min_distance_m &&
        norm2d(ex, ey) < cfg.mission.lap_gate_radius_m && passed) {
      ++laps;
      since_lap_m = 0.0;
    }
  }

  bool check_done(const VehicleStateEstimate& st) {
    const MissionKind k = cfg.mission.kind;
    if (!known.empty() && (k == MissionKind::Acceleration || k == MissionKind::Skidpad)) {
      const double s_now = known_s[known_idx];
      if (k == MissionKind::Acceleration)
        return s_now - start_s >=
               cfg.mission.acceleration_length_m + cfg.mission.acceleration_run_out_m;
      return s_now >= known_s.back() - cfg.mission.skidpad_stop_m;
    }
    if (k == MissionKind::Acceleration) {
      // No known route: straight-line distance from the start.
      return norm2d(st.x_m - start_x, st.y_m - start_y) >=
             cfg.mission.acceleration_length_m + cfg.mission.acceleration_run_out_m;
    }
    return laps >= mission_laps(k) && since_final_m >= cfg.mission.finish_run_out_m;
  }

  ControlCommand drive(double t, double dt, const VehicleStateEstimate& st,
                       const ConeObservations* cones) {
    const double v = st.vx_mps;
    auto since = std::chrono::steady_clock::now();
    bool closed_end = false;
    if (!known.empty()) {
      track_known(st);
      const std::size_t from = known_idx >= 4 ? known_idx - 4 : 0;
      std::size_t to = from;
      while (to < known.size() && known_s[to] <= known_s[known_idx] + cfg.known_path_window_m) ++to;
      path.assign(known.begin() + static_cast<std::ptrdiff_t>(from),
                  known.begin() + static_cast<std::ptrdiff_t>(to));
      closed_end = to == known.size();
      last_path_t = t;
    } else if (cones != nullptr && planner.update(st, *cones)) {
      path.assign(planner.path().begin(), planner.path().end());
      last_path_t = t;
    }
    diag.path_valid = path.size() >= 2 && t - last_path_t <= cfg.no_path_fault_s;
    if (!diag.path_valid) {
      ControlCommand cmd;
      cmd.stamp_s = t;
      cmd.brake = cfg.mission.finish_brake;
      diag.status = "no path";
      diag.target_speed_mps = 0.0;
      return cmd;
    }
    if (mission_done) {
      // Controlled stop: a speed target that ramps down, tracked by the speed
      // controller, with steering still following the path.
      if (std::isnan(done_t)) done_t = t, done_v = std::max(0.0, v);
      const double ramp = std::max(0.0, done_v - cfg.mission.finish_decel_mps2 * (t - done_t));
      speeds.assign(path.size(), ramp);
    } else {
      SpeedProfileConfig sc = cfg.speed;
      // A known route is known beyond the window; only its true end is a stop.
      if (!known.empty()) sc.end_speed_mps = closed_end ? 0.0 : sc.max_speed_mps;
      speed_profile(path, sc, v, false, speeds);
    }
    diag.timing.planning_s += lap(since);
    if (mpc) {
      ControlCommand cmd = mpc->control(st, path, speeds, dt);
      diag.timing.control_s += lap(since);
      diag.lookahead_m = 0.0;
      diag.target_speed_mps = mpc->last_target_speed_mps();
      diag.status = mission_done ? "stopping" : (mpc->fallen_back() ? "mpc fallback" : "ok");
      return cmd;
    }
    ControlCommand cmd = pp.control(st, path, speeds, dt);
    diag.timing.control_s += lap(since);
    diag.lookahead_m = pp.last_lookahead_m();
    diag.target_speed_mps = pp.last_target_speed_mps();
    diag.status = mission_done ? "stopping" : (t - last_path_t > 0.0 ? "old path" : "ok");
    return cmd;
  }

  ControlCommand step(double t_s, const VehicleStateEstimate& state, const ConeObservations* cones,
                      const AsSignals& signals, bool loc_fault);

  // After the first lap: the map's centerline, through latitude/longitude and
  // back as the paper does, becomes the known route, laid out from the point
  // nearest the car for the laps left plus one so its end is never near.
  void follow_map_route(const VehicleStateEstimate& st) {
    const MapCenterline& c = *mapper->centerline();
    const double lat0 = cfg.localization.datum_lat_deg, lon0 = cfg.localization.datum_lon_deg;
    const std::vector<PathPoint> loop =
        from_geodetic(to_geodetic(c.points, lat0, lon0), c.points, lat0, lon0);
    std::size_t near = 0;
    double best = std::numeric_limits<double>::infinity();
    for (std::size_t i = 0; i < loop.size(); ++i) {
      const double d = norm2d(loop[i].x_m - st.x_m, loop[i].y_m - st.y_m);
      if (d < best) best = d, near = i;
    }
    const int copies = std::max(1, mission_laps(cfg.mission.kind) - laps + 1);
    std::vector<PathPoint> route;
    route.reserve(loop.size() * static_cast<std::size_t>(copies) + 1);
    for (int k = 0; k < copies; ++k)
      for (std::size_t i = 0; i < loop.size(); ++i) route.push_back(loop[(near + i) % loop.size()]);
    route.push_back(loop[near]);
    known = resample(route, std::max(0.05, cfg.planner.path_spacing_m));
    known_s.assign(known.size(), 0.0);
    for (std::size_t i = 1; i < known.size(); ++i)
      known_s[i] =
          known_s[i - 1] + norm2d(known[i].x_m - known[i - 1].x_m, known[i].y_m - known[i - 1].y_m);
    known_idx = 0;
    on_map_route = true;
  }

  // LiDAR cones of a scan in the body frame at t (the planner maps a frame
  // with the pose of the step it arrives in): detected at the scan's stamp,
  // then moved by the car's motion since, at the estimate's velocity.
  void perceive(double t, const LidarScan& scan, const VehicleStateEstimate& st) {
    const Eigen::Vector3d vel(st.vx_mps, st.vy_mps, st.yaw_rate_radps);
    lidar_frame = lidar_perception->process(scan, vel);
    const std::size_t coloured = move_frame(lidar_frame, vel, t - scan.stamp_s);
    lidar_frame.stamp_s = t;
    diag.lidar_cones = lidar_frame.cones.size();
    diag.lidar_coloured = coloured;
    ++diag.lidar_scans;
  }

  // Camera cones of a frame in the body frame at t: detected and placed on
  // the ground at the image's stamp (a frame is one instant, no deskew), then
  // moved by the car's motion since, at the estimate's velocity.
  void perceive(double t, const CameraImage& image, const VehicleStateEstimate& st) {
    const Eigen::Vector3d vel(st.vx_mps, st.vy_mps, st.yaw_rate_radps);
    camera_frame = camera_perception->process(image);
    const std::size_t coloured = move_frame(camera_frame, vel, t - image.stamp_s);
    camera_frame.stamp_s = t;
    diag.camera_cones = camera_frame.cones.size();
    diag.camera_coloured = coloured;
    diag.camera_detections = camera_perception->last_debug().detections;
    ++diag.camera_frames;
  }
};

Stack::Stack(const StackConfig& cfg, std::vector<PathPoint> known_path,
             std::unique_ptr<ConeDetector> camera_detector)
    : impl_(std::make_unique<Impl>(cfg, std::move(known_path), std::move(camera_detector))) {}
Stack::~Stack() = default;

ControlCommand Stack::step(double t_s, const SensorInputs& in, const AsSignals& signals) {
  Impl& m = *impl_;
  StackTiming& time = m.diag.timing;
  auto since = std::chrono::steady_clock::now();
  m.loc.process(t_s, in);
  time.localization_s += lap(since);
  const LocalizationHealth& h = m.loc.health();
  if (h.ok) {
    m.loc_bad_since = std::numeric_limits<double>::quiet_NaN();
  } else if (std::isnan(m.loc_bad_since)) {
    m.loc_bad_since = t_s;
  }
  const bool loc_fault =
      !std::isnan(m.loc_bad_since) && t_s - m.loc_bad_since > m.cfg.localization_fault_s;
  const ConeObservations* cones = in.cones;
  if (m.mapper) {
    // Every sensor's frame goes into the map; the planner plans on the map
    // whenever new evidence arrived.
    const VehicleStateEstimate& est = m.loc.estimate();
    bool fresh = false;
    if (m.lidar_perception && in.lidar != nullptr) {
      m.perceive(t_s, *in.lidar, est);
      time.lidar_perception_s += lap(since);
      m.mapper->add(m.lidar_frame, est, MapSensor::Lidar);
      fresh = true;
    }
    if (m.camera_perception && in.camera != nullptr) {
      time.mapping_s += lap(since);
      m.perceive(t_s, *in.camera, est);
      time.camera_perception_s += lap(since);
      m.mapper->add(m.camera_frame, est, MapSensor::Camera);
      fresh = true;
    }
    if (!m.lidar_perception && !m.camera_perception && in.cones != nullptr) {
      m.mapper->add(*in.cones, est, MapSensor::GroundTruth);
      fresh = true;
    }
    if (m.as.state() == AsState::Driving) m.mapper->update(est);
    cones = fresh ? &m.mapper->planner_cones(est) : nullptr;
    m.diag.map_frames = m.mapper->frames();
    m.diag.map_cones = fresh ? cones->cones.size() : m.diag.map_cones;
    m.diag.map_lap_closed = m.mapper->lap_closed();
    if (m.mapper->lap_closed()) m.diag.map_centerline_m = m.mapper->centerline()->length_m;
    if (m.mapper->lap_closed() && m.cfg.use_map_centerline && !m.on_map_route)
      m.follow_map_route(est);
    time.mapping_s += lap(since);
  } else if (m.lidar_perception) {
    cones = nullptr;
    if (in.lidar != nullptr) {
      m.perceive(t_s, *in.lidar, m.loc.estimate());
      cones = &m.lidar_frame;
    }
    time.lidar_perception_s += lap(since);
  } else if (m.camera_perception) {
    cones = nullptr;
    if (in.camera != nullptr) {
      m.perceive(t_s, *in.camera, m.loc.estimate());
      cones = &m.camera_frame;
    }
    time.camera_perception_s += lap(since);
  }
  const ControlCommand cmd = m.step(t_s, m.loc.estimate(), cones, signals, loc_fault);
  m.diag.localization = localization_status(m.cfg.localization.mode, h);
  return cmd;
}

ControlCommand Stack::step(double t_s, const VehicleStateEstimate& state,
                           const ConeObservations* cones, const AsSignals& signals) {
  return impl_->step(t_s, state, cones, signals, false);
}

ControlCommand Stack::Impl::step(double t_s, const VehicleStateEstimate& state,
                                 const ConeObservations* cones, const AsSignals& signals,
                                 bool loc_fault) {
  Impl& m = *this;
  m.est = state;
  const double dt =
      std::isnan(m.last_t) ? 1.0 / std::max(1.0, m.cfg.rate_hz) : std::max(0.0, t_s - m.last_t);
  m.last_t = t_s;
  const bool standstill = norm2d(state.vx_mps, state.vy_mps) < m.cfg.mission.standstill_speed_mps;

  if (m.as.state() == AsState::Driving) {
    if (!m.started) m.begin_driving(t_s, state);
    m.update_laps(state);
    if (!m.known.empty()) m.track_known(state);
    m.mission_done = m.mission_done || m.check_done(state);
  }
  const bool driving = m.started && m.as.state() == AsState::Driving;
  const bool mpc_fault = m.mpc && m.mpc->request_emergency();
  const bool fault =
      driving && (t_s - m.last_path_t > m.cfg.no_path_fault_s || loc_fault || mpc_fault);
  if (driving && loc_fault) m.loc_fault_seen = true;
  m.as.update(t_s, signals, m.mission_done, standstill, fault);

  ControlCommand cmd;
  cmd.stamp_s = t_s;
  switch (m.as.state()) {
    case AsState::Off:
    case AsState::Ready:
      cmd.brake = 1.0;
      m.diag.status = to_string(m.as.state());
      break;
    case AsState::Finished:
      cmd.brake = m.cfg.mission.finish_brake;
      m.diag.status = "finished";
      break;
    case AsState::Emergency:
      cmd.ebs = true;
      cmd.brake = m.cfg.mission.ebs_brake;
      m.diag.status = m.loc_fault_seen                        ? "emergency: localization"
                      : (m.mpc && m.mpc->request_emergency()) ? "emergency: mpc"
                                                              : "emergency";
      break;
    case AsState::Driving:
      // Entered Driving this very step: begin from here.
      if (!m.started) m.begin_driving(t_s, state);
      cmd = m.drive(t_s, dt, state, cones);
      cmd.stamp_s = t_s;
      break;
  }
  if (m.as.state() != AsState::Driving) {
    m.diag.target_speed_mps = 0.0;
  }
  m.diag.as_state = m.as.state();
  m.diag.laps_counted = m.laps;
  m.diag.path_points = m.path.size();
  return cmd;
}

const VehicleStateEstimate& Stack::estimate() const { return impl_->est; }
const Localizer& Stack::localizer() const { return impl_->loc; }
AsState Stack::state() const { return impl_->as.state(); }
const StackDiagnostics& Stack::diagnostics() const { return impl_->diag; }
const std::vector<PathPoint>& Stack::local_path() const { return impl_->path; }
const ConeObservations& Stack::lidar_cones() const { return impl_->lidar_frame; }
const ConeObservations& Stack::camera_cones() const { return impl_->camera_frame; }
const ConeMapper* Stack::mapper() const { return impl_->mapper.get(); }
const std::vector<ImageDetection>& Stack::camera_detections() const {
  static const std::vector<ImageDetection> none;
  return impl_->camera_perception ? impl_->camera_perception->last_detections() : none;
}
const char* Stack::camera_detector_precision() const {
  return impl_->camera_perception ? impl_->camera_perception->detector().precision() : "";
}
const std::vector<MpcPlanPoint>& Stack::mpc_plan() const {
  static const std::vector<MpcPlanPoint> none;
  return impl_->mpc ? impl_->mpc->plan() : none;
}

}  // namespace shark::autonomy
