#include "scenarios/video.h"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <deque>
#include <exception>
#include <filesystem>
#include <numbers>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>
#include <stdexcept>
#include <utility>
#include <vector>

#include "autonomy/control/mpc.h"
#include "autonomy/mapping/cone_grid_map.h"
#include "render/labels.h"
#include "sim/world.h"

namespace shark::scenarios {

namespace {

// OpenCV draws in BGR; colours below are written as RGB.
cv::Scalar rgb(int r, int g, int b) { return cv::Scalar(b, g, r); }

const cv::Scalar kBackground = rgb(44, 46, 50);  // asphalt
const cv::Scalar kGrid = rgb(60, 63, 68);
const cv::Scalar kText = rgb(240, 240, 240);
const cv::Scalar kPath = rgb(0, 220, 255);      // planned path: cyan
const cv::Scalar kMpc = rgb(120, 255, 60);      // MPC prediction: green
const cv::Scalar kCar = rgb(235, 235, 235);     // true car: white
const cv::Scalar kEstimate = rgb(255, 0, 220);  // estimated pose: magenta
const cv::Scalar kTrail = rgb(150, 150, 160);
const cv::Scalar kUnknown = rgb(160, 160, 160);  // mapped cone of no colour

cv::Scalar cone_colour(tracks::ConeColor c) {
  switch (c) {
    case tracks::ConeColor::Blue:
      return rgb(40, 110, 255);
    case tracks::ConeColor::Yellow:
      return rgb(255, 220, 0);
    case tracks::ConeColor::Red:
      return rgb(235, 40, 40);
    case tracks::ConeColor::Orange:
      return rgb(255, 140, 0);
    case tracks::ConeColor::BigOrange:
      return rgb(255, 100, 0);
  }
  return kUnknown;
}

cv::Scalar mapped_colour(autonomy::ObservedColor c, tracks::ColorScheme scheme) {
  switch (c) {
    case autonomy::ObservedColor::Left:
      return cone_colour(tracks::cone_color(tracks::ConeRole::Left, scheme));
    case autonomy::ObservedColor::Right:
      return cone_colour(tracks::cone_color(tracks::ConeRole::Right, scheme));
    case autonomy::ObservedColor::SmallOrange:
      return cone_colour(tracks::ConeColor::Orange);
    case autonomy::ObservedColor::BigOrange:
      return cone_colour(tracks::ConeColor::BigOrange);
    case autonomy::ObservedColor::Unknown:
      break;
  }
  return kUnknown;
}

// Detector classes (render/labels.h): 0 blue, 1 yellow, 2 red, 3 orange, 4 big orange.
cv::Scalar class_colour(int cls) {
  static const std::array<cv::Scalar, 5> c = {rgb(40, 110, 255), rgb(255, 220, 0), rgb(255, 40, 40),
                                              rgb(255, 140, 0), rgb(255, 0, 255)};
  return c[static_cast<std::size_t>(std::clamp(cls, 0, 4))];
}

cv::Scalar dim(const cv::Scalar& c) { return 0.45 * c + 0.55 * cv::Scalar(128, 128, 128); }

int fourcc(VideoCodec c) {
  switch (c) {
    case VideoCodec::Mp4v:
      return cv::VideoWriter::fourcc('m', 'p', '4', 'v');
    case VideoCodec::Avc1:
      return cv::VideoWriter::fourcc('a', 'v', 'c', '1');
    case VideoCodec::Mjpg:
      return cv::VideoWriter::fourcc('M', 'J', 'P', 'G');
  }
  return 0;
}

void open_writer(cv::VideoWriter& w, const std::string& path, VideoCodec codec, double fps,
                 int width, int height) {
  bool ok = false;
  std::string why;
  try {
    ok = w.open(path, cv::CAP_FFMPEG, fourcc(codec), fps, cv::Size(width, height));
  } catch (const cv::Exception& e) {
    why = std::string(": ") + e.what();
  }
  if (!ok || !w.isOpened())
    throw std::runtime_error("cannot open video '" + path + "' for writing (" + to_string(codec) +
                             ", " + std::to_string(width) + " x " + std::to_string(height) +
                             " px)" + why);
}

// Sub-pixel drawing: OpenCV's shift argument, coordinates in 1/16 px.
constexpr int kShift = 4;
constexpr double kSub = 16.0;
cv::Point sub(double u, double v) {
  return cv::Point(static_cast<int>(std::lround(u * kSub)),
                   static_cast<int>(std::lround(v * kSub)));
}

void put(cv::Mat& m, const std::string& s, int u, int v, double scale, const cv::Scalar& c,
         int thickness = 1) {
  cv::putText(m, s, cv::Point(u, v), cv::FONT_HERSHEY_SIMPLEX, scale, c, thickness, cv::LINE_AA);
}

// A dark translucent panel behind text.
void panel(cv::Mat& m, cv::Rect r) {
  r &= cv::Rect(0, 0, m.cols, m.rows);
  if (r.area() <= 0) return;
  cv::Mat roi = m(r);
  roi.convertTo(roi, -1, 0.35, 0.0);
}

std::string fmt(const char* f, double a) {
  char b[96];
  std::snprintf(b, sizeof b, f, a);
  return b;
}

}  // namespace

const char* to_string(VideoCodec c) {
  switch (c) {
    case VideoCodec::Mp4v:
      return "mp4v";
    case VideoCodec::Avc1:
      return "avc1";
    case VideoCodec::Mjpg:
      return "mjpg";
  }
  return "?";
}

VideoCodec parse_video_codec(const std::string& name) {
  if (name == "mp4v") return VideoCodec::Mp4v;
  if (name == "avc1" || name == "h264") return VideoCodec::Avc1;
  if (name == "mjpg") return VideoCodec::Mjpg;
  throw std::invalid_argument("unknown video codec '" + name + "' (mp4v, avc1 or mjpg)");
}

const char* video_extension(VideoCodec c) { return c == VideoCodec::Mjpg ? "avi" : "mp4"; }

void validate(const VideoConfig& c) {
  auto need = [](bool ok, const char* what) {
    if (!ok) throw std::invalid_argument(std::string("video: ") + what);
  };
  need(std::isfinite(c.fps) && c.fps > 0.0 && c.fps <= 1000.0, "fps must be in (0, 1000]");
  need(c.width_px >= 160 && c.width_px <= 4096 && c.width_px % 2 == 0,
       "width_px must be even and in [160, 4096]");
  need(c.height_px >= 120 && c.height_px <= 4096 && c.height_px % 2 == 0,
       "height_px must be even and in [120, 4096]");
  need(std::isfinite(c.view_width_m) && c.view_width_m > 1.0, "view_width_m must be > 1 m");
  need(c.car_from_bottom >= 0.0 && c.car_from_bottom <= 1.0, "car_from_bottom must be in [0, 1]");
  need(c.overview_px >= 0 && c.overview_px < std::min(c.width_px, c.height_px),
       "overview_px must be >= 0 and smaller than the frame");
  need(std::isfinite(c.trail_s) && c.trail_s >= 0.0, "trail_s must be >= 0");
  need(std::isfinite(c.scale_bar_m) && c.scale_bar_m > 0.0, "scale_bar_m must be > 0");
}

struct VideoRecorder::Impl {
  VideoConfig cfg;
  tracks::ColorScheme scheme;
  std::string scenario_name;
  double body_length_m, body_width_m, body_offset_m;  // box centre ahead of the CoG
  bool camera_perception = false;                     // the stack runs the detector
  double min_score = 0.5;
  int cam_w = 0, cam_h = 0;

