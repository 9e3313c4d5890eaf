#include "tracks/formats.h"

#include <yaml-cpp/yaml.h>

#include <Eigen/Dense>

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <fstream>
#include <numbers>
#include <sstream>
#include <stdexcept>

#include "tracks/geometry.h"

namespace shark::tracks {

namespace {

using geom::Vec2;

// Shortest text that reads back to the same double, so files round-trip
// exactly and the same track gives the same bytes.
std::string num(double v) {
  if (v == 0.0) return "0";  // also folds -0
  char buf[64];
  const auto res = std::to_chars(buf, buf + sizeof buf, v);
  std::string s(buf, res.ptr);
  if (s.find_first_of(".en") == std::string::npos) s += ".0";
  return s;
}

std::string lower(std::string s) {
  for (auto& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

std::string read_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error("cannot open track file '" + path + "'");
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// ---- strict YAML access ---------------------------------------------------

[[noreturn]] void fail(const std::string& file, const YAML::Mark& m, const std::string& what) {
  std::ostringstream o;
  o << file;
  if (!m.is_null()) o << ':' << (m.line + 1) << ':' << (m.column + 1);
  o << ": " << what;
  throw std::runtime_error(o.str());
}

double as_double(const std::string& file, const YAML::Node& n, const std::string& key) {
  if (!n.IsScalar()) fail(file, n.Mark(), "'" + key + "' must be a number");
  try {
    return n.as<double>();
  } catch (const YAML::Exception&) {
    fail(file, n.Mark(), "'" + key + "' must be a number, got '" + n.Scalar() + "'");
  }
}

bool as_bool(const std::string& file, const YAML::Node& n, const std::string& key) {
  if (!n.IsScalar()) fail(file, n.Mark(), "'" + key + "' must be true or false");
  try {
    return n.as<bool>();
  } catch (const YAML::Exception&) {
    fail(file, n.Mark(), "'" + key + "' must be true or false, got '" + n.Scalar() + "'");
  }
}

std::string as_string(const std::string& file, const YAML::Node& n, const std::string& key) {
  if (!n.IsScalar()) fail(file, n.Mark(), "'" + key + "' must be a string");
  return n.Scalar();
}

void only_keys(const std::string& file, const YAML::Node& map, const std::string& what,
               std::initializer_list<const char*> allowed) {
  if (!map.IsMap()) fail(file, map.Mark(), "'" + what + "' must be a mapping");
  for (const auto& kv : map) {
    const std::string k = kv.first.Scalar();
    bool ok = false;
    for (const char* a : allowed) ok = ok || k == a;
    if (!ok) {
      std::string list;
      for (const char* a : allowed) list += (list.empty() ? "" : ", ") + std::string(a);
      fail(file, kv.first.Mark(),
           "unknown key '" + k + "' in " + what + " (allowed: " + list + ")");
    }
  }
}

Vec2 as_point(const std::string& file, const YAML::Node& n, const std::string& key) {
  if (!n.IsSequence() || n.size() < 2) fail(file, n.Mark(), "'" + key + "' must be a list [x, y]");
  return Vec2(as_double(file, n[0], key + "[0]"), as_double(file, n[1], key + "[1]"));
}

Gate as_gate(const std::string& file, const YAML::Node& n, const std::string& key) {
  if (!n.IsSequence() || n.size() != 2)
    fail(file, n.Mark(), "'" + key + "' must be a list of two points [[ax, ay], [bx, by]]");
  Gate g;
  g.a = as_point(file, n[0], key);
  g.b = as_point(file, n[1], key);
  return g;
}

ConeRole role_from(const std::string& file, const YAML::Node& n) {
  const std::string s = as_string(file, n, "role");
  if (s == "left") return ConeRole::Left;
  if (s == "right") return ConeRole::Right;
  if (s == "small_orange") return ConeRole::SmallOrange;
  if (s == "big_orange") return ConeRole::BigOrange;
  fail(file, n.Mark(), "'role' must be left, right, small_orange or big_orange, got '" + s + "'");
}

bool has_gate(const Gate& g) { return (g.a - g.b).norm() > 1e-12; }

void finish_import(Track& t, const std::string& origin) {
  if (!t.centerline.empty()) return;
  try {
    derive_centerline(t);
  } catch (const std::exception& e) {
    throw std::runtime_error(origin + ": " + e.what());
  }
  // Cone colours define the driving direction (left boundary on the left);
  // a start pose facing the other way (EUFS peanut) is turned round.
  {
    const auto pr = project(t.centerline, t.centerline_closed, Vec2(t.start.x_m, t.start.y_m));
    if (std::cos(t.start.yaw_rad - pr.heading_rad) < 0.0 && t.kind != TrackKind::Skidpad)
      t.start.yaw_rad = std::remainder(t.start.yaw_rad + std::numbers::pi, 2.0 * std::numbers::pi);
  }
  if (!has_gate(t.start_finish)) {
    // Loop: at s = 0 (derive put it at the big cones or the car); open: the
    // furthest big orange cones (the finish), else 75 m (acceleration).
    double s = 0.0;
    if (t.kind == TrackKind::Acceleration) {
      s = std::min(t.length_m(),
                   project(t.centerline, false, Vec2(t.start.x_m, t.start.y_m)).s_m + 75.0);
      double far = -1.0;
      for (const auto& c : t.cones)
        if (c.role == ConeRole::BigOrange)
          far = std::max(far, project(t.centerline, false, Vec2(c.x_m, c.y_m)).s_m);
      if (far > 10.0) s = far;
    }
    t.start_finish = geom::gate_at(t.centerline, s, 1.0);
  }
}

// Open tracks from foreign files: skidpad / acceleration by name, else by shape.
TrackKind infer_open_kind(const Track& t, const std::string& origin) {
  const std::string n = lower(origin);
  if (n.find("skid") != std::string::npos) return TrackKind::Skidpad;
  if (n.find("accel") != std::string::npos) return TrackKind::Acceleration;
  // Boundary cones spread far to both sides of the start heading: skidpad.
  const Vec2 p0(t.start.x_m, t.start.y_m);
  const Vec2 d(std::cos(t.start.yaw_rad), std::sin(t.start.yaw_rad));
  double lo = 0.0, hi = 0.0;
  for (const auto& c : t.cones) {
    if (c.role != ConeRole::Left && c.role != ConeRole::Right) continue;
    const double lat = geom::cross(d, Vec2(c.x_m, c.y_m) - p0);
    lo = std::min(lo, lat);
    hi = std::max(hi, lat);
  }
  return (hi > 12.0 && lo < -12.0) ? TrackKind::Skidpad : TrackKind::Acceleration;
}

// A loop when the cones do not lie along one line (acceleration) and the name
// does not say otherwise.
TrackKind infer_kind_from_cones(const Track& t, const std::string& origin) {
  const std::string n = lower(origin);
  if (n.find("skid") != std::string::npos) return TrackKind::Skidpad;
  if (n.find("accel") != std::string::npos) return TrackKind::Acceleration;
  std::vector<Vec2> pts;
  for (const auto& c : t.cones)
    if (c.role == ConeRole::Left || c.role == ConeRole::Right) pts.emplace_back(c.x_m, c.y_m);
  if (pts.size() < 3) return TrackKind::Acceleration;
  Vec2 mean(0, 0);
  for (const auto& p : pts) mean += p;
  mean /= static_cast<double>(pts.size());
  Eigen::Matrix2d C = Eigen::Matrix2d::Zero();
  for (const auto& p : pts) C += (p - mean) * (p - mean).transpose();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> es(C);
  const double minor = std::sqrt(std::max(0.0, es.eigenvalues()(0)));
  const double major = std::sqrt(std::max(1e-12, es.eigenvalues()(1)));
  if (minor / major < 0.1) return TrackKind::Acceleration;
  return TrackKind::Loop;
}

}  // namespace

// ---- format detection and files ------------------------------------------------

TrackFormat detect_format(const std::string& path) {
  const std::string p = lower(path);
  auto ends = [&](const char* e) {
    const std::string s(e);
    return p.size() >= s.size() && p.compare(p.size() - s.size(), s.size(), s) == 0;
  };
  if (ends(".csv")) return TrackFormat::EufsCsv;
  if (ends(".yaml") || ends(".yml")) {
    try {
      const YAML::Node root = YAML::LoadFile(path);
      if (root.IsMap() && root["track"]) return TrackFormat::PacSim;
    } catch (const YAML::Exception&) {
      // unreadable: the Shark parser reports the error with its position
    }
    return TrackFormat::Shark;
  }
  throw std::runtime_error("track file '" + path +
                           "': unknown extension (expected .yaml, .yml or .csv)");
}

Track load_track(const std::string& path) {
  const TrackFormat f = detect_format(path);
  const std::string text = read_file(path);
  switch (f) {
    case TrackFormat::EufsCsv:
      return parse_eufs_csv(text, path);
    case TrackFormat::PacSim:
      return parse_pacsim_yaml(text, path);
    case TrackFormat::Shark:
      break;
  }
  return parse_shark_yaml(text, path);
}

void save_track(const Track& track, const std::string& path, TrackFormat format) {
  std::string text;
  switch (format) {
    case TrackFormat::Shark:
      text = write_shark_yaml(track);
      break;
    case TrackFormat::EufsCsv:
      text = write_eufs_csv(track);
      break;
    case TrackFormat::PacSim:
      text = write_pacsim_yaml(track);
      break;
  }
  std::ofstream out(path, std::ios::binary);
  if (!out) throw std::runtime_error("cannot write track file '" + path + "'");
  out << text;
  if (!out) throw std::runtime_error("error writing track file '" + path + "'");
}

// ---- shark YAML -------------------------------------------------------------------

std::string write_shark_yaml(const Track& t) {
  std::ostringstream o;
  o << "# shark track file (see tracks/formats.cpp for the schema)\n";
  o << "format: shark-track-1\n";
  o << "name: \"" << t.name << "\"\n";
  o << "kind: " << to_string(t.kind) << "\n";
  o << "scheme: " << to_string(t.scheme) << "\n";
  o << "origin: {lat_deg: " << num(t.origin.lat_deg) << ", lon_deg: " << num(t.origin.lon_deg)
    << ", alt_m: " << num(t.origin.alt_m) << "}\n";
  o << "start: {x_m: " << num(t.start.x_m) << ", y_m: " << num(t.start.y_m)
    << ", yaw_rad: " << num(t.start.yaw_rad) << "}\n";
  auto gate = [&](const Gate& g) {
    return "[[" + num(g.a.x()) + ", " + num(g.a.y()) + "], [" + num(g.b.x()) + ", " + num(g.b.y()) +
           "]]";
  };
  o << "start_finish: " << gate(t.start_finish) << "\n";
  o << "sectors: [";
  for (std::size_t i = 0; i < t.sectors.size(); ++i) o << (i ? ", " : "") << gate(t.sectors[i]);
  o << "]\n";
  o << "stop_zone_m: " << num(t.stop_zone_m) << "\n";
  o << "cones:\n";
  for (const auto& c : t.cones)
    o << "  - {x: " << num(c.x_m) << ", y: " << num(c.y_m) << ", role: " << to_string(c.role)
      << "}\n";
  if (!t.centerline.empty()) {
    o << "centerline:\n";
    o << "  closed: " << (t.centerline_closed ? "true" : "false") << "\n";
    o << "  # s_m, x_m, y_m, heading_rad, curvature_1pm, width_left_m, width_right_m\n";
    o << "  points:\n";
    for (const auto& p : t.centerline)
      o << "    - [" << num(p.s_m) << ", " << num(p.x_m) << ", " << num(p.y_m) << ", "
        << num(p.heading_rad) << ", " << num(p.curvature_1pm) << ", " << num(p.width_left_m) << ", "
        << num(p.width_right_m) << "]\n";
  }
  return o.str();
}

Track parse_shark_yaml(const std::string& text, const std::string& file) {
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::ParserException& e) {
    fail(file, e.mark, "YAML syntax error: " + e.msg);
  }
  if (!root.IsMap()) fail(file, root.Mark(), "a shark track file must be a mapping");
  only_keys(file, root, "track file",
            {"format", "name", "kind", "scheme", "origin", "start", "start_finish", "sectors",
             "stop_zone_m", "cones", "centerline"});
  Track t;
  if (root["format"]) {
    const std::string f = as_string(file, root["format"], "format");
    if (f != "shark-track-1")
      fail(file, root["format"].Mark(), "unsupported format '" + f + "' (expected shark-track-1)");
  }
  if (!root["name"]) fail(file, root.Mark(), "missing key 'name'");
  t.name = as_string(file, root["name"], "name");
  if (!root["kind"]) fail(file, root.Mark(), "missing key 'kind'");
  {
    const std::string k = as_string(file, root["kind"], "kind");
    if (k == "loop")
      t.kind = TrackKind::Loop;
    else if (k == "acceleration")
      t.kind = TrackKind::Acceleration;
    else if (k == "skidpad")
      t.kind = TrackKind::Skidpad;
    else
      fail(file, root["kind"].Mark(),
           "'kind' must be loop, acceleration or skidpad, got '" + k + "'");
  }
  t.centerline_closed = t.kind == TrackKind::Loop;
  if (root["scheme"]) {
    const std::string s = as_string(file, root["scheme"], "scheme");
    if (s == "fsac")
      t.scheme = ColorScheme::FSAC;
    else if (s == "fsg")
      t.scheme = ColorScheme::FSG;
    else
      fail(file, root["scheme"].Mark(), "'scheme' must be fsac or fsg, got '" + s + "'");
  }
  if (const auto o = root["origin"]) {
    only_keys(file, o, "origin", {"lat_deg", "lon_deg", "alt_m"});
    if (o["lat_deg"]) t.origin.lat_deg = as_double(file, o["lat_deg"], "origin.lat_deg");
    if (o["lon_deg"]) t.origin.lon_deg = as_double(file, o["lon_deg"], "origin.lon_deg");
    if (o["alt_m"]) t.origin.alt_m = as_double(file, o["alt_m"], "origin.alt_m");
    if (std::abs(t.origin.lat_deg) > 90.0)
      fail(file, o["lat_deg"].Mark(), "'origin.lat_deg' out of range [-90, 90]");
    if (std::abs(t.origin.lon_deg) > 180.0)
      fail(file, o["lon_deg"].Mark(), "'origin.lon_deg' out of range [-180, 180]");
  }
  if (const auto s = root["start"]) {
    only_keys(file, s, "start", {"x_m", "y_m", "yaw_rad"});
    if (s["x_m"]) t.start.x_m = as_double(file, s["x_m"], "start.x_m");
    if (s["y_m"]) t.start.y_m = as_double(file, s["y_m"], "start.y_m");
    if (s["yaw_rad"]) t.start.yaw_rad = as_double(file, s["yaw_rad"], "start.yaw_rad");
  }
  if (root["start_finish"]) t.start_finish = as_gate(file, root["start_finish"], "start_finish");
  if (const auto s = root["sectors"]) {
    if (!s.IsSequence()) fail(file, s.Mark(), "'sectors' must be a list of gates");
    for (const auto& g : s) t.sectors.push_back(as_gate(file, g, "sectors[]"));
  }
  if (root["stop_zone_m"]) {
    t.stop_zone_m = as_double(file, root["stop_zone_m"], "stop_zone_m");
    if (t.stop_zone_m < 0.0) fail(file, root["stop_zone_m"].Mark(), "'stop_zone_m' must be >= 0");
  }
  const auto cones = root["cones"];
  if (!cones) fail(file, root.Mark(), "missing key 'cones'");
  if (!cones.IsSequence()) fail(file, cones.Mark(), "'cones' must be a list of {x, y, role}");
  for (const auto& c : cones) {
    only_keys(file, c, "cone", {"x", "y", "role"});
    for (const char* k : {"x", "y", "role"})
      if (!c[k]) fail(file, c.Mark(), std::string("cone is missing key '") + k + "'");
    t.cones.push_back(
        {as_double(file, c["x"], "x"), as_double(file, c["y"], "y"), role_from(file, c["role"])});
  }
  if (const auto cl = root["centerline"]) {
    only_keys(file, cl, "centerline", {"closed", "points"});
    if (cl["closed"]) t.centerline_closed = as_bool(file, cl["closed"], "centerline.closed");
    const auto pts = cl["points"];
    if (!pts || !pts.IsSequence())
      fail(file, cl.Mark(),
           "'centerline.points' must be a list of [s, x, y, heading, curvature, width_left, "
           "width_right]");
    for (const auto& p : pts) {
      if (!p.IsSequence() || p.size() != 7)
        fail(file, p.Mark(),
             "centerline point must have 7 numbers [s, x, y, heading, curvature, width_left, "
             "width_right]");
      CenterlinePoint q;
      q.s_m = as_double(file, p[0], "centerline.points[].s");
      q.x_m = as_double(file, p[1], "centerline.points[].x");
      q.y_m = as_double(file, p[2], "centerline.points[].y");
      q.heading_rad = as_double(file, p[3], "centerline.points[].heading");
      q.curvature_1pm = as_double(file, p[4], "centerline.points[].curvature");
      q.width_left_m = as_double(file, p[5], "centerline.points[].width_left");
      q.width_right_m = as_double(file, p[6], "centerline.points[].width_right");
      if (!t.centerline.empty() && q.s_m < t.centerline.back().s_m)
        fail(file, p.Mark(), "centerline s must not decrease");
      t.centerline.push_back(q);
    }
    if (t.centerline.size() < 2) fail(file, cl.Mark(), "centerline needs at least 2 points");
  }
  finish_import(t, file);
  return t;
}

// ---- EUFS CSV --------------------------------------------------------------------

std::string write_eufs_csv(const Track& t) {
  std::ostringstream o;
  o << "tag,x,y,direction,x_variance,y_variance,xy_covariance\n";
  for (const auto& c : t.cones) {
    const char* tag = "blue";
    switch (c.role) {
      case ConeRole::Left:
        tag = "blue";
        break;
      case ConeRole::Right:
        tag = "yellow";
        break;
      case ConeRole::SmallOrange:
        tag = "orange";
        break;
      case ConeRole::BigOrange:
        tag = "big_orange";
        break;
    }
    o << tag << "," << num(c.x_m) << "," << num(c.y_m) << ",0.0,0.01,0.01,0.0\n";
  }
  o << "car_start," << num(t.start.x_m) << "," << num(t.start.y_m) << "," << num(t.start.yaw_rad)
    << ",0.0,0.0,0.0\n";
  return o.str();
}

Track parse_eufs_csv(const std::string& text, const std::string& file) {
  Track t;
  {
    std::string base = file.substr(file.find_last_of('/') + 1);
    t.name = base.substr(0, base.find_last_of('.'));
  }
  t.scheme = ColorScheme::FSG;  // EUFS tags are FSG colours
  std::istringstream in(text);
  std::string line;
  int lineno = 0;
  auto err = [&](const std::string& what) {
    throw std::runtime_error(file + ":" + std::to_string(lineno) + ": " + what);
  };
  while (std::getline(in, line)) {
    ++lineno;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.find_first_not_of(" \t") == std::string::npos) continue;
    std::vector<std::string> f;
    std::stringstream ls(line);
    std::string cell;
    while (std::getline(ls, cell, ',')) f.push_back(cell);
    if (f.empty()) continue;
    if (lineno == 1 && f[0] == "tag") continue;  // header
    if (f.size() < 3) err("expected at least tag,x,y");
    auto number = [&](std::size_t i, const char* what) {
      double v = 0.0;
      const std::string& s = f[i];
      const auto b = s.find_first_not_of(" \t");
      const auto e = s.find_last_not_of(" \t");
      if (b == std::string::npos) err(std::string("empty ") + what);
      const auto res = std::from_chars(s.data() + b, s.data() + e + 1, v);
      if (res.ec != std::errc() || res.ptr != s.data() + e + 1)
        err(std::string("bad ") + what + " '" + s + "'");
      return v;
    };
    const std::string tag = f[0];
    const double x = number(1, "x"), y = number(2, "y");
    if (tag == "blue")
      t.cones.push_back({x, y, ConeRole::Left});
    else if (tag == "yellow")
      t.cones.push_back({x, y, ConeRole::Right});
    else if (tag == "orange")
      t.cones.push_back({x, y, ConeRole::SmallOrange});
    else if (tag == "big_orange")
      t.cones.push_back({x, y, ConeRole::BigOrange});
    else if (tag == "car_start")
      t.start = {x, y, f.size() > 3 ? number(3, "direction") : 0.0};
    else if (tag == "midpoint")
      continue;  // EUFS's own reference points; we derive ours
    else
      err("unknown tag '" + tag +
          "' (expected blue, yellow, orange, big_orange, car_start, midpoint)");
  }
  t.kind = infer_kind_from_cones(t, file);
  t.centerline_closed = t.kind == TrackKind::Loop;
  if (t.kind == TrackKind::Acceleration) t.stop_zone_m = 0.0;
  finish_import(t, file);
  return t;
}

// ---- PacSim YAML ------------------------------------------------------------------

std::string write_pacsim_yaml(const Track& t) {
  std::ostringstream o;
  o << "track:\n";
  o << "  version: 1.0\n";
  o << "  lanesFirstWithLastConnected: " << (t.kind == TrackKind::Loop ? "true" : "false") << "\n";
  o << "  start:\n    position: [" << num(t.start.x_m) << ", " << num(t.start.y_m)
    << ", 0.0]\n    orientation: [0.0, 0.0, " << num(t.start.yaw_rad) << "]\n";
  o << "  earthToTrack:\n    position: [0.0, 0.0, 0.0]\n    orientation: [0.0, 0.0, 0.0]\n";
  auto list = [&](const char* key, auto pred) {
    std::ostringstream l;
    bool any = false;
    for (const auto& c : t.cones) {
      if (!pred(c)) continue;
      const char* cls = c.role == ConeRole::Left        ? "blue"
                        : c.role == ConeRole::Right     ? "yellow"
                        : c.role == ConeRole::BigOrange ? "big-orange"
                                                        : "small-orange";
      l << "  - position: [" << num(c.x_m) << ", " << num(c.y_m) << ", 0.0]\n    class: " << cls
        << "\n";
      any = true;
    }
    o << "  " << key << ":";
    if (any)
      o << "\n" << l.str();
    else
      o << " []\n";
  };
  list("left", [](const Cone& c) { return c.role == ConeRole::Left; });
  list("right", [](const Cone& c) { return c.role == ConeRole::Right; });
  std::vector<Gate> gates;
  if (t.kind == TrackKind::Acceleration) {
    gates = t.sectors;
    gates.push_back(t.start_finish);
  } else {
    gates.push_back(t.start_finish);
    gates.insert(gates.end(), t.sectors.begin(), t.sectors.end());
  }
  o << "  time_keeping:\n";
  for (const auto& g : gates)
    for (const Vec2& p : {g.a, g.b})
      o << "  - position: [" << num(p.x()) << ", " << num(p.y())
        << ", 0.0]\n    class: timekeeping\n";
  list("unknown", [](const Cone& c) {
    return c.role == ConeRole::SmallOrange || c.role == ConeRole::BigOrange;
  });
  return o.str();
}

Track parse_pacsim_yaml(const std::string& text, const std::string& file) {
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::ParserException& e) {
    fail(file, e.mark, "YAML syntax error: " + e.msg);
  }
  if (!root.IsMap() || !root["track"])
    fail(file, root.Mark(), "a PacSim track file needs a top-level 'track:'");
  const YAML::Node tr = root["track"];
  if (!tr.IsMap()) fail(file, tr.Mark(), "'track' must be a mapping");
  Track t;
  {
    std::string base = file.substr(file.find_last_of('/') + 1);
    t.name = base.substr(0, base.find_last_of('.'));
  }
  t.scheme = ColorScheme::FSG;  // PacSim's classes are FSG colours
  bool closed = true;
  if (tr["lanesFirstWithLastConnected"])
    closed = as_bool(file, tr["lanesFirstWithLastConnected"], "lanesFirstWithLastConnected");
  auto vec3 = [&](const YAML::Node& n, const std::string& key) {
    if (!n.IsSequence() || n.size() != 3) fail(file, n.Mark(), "'" + key + "' must be [x, y, z]");
    return Eigen::Vector3d(as_double(file, n[0], key), as_double(file, n[1], key),
                           as_double(file, n[2], key));
  };
  if (const auto s = tr["start"]) {
    if (!s.IsMap()) fail(file, s.Mark(), "'start' must be a mapping");
    if (s["position"]) {
      const auto p = vec3(s["position"], "start.position");
      t.start.x_m = p.x();
      t.start.y_m = p.y();
    }
    if (s["orientation"]) t.start.yaw_rad = vec3(s["orientation"], "start.orientation").z();
  }
  auto cones = [&](const char* key, ConeRole list_role, bool has_role) {
    const auto l = tr[key];
    if (!l) return;
    if (!l.IsSequence()) fail(file, l.Mark(), std::string("'") + key + "' must be a list of cones");
    for (const auto& c : l) {
      if (!c.IsMap() || !c["position"])
        fail(file, c.Mark(), std::string("cone in '") + key + "' needs 'position'");
      const auto p = vec3(c["position"], std::string(key) + "[].position");
      const std::string cls = c["class"] ? as_string(file, c["class"], "class") : "unknown";
      ConeRole role;
      if (cls == "blue")
        role = ConeRole::Left;
      else if (cls == "yellow")
        role = ConeRole::Right;
      else if (cls == "small-orange" || cls == "orange")
        role = ConeRole::SmallOrange;
      else if (cls == "big-orange")
        role = ConeRole::BigOrange;
      else if (cls == "invisible" || cls == "timekeeping")
        continue;  // not a physical cone
      else if (cls == "unknown" && has_role)
        role = list_role;
      else if (cls == "unknown")
        continue;
      else
        fail(file, c["class"].Mark(), "unknown cone class '" + cls + "'");
      t.cones.push_back({p.x(), p.y(), role});
    }
  };
  cones("left", ConeRole::Left, true);
  cones("right", ConeRole::Right, true);
  cones("unknown", ConeRole::Left, false);
  // Timekeeping: consecutive pairs are gates (invisible ones included: they
  // still mark a line).
  std::vector<Gate> gates;
  if (const auto tk = tr["time_keeping"]) {
    if (!tk.IsSequence()) fail(file, tk.Mark(), "'time_keeping' must be a list");
    std::vector<Vec2> pts;
    for (const auto& c : tk) {
      if (!c.IsMap() || !c["position"]) fail(file, c.Mark(), "time_keeping entry needs 'position'");
      const auto p = vec3(c["position"], "time_keeping[].position");
      pts.emplace_back(p.x(), p.y());
    }
    for (std::size_t i = 0; i + 1 < pts.size(); i += 2) {
      Gate g;
      g.a = pts[i];
      g.b = pts[i + 1];
      gates.push_back(g);
    }
  }
  t.kind = closed ? TrackKind::Loop : infer_open_kind(t, file);
  t.centerline_closed = closed;
  if (!gates.empty()) {
    if (t.kind == TrackKind::Acceleration) {
      t.start_finish = gates.back();
      t.sectors.assign(gates.begin(), gates.end() - 1);
    } else {
      t.start_finish = gates.front();
      t.sectors.assign(gates.begin() + 1, gates.end());
    }
  }
  finish_import(t, file);
  return t;
}

