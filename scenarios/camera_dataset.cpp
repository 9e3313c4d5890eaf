#include "scenarios/camera_dataset.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <future>
#include <nlohmann/json.hpp>
#include <stdexcept>

#include "render/image_io.h"
#include "render/renderer.h"

namespace shark::scenarios {

namespace {

constexpr std::uint64_t kTrackRngSalt = 0xCA3E7A0D474A5E7ull;

std::string stem(std::uint64_t track_seed, int frame) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "t%06llu_f%04d", static_cast<unsigned long long>(track_seed),
                frame);
  return buf;
}

nlohmann::json rgb_json(const render::Rgb& c) { return {c[0], c[1], c[2]}; }

nlohmann::json appearance_json(const render::Appearance& a) {
  return {{"sun_azimuth_rad", a.sun_azimuth_rad},
          {"sun_elevation_rad", a.sun_elevation_rad},
          {"sun_intensity", a.sun_intensity},
          {"ambient", a.ambient},
          {"sun_rgb", rgb_json(a.sun_rgb)},
          {"ground_rgb", rgb_json(a.ground_rgb)},
          {"ground_contrast", a.ground_contrast},
          {"ground_texture_m", a.ground_texture_m},
          {"ground_seed", a.ground_seed},
          {"sky_horizon_rgb", rgb_json(a.sky_horizon_rgb)},
          {"sky_zenith_rgb", rgb_json(a.sky_zenith_rgb)},
          {"exposure", a.exposure},
          {"noise_sigma_dn", a.noise_sigma_dn},
          {"noise_seed", a.noise_seed}};
}

nlohmann::json camera_json(const render::CameraModel& cam) {
  const render::CameraConfig& c = cam.config();
  return {{"width_px", cam.width()},
          {"height_px", cam.height()},
          {"fx_px", cam.fx()},
          {"fy_px", cam.fy()},
          {"cx_px", cam.cx()},
          {"cy_px", cam.cy()},
          {"k1", c.k1},
          {"k2", c.k2},
          {"p1", c.p1},
          {"p2", c.p2},
          {"mount",
           {{"x_m", c.mount.x_m},
            {"y_m", c.mount.y_m},
            {"z_m", c.mount.z_m},
            {"roll_rad", c.mount.roll_rad},
            {"pitch_rad", c.mount.pitch_rad},
            {"yaw_rad", c.mount.yaw_rad}}},
          {"gain", c.gain},
          {"noise_sigma_dn", c.noise_sigma_dn},
          {"pixel_convention", "(0,0) = centre of the top-left pixel"}};
}

}  // namespace

void validate(const CameraDatasetConfig& c) {
  auto bad = [](const std::string& what) {
    throw std::invalid_argument("dataset camera: " + what);
  };
  if (c.tracks < 1) bad("tracks must be >= 1");
  if (c.frames_per_track < 1) bad("frames_per_track must be >= 1");
  if (c.val_tracks < 0 || c.val_tracks > c.tracks) bad("val_tracks must be in 0..tracks");
  if (!(c.lateral_max_m >= 0.0 && c.lateral_max_m <= 5.0)) bad("lateral_max_m must be in [0, 5]");
  if (!(c.near_start_m >= 0.0 && c.near_start_m <= 1000.0))
    bad("near_start_m must be in [0, 1000]");
  if (!(c.heading_sigma_rad >= 0.0 && c.heading_sigma_rad <= 1.0))
    bad("heading_sigma_rad must be in [0, 1]");
  if (c.png_compression < 0 || c.png_compression > 9) bad("png_compression must be in 0..9");
  render::validate(c.camera);
  render::validate(c.appearance);
  render::validate(c.labels);
}

