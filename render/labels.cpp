#include "render/labels.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <sstream>
#include <stdexcept>

#include "render/cone_mesh.h"

namespace shark::render {

void validate(const LabelConfig& c) {
  if (c.min_visible_px < 1) throw std::invalid_argument("LabelConfig: min_visible_px must be >= 1");
  if (!(c.max_range_m > 0.0)) throw std::invalid_argument("LabelConfig: max_range_m must be > 0");
}

const char* label_box_rule_name(LabelBoxRule r) {
  switch (r) {
    case LabelBoxRule::Visible:
      return "visible";
    case LabelBoxRule::Whole:
      return "whole";
    case LabelBoxRule::Amodal:
      return "amodal";
  }
  return "?";
}

LabelBoxRule parse_label_box_rule(const std::string& name) {
  if (name == "visible") return LabelBoxRule::Visible;
  if (name == "whole") return LabelBoxRule::Whole;
  if (name == "amodal") return LabelBoxRule::Amodal;
  throw std::invalid_argument(
      "label boxes (--boxes) must be 'whole', 'visible' or 'amodal', got '" + name + "'");
}

bool projected_box(const SceneCone& cone, const CameraModel& camera, const tracks::Pose2& car,
                   Box& out) {
  const Eigen::Isometry3d w2c = camera.world_to_camera(car);
  double umin = std::numeric_limits<double>::infinity(), vmin = umin;
  double umax = -umin, vmax = -umin;
  for (const Eigen::Vector3d& p : cone_mesh_points(cone)) {
    const auto uv = camera.project_camera(w2c * p);
    if (!uv) return false;
    umin = std::min(umin, uv->x()), umax = std::max(umax, uv->x());
    vmin = std::min(vmin, uv->y()), vmax = std::max(vmax, uv->y());
  }
  out = {umin, vmin, umax, vmax};
  return true;
}

std::vector<ConeLabel> label_cones(const Scene& scene, const CameraModel& camera,
                                   const tracks::Pose2& car, const IdImage& ids,
                                   const LabelConfig& cfg) {
  validate(cfg);
  if (ids.width != camera.width() || ids.height != camera.height() ||
      ids.id.size() != static_cast<std::size_t>(ids.width) * ids.height)
    throw std::invalid_argument("label_cones: id image does not match the camera");
  struct Acc {
    int n = 0, umin = 0, umax = -1, vmin = 0, vmax = -1;
  };
  std::vector<Acc> acc(scene.cones.size());
  for (int v = 0; v < ids.height; ++v) {
    const std::uint32_t* row = ids.id.data() + static_cast<std::size_t>(v) * ids.width;
    for (int u = 0; u < ids.width; ++u) {
      const std::uint32_t id = row[u];
      if (id == 0 || id > acc.size()) continue;
      Acc& a = acc[id - 1];
      if (a.n++ == 0) {
        a.umin = a.umax = u;
        a.vmin = a.vmax = v;
      } else {
        a.umin = std::min(a.umin, u), a.umax = std::max(a.umax, u);
        a.vmin = std::min(a.vmin, v), a.vmax = std::max(a.vmax, v);
      }
    }
  }
  const Eigen::Isometry3d c2w = camera.world_to_camera(car).inverse();
  const double cam_x = c2w.translation().x(), cam_y = c2w.translation().y();
  const double w = camera.width(), h = camera.height();
  std::vector<double> range(scene.cones.size());  // camera to each cone's base centre [m]
  for (std::size_t i = 0; i < range.size(); ++i)
    range[i] = std::hypot(scene.cones[i].x_m - cam_x, scene.cones[i].y_m - cam_y);
  std::vector<ConeLabel> out;
  for (std::size_t i = 0; i < acc.size(); ++i) {
    const Acc& a = acc[i];
    const SceneCone& cone = scene.cones[i];
    if (a.n < cfg.min_visible_px) continue;
    if (!cfg.label_knocked && cone.knocked_over()) continue;
    ConeLabel l;
    l.cone = i;
    l.cls = static_cast<int>(cone.color);
    l.visible_px = a.n;
    l.visible = {a.umin - 0.5, a.vmin - 0.5, a.umax + 0.5, a.vmax + 0.5};
    l.range_m = range[i];
    if (l.range_m > cfg.max_range_m) continue;
    const auto g = camera.project_world(Eigen::Vector3d(cone.x_m, cone.y_m, 0.0), car);
    if (g) l.ground_px = *g;
    Box p;
    if (projected_box(cone, camera, car, p)) {
      l.truncated = p.left < -0.5 || p.top < -0.5 || p.right > w - 0.5 || p.bottom > h - 0.5;
      l.projected = {std::max(p.left, -0.5), std::max(p.top, -0.5), std::min(p.right, w - 0.5),
                     std::min(p.bottom, h - 0.5)};
    } else {
      l.truncated = true;  // part of it behind the camera
      l.projected = l.visible;
    }
    out.push_back(l);
  }
  for (ConeLabel& l : out) {
    // Any pixel of a nearer cone in the projected box, grown to whole pixels.
    const int u0 = std::max(0, static_cast<int>(std::floor(l.projected.left)));
    const int u1 = std::min(ids.width - 1, static_cast<int>(std::ceil(l.projected.right)));
    const int v0 = std::max(0, static_cast<int>(std::floor(l.projected.top)));
    const int v1 = std::min(ids.height - 1, static_cast<int>(std::ceil(l.projected.bottom)));
    for (int v = v0; v <= v1 && !l.hidden_by_cone; ++v) {
      const std::uint32_t* row = ids.id.data() + static_cast<std::size_t>(v) * ids.width;
      for (int u = u0; u <= u1; ++u) {
        const std::uint32_t id = row[u];
        if (id == 0 || id > acc.size() || id - 1 == l.cone) continue;
        if (range[id - 1] < l.range_m) {
          l.hidden_by_cone = true;
          break;
        }
      }
    }
    const bool whole = cfg.boxes == LabelBoxRule::Amodal ||
                       (cfg.boxes == LabelBoxRule::Whole && !l.hidden_by_cone);
    l.box = whole ? l.projected : l.visible;
    l.contact_px = {0.5 * (l.box.left + l.box.right), l.box.bottom};
  }
  return out;
}

const std::vector<std::string>& class_names() {
  static const std::vector<std::string> names{"blue", "yellow", "red", "orange", "big_orange"};
  return names;
}

YoloBox to_yolo(const ConeLabel& l, int width, int height) {
  YoloBox y;
  y.cls = l.cls;
  y.cx = (0.5 * (l.box.left + l.box.right) + 0.5) / width;
  y.cy = (0.5 * (l.box.top + l.box.bottom) + 0.5) / height;
  y.w = l.box.width() / width;
  y.h = l.box.height() / height;
  return y;
}

void write_yolo(const std::string& path, const std::vector<ConeLabel>& labels, int width,
                int height) {
  std::FILE* f = std::fopen(path.c_str(), "w");
  if (!f) throw std::runtime_error("cannot write labels " + path);
  for (const ConeLabel& l : labels) {
    const YoloBox y = to_yolo(l, width, height);
    std::fprintf(f, "%d %.6f %.6f %.6f %.6f\n", y.cls, y.cx, y.cy, y.w, y.h);
  }
  if (std::fclose(f) != 0) throw std::runtime_error("cannot write labels " + path);
}

std::vector<YoloBox> read_yolo(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error("cannot read labels " + path);
  std::vector<YoloBox> out;
  std::string line;
  int lineno = 0;
  const int classes = static_cast<int>(class_names().size());
  while (std::getline(in, line)) {
    ++lineno;
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    std::istringstream ss(line);
    YoloBox y;
    std::string extra;
    if (!(ss >> y.cls >> y.cx >> y.cy >> y.w >> y.h) || (ss >> extra))
      throw std::runtime_error(path + ":" + std::to_string(lineno) +
                               ": expected 'class cx cy w h'");
    if (y.cls < 0 || y.cls >= classes)
      throw std::runtime_error(path + ":" + std::to_string(lineno) + ": class out of range");
    for (double v : {y.cx, y.cy, y.w, y.h})
      if (!(v >= 0.0 && v <= 1.0))
        throw std::runtime_error(path + ":" + std::to_string(lineno) +
                                 ": coordinates must be in [0, 1]");
    out.push_back(y);
  }
  return out;
}

void write_class_list(const std::string& path) {
  std::ofstream out(path);
  for (const std::string& n : class_names()) out << n << "\n";
  if (!out) throw std::runtime_error("cannot write " + path);
}

}  // namespace shark::render