// ---- JSON for plots ---------------------------------------------------------------

std::string track_to_json(const Track& t) {
  std::ostringstream o;
  auto str = [](const std::string& s) {
    std::string r = "\"";
    for (char c : s) {
      if (c == '"' || c == '\\') r += '\\';
      if (static_cast<unsigned char>(c) >= 0x20) r += c;
    }
    return r + "\"";
  };
  auto pt = [](const Vec2& p) {
    std::string r;
    r += '[';
    r += num(p.x());
    r += ", ";
    r += num(p.y());
    r += ']';
    return r;
  };
  o << "{\"name\": " << str(t.name) << ", \"kind\": \"" << to_string(t.kind) << "\", \"scheme\": \""
    << to_string(t.scheme) << "\", \"length_m\": " << num(t.length_m())
    << ", \"closed\": " << (t.centerline_closed ? "true" : "false")
    << ", \"stop_zone_m\": " << num(t.stop_zone_m) << ",\n \"cones\": [";
  for (std::size_t i = 0; i < t.cones.size(); ++i) {
    const auto& c = t.cones[i];
    o << (i ? ",\n  " : "\n  ") << "{\"x\": " << num(c.x_m) << ", \"y\": " << num(c.y_m)
      << ", \"role\": \"" << to_string(c.role) << "\", \"color\": \""
      << to_string(cone_color(c.role, t.scheme)) << "\"}";
  }
  o << "],\n \"centerline\": {";
  auto col = [&](const char* key, auto get, bool last) {
    o << "\"" << key << "\": [";
    for (std::size_t i = 0; i < t.centerline.size(); ++i)
      o << (i ? ", " : "") << num(get(t.centerline[i]));
    o << "]" << (last ? "" : ",\n  ");
  };
  col(
      "s", [](const CenterlinePoint& p) { return p.s_m; }, false);
  col(
      "x", [](const CenterlinePoint& p) { return p.x_m; }, false);
  col(
      "y", [](const CenterlinePoint& p) { return p.y_m; }, false);
  col(
      "width_left", [](const CenterlinePoint& p) { return p.width_left_m; }, false);
  col(
      "width_right", [](const CenterlinePoint& p) { return p.width_right_m; }, true);
  o << "},\n \"start\": {\"x\": " << num(t.start.x_m) << ", \"y\": " << num(t.start.y_m)
    << ", \"yaw\": " << num(t.start.yaw_rad) << "},\n \"start_finish\": [" << pt(t.start_finish.a)
    << ", " << pt(t.start_finish.b) << "],\n \"sectors\": [";
  for (std::size_t i = 0; i < t.sectors.size(); ++i)
    o << (i ? ", " : "") << "[" << pt(t.sectors[i].a) << ", " << pt(t.sectors[i].b) << "]";
  o << "]}\n";
  return o.str();
}

}  // namespace shark::tracks
