#include "tracks/track.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <stdexcept>

#include "common/math.h"
#include "tracks/geometry.h"

namespace shark::tracks {

using geom::Vec2;

double Track::length_m() const {
  if (centerline.size() < 2) return 0.0;
  const auto& last = centerline.back();
  if (!centerline_closed) return last.s_m;
  return last.s_m + norm2d(centerline.front().x_m - last.x_m, centerline.front().y_m - last.y_m);
}

std::vector<Eigen::Vector2d> Track::boundary(ConeRole side) const {
  std::vector<Eigen::Vector2d> out;
  for (const auto& c : cones)
    if (c.role == side) out.emplace_back(c.x_m, c.y_m);
  return out;
}

ConeColor cone_color(ConeRole role, ColorScheme scheme) {
  switch (role) {
    case ConeRole::Left:
      return scheme == ColorScheme::FSAC ? ConeColor::Red : ConeColor::Blue;
    case ConeRole::Right:
      return scheme == ColorScheme::FSAC ? ConeColor::Blue : ConeColor::Yellow;
    case ConeRole::SmallOrange:
      return ConeColor::Orange;
    case ConeRole::BigOrange:
      return ConeColor::BigOrange;
  }
  return ConeColor::Orange;
}

const char* to_string(ConeRole role) {
  switch (role) {
    case ConeRole::Left:
      return "left";
    case ConeRole::Right:
      return "right";
    case ConeRole::SmallOrange:
      return "small_orange";
    case ConeRole::BigOrange:
      return "big_orange";
  }
  return "?";
}

const char* to_string(ColorScheme scheme) { return scheme == ColorScheme::FSAC ? "fsac" : "fsg"; }

const char* to_string(TrackKind kind) {
  switch (kind) {
    case TrackKind::Loop:
      return "loop";
    case TrackKind::Acceleration:
      return "acceleration";
    case TrackKind::Skidpad:
      return "skidpad";
  }
  return "?";
}

const char* to_string(ConeColor color) {
  switch (color) {
    case ConeColor::Blue:
      return "blue";
    case ConeColor::Yellow:
      return "yellow";
    case ConeColor::Red:
      return "red";
    case ConeColor::Orange:
      return "orange";
    case ConeColor::BigOrange:
      return "big_orange";
  }
  return "?";
}

namespace {

double wrap_angle(double a) {
  while (a > std::numbers::pi) a -= 2.0 * std::numbers::pi;
  while (a < -std::numbers::pi) a += 2.0 * std::numbers::pi;
  return a;
}

// Projection of p on segment i (from point i to i+1, wrapping when closed);
// returns the squared distance.
double project_segment(const std::vector<CenterlinePoint>& path, bool closed, std::size_t i,
                       const Vec2& p, PathProjection* out) {
  const std::size_t n = path.size();
  const auto& A = path[i];
  const auto& B = path[(i + 1) % n];
  const Vec2 a(A.x_m, A.y_m);
  const Vec2 b(B.x_m, B.y_m);
  double t = 0.0;
  const Vec2 q = geom::closest_on_segment(a, b, p, &t);
  const double d2 = (q - p).squaredNorm();
  if (out) {
    const double seg_len = (b - a).norm();
    const double s_b = (closed && i + 1 == n) ? A.s_m + seg_len : B.s_m;
    out->s_m = A.s_m + t * (s_b - A.s_m);
    const Vec2 dir = seg_len > 0.0 ? Vec2((b - a) / seg_len)
                                   : Vec2(std::cos(A.heading_rad), std::sin(A.heading_rad));
    const double side = geom::cross(dir, p - q);
    out->lateral_m = (side >= 0.0 ? 1.0 : -1.0) * std::sqrt(d2);
    out->heading_rad = wrap_angle(A.heading_rad + t * wrap_angle(B.heading_rad - A.heading_rad));
    out->width_left_m = A.width_left_m + t * (B.width_left_m - A.width_left_m);
    out->width_right_m = A.width_right_m + t * (B.width_right_m - A.width_right_m);
    out->segment = i;
  }
  return d2;
}

std::size_t segment_count(const std::vector<CenterlinePoint>& path, bool closed) {
  if (path.size() < 2) return 0;
  return closed ? path.size() : path.size() - 1;
}

}  // namespace

PathProjection project(const std::vector<CenterlinePoint>& path, bool closed, const Vec2& p) {
  PathProjection best;
  if (path.empty()) return best;
  if (path.size() == 1) {
    best.s_m = path[0].s_m;
    best.lateral_m = (p - Vec2(path[0].x_m, path[0].y_m)).norm();
    best.heading_rad = path[0].heading_rad;
    return best;
  }
  double best_d2 = std::numeric_limits<double>::infinity();
  const std::size_t segs = segment_count(path, closed);
  for (std::size_t i = 0; i < segs; ++i) {
    const double d2 = project_segment(path, closed, i, p, nullptr);
    if (d2 < best_d2) {
      best_d2 = d2;
      best.segment = i;
    }
  }
  project_segment(path, closed, best.segment, p, &best);
  return best;
}

PathProjection project_near(const std::vector<CenterlinePoint>& path, bool closed, const Vec2& p,
                            std::size_t hint, std::size_t window) {
  const std::size_t segs = segment_count(path, closed);
  if (segs == 0 || 2 * window + 1 >= segs) return project(path, closed, p);
  hint = std::min(hint, segs - 1);
  double best_d2 = std::numeric_limits<double>::infinity();
  std::size_t best_i = hint;
  long best_k = 0;
  const long w = static_cast<long>(window);
  for (long k = -w; k <= w; ++k) {
    long i = static_cast<long>(hint) + k;
    if (closed) {
      i = ((i % static_cast<long>(segs)) + static_cast<long>(segs)) % static_cast<long>(segs);
    } else if (i < 0 || i >= static_cast<long>(segs)) {
      continue;
    }
    const double d2 = project_segment(path, closed, static_cast<std::size_t>(i), p, nullptr);
    if (d2 < best_d2) {
      best_d2 = d2;
      best_i = static_cast<std::size_t>(i);
      best_k = k;
    }
  }
  PathProjection out;
  project_segment(path, closed, best_i, p, &out);
  // The car left the window (best at its edge) or is far from the path (more
  // than the track half width plus a margin): search everything.
  const bool at_edge = (best_k == -w || best_k == w);
  const double far = std::max(out.width_left_m, out.width_right_m) + 3.0;
  if (at_edge || std::abs(out.lateral_m) > far) return project(path, closed, p);
  return out;
}

std::vector<CenterlinePoint> resample_centerline(const std::vector<CenterlinePoint>& raw,
                                                 bool closed, double spacing_m) {
  if (!(spacing_m > 0.0)) throw std::invalid_argument("resample_centerline: spacing must be > 0");
  // Drop repeated points (zero-length segments).
  std::vector<CenterlinePoint> pts;
  pts.reserve(raw.size());
  for (const auto& p : raw)
    if (pts.empty() || norm2d(p.x_m - pts.back().x_m, p.y_m - pts.back().y_m) > 1e-9)
      pts.push_back(p);
  if (closed && pts.size() > 1 &&
      norm2d(pts.front().x_m - pts.back().x_m, pts.front().y_m - pts.back().y_m) <= 1e-9)
    pts.pop_back();
  if (pts.size() < 2 || (closed && pts.size() < 3))
    throw std::invalid_argument("resample_centerline: need at least 2 (open) or 3 (closed) points");
  if (closed) pts.push_back(pts.front());
  std::vector<double> cum(pts.size(), 0.0);
  for (std::size_t i = 1; i < pts.size(); ++i)
    cum[i] = cum[i - 1] + norm2d(pts[i].x_m - pts[i - 1].x_m, pts[i].y_m - pts[i - 1].y_m);
  const double total = cum.back();
  const auto nseg =
      static_cast<std::size_t>(std::max(closed ? 3.0 : 1.0, std::round(total / spacing_m)));
  const double ds = total / static_cast<double>(nseg);
  const std::size_t count = closed ? nseg : nseg + 1;
  std::vector<CenterlinePoint> out(count);
  std::size_t seg = 0;
  for (std::size_t k = 0; k < count; ++k) {
    const double s = (k + 1 == count && !closed) ? total : ds * static_cast<double>(k);
    while (seg + 2 < cum.size() && cum[seg + 1] < s) ++seg;
    const double len = cum[seg + 1] - cum[seg];
    const double u = len > 0.0 ? std::clamp((s - cum[seg]) / len, 0.0, 1.0) : 0.0;
    const auto& a = pts[seg];
    const auto& b = pts[seg + 1];
    auto& o = out[k];
    o.s_m = s;
    o.x_m = a.x_m + u * (b.x_m - a.x_m);
    o.y_m = a.y_m + u * (b.y_m - a.y_m);
    o.width_left_m = a.width_left_m + u * (b.width_left_m - a.width_left_m);
    o.width_right_m = a.width_right_m + u * (b.width_right_m - a.width_right_m);
  }
  const auto n = static_cast<long>(count);
  auto at = [&](long i) -> Vec2 {
    if (closed)
      i = ((i % n) + n) % n;
    else
      i = std::clamp(i, 0L, n - 1);
    return Vec2(out[static_cast<std::size_t>(i)].x_m, out[static_cast<std::size_t>(i)].y_m);
  };
  // Heading: the chord between the neighbours (parallel to the tangent of a
  // circle through the three points). Curvature: Menger curvature of the
  // points +-k apart, k*ds ~ 1 m, which is exact on arcs and averages out the
  // corners a polyline through cones has.
  const long k = std::max(1L, static_cast<long>(std::lround(1.0 / ds)));
  for (long i = 0; i < n; ++i) {
    const Vec2 d = at(i + 1) - at(i - 1);
    out[static_cast<std::size_t>(i)].heading_rad = std::atan2(d.y(), d.x());
    long ia = i - k, ib = i + k;
    if (!closed) {
      // Near the ends keep the stencil inside the path (centred, shorter).
      const long kk = std::min({k, i, n - 1 - i});
      ia = i - kk;
      ib = i + kk;
    }
    const Vec2 a = at(ia), b = at(i), c = at(ib);
    double kappa = 0.0;
    if (ia != i && ib != i && ia != ib) {
      const double denom = (b - a).norm() * (c - b).norm() * (c - a).norm();
      if (denom > 1e-12) kappa = 2.0 * geom::cross(b - a, c - b) / denom;
    }
    out[static_cast<std::size_t>(i)].curvature_1pm = kappa;
  }
  if (!closed && n >= 2) {
    // Ends: copy the neighbour's curvature (one-sided stencils are unreliable).
    out.front().curvature_1pm = out[1].curvature_1pm;
    out.back().curvature_1pm = out[static_cast<std::size_t>(n - 2)].curvature_1pm;
  }
  return out;
}

}  // namespace shark::tracks