  cv::VideoWriter topdown, camera;
  std::string topdown_path, camera_path, error;
  bool finished = false;
  std::size_t topdown_frames = 0, camera_frames = 0;
  std::uint64_t next_frame = 0;  // index of the next top-down frame (time next_frame / fps)
  double wall_s = 0.0, cpu_s = 0.0;

  // Follow view: pixels per metre and where the car sits.
  double ppm = 0.0, u0 = 0.0, v0 = 0.0;
  // Overview inset: north-up, world -> inset pixels.
  cv::Mat overview_bg;
  double ov_scale = 0.0, ov_x0 = 0.0, ov_y1 = 0.0, ov_ox = 0.0, ov_oy = 0.0;
  cv::Rect ov_rect;

  // Mapped cones, extracted again only when the map took new frames.
  std::vector<autonomy::MappedCone> view_cones, all_cones;
  std::size_t view_cones_frames = SIZE_MAX, all_cones_frames = SIZE_MAX;
  double view_cones_x = 0.0, view_cones_y = 0.0;  // where view_cones were taken around
  double all_cones_t = -1e9;

  std::deque<std::array<double, 3>> trail;  // (t, x, y) at frame times
  // The true pose after every physics step of the last second (t, x, y,
  // yaw): the estimate is of its stack step's time, the truth then is here.
  std::deque<std::array<double, 4>> truth;

  // Camera: the frame the stack has not processed yet.
  autonomy::CameraImage pending;
  bool have_pending = false;
  std::size_t stack_frames_seen = 0;

  cv::Mat frame;  // BGR top-down canvas, reused
  cv::Mat cam;    // BGR camera canvas, reused

