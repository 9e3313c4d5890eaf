// shark calibrate camera: the ground homography from four marks found in a
// rendered frame (scenarios/calibration.h, paper §II-C); shark calibrate
// eval: the homography's cone position error against range.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <stdexcept>
#include <string>

#include "autonomy/perception/vision/ground_homography.h"
#include "cli/args.h"
#include "cli/commands.h"
#include "render/image_io.h"
#include "scenarios/calibration.h"
#include "scenarios/config_io.h"

namespace shark::cli {

namespace {

const char* kHelp =
    "usage: shark calibrate camera [SCENARIO] --out FILE.yaml [options]\n"
    "       shark calibrate eval [SCENARIO] [--calibration FILE.yaml] [options]\n"
    "\n"
    "camera: what the paper's team did (§II-C): the car stands on flat ground with four white\n"
    "marks painted at known body-frame points (default 5 and 15 m ahead, 2 m left and right);\n"
    "one frame of the car's camera (the scenario's sensors.camera, or the default camera) is\n"
    "rendered, the marks are found in it (threshold, connected components, centroids with\n"
    "their perspective bias corrected), and the 3 x 3 ground homography (eq. 10-11) is fitted\n"
    "to them. Prints each mark's pixel and re-projection error and the errors at check marks\n"
    "(a second frame, 4-20 m ahead), writes FILE.yaml (OpenCV FileStorage YAML).\n"
    "  --out FILE.yaml        the calibration (required)\n"
    "  --image FILE.png       also the calibration frame with the found centres marked\n"
    "  --check-image FILE.png also the check frame with the found centres marked\n"
    "  --near X --far X       range of the mark pairs [m] (default 5, 15)\n"
    "  --half-width Y         marks at y = +-Y [m] (default 2)\n"
    "  --no-refine            plain centroids (no perspective-bias correction)\n"
    "\n"
    "eval: cone position error of a homography against range, on rendered frames of\n"
    "generated tracks: each ground-truth label's contact point (bottom-edge midpoint) ->\n"
    "homography -> base correction, against the true cone base centre in the body frame.\n"
    "  --calibration FILE     the homography (default: the shipped\n"
    "                         autonomy/models/camera_default_calibration.yaml)\n"
    "  --tracks N             generated tracks (default 8), seeds S.. (default S = 1000000)\n"
    "  --frames-per-track K   car poses per track (default 20)\n"
    "  --seed S\n"
    "  --no-base-correction   report the contact point itself (the plate's front edge)\n"
    "Exit 0 on success, 2 on bad input or when the marks are not found.\n";

render::CameraConfig scenario_camera(const std::string& path) {
  if (path.empty()) return {};
  const scenarios::Scenario sc = scenarios::load_scenario(path);
  if (!sc.sensors.camera.enabled)
    std::printf("note: %s has sensors.camera.enabled: false; calibrating its camera anyway\n",
                path.c_str());
  return sc.sensors.camera.config;
}

int calibrate(int argc, char** argv) {
  std::string scenario, out, image, check_image;
  scenarios::CalibrationConfig cfg;
  double near = 5.0, far = 15.0, half = 2.0;
  for (int i = 0; i < argc; ++i) {
    const std::string k = argv[i];
    if (k == "--help" || k == "-h") {
      std::printf("%s", kHelp);
      return 0;
    }
    if (k == "--no-refine") {
      cfg.refine_iterations = 0;
      continue;
    }
    if (k.rfind("--", 0) != 0) {
      if (!scenario.empty()) throw std::runtime_error("calibrate camera: unexpected '" + k + "'");
      scenario = k;
      continue;
    }
    if (i + 1 >= argc) throw std::runtime_error("option " + k + " needs a value");
    const std::string v = argv[++i];
    if (k == "--out")
      out = v;
    else if (k == "--image")
      image = v;
    else if (k == "--check-image")
      check_image = v;
    else if (k == "--near")
      near = to_double(k, v);
    else if (k == "--far")
      far = to_double(k, v);
    else if (k == "--half-width")
      half = to_double(k, v);
    else
      throw std::runtime_error("calibrate camera: unknown option " + k +
                               " (see shark calibrate --help)");
  }
  if (out.empty()) throw std::runtime_error("calibrate camera: --out FILE.yaml is required");
  if (!(near > 0.0 && far > near && half > 0.0))
    throw std::runtime_error("calibrate camera: need 0 < --near < --far and --half-width > 0");
  cfg.points = {{near, half}, {near, -half}, {far, half}, {far, -half}};
  const render::CameraConfig camera = scenario_camera(scenario);
  const scenarios::CalibrationResult r = scenarios::calibrate_camera(camera, cfg);

  std::printf("camera %dx%d, fx %.1f px, mount (%.3f, %.3f, %.3f) m, pitch %.4f rad\n",
              r.homography.camera().width_px, r.homography.camera().height_px,
              r.homography.camera().fx_px, camera.mount.x_m, camera.mount.y_m, camera.mount.z_m,
              camera.mount.pitch_rad);
  std::printf("calibration marks (found in the frame):\n");
  std::printf("  %-16s %-20s %-20s %7s %10s\n", "ground [m]", "centroid [px]", "corrected [px]",
              "area", "error [m]");
  for (const auto& m : r.marks)
    std::printf("  (%5.2f, %5.2f)   (%7.2f, %7.2f)    (%7.2f, %7.2f)    %5d px %9.5f\n",
                m.ground_m.x(), m.ground_m.y(), m.centroid_px.x(), m.centroid_px.y(),
                m.pixel_px.x(), m.pixel_px.y(), m.area_px, m.error_m);
  std::printf("check marks (second frame, not fitted):\n");
  std::printf("  %-16s %-20s %-18s %9s %8s\n", "ground [m]", "pixel [px]", "mapped [m]",
              "error [m]", "% range");
  double worst_pct = 0.0;
  int found = 0;
  for (const auto& m : r.checks) {
    if (!m.found) {
      std::printf("  (%5.2f, %5.2f)   not found in the frame\n", m.ground_m.x(), m.ground_m.y());
      continue;
    }
    ++found;
    const double pct = 100.0 * m.error_m / m.ground_m.norm();
    worst_pct = std::max(worst_pct, pct);
    std::printf("  (%5.2f, %5.2f)   (%7.2f, %7.2f)    (%6.3f, %6.3f)  %9.4f %7.3f%%\n",
                m.ground_m.x(), m.ground_m.y(), m.pixel_px.x(), m.pixel_px.y(), m.mapped_m.x(),
                m.mapped_m.y(), m.error_m, pct);
  }
  std::printf("%d of %zu check marks found; largest error %.3f %% of range\n", found,
              r.checks.size(), worst_pct);
  const Eigen::Matrix3d& h = r.homography.matrix();
  std::printf("H (column vectors, [x' y' w']^T = H [u v 1]^T; the paper's A = H^T):\n");
  for (int i = 0; i < 3; ++i) std::printf("  [% .9e % .9e % .9e]\n", h(i, 0), h(i, 1), h(i, 2));
  const std::filesystem::path p(out);
  if (p.has_parent_path()) std::filesystem::create_directories(p.parent_path());
  r.homography.save(out);
  std::printf("wrote %s\n", out.c_str());
  if (!image.empty()) {
    render::write_png(image, scenarios::draw_calibration(r.image, r.marks), 6);
    std::printf("wrote %s\n", image.c_str());
  }
  if (!check_image.empty()) {
    render::write_png(check_image, scenarios::draw_calibration(r.check_image, r.checks), 6);
    std::printf("wrote %s\n", check_image.c_str());
  }
  return 0;
}

int eval(int argc, char** argv) {
  std::string calib, scenario;
  scenarios::HomographyEvalConfig cfg;
  for (int i = 0; i < argc; ++i) {
    const std::string k = argv[i];
    if (k == "--help" || k == "-h") {
      std::printf("%s", kHelp);
      return 0;
    }
    if (k == "--no-base-correction") {
      cfg.correct_base = false;
      continue;
    }
    if (k.rfind("--", 0) != 0) {
      if (!scenario.empty()) throw std::runtime_error("calibrate eval: unexpected '" + k + "'");
      scenario = k;
      continue;
    }
    if (i + 1 >= argc) throw std::runtime_error("option " + k + " needs a value");
    const std::string v = argv[++i];
    if (k == "--calibration")
      calib = v;
    else if (k == "--tracks")
      cfg.tracks = static_cast<int>(to_int(k, v));
    else if (k == "--frames-per-track")
      cfg.frames_per_track = static_cast<int>(to_int(k, v));
    else if (k == "--seed")
      cfg.seed = static_cast<std::uint64_t>(to_int(k, v));
    else
      throw std::runtime_error("calibrate eval: unknown option " + k +
                               " (see shark calibrate --help)");
  }
  if (calib.empty()) calib = SHARK_SOURCE_DIR "/autonomy/models/camera_default_calibration.yaml";
  const autonomy::GroundHomography h = autonomy::GroundHomography::load(calib);
  const render::CameraConfig camera = scenario_camera(scenario);
  const scenarios::HomographyEval ev = scenarios::evaluate_homography(h, camera, cfg);
  std::printf(
      "homography %s\n%zu frames of %d tracks (seeds %llu..), %zu cones, %zu labels left "
      "out (truncated / bottom or side hidden); base correction %s\n",
      calib.c_str(), ev.frames, cfg.tracks, static_cast<unsigned long long>(cfg.seed), ev.cones,
      ev.skipped, cfg.correct_base ? "on" : "off");
  std::printf("  %-9s %6s %10s %9s %8s %8s %11s %10s\n", "range", "cones", "mean [m]", "p95 [m]",
              "mean %", "p95 %", "bias [m]", "raw [m]");
  for (const auto& b : ev.bins)
    std::printf("  %4.0f-%-4.0f %6zu %10.3f %9.3f %7.2f%% %7.2f%% %+11.3f %10.3f\n", b.lo_m, b.hi_m,
                b.cones, b.mean_error_m, b.p95_error_m, b.mean_pct, b.p95_pct, b.mean_bias_m,
                b.mean_raw_error_m);
  std::printf("at 10 m (9-11 m, %zu cones): mean %.2f %% of range, p95 %.2f %% (target <= 2 %%)\n",
              ev.at10_cones, ev.at10_mean_pct, ev.at10_p95_pct);
  std::printf(
      "(bias: signed error along the viewing ray, + = too far; raw: the contact point "
      "itself, without the base correction)\n");
  return 0;
}

}  // namespace

int cmd_calibrate(int argc, char** argv) {
  if (argc < 1 || std::string(argv[0]) == "--help" || std::string(argv[0]) == "-h") {
    std::printf("%s", kHelp);
    return argc < 1 ? 2 : 0;
  }
  const std::string what = argv[0];
  try {
    if (what == "camera") return calibrate(argc - 1, argv + 1);
    if (what == "eval") return eval(argc - 1, argv + 1);
    std::fprintf(stderr, "shark calibrate: unknown '%s' (camera | eval)\n", what.c_str());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "shark calibrate %s: %s\n", what.c_str(), e.what());
    return 2;
  }
}

}  // namespace shark::cli