DatasetPose draw_pose(const tracks::Track& track, const CameraDatasetConfig& cfg, Rng& rng) {
  if (track.centerline.size() < 2) throw std::invalid_argument("dataset camera: no centerline");
  const std::size_t n = track.centerline.size();
  std::size_t first = 0;  // the centerline points poses are drawn from: [first, n)
  if (cfg.near_start_m > 0.0) {
    const double from = track.centerline.back().s_m - cfg.near_start_m;
    while (first + 1 < n && track.centerline[first].s_m < from) ++first;
  }
  const auto i = static_cast<std::size_t>(
      rng.uniform_int(static_cast<std::int64_t>(first), static_cast<std::int64_t>(n) - 1));
  const tracks::CenterlinePoint& p = track.centerline[i];
  const double lat = rng.uniform(-cfg.lateral_max_m, cfg.lateral_max_m);
  const double herr = rng.normal(0.0, cfg.heading_sigma_rad);
  // Stay 0.5 m inside the boundaries (narrow parts: on the centerline).
  const double lo = -std::max(0.0, p.width_right_m - 0.5), hi = std::max(0.0, p.width_left_m - 0.5);
  DatasetPose d;
  d.s_m = p.s_m;
  d.lateral_m = std::clamp(lat, lo, hi);
  d.heading_error_rad = herr;
  d.car = {p.x_m - std::sin(p.heading_rad) * d.lateral_m,
           p.y_m + std::cos(p.heading_rad) * d.lateral_m, p.heading_rad + herr};
  return d;
}