  Impl(const VideoConfig& c, const Scenario& sc, const tracks::Track& track, const std::string& dir)
      : cfg(c), scheme(track.scheme), scenario_name(sc.name) {
    validate(cfg);
    body_length_m = sc.vehicle.body_length_m;
    body_width_m = sc.vehicle.body_width_m;
    body_offset_m = 0.5 * (sc.vehicle.cg_to_front_m - sc.vehicle.lr());  // as sim/world.cpp
    const auto src = sc.autonomy.perception.cones;
    camera_perception =
        src == autonomy::ConeSource::Camera || src == autonomy::ConeSource::LidarCamera;
    min_score = sc.autonomy.perception.camera.min_score;
    ppm = cfg.width_px / cfg.view_width_m;
    u0 = 0.5 * cfg.width_px;
    v0 = cfg.heading_up ? (1.0 - cfg.car_from_bottom) * cfg.height_px : 0.5 * cfg.height_px;
    build_overview(track);

    const std::filesystem::path d(dir);
    const char* ext = video_extension(cfg.codec);
    topdown_path = (d / (std::string("video_topdown.") + ext)).string();
    open_writer(topdown, topdown_path, cfg.codec, cfg.fps, cfg.width_px, cfg.height_px);
    if (cfg.camera && sc.sensors.camera.enabled) {
      cam_w = sc.sensors.camera.config.width_px;
      cam_h = sc.sensors.camera.config.height_px;
      camera_path = (d / (std::string("video_camera.") + ext)).string();
      // One video frame per camera frame, played at the camera's rate.
      open_writer(camera, camera_path, cfg.codec, sc.sensors.camera.config.rate_hz, cam_w, cam_h);
    }
    frame.create(cfg.height_px, cfg.width_px, CV_8UC3);
  }

  void build_overview(const tracks::Track& track) {
    if (cfg.overview_px <= 0 || track.cones.empty()) return;
    double x0 = 1e300, x1 = -1e300, y0 = 1e300, y1 = -1e300;
    for (const auto& c : track.cones) {
      x0 = std::min(x0, c.x_m), x1 = std::max(x1, c.x_m);
      y0 = std::min(y0, c.y_m), y1 = std::max(y1, c.y_m);
    }
    const int side = cfg.overview_px, pad = 8;
    const double span = std::max({x1 - x0, y1 - y0, 1.0});
    ov_scale = (side - 2.0 * pad) / span;
    // Centred in the square.
    ov_ox = pad + 0.5 * ((side - 2.0 * pad) - ov_scale * (x1 - x0));
    ov_oy = pad + 0.5 * ((side - 2.0 * pad) - ov_scale * (y1 - y0));
    ov_x0 = x0, ov_y1 = y1;
    ov_rect = cv::Rect(cfg.width_px - side - 10, 10, side, side);
    overview_bg.create(side, side, CV_8UC3);
    overview_bg.setTo(rgb(28, 30, 33));
    cv::rectangle(overview_bg, cv::Rect(0, 0, side, side), rgb(120, 120, 120), 1);
    std::vector<cv::Point> line;
    for (const auto& p : track.centerline) line.push_back(sub(ov_u(p.x_m), ov_v(p.y_m)));
    if (line.size() >= 2)
      cv::polylines(overview_bg, line, track.centerline_closed, rgb(70, 72, 78), 1, cv::LINE_AA,
                    kShift);
    for (const auto& c : track.cones)
      cv::circle(overview_bg, sub(ov_u(c.x_m), ov_v(c.y_m)), static_cast<int>(1.2 * kSub),
                 dim(cone_colour(tracks::cone_color(c.role, scheme))), cv::FILLED, cv::LINE_AA,
                 kShift);
  }
  double ov_u(double x) const { return ov_ox + ov_scale * (x - ov_x0); }
  double ov_v(double y) const { return ov_oy + ov_scale * (ov_y1 - y); }

  // World -> follow-view pixels for the car pose (cx, cy, cyaw).
  struct View {
    double cx, cy, c, s;  // c, s: cos/sin of the view's rotation
  };
  View view_of(double x, double y, double yaw) const {
    const double a = cfg.heading_up ? yaw - 0.5 * std::numbers::pi : 0.0;  // heading -> screen up
    return {x, y, std::cos(a), std::sin(a)};
  }
  cv::Point2d to_px(const View& w, double x, double y) const {
    const double dx = x - w.cx, dy = y - w.cy;
    // Rotate by -a, then screen u right = +x', v down = -y'.
    const double rx = w.c * dx + w.s * dy, ry = -w.s * dx + w.c * dy;
    return {u0 + ppm * rx, v0 - ppm * ry};
  }
  cv::Point to_sub(const View& w, double x, double y) const {
    const cv::Point2d p = to_px(w, x, y);
    return sub(p.x, p.y);
  }

