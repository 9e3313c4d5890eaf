#include "scenarios/calibration.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <sstream>
#include <stdexcept>

#include "render/labels.h"
#include "render/renderer.h"
#include "scenarios/camera_dataset.h"
#include "tracks/generator.h"

namespace shark::scenarios {

namespace {

constexpr std::uint64_t kEvalSalt = 0x4E0A06A7B1C3D2E1ull;

[[noreturn]] void bad(const std::string& what) {
  throw std::invalid_argument("calibrate: " + what);
}

Eigen::Vector2d to_world(const tracks::Pose2& car, const Eigen::Vector2d& b) {
  const double c = std::cos(car.yaw_rad), s = std::sin(car.yaw_rad);
  return {car.x_m + c * b.x() - s * b.y(), car.y_m + s * b.x() + c * b.y()};
}

Eigen::Vector2d to_body(const tracks::Pose2& car, const Eigen::Vector2d& w) {
  const double c = std::cos(car.yaw_rad), s = std::sin(car.yaw_rad);
  const Eigen::Vector2d d = w - Eigen::Vector2d(car.x_m, car.y_m);
  return {c * d.x() + s * d.y(), -s * d.x() + c * d.y()};
}

// Area centroid of a simple polygon (shoelace).
Eigen::Vector2d polygon_centroid(const std::vector<Eigen::Vector2d>& p) {
  double a = 0.0;
  Eigen::Vector2d c = Eigen::Vector2d::Zero();
  for (std::size_t i = 0; i < p.size(); ++i) {
    const Eigen::Vector2d& q = p[i];
    const Eigen::Vector2d& r = p[(i + 1) % p.size()];
    const double cross = q.x() * r.y() - r.x() * q.y();
    a += cross;
    c += (q + r) * cross;
  }
  return c / (3.0 * a);
}

// Pixel centroid of the mark minus the image of its centre, with the
// current homography (nullopt if a corner does not map into the image side).
std::optional<Eigen::Vector2d> perspective_bias(const autonomy::GroundHomography& h,
                                                const render::GroundMarker& body_mark) {
  std::vector<Eigen::Vector2d> img;
  for (const auto& c : render::marker_corners(body_mark)) {
    const auto uv = h.ground_to_image(c[0], c[1]);
    if (!uv) return std::nullopt;
    img.push_back(*uv);
  }
  const auto centre = h.ground_to_image(body_mark.x_m, body_mark.y_m);
  if (!centre) return std::nullopt;
  return polygon_centroid(img) - *centre;
}

std::string describe(const std::vector<autonomy::MarkBlob>& blobs) {
  std::ostringstream os;
  for (const auto& b : blobs)
    os << " (" << std::lround(b.centroid_px.x()) << ", " << std::lround(b.centroid_px.y()) << ") "
       << b.area_px << " px;";
  return os.str();
}

}  // namespace

void validate(const CalibrationConfig& c) {
  if (c.points.size() != 4) bad("needs exactly four marked points");
  for (const auto& p : c.points)
    if (!p.allFinite()) bad("non-finite marked point");
  for (const auto& p : c.check_points)
    if (!p.allFinite()) bad("non-finite check point");
  if (!(c.mark_length_per_m > 0.0 && c.mark_width_per_m > 0.0 && c.mark_min_length_m > 0.0 &&
        c.mark_min_width_m > 0.0))
    bad("mark sizes must be positive");
  if (c.threshold_dn < 1 || c.threshold_dn > 255) bad("threshold_dn must be in 1..255");
  if (c.min_mark_px < 1) bad("min_mark_px must be >= 1");
  if (c.refine_iterations < 0 || c.refine_iterations > 10) bad("refine_iterations in 0..10");
  render::validate(c.look);
}

std::vector<Eigen::Vector2d> default_check_points() {
  std::vector<Eigen::Vector2d> p;
  for (double x : {4.0, 7.0, 10.0, 13.0, 16.0, 20.0})
    for (double y : {2.5, 0.0, -2.5}) p.emplace_back(x, y);
  return p;
}

std::vector<render::GroundMarker> marks_for(const std::vector<Eigen::Vector2d>& body_points,
                                            const CalibrationConfig& cfg,
                                            const tracks::Pose2& car) {
  std::vector<render::GroundMarker> out;
  for (const Eigen::Vector2d& b : body_points) {
    const double range = b.norm();
    const Eigen::Vector2d w = to_world(car, b);
    render::GroundMarker m;
    m.x_m = w.x();
    m.y_m = w.y();
    m.yaw_rad = car.yaw_rad;
    m.length_m = std::max(cfg.mark_min_length_m, cfg.mark_length_per_m * range);
    m.width_m = std::max(cfg.mark_min_width_m, cfg.mark_width_per_m * range);
    out.push_back(m);
  }
  return out;
}

autonomy::HomographyCamera homography_camera(const render::CameraModel& cam) {
  autonomy::HomographyCamera h;
  const render::CameraConfig& c = cam.config();
  h.width_px = cam.width();
  h.height_px = cam.height();
  h.fx_px = cam.fx();
  h.fy_px = cam.fy();
  h.cx_px = cam.cx();
  h.cy_px = cam.cy();
  h.k1 = c.k1;
  h.k2 = c.k2;
  h.p1 = c.p1;
  h.p2 = c.p2;
  h.x_m = c.mount.x_m;
  h.y_m = c.mount.y_m;
  h.z_m = c.mount.z_m;
  h.yaw_rad = c.mount.yaw_rad;
  return h;
}

CalibrationResult calibrate_camera(const render::CameraConfig& camera,
                                   const CalibrationConfig& cfg) {
  validate(cfg);
  // Layout: two nearer points (both nearer than both farther ones), left and right in each pair.
  std::vector<std::size_t> order(4);
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
    return cfg.points[a].x() < cfg.points[b].x();
  });
  if (!(std::max(cfg.points[order[0]].x(), cfg.points[order[1]].x()) <
        std::min(cfg.points[order[2]].x(), cfg.points[order[3]].x())))
    bad("the marked points must be two nearer and two farther ones (by x)");
  for (int pair = 0; pair < 2; ++pair) {
    std::size_t& l = order[static_cast<std::size_t>(2 * pair)];
    std::size_t& r = order[static_cast<std::size_t>(2 * pair + 1)];
    if (cfg.points[l].y() < cfg.points[r].y()) std::swap(l, r);
    if (!(cfg.points[l].y() > cfg.points[r].y()))
      bad("each pair of marked points needs a left and a right one (different y)");
  }

  render::OsMesaRenderer renderer(camera);
  const render::CameraModel& cam = renderer.camera();
  const autonomy::HomographyCamera hcam = homography_camera(cam);
  const tracks::Pose2 car{0.0, 0.0, 0.0};  // body frame = world frame
  render::Scene scene;
  scene.look = cfg.look;
  scene.markers = marks_for(cfg.points, cfg, car);

  CalibrationResult res{
      autonomy::GroundHomography(Eigen::Matrix3d::Identity(), hcam), {}, {}, {}, {}};
  res.image = renderer.render(scene, car, 0.0);
  std::vector<autonomy::MarkBlob> blobs =
      autonomy::find_mark_blobs(res.image, cfg.threshold_dn, cfg.min_mark_px);
  if (blobs.size() != 4) {
    std::ostringstream os;
    os << "calibrate: found " << blobs.size()
       << " marks in the calibration frame, expected 4 (every channel >= " << cfg.threshold_dn
       << " DN, >= " << cfg.min_mark_px << " px, not touching the border):" << describe(blobs)
       << " - are the marked points in the camera's view, and is the light bright enough?";
    throw std::runtime_error(os.str());
  }
  // Lowest two in the image = the nearer pair; in each pair the left (smaller u) = larger y.
  std::stable_sort(blobs.begin(), blobs.end(), [](const auto& a, const auto& b) {
    return a.centroid_px.y() > b.centroid_px.y();
  });
  for (int pair = 0; pair < 2; ++pair)
    if (blobs[static_cast<std::size_t>(2 * pair)].centroid_px.x() >
        blobs[static_cast<std::size_t>(2 * pair + 1)].centroid_px.x())
      std::swap(blobs[static_cast<std::size_t>(2 * pair)],
                blobs[static_cast<std::size_t>(2 * pair + 1)]);
  res.marks.resize(4);
  for (std::size_t k = 0; k < 4; ++k) {
    FoundMark& m = res.marks[order[k]];
    m.ground_m = cfg.points[order[k]];
    m.centroid_px = blobs[k].centroid_px;
    m.pixel_px = m.centroid_px;
    m.area_px = blobs[k].area_px;
    m.found = true;
  }
  auto fit = [&] {
    std::vector<autonomy::GroundPointPair> pairs;
    for (const FoundMark& m : res.marks)
      pairs.push_back({m.pixel_px.x(), m.pixel_px.y(), m.ground_m.x(), m.ground_m.y()});
    std::ostringstream src;
    src << "shark calibrate camera: " << cam.width() << "x" << cam.height() << ", fx " << cam.fx()
        << " px, mount (" << camera.mount.x_m << ", " << camera.mount.y_m << ", "
        << camera.mount.z_m << ") m pitch " << camera.mount.pitch_rad
        << " rad; four ground marks found in a rendered frame (centroids, perspective bias "
           "corrected "
        << cfg.refine_iterations << "x)";
    return autonomy::GroundHomography::fit(pairs, hcam, src.str());
  };
  try {
    res.homography = fit();
    for (int it = 0; it < cfg.refine_iterations; ++it) {
      for (std::size_t k = 0; k < 4; ++k) {
        FoundMark& m = res.marks[k];
        const auto bias =
            perspective_bias(res.homography, marks_for({m.ground_m}, cfg, car).front());
        if (bias) m.pixel_px = m.centroid_px - *bias;
      }
      res.homography = fit();
    }
  } catch (const std::invalid_argument& e) {
    throw std::runtime_error(std::string("calibrate: the found marks give no homography: ") +
                             e.what());
  }
  for (FoundMark& m : res.marks) {
    const auto g = res.homography.image_to_ground(m.pixel_px.x(), m.pixel_px.y());
    m.mapped_m = g ? *g : Eigen::Vector2d::Constant(std::nan(""));
    m.error_m = g ? (*g - m.ground_m).norm() : std::nan("");
  }

  // The check frame.
  const std::vector<Eigen::Vector2d> checks =
      cfg.check_points.empty() ? default_check_points() : cfg.check_points;
  res.checks.resize(checks.size());
  for (std::size_t i = 0; i < checks.size(); ++i) res.checks[i].ground_m = checks[i];
  if (!checks.empty()) {
    render::Scene cs;
    cs.look = cfg.look;
    cs.look.noise_seed = cfg.look.noise_seed + 1;
    cs.markers = marks_for(checks, cfg, car);
    res.check_image = renderer.render(cs, car, 0.0);
    const auto cblobs =
        autonomy::find_mark_blobs(res.check_image, cfg.threshold_dn, cfg.min_mark_px);
    for (const autonomy::MarkBlob& b : cblobs) {
      const auto g = res.homography.image_to_ground(b.centroid_px.x(), b.centroid_px.y());
      if (!g) continue;
      std::size_t best = checks.size();
      double best_d = 1e30;
      for (std::size_t i = 0; i < checks.size(); ++i) {
        const double d = (*g - checks[i]).norm();
        if (d < best_d) best_d = d, best = i;
      }
      if (best == checks.size() || best_d > std::max(0.5, 0.1 * checks[best].norm())) continue;
      FoundMark& m = res.checks[best];
      if (m.found && m.area_px >= b.area_px) continue;  // two blobs for one point: the larger
      m.found = true;
      m.centroid_px = b.centroid_px;
      m.area_px = b.area_px;
      const auto bias = perspective_bias(res.homography, marks_for({m.ground_m}, cfg, car).front());
      m.pixel_px = bias ? Eigen::Vector2d(m.centroid_px - *bias) : m.centroid_px;
      const auto gc = res.homography.image_to_ground(m.pixel_px.x(), m.pixel_px.y());
      m.mapped_m = gc ? *gc : *g;
      m.error_m = (m.mapped_m - m.ground_m).norm();
    }
  }
  return res;
}

