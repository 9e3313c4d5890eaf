// shark render SCENARIO --at T: one camera frame of a scenario for a person
// to look at; and shark dataset camera: labelled frames for the detector
// (scenarios/render_frame.h, scenarios/camera_dataset.h).
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <stdexcept>
#include <string>

#include "cli/args.h"
#include "cli/commands.h"
#include "render/image_io.h"
#include "render/labels.h"
#include "scenarios/camera_dataset.h"
#include "scenarios/config_io.h"
#include "scenarios/render_frame.h"
#include "scenarios/runner/runner.h"

namespace shark::cli {

namespace {

const char* kRenderHelp =
    "usage: shark render SCENARIO --at T --out FILE.png [options]\n"
    "Runs the scenario's closed loop up to simulation time T and writes what the car's\n"
    "camera sees then (OSMesa, 640 x 480 default camera on the main hoop), DOO cones lying\n"
    "on their side. Exit 0 on success, 2 on bad input.\n"
    "  --at T             simulation time [s] (required; a run that ends earlier gives its\n"
    "                     last moment)\n"
    "  --out FILE         PNG to write (required)\n"
    "  --labels           also write FILE_labels.png (label boxes and contact points drawn)\n"
    "                     and FILE.txt (YOLO labels), and list the boxes\n"
    "  --width W --height H   image size (default 640 x 480)\n";

const char* kDatasetHelp =
    "usage: shark dataset camera --tracks N --frames-per-track K --out DIR [options]\n"
    "Labelled camera frames from random generated tracks: on each track the car stands at K\n"
    "poses along the centerline (up to 0.6 m off it, heading noise 0.08 rad), with a fresh\n"
    "appearance per frame (sun, ground, sky, exposure, noise, cone tint, knocked over or\n"
    "moved cones). Writes DIR/images/*.png, DIR/labels/*.txt (YOLO: class cx cy w h,\n"
    "normalised; contact point = bottom-edge midpoint of the box),\n"
    "DIR/classes.txt, DIR/train.txt, DIR/val.txt and DIR/manifest.json. Same args, same bytes.\n"
    "  --tracks N             generated tracks (required), seeds S .. S+N-1\n"
    "  --frames-per-track K   frames per track (required)\n"
    "  --out DIR              output directory (required)\n"
    "  --seed S               first track seed (default 1)\n"
    "  --scheme fsac|fsg      cone colours (default fsac)\n"
    "  --width W --height H   image size (default 640 x 480)\n"
    "  --val-tracks M         the last M tracks go to val.txt (default 0)\n"
    "  --min-visible-px P     fewer visible pixels: no label (default 12)\n"
    "  --boxes whole|visible|amodal\n"
    "                         label box: the whole cone's projected box unless a nearer cone\n"
    "                         shows inside it, else its visible pixels' box (default\n"
    "                         whole); visible: always the visible pixels' box; amodal:\n"
    "                         always the projected box, hidden parts included\n"
    "  --png-compression L    zlib level 0..9 (default 1)\n"
    "  --near-start M         every pose within M m before the start line, the start gate's\n"
    "                         big orange cones ahead (default 0: anywhere on the lap)\n";

tracks::ColorScheme parse_scheme(const std::string& v) {
  if (v == "fsac") return tracks::ColorScheme::FSAC;
  if (v == "fsg") return tracks::ColorScheme::FSG;
  throw std::runtime_error("--scheme must be fsac or fsg, got '" + v + "'");
}

int checked_int(const std::string& k, const std::string& v, long long lo, long long hi) {
  const long long x = to_int(k, v);
  if (x < lo || x > hi)
    throw std::runtime_error(k + " must be in " + std::to_string(lo) + ".." + std::to_string(hi));
  return static_cast<int>(x);
}

}  // namespace

int cmd_render_scenario(int argc, char** argv) {
  if (argc < 1 || std::string(argv[0]) == "--help" || std::string(argv[0]) == "-h") {
    std::printf("%s", kRenderHelp);
    return argc < 1 ? 2 : 0;
  }
  try {
    const std::string scenario_path = argv[0];
    double at = -1.0;
    std::string out;
    bool labels = false;
    render::CameraConfig cam;
    for (ArgWalker a(argc - 1, argv + 1, "render"); a.next();) {
      const std::string& k = a.arg();
      if (a.is_help()) {
        std::printf("%s", kRenderHelp);
        return 0;
      }
      if (!a.is_option()) throw std::runtime_error("render: unexpected '" + k + "'");
      if (k == "--labels")
        labels = true;
      else if (k == "--at")
        at = to_double(k, a.value());
      else if (k == "--out")
        out = a.value();
      else if (k == "--width")
        cam.width_px = checked_int(k, a.value(), 16, 8192);
      else if (k == "--height")
        cam.height_px = checked_int(k, a.value(), 16, 8192);
      else
        a.unknown();
    }
    if (!(at >= 0.0)) throw std::runtime_error("render: --at T (T >= 0) is required");
    if (out.empty()) throw std::runtime_error("render: --out FILE.png is required");
    const scenarios::Scenario sc = scenarios::load_scenario(scenario_path);
    const tracks::Track track = scenarios::make_track(sc);
    const scenarios::RenderedFrame f = scenarios::render_scenario_at(sc, track, at, cam, labels);
    const std::filesystem::path p(out);
    if (p.has_parent_path()) std::filesystem::create_directories(p.parent_path());
    render::write_png(out, f.image, 6);
    std::printf("%s: t = %.3f s, car at (%.2f, %.2f) yaw %.3f rad, %zu cones in the scene\n",
                out.c_str(), f.time_s, f.car.x_m, f.car.y_m, f.car.yaw_rad, f.scene.cones.size());
    if (f.time_s + 1e-9 < at)
      std::printf("note: the run ended before %.3f s (%s); this is its last moment\n", at,
                  f.stop_reason.c_str());
    if (labels) {
      const std::string stem = (p.parent_path() / p.stem()).string();
      render::write_png(stem + "_labels.png", render::draw_labels(f.image, f.labels), 6);
      render::write_yolo(stem + ".txt", f.labels, f.image.width, f.image.height);
      std::printf("%zu labelled cones -> %s_labels.png, %s.txt\n", f.labels.size(), stem.c_str(),
                  stem.c_str());
      for (const render::ConeLabel& l : f.labels)
        std::printf(
            "  cone %4zu %-10s box [%.1f %.1f %.1f %.1f] contact (%.1f, %.1f) %5d px %5.1f m%s\n",
            l.cone, render::class_names()[l.cls].c_str(), l.box.left, l.box.top, l.box.right,
            l.box.bottom, l.contact_px.x(), l.contact_px.y(), l.visible_px, l.range_m,
            l.truncated ? " (truncated)" : "");
    }
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "shark render: %s\n", e.what());
    return 2;
  }
}