  std::array<cv::Point, 4> box(const View& w, double x, double y, double yaw) const {
    const double c = std::cos(yaw), s = std::sin(yaw);
    const double hl = 0.5 * body_length_m, hw = 0.5 * body_width_m;
    const double bx = x + body_offset_m * c, by = y + body_offset_m * s;
    std::array<cv::Point, 4> out;
    const double corners[4][2] = {{hl, hw}, {hl, -hw}, {-hl, -hw}, {-hl, hw}};
    for (int i = 0; i < 4; ++i) {
      const double px = bx + corners[i][0] * c - corners[i][1] * s;
      const double py = by + corners[i][0] * s + corners[i][1] * c;
      out[static_cast<std::size_t>(i)] = to_sub(w, px, py);
    }
    return out;
  }

  // The true pose at time t (the nearest recorded; the current one if none).
  std::array<double, 4> truth_at(double t) const {
    std::array<double, 4> best =
        truth.empty() ? std::array<double, 4>{t, 0.0, 0.0, 0.0} : truth.back();
    double bd = 1e300;
    for (auto it = truth.rbegin(); it != truth.rend(); ++it) {
      const double d = std::abs((*it)[0] - t);
      if (d < bd) bd = d, best = *it;
      if ((*it)[0] < t - 0.01) break;
    }
    return best;
  }

  // The estimate of the last stack step carried to now by the true motion
  // since that step, so the outline's offset from the car is the
  // localization error (not the stack's step lag); and that error [m].
  std::pair<std::array<double, 3>, double> estimate_now(const autonomy::VehicleStateEstimate& e,
                                                        const sim::VehicleState& car) const {
    const std::array<double, 4> then = truth_at(e.stamp_s);
    // Truth motion since then, in the truth's frame then.
    const double c0 = std::cos(then[3]), s0 = std::sin(then[3]);
    const double dx = car.x_m - then[1], dy = car.y_m - then[2];
    const double fx = c0 * dx + s0 * dy, fy = -s0 * dx + c0 * dy, dyaw = car.yaw_rad - then[3];
    const double ce = std::cos(e.yaw_rad), se = std::sin(e.yaw_rad);
    const std::array<double, 3> now = {e.x_m + ce * fx - se * fy, e.y_m + se * fx + ce * fy,
                                       e.yaw_rad + dyaw};
    return {now, std::hypot(e.x_m - then[1], e.y_m - then[2])};
  }

  void refresh_map(const autonomy::Stack& stack, double t, double x, double y) {
    const autonomy::ConeMapper* mapper = stack.mapper();
    if (!mapper) return;
    const std::size_t frames = mapper->frames();
    // The view's far corner from the car, with a margin.
    const double far_m = std::hypot(0.5 * cfg.width_px, std::max(v0, cfg.height_px - v0)) / ppm;
    const double moved = std::hypot(x - view_cones_x, y - view_cones_y);
    if (frames != view_cones_frames || moved > 1.0) {
      view_cones = mapper->grid().cones(x, y, far_m + 2.0);
      view_cones_frames = frames;
      view_cones_x = x, view_cones_y = y;
    }
    // The whole map for the inset: once a simulated second is enough there.
    if (cfg.overview_px > 0 && frames != all_cones_frames && t - all_cones_t >= 1.0) {
      all_cones = mapper->grid().cones();
      all_cones_frames = frames;
      all_cones_t = t;
    }
  }

