#include "tracks/geometry.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <stdexcept>

namespace shark::tracks::geom {

Vec2 closest_on_segment(const Vec2& a, const Vec2& b, const Vec2& p, double* t) {
  const Vec2 ab = b - a;
  const double len2 = ab.squaredNorm();
  double u = 0.0;
  if (len2 > 0.0) u = std::clamp((p - a).dot(ab) / len2, 0.0, 1.0);
  if (t) *t = u;
  return a + u * ab;
}

double distance_to_polyline(const std::vector<Vec2>& line, bool closed, const Vec2& p) {
  if (line.empty()) return std::numeric_limits<double>::infinity();
  if (line.size() == 1) return (line[0] - p).norm();
  double best = std::numeric_limits<double>::infinity();
  const std::size_t n = line.size();
  const std::size_t segs = closed ? n : n - 1;
  for (std::size_t i = 0; i < segs; ++i) {
    const Vec2 q = closest_on_segment(line[i], line[(i + 1) % n], p);
    best = std::min(best, (q - p).squaredNorm());
  }
  return std::sqrt(best);
}

Vec2 closest_on_polyline(const std::vector<Vec2>& line, bool closed, const Vec2& p) {
  if (line.size() < 2) return line.empty() ? p : line[0];
  double best = std::numeric_limits<double>::infinity();
  Vec2 out = line[0];
  const std::size_t n = line.size();
  const std::size_t segs = closed ? n : n - 1;
  for (std::size_t i = 0; i < segs; ++i) {
    const Vec2 q = closest_on_segment(line[i], line[(i + 1) % n], p);
    const double d2 = (q - p).squaredNorm();
    if (d2 < best) {
      best = d2;
      out = q;
    }
  }
  return out;
}

bool segments_intersect(const Vec2& a, const Vec2& b, const Vec2& c, const Vec2& d, Vec2* where) {
  const Vec2 r = b - a;
  const Vec2 s = d - c;
  const double denom = cross(r, s);
  if (std::abs(denom) < 1e-15) return false;  // parallel: treated as not crossing
  const double t = cross(c - a, s) / denom;
  const double u = cross(c - a, r) / denom;
  if (t < 0.0 || t > 1.0 || u < 0.0 || u > 1.0) return false;
  if (where) *where = a + t * r;
  return true;
}

double polyline_length(const std::vector<Vec2>& line, bool closed) {
  double len = 0.0;
  for (std::size_t i = 1; i < line.size(); ++i) len += (line[i] - line[i - 1]).norm();
  if (closed && line.size() > 1) len += (line.front() - line.back()).norm();
  return len;
}

std::vector<Vec2> sample_polyline(const std::vector<Vec2>& line, bool closed, double spacing) {
  if (line.size() < 2 || !(spacing > 0.0)) return line;
  std::vector<Vec2> pts = line;
  if (closed) pts.push_back(line.front());
  std::vector<double> cum(pts.size(), 0.0);
  for (std::size_t i = 1; i < pts.size(); ++i) cum[i] = cum[i - 1] + (pts[i] - pts[i - 1]).norm();
  const double total = cum.back();
  const auto n = static_cast<std::size_t>(std::max(1.0, std::ceil(total / spacing - 1e-9)));
  const double ds = total / static_cast<double>(n);
  std::vector<Vec2> out;
  const std::size_t count = closed ? n : n + 1;
  out.reserve(count);
  std::size_t seg = 0;
  for (std::size_t k = 0; k < count; ++k) {
    const double s = std::min(total, ds * static_cast<double>(k));
    while (seg + 2 < cum.size() && cum[seg + 1] < s) ++seg;
    const double len = cum[seg + 1] - cum[seg];
    const double u = len > 0.0 ? (s - cum[seg]) / len : 0.0;
    out.push_back(pts[seg] + u * (pts[seg + 1] - pts[seg]));
  }
  return out;
}

std::vector<Vec2> offset_curve(const std::vector<CenterlinePoint>& cl, bool /*closed*/, int side) {
  std::vector<Vec2> out;
  out.reserve(cl.size());
  for (const auto& p : cl) {
    const Vec2 n(-std::sin(p.heading_rad), std::cos(p.heading_rad));
    const double w = side > 0 ? p.width_left_m : -p.width_right_m;
    out.emplace_back(p.x_m + w * n.x(), p.y_m + w * n.y());
  }
  return out;
}

Gate gate_at(const std::vector<CenterlinePoint>& cl, double s_m, double margin_m) {
  Gate g;
  if (cl.empty()) return g;
  std::size_t best = 0;
  for (std::size_t i = 0; i < cl.size(); ++i)
    if (std::abs(cl[i].s_m - s_m) < std::abs(cl[best].s_m - s_m)) best = i;
  const auto& p = cl[best];
  const Vec2 c(p.x_m, p.y_m);
  const Vec2 n(-std::sin(p.heading_rad), std::cos(p.heading_rad));
  g.a = c + (p.width_left_m + margin_m) * n;
  g.b = c - (p.width_right_m + margin_m) * n;
  return g;
}

Track track_from_loop(const std::string& name, const std::vector<CenterlinePoint>& centerline,
                      double cone_spacing_m, ColorScheme scheme, double start_back_m) {
  if (centerline.size() < 3) throw std::invalid_argument("track_from_loop: centerline too short");
  Track t;
  t.name = name;
  t.kind = TrackKind::Loop;
  t.scheme = scheme;
  t.centerline = centerline;
  t.centerline_closed = true;
  // Big orange cones stand 0.3 m either side of the line (as FSG lays them);
  // the boundary cone that would stand on the line is replaced by them.
  constexpr double kBigOffset = 0.3;
  std::vector<Cone> bigs;
  for (int side : {+1, -1}) {
    const std::vector<Vec2> boundary = offset_curve(centerline, true, side);
    const std::vector<Vec2> cones = sample_polyline(boundary, true, cone_spacing_m);
    const ConeRole role = side > 0 ? ConeRole::Left : ConeRole::Right;
    for (std::size_t i = 1; i < cones.size(); ++i)
      t.cones.push_back({cones[i].x(), cones[i].y(), role});
    // Along the boundary at +-0.3 m of its first point (the line at s = 0).
    const Vec2 fwd = (boundary[1] - boundary[0]).normalized();
    const Vec2 back = (boundary.back() - boundary[0]).normalized();
    const Vec2 p0 = boundary[0];
    bigs.push_back(
        {p0.x() + kBigOffset * back.x(), p0.y() + kBigOffset * back.y(), ConeRole::BigOrange});
    bigs.push_back(
        {p0.x() + kBigOffset * fwd.x(), p0.y() + kBigOffset * fwd.y(), ConeRole::BigOrange});
  }
  t.cones.insert(t.cones.end(), bigs.begin(), bigs.end());
  const double len = t.length_m();
  // Start pose start_back_m behind the line, on the centerline.
  const double s_start = len - start_back_m;
  const std::size_t n = centerline.size();
  const double ds = len / static_cast<double>(n);
  const auto i0 = static_cast<std::size_t>(std::floor(s_start / ds)) % n;
  const std::size_t i1 = (i0 + 1) % n;
  const double u = (s_start - static_cast<double>(i0) * ds) / ds;
  const auto& a = centerline[i0];
  const auto& b = centerline[i1];
  t.start.x_m = a.x_m + u * (b.x_m - a.x_m);
  t.start.y_m = a.y_m + u * (b.y_m - a.y_m);
  t.start.yaw_rad = std::atan2(b.y_m - a.y_m, b.x_m - a.x_m);
  t.start_finish = gate_at(centerline, 0.0, 1.0);
  return t;
}

std::vector<CenterlinePoint> skidpad_route(const Vec2& X, const Vec2& d, double r, double entry_m,
                                           double exit_m, double half_width, double spacing_m) {
  const Vec2 n(-d.y(), d.x());
  std::vector<Vec2> local;
  // Dense analytic points (spacing/10) so the even resampling stays on the arcs.
  const double h = spacing_m / 10.0;
  for (double x = -entry_m; x < 0.0; x += h) local.emplace_back(x, 0.0);
  const double circle = 2.0 * std::numbers::pi * r;
  const auto steps = static_cast<int>(std::ceil(2.0 * circle / h));
  const double dt = 2.0 * circle / steps;
  for (int k = 0; k < steps; ++k) {
    const double phi = std::numbers::pi / 2.0 - k * dt / r;
    local.emplace_back(r * std::cos(phi), -r + r * std::sin(phi));
  }
  for (int k = 0; k < steps; ++k) {
    const double phi = -std::numbers::pi / 2.0 + k * dt / r;
    local.emplace_back(r * std::cos(phi), r + r * std::sin(phi));
  }
  for (double x = 0.0; x < exit_m + 1e-9; x += h) local.emplace_back(x, 0.0);
  local.back() = Vec2(exit_m, 0.0);
  std::vector<CenterlinePoint> raw;
  raw.reserve(local.size());
  for (const auto& p : local) {
    CenterlinePoint c;
    const Vec2 w = X + p.x() * d + p.y() * n;
    c.x_m = w.x();
    c.y_m = w.y();
    c.width_left_m = half_width;
    c.width_right_m = half_width;
    raw.push_back(c);
  }
  return resample_centerline(raw, false, spacing_m);
}

}  // namespace shark::tracks::geom