int cmd_dataset_camera(int argc, char** argv) {
  try {
    scenarios::CameraDatasetConfig cfg;
    long long tracks = -1, frames = -1, seed = 1;
    std::string out;
    for (ArgWalker a(argc, argv, "dataset camera"); a.next();) {
      const std::string& k = a.arg();
      if (a.is_help()) {
        std::printf("%s", kDatasetHelp);
        return 0;
      }
      if (!a.is_option()) throw std::runtime_error("dataset camera: unexpected '" + k + "'");
      if (k == "--tracks")
        tracks = to_int(k, a.value());
      else if (k == "--frames-per-track")
        frames = to_int(k, a.value());
      else if (k == "--out")
        out = a.value();
      else if (k == "--seed")
        seed = to_int(k, a.value());
      else if (k == "--scheme")
        cfg.scheme = parse_scheme(a.value());
      else if (k == "--width")
        cfg.camera.width_px = checked_int(k, a.value(), 16, 8192);
      else if (k == "--height")
        cfg.camera.height_px = checked_int(k, a.value(), 16, 8192);
      else if (k == "--val-tracks")
        cfg.val_tracks = checked_int(k, a.value(), 0, 1000000);
      else if (k == "--min-visible-px")
        cfg.labels.min_visible_px = checked_int(k, a.value(), 1, 1000000);
      else if (k == "--boxes")
        cfg.labels.boxes = render::parse_label_box_rule(a.value());
      else if (k == "--png-compression")
        cfg.png_compression = checked_int(k, a.value(), 0, 9);
      else if (k == "--near-start")
        cfg.near_start_m = static_cast<double>(checked_int(k, a.value(), 1, 1000));
      else
        a.unknown();
    }
    if (tracks < 1 || tracks > 1000000)
      throw std::runtime_error("dataset camera: --tracks N (1..1000000) is required");
    if (frames < 1 || frames > 1000000)
      throw std::runtime_error("dataset camera: --frames-per-track K (1..1000000) is required");
    if (out.empty()) throw std::runtime_error("dataset camera: --out DIR is required");
    if (seed < 0) throw std::runtime_error("dataset camera: --seed must be >= 0");
    cfg.tracks = static_cast<int>(tracks);
    cfg.frames_per_track = static_cast<int>(frames);
    cfg.seed = static_cast<std::uint64_t>(seed);
    if (cfg.val_tracks > cfg.tracks)
      throw std::runtime_error("dataset camera: --val-tracks must be <= --tracks");
    const bool tty = isatty(STDERR_FILENO) != 0;
    const scenarios::CameraDatasetStats st =
        scenarios::write_camera_dataset(cfg, out, [&](std::size_t done, std::size_t n) {
          if (tty && (done % 10 == 0 || done == n))
            std::fprintf(stderr, "\rimage %zu/%zu", done, n);
        });
    if (tty) std::fprintf(stderr, "\n");
    std::printf("%s: %zu images from %d tracks, %zu boxes (", out.c_str(), st.images, cfg.tracks,
                st.boxes);
    for (std::size_t c = 0; c < render::class_names().size(); ++c)
      std::printf("%s%s %zu", c ? ", " : "", render::class_names()[c].c_str(), st.per_class[c]);
    std::printf("), %zu without a box\n", st.empty_images);
    std::printf("%.1f labelled images/s (%.2f s)\n",
                st.wall_s > 0.0 ? static_cast<double>(st.images) / st.wall_s : 0.0, st.wall_s);
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "shark dataset: %s\n", e.what());
    return 2;
  }
}

}  // namespace shark::cli