  void draw_topdown(const StepView& sv) {
    const sim::World& world = sv.world;
    const autonomy::Stack& stack = sv.stack;
    const sim::VehicleState& car = world.vehicle();
    const double t = world.time_s();
    const View w = view_of(car.x_m, car.y_m, car.yaw_rad);
    cv::Mat& m = frame;
    m.setTo(kBackground);

    // A world-fixed 10 m grid, so motion reads in the turning view.
    {
      const double half = std::hypot(cfg.width_px, cfg.height_px) / ppm;
      const double step = 10.0;
      const double gx0 = std::floor((car.x_m - half) / step) * step;
      const double gy0 = std::floor((car.y_m - half) / step) * step;
      for (double gx = gx0; gx <= car.x_m + half; gx += step)
        cv::line(m, to_sub(w, gx, car.y_m - half), to_sub(w, gx, car.y_m + half), kGrid, 1,
                 cv::LINE_8, kShift);
      for (double gy = gy0; gy <= car.y_m + half; gy += step)
        cv::line(m, to_sub(w, car.x_m - half, gy), to_sub(w, car.x_m + half, gy), kGrid, 1,
                 cv::LINE_8, kShift);
    }

    // Trail of the true car.
    if (cfg.trail_s > 0.0) {
      trail.push_back({t, car.x_m, car.y_m});
      while (!trail.empty() && trail.front()[0] < t - cfg.trail_s) trail.pop_front();
      std::vector<cv::Point> pts;
      pts.reserve(trail.size());
      for (const auto& p : trail) pts.push_back(to_sub(w, p[1], p[2]));
      if (pts.size() >= 2) cv::polylines(m, pts, false, kTrail, 1, cv::LINE_AA, kShift);
    }

    const double margin_m = 3.0;
    const double reach_m = std::hypot(cfg.width_px, cfg.height_px) / ppm + margin_m;
    auto visible = [&](double x, double y) {
      return std::abs(x - car.x_m) < reach_m && std::abs(y - car.y_m) < reach_m;
    };

    // True cones: rings in their colours at where they stand now; DOO crossed.
    std::size_t doo = 0;
    for (const sim::ConeStatus& c : world.cones()) {
      if (c.down_or_out) ++doo;
      if (!visible(c.x_m, c.y_m)) continue;
      const bool big = c.role == tracks::ConeRole::BigOrange;
      const cv::Scalar col = cone_colour(tracks::cone_color(c.role, scheme));
      const cv::Point p = to_sub(w, c.x_m, c.y_m);
      const int r = static_cast<int>(std::lround((big ? 0.44 : 0.36) * ppm * kSub));
      cv::circle(m, p, r, col, 2, cv::LINE_AA, kShift);
      if (c.down_or_out) {
        const int d = r;
        cv::line(m, p + cv::Point(-d, -d), p + cv::Point(d, d), col, 2, cv::LINE_AA, kShift);
        cv::line(m, p + cv::Point(-d, d), p + cv::Point(d, -d), col, 2, cv::LINE_AA, kShift);
      }
    }

    // Mapped cones: dots in the map's colour belief.
    refresh_map(stack, t, car.x_m, car.y_m);
    if (stack.mapper()) {
      const int r = static_cast<int>(std::lround(0.15 * ppm * kSub));
      for (const auto& c : view_cones)
        cv::circle(m, to_sub(w, c.x_m, c.y_m), r, mapped_colour(c.color, scheme), cv::FILLED,
                   cv::LINE_AA, kShift);
    }

    // Planned path and the MPC's prediction.
    {
      std::vector<cv::Point> pts;
      for (const auto& p : stack.local_path()) pts.push_back(to_sub(w, p.x_m, p.y_m));
      // Wide and under the MPC's line: the two often coincide.
      if (pts.size() >= 2) cv::polylines(m, pts, false, kPath, 5, cv::LINE_AA, kShift);
      pts.clear();
      for (const auto& p : stack.mpc_plan()) pts.push_back(to_sub(w, p.x_m, p.y_m));
      if (pts.size() >= 2) cv::polylines(m, pts, false, kMpc, 2, cv::LINE_AA, kShift);
      for (const cv::Point& p : pts)
        cv::circle(m, p, static_cast<int>(2 * kSub), kMpc, cv::FILLED, cv::LINE_AA, kShift);
    }

    // The true car (filled, a dark nose mark) and the estimate (outline).
    {
      const auto b = box(w, car.x_m, car.y_m, car.yaw_rad);
      cv::fillConvexPoly(m, b.data(), 4, kCar, cv::LINE_AA, kShift);
      const double c = std::cos(car.yaw_rad), s = std::sin(car.yaw_rad);
      const double nose = body_offset_m + 0.5 * body_length_m;
      const std::array<cv::Point, 3> tri = {
          to_sub(w, car.x_m + (nose - 0.05) * c, car.y_m + (nose - 0.05) * s),
          to_sub(w, car.x_m + (nose - 0.7) * c - 0.4 * s, car.y_m + (nose - 0.7) * s + 0.4 * c),
          to_sub(w, car.x_m + (nose - 0.7) * c + 0.4 * s, car.y_m + (nose - 0.7) * s - 0.4 * c)};
      cv::fillConvexPoly(m, tri.data(), 3, rgb(60, 60, 60), cv::LINE_AA, kShift);
      const autonomy::VehicleStateEstimate& e = stack.estimate();
      if (std::isfinite(e.x_m) && std::isfinite(e.y_m) && std::isfinite(e.yaw_rad)) {
        const auto en = estimate_now(e, car).first;
        const auto eb = box(w, en[0], en[1], en[2]);
        cv::polylines(m, std::vector<cv::Point>(eb.begin(), eb.end()), true, kEstimate, 2,
                      cv::LINE_AA, kShift);
      }
    }

    draw_overview(m, w, car, stack.mapper() != nullptr);
    draw_text(m, sv, doo);
    draw_legend(m, stack.mapper() != nullptr);
  }