CameraDatasetStats write_camera_dataset(const CameraDatasetConfig& cfg, const std::string& out_dir,
                                        const CameraDatasetProgress& progress) {
  validate(cfg);
  const auto wall0 = std::chrono::steady_clock::now();
  namespace fs = std::filesystem;
  const fs::path root(out_dir);
  fs::create_directories(root / "images");
  fs::create_directories(root / "labels");
  render::write_class_list((root / "classes.txt").string());

  render::OsMesaRenderer renderer(cfg.camera);
  const render::CameraModel& cam = renderer.camera();
  const int w = cam.width(), h = cam.height();
  CameraDatasetStats st;
  nlohmann::json tracks_j = nlohmann::json::array(), images_j = nlohmann::json::array();
  std::vector<std::string> train, val;
  const std::size_t total =
      static_cast<std::size_t>(cfg.tracks) * static_cast<std::size_t>(cfg.frames_per_track);
  // PNG encoding (the larger cost) runs on two writer threads while the
  // next frames render; the files' bytes do not depend on it.
  constexpr std::size_t kWriters = 2;
  std::future<void> pending[kWriters];
  std::size_t slot = 0;
  for (int ti = 0; ti < cfg.tracks; ++ti) {
    const std::uint64_t tseed = cfg.seed + static_cast<std::uint64_t>(ti);
    tracks::GeneratorConfig g = cfg.generator;
    g.scheme = cfg.scheme;
    const tracks::Track track = tracks::generate_track(tseed, g);
    const bool is_val = ti >= cfg.tracks - cfg.val_tracks;
    Rng trng(tseed ^ kTrackRngSalt);
    nlohmann::json stems = nlohmann::json::array();
    const std::vector<render::SceneCone> base = render::cones_from_track(track);
    for (int fi = 0; fi < cfg.frames_per_track; ++fi) {
      Rng rng = trng.fork();
      const DatasetPose pose = draw_pose(track, cfg, rng);
      render::Scene scene;
      scene.look = render::draw_appearance(cfg.appearance, rng);
      scene.cones = base;
      render::vary_cones(scene.cones, cfg.appearance, rng);
      autonomy::CameraImage img = renderer.render(scene, pose.car, 0.0);
      render::IdImage ids;
      renderer.render_ids(scene, pose.car, ids);
      std::vector<render::ConeLabel> labels =
          render::label_cones(scene, cam, pose.car, ids, cfg.labels);

      const std::string name = stem(tseed, fi);
      const std::string img_rel = "images/" + name + ".png";
      const std::string lab_rel = "labels/" + name + ".txt";
      (is_val ? val : train).push_back(img_rel);
      stems.push_back(name);
      ++st.images;
      st.boxes += labels.size();
      if (labels.empty()) ++st.empty_images;
      std::size_t knocked = 0;
      for (const render::ConeLabel& l : labels) {
        ++st.per_class[l.cls];
        knocked += scene.cones[l.cone].knocked_over();
      }
      images_j.push_back(
          {{"file", img_rel},
           {"labels", lab_rel},
           {"track_seed", tseed},
           {"split", is_val ? "val" : "train"},
           {"pose", {{"x_m", pose.car.x_m}, {"y_m", pose.car.y_m}, {"yaw_rad", pose.car.yaw_rad}}},
           {"s_m", pose.s_m},
           {"lateral_m", pose.lateral_m},
           {"heading_error_rad", pose.heading_error_rad},
           {"boxes", labels.size()},
           {"knocked_boxes", knocked},
           {"appearance", appearance_json(scene.look)}});
      std::future<void>& job = pending[slot];
      slot = (slot + 1) % kWriters;
      if (job.valid()) job.get();
      job = std::async(std::launch::async, [img = std::move(img), labels = std::move(labels), root,
                                            img_rel, lab_rel, w, h, level = cfg.png_compression] {
        render::write_png((root / img_rel).string(), img, level, true);
        render::write_yolo((root / lab_rel).string(), labels, w, h);
      });
      if (progress) progress(st.images, total);
    }
    tracks_j.push_back({{"index", ti},
                        {"seed", tseed},
                        {"split", is_val ? "val" : "train"},
                        {"length_m", track.length_m()},
                        {"cones", track.cones.size()},
                        {"images", stems}});
  }
  for (std::future<void>& job : pending)
    if (job.valid()) job.get();

  auto write_list = [&](const char* file, const std::vector<std::string>& list) {
    std::ofstream out(root / file);
    for (const std::string& s : list) out << s << "\n";
    if (!out) throw std::runtime_error("dataset camera: cannot write " + (root / file).string());
  };
  write_list("train.txt", train);
  write_list("val.txt", val);
  nlohmann::json per_class = nlohmann::json::object();
  for (std::size_t c = 0; c < render::class_names().size(); ++c)
    per_class[render::class_names()[c]] = st.per_class[c];
  nlohmann::json manifest = {
      {"format", "shark-camera-dataset v1"},
      {"seed", cfg.seed},
      {"scheme", tracks::to_string(cfg.scheme)},
      {"tracks_count", cfg.tracks},
      {"frames_per_track", cfg.frames_per_track},
      {"val_tracks", cfg.val_tracks},
      {"lateral_max_m", cfg.lateral_max_m},
      {"heading_sigma_rad", cfg.heading_sigma_rad},
      {"min_visible_px", cfg.labels.min_visible_px},
      {"label_boxes", render::label_box_rule_name(cfg.labels.boxes)},
      {"label_rule",
       std::string(cfg.labels.boxes == render::LabelBoxRule::Whole
                       ? "box = bounding box of the cone's projected mesh, clipped to the image, "
                         "or of its visible pixels (id pass) where a nearer cone shows inside "
                         "that box"
                   : cfg.labels.boxes == render::LabelBoxRule::Amodal
                       ? "box = bounding box of the cone's projected mesh, clipped to the image, "
                         "hidden parts included (a cone is labelled when its visible pixels "
                         "reach min_visible_px)"
                       : "box = bounding box of the cone's visible pixels (id pass)") +
           "; contact point = bottom-edge midpoint; YOLO: class cx cy w h normalised, image "
           "edges at 0 and 1"},
      {"classes", render::class_names()},
      {"camera", camera_json(cam)},
      {"counts",
       {{"images", st.images},
        {"boxes", st.boxes},
        {"empty_images", st.empty_images},
        {"per_class", per_class}}},
      {"tracks", tracks_j},
      {"images", images_j}};
  if (cfg.near_start_m > 0.0) manifest["near_start_m"] = cfg.near_start_m;
  std::ofstream mf(root / "manifest.json");
  mf << manifest.dump(1) << "\n";
  if (!mf) throw std::runtime_error("dataset camera: cannot write manifest.json");
  st.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  return st;
}

}  // namespace shark::scenarios