autonomy::CameraImage draw_calibration(const autonomy::CameraImage& img,
                                       const std::vector<FoundMark>& marks) {
  autonomy::CameraImage out = img;
  auto put = [&](int u, int v, std::uint8_t r, std::uint8_t g, std::uint8_t b) {
    if (u < 0 || v < 0 || u >= out.width || v >= out.height) return;
    const std::size_t i = (static_cast<std::size_t>(v) * out.width + u) * 3;
    out.rgb[i] = r, out.rgb[i + 1] = g, out.rgb[i + 2] = b;
  };
  for (const FoundMark& m : marks) {
    if (!m.found) continue;
    const int u = static_cast<int>(std::lround(m.pixel_px.x()));
    const int v = static_cast<int>(std::lround(m.pixel_px.y()));
    for (int d = -6; d <= 6; ++d) {
      put(u + d, v, 255, 0, 0);
      put(u, v + d, 255, 0, 0);
    }
  }
  return out;
}

HomographyEval evaluate_homography(const autonomy::GroundHomography& h,
                                   const render::CameraConfig& camera,
                                   const HomographyEvalConfig& cfg) {
  if (cfg.tracks < 1 || cfg.frames_per_track < 1) bad("eval: tracks and frames must be >= 1");
  if (!(cfg.bin_m > 0.0) || !(cfg.max_range_m > cfg.bin_m * 0.5)) bad("eval: bad range bins");
  render::OsMesaRenderer renderer(camera);
  const render::CameraModel& cam = renderer.camera();
  const autonomy::HomographyCamera& hc = h.camera();
  if (hc.width_px != cam.width() || hc.height_px != cam.height())
    bad("eval: the homography was made for " + std::to_string(hc.width_px) + "x" +
        std::to_string(hc.height_px) + " images, the camera is " + std::to_string(cam.width()) +
        "x" + std::to_string(cam.height()));
  CameraDatasetConfig dc;
  dc.camera = camera;
  render::LabelConfig lc;
  lc.min_visible_px = cfg.min_visible_px;
  lc.label_knocked = false;
  // The contact point of the visible pixels' box, as the figures in
  // docs/camera.md were measured (cones with bottom and sides in view only).
  lc.boxes = render::LabelBoxRule::Visible;
  const int nbins = static_cast<int>(std::ceil(cfg.max_range_m / cfg.bin_m - 1e-9));
  std::vector<std::vector<double>> err(static_cast<std::size_t>(nbins)), pct(err.size()),
      raw(err.size()), bias(err.size());
  std::vector<double> at10;
  HomographyEval ev;
  const Eigen::Vector2d cam_foot(hc.x_m, hc.y_m);
  for (int ti = 0; ti < cfg.tracks; ++ti) {
    const std::uint64_t tseed = cfg.seed + static_cast<std::uint64_t>(ti);
    const tracks::Track track = tracks::generate_track(tseed);
    Rng trng(tseed ^ kEvalSalt);
    render::Scene scene;
    scene.cones = render::cones_from_track(track);
    for (int fi = 0; fi < cfg.frames_per_track; ++fi) {
      Rng rng = trng.fork();
      const DatasetPose pose = draw_pose(track, dc, rng);
      render::IdImage ids;
      renderer.render_ids(scene, pose.car, ids);
      const auto labels = render::label_cones(scene, cam, pose.car, ids, lc);
      ++ev.frames;
      for (const render::ConeLabel& l : labels) {
        // The contact point needs the cone's bottom and both sides in view.
        if (l.truncated || std::abs(l.visible.bottom - l.projected.bottom) > 1.0 ||
            std::abs(l.visible.left - l.projected.left) > 1.0 ||
            std::abs(l.visible.right - l.projected.right) > 1.0) {
          ++ev.skipped;
          continue;
        }
        const render::SceneCone& c = scene.cones[l.cone];
        const Eigen::Vector2d truth = to_body(pose.car, {c.x_m, c.y_m});
        const double range = (truth - cam_foot).norm();
        if (range >= cfg.max_range_m) continue;
        const auto g = h.image_to_ground(l.contact_px.x(), l.contact_px.y());
        if (!g) {
          ++ev.skipped;
          continue;
        }
        const double offset = render::cone_dims(c.color).plate_half_m;
        const Eigen::Vector2d est =
            cfg.correct_base ? autonomy::base_centre_from_contact(*g, hc, offset) : *g;
        const Eigen::Vector2d dir = (truth - cam_foot) / range;
        const auto b =
            static_cast<std::size_t>(std::min(nbins - 1, static_cast<int>(range / cfg.bin_m)));
        const double e = (est - truth).norm();
        err[b].push_back(e);
        pct[b].push_back(100.0 * e / range);
        raw[b].push_back((*g - truth).norm());
        bias[b].push_back((est - truth).dot(dir));
        if (range >= 9.0 && range <= 11.0) at10.push_back(100.0 * e / range);
        ++ev.cones;
      }
    }
  }
  auto mean = [](const std::vector<double>& v) {
    return v.empty() ? 0.0 : std::accumulate(v.begin(), v.end(), 0.0) / v.size();
  };
  auto p95 = [](std::vector<double> v) {
    if (v.empty()) return 0.0;
    std::sort(v.begin(), v.end());
    return v[std::min(v.size() - 1, static_cast<std::size_t>(std::ceil(0.95 * v.size())) - 1)];
  };
  for (int b = 0; b < nbins; ++b) {
    const auto i = static_cast<std::size_t>(b);
    HomographyRangeBin r;
    r.lo_m = b * cfg.bin_m;
    r.hi_m = std::min(cfg.max_range_m, (b + 1) * cfg.bin_m);
    r.cones = err[i].size();
    r.mean_error_m = mean(err[i]);
    r.p95_error_m = p95(err[i]);
    r.mean_pct = mean(pct[i]);
    r.p95_pct = p95(pct[i]);
    r.mean_raw_error_m = mean(raw[i]);
    r.mean_bias_m = mean(bias[i]);
    ev.bins.push_back(r);
  }
  ev.at10_cones = at10.size();
  ev.at10_mean_pct = mean(at10);
  ev.at10_p95_pct = p95(at10);
  return ev;
}

}  // namespace shark::scenarios