  void draw_overview(cv::Mat& m, const View& w, const sim::VehicleState& car, bool mapped) {
    if (overview_bg.empty()) return;
    cv::Mat roi = m(ov_rect);
    overview_bg.copyTo(roi);
    if (mapped)
      for (const auto& c : all_cones)
        cv::circle(roi, sub(ov_u(c.x_m), ov_v(c.y_m)), static_cast<int>(1.2 * kSub),
                   mapped_colour(c.color, scheme), cv::FILLED, cv::LINE_AA, kShift);
    // The follow view's footprint and the car.
    std::vector<cv::Point> quad;
    const double corners[4][2] = {{0.0, 0.0},
                                  {1.0 * cfg.width_px, 0.0},
                                  {1.0 * cfg.width_px, 1.0 * cfg.height_px},
                                  {0.0, 1.0 * cfg.height_px}};
    for (const auto& q : corners) {
      // Inverse of to_px.
      const double rx = (q[0] - u0) / ppm, ry = (v0 - q[1]) / ppm;
      const double x = w.cx + w.c * rx - w.s * ry, y = w.cy + w.s * rx + w.c * ry;
      quad.push_back(sub(ov_u(x), ov_v(y)));
    }
    cv::polylines(roi, quad, true, rgb(200, 200, 200), 1, cv::LINE_AA, kShift);
    cv::circle(roi, sub(ov_u(car.x_m), ov_v(car.y_m)), static_cast<int>(3 * kSub), kCar, cv::FILLED,
               cv::LINE_AA, kShift);
  }

  void draw_text(cv::Mat& m, const StepView& sv, std::size_t doo) {
    const sim::VehicleState& car = sv.world.vehicle();
    const autonomy::StackDiagnostics& d = sv.stack.diagnostics();
    const autonomy::VehicleStateEstimate& e = sv.stack.estimate();
    std::vector<std::string> lines;
    lines.push_back(scenario_name);
    char b[200];
    std::snprintf(b, sizeof b, "t %7.2f s   v %5.2f m/s   steer %+6.3f rad", sv.world.time_s(),
                  std::hypot(car.vx_mps, car.vy_mps), car.steer_rad);
    lines.push_back(b);
    std::snprintf(b, sizeof b, "AS %s   laps %d   target %4.1f m/s",
                  autonomy::to_string(d.as_state), d.laps_counted, d.target_speed_mps);
    lines.push_back(b);
    lines.push_back("status " + d.status);
    const double pos_err = estimate_now(e, car).second;
    std::snprintf(b, sizeof b, "loc %s   err %.3f m",
                  d.localization.empty() ? "-" : d.localization.c_str(), pos_err);
    lines.push_back(b);
    if (sv.stack.mapper()) {
      std::snprintf(b, sizeof b, "map %zu cones, %zu frames%s", d.map_cones, d.map_frames,
                    d.map_lap_closed ? ", lap closed" : "");
      lines.push_back(b);
    }
    if (d.mpc) {
      std::snprintf(b, sizeof b, "MPC %s, %d it, %llu fallback steps",
                    autonomy::to_string(d.mpc->status), d.mpc->iterations,
                    static_cast<unsigned long long>(d.mpc->fallback_steps));
      lines.push_back(b);
    }
    std::snprintf(b, sizeof b, "cones down or out: %zu", doo);
    lines.push_back(b);
    const int lh = 20, width = 400;
    panel(m, cv::Rect(6, 6, width, 10 + lh * static_cast<int>(lines.size())));
    for (std::size_t i = 0; i < lines.size(); ++i)
      put(m, lines[i], 14, 24 + lh * static_cast<int>(i), i == 0 ? 0.55 : 0.5,
          i == 0 ? rgb(255, 230, 120) : kText);
  }

  void draw_legend(cv::Mat& m, bool mapped) {
    const int x = 10, lh = 18;
    const int rows = mapped ? 6 : 5;
    const int y0 = cfg.height_px - 12 - lh * rows;
    panel(m, cv::Rect(x - 4, y0 - 14, 190, lh * rows + 10));
    int y = y0;
    auto label = [&](const std::string& s) {
      put(m, s, x + 34, y + 4, 0.45, kText);
      y += lh;
    };
    const cv::Scalar left = cone_colour(tracks::cone_color(tracks::ConeRole::Left, scheme));
    const cv::Scalar right = cone_colour(tracks::cone_color(tracks::ConeRole::Right, scheme));
    cv::circle(m, cv::Point(x + 8, y), 6, left, 2, cv::LINE_AA);
    cv::circle(m, cv::Point(x + 24, y), 6, right, 2, cv::LINE_AA);
    label("true cone");
    if (mapped) {
      cv::circle(m, cv::Point(x + 8, y), 3, left, cv::FILLED, cv::LINE_AA);
      cv::circle(m, cv::Point(x + 24, y), 3, right, cv::FILLED, cv::LINE_AA);
      label("mapped cone");
    }
    cv::line(m, cv::Point(x, y), cv::Point(x + 28, y), kPath, 5, cv::LINE_AA);
    label("planned path");
    cv::line(m, cv::Point(x, y), cv::Point(x + 28, y), kMpc, 2, cv::LINE_AA);
    label("MPC prediction");
    cv::rectangle(m, cv::Rect(x + 4, y - 5, 20, 10), kCar, cv::FILLED);
    label("car (true)");
    cv::rectangle(m, cv::Rect(x + 4, y - 5, 20, 10), kEstimate, 2);
    label("estimated pose");

    // Scale bar, lower right.
    const int len = static_cast<int>(std::lround(cfg.scale_bar_m * ppm));
    const int bx1 = cfg.width_px - 20, bx0 = bx1 - len, by = cfg.height_px - 20;
    panel(m, cv::Rect(bx0 - 8, by - 26, len + 16, 34));
    cv::line(m, cv::Point(bx0, by), cv::Point(bx1, by), kText, 2);
    cv::line(m, cv::Point(bx0, by - 5), cv::Point(bx0, by + 3), kText, 2);
    cv::line(m, cv::Point(bx1, by - 5), cv::Point(bx1, by + 3), kText, 2);
    put(m, fmt("%g m", cfg.scale_bar_m), bx0 + len / 2 - 16, by - 9, 0.45, kText);
    if (cfg.heading_up) put(m, "heading up", bx0 - 100, by + 2, 0.4, kText);
  }

  // The camera frame with the boxes of that frame (boxes: nullptr = none known).
  void write_camera(const autonomy::CameraImage& img,
                    const std::vector<autonomy::ImageDetection>* boxes) {
    if (img.width != cam_w || img.height != cam_h ||
        img.rgb.size() != static_cast<std::size_t>(cam_w) * cam_h * 3)
      return;  // a frame of another size cannot go into this file
    const cv::Mat src(img.height, img.width, CV_8UC3, const_cast<std::uint8_t*>(img.rgb.data()));
    cv::cvtColor(src, cam, cv::COLOR_RGB2BGR);
    std::size_t kept = 0;
    if (boxes) {
      const auto& names = render::class_names();
      // Low scores first, so the boxes that count stay on top.
      std::vector<const autonomy::ImageDetection*> order;
      for (const auto& d : *boxes) order.push_back(&d);
      std::stable_sort(order.begin(), order.end(),
                       [](const auto* a, const auto* b) { return a->score < b->score; });
      for (const auto* d : order) {
        const bool strong = d->score >= min_score;
        if (strong) ++kept;
        const cv::Scalar c = strong ? class_colour(d->cls) : dim(class_colour(d->cls));
        const cv::Point a = sub(d->left_px + 0.5, d->top_px + 0.5);
        const cv::Point q = sub(d->right_px - 0.5, d->bottom_px - 0.5);
        cv::rectangle(cam, a, q, c, strong ? 2 : 1, cv::LINE_AA, kShift);
        const std::string name = d->cls >= 0 && static_cast<std::size_t>(d->cls) < names.size()
                                     ? names[static_cast<std::size_t>(d->cls)]
                                     : std::to_string(d->cls);
        char b[64];
        std::snprintf(b, sizeof b, "%s %.2f", name.c_str(), d->score);
        // On a dark tag, so small text reads on the grey ground.
        int base = 0;
        const cv::Size ts = cv::getTextSize(b, cv::FONT_HERSHEY_SIMPLEX, 0.4, 1, &base);
        const int tu =
            std::clamp(static_cast<int>(d->left_px), 0, std::max(0, cam_w - ts.width - 4));
        const int tv = std::max(ts.height + 4, static_cast<int>(d->top_px) - 2);
        cv::rectangle(cam, cv::Rect(tu, tv - ts.height - 3, ts.width + 4, ts.height + 5),
                      rgb(20, 20, 20), cv::FILLED);
        put(cam, b, tu + 2, tv, 0.4, c);
      }
    }
    char b[160];
    if (boxes)
      std::snprintf(b, sizeof b, "t %.2f s   frame %zu   boxes %zu (%zu >= %.2f)", img.stamp_s,
                    camera_frames + 1, boxes->size(), kept, min_score);
    else
      std::snprintf(b, sizeof b, "t %.2f s   frame %zu   %s", img.stamp_s, camera_frames + 1,
                    camera_perception ? "not processed by the stack" : "no camera perception");
    panel(cam, cv::Rect(0, 0, cam_w, 22));
    put(cam, b, 8, 16, 0.45, kText);
    camera.write(cam);
    ++camera_frames;
  }

  void on_camera(const StepView& sv) {
    const std::size_t processed = sv.stack.diagnostics().camera_frames;
    if (have_pending && processed != stack_frames_seen) {
      write_camera(pending, &sv.stack.camera_detections());
      have_pending = false;
    }
    stack_frames_seen = processed;
    if (!sv.camera_image) return;
    if (have_pending) write_camera(pending, nullptr);  // a newer frame came first
    if (camera_perception) {
      pending = *sv.camera_image;
      have_pending = true;
    } else {
      write_camera(*sv.camera_image, nullptr);
    }
  }

  bool observe(const StepView& sv) {
    if (finished || !error.empty()) return true;
    const auto w0 = std::chrono::steady_clock::now();
    const std::clock_t c0 = std::clock();
    try {
      if (camera.isOpened()) on_camera(sv);
      const sim::VehicleState& v = sv.world.vehicle();
      truth.push_back({sv.world.time_s(), v.x_m, v.y_m, v.yaw_rad});
      while (truth.size() > 2 && truth.front()[0] < sv.world.time_s() - 1.0) truth.pop_front();
      // Frame k at simulation time k / fps (the first at the first step).
      const double t = sv.world.time_s();
      const double half_dt = 0.5 * sv.world.config().dt_s;
      if (t + half_dt >= static_cast<double>(next_frame) / cfg.fps) {
        draw_topdown(sv);
        topdown.write(frame);
        ++topdown_frames;
        next_frame = static_cast<std::uint64_t>(std::floor((t + half_dt) * cfg.fps)) + 1;
      }
    } catch (const std::exception& e) {
      error = std::string("video: ") + e.what();
    }
    wall_s += std::chrono::duration<double>(std::chrono::steady_clock::now() - w0).count();
    cpu_s += static_cast<double>(std::clock() - c0) / CLOCKS_PER_SEC;
    return true;
  }

  void finish() {
    if (finished) return;
    finished = true;
    try {
      if (have_pending && error.empty()) write_camera(pending, nullptr);
      have_pending = false;
      topdown.release();
      camera.release();
    } catch (const std::exception& e) {
      if (error.empty()) error = std::string("video: ") + e.what();
    }
  }
};

VideoRecorder::VideoRecorder(const VideoConfig& cfg, const Scenario& scenario,
                             const tracks::Track& track, const std::string& out_dir)
    : impl_(std::make_unique<Impl>(cfg, scenario, track, out_dir)) {}
VideoRecorder::~VideoRecorder() { impl_->finish(); }

StepObserver VideoRecorder::observer() {
  Impl* im = impl_.get();
  return [im](const StepView& v) { return im->observe(v); };
}
void VideoRecorder::finish() { impl_->finish(); }
const std::string& VideoRecorder::topdown_path() const { return impl_->topdown_path; }
const std::string& VideoRecorder::camera_path() const { return impl_->camera_path; }
std::size_t VideoRecorder::topdown_frames() const { return impl_->topdown_frames; }
std::size_t VideoRecorder::camera_frames() const { return impl_->camera_frames; }
double VideoRecorder::wall_time_s() const { return impl_->wall_s; }
double VideoRecorder::cpu_time_s() const { return impl_->cpu_s; }
const std::string& VideoRecorder::error() const { return impl_->error; }

VideoInfo read_video(const std::string& path,
                     const std::function<void(int, const autonomy::CameraImage&)>& each) {
  cv::VideoCapture cap(path, cv::CAP_FFMPEG);
  if (!cap.isOpened()) throw std::runtime_error("cannot open video '" + path + "' for reading");
  VideoInfo info;
  info.fps = cap.get(cv::CAP_PROP_FPS);
  cv::Mat bgr, rgb_m;
  autonomy::CameraImage img;
  while (cap.read(bgr)) {
    if (bgr.empty()) break;
    info.width = bgr.cols, info.height = bgr.rows;
    if (each) {
      cv::cvtColor(bgr, rgb_m, cv::COLOR_BGR2RGB);
      img.width = rgb_m.cols, img.height = rgb_m.rows;
      img.stamp_s = 0.0;
      img.rgb.assign(rgb_m.data, rgb_m.data + rgb_m.total() * 3);
      each(info.frames, img);
    }
    ++info.frames;
  }
  return info;
}

}  // namespace shark::scenarios
