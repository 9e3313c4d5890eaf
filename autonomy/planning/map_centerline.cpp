#include "autonomy/planning/map_centerline.h"

#include <GeographicLib/LocalCartesian.hpp>
#include <algorithm>
#include <cmath>
#include <map>
#include <opencv2/imgproc.hpp>

namespace shark::autonomy {

namespace {

constexpr double kPi = 3.14159265358979323846;

double wrap(double a) {
  while (a > kPi) a -= 2.0 * kPi;
  while (a < -kPi) a += 2.0 * kPi;
  return a;
}

struct Mid {
  double x, y, wl, wr;
  double gx, gy;  // unit vector from the left to the right cone
  bool used = false;
};

// Midpoints of the Delaunay edges that join a left and a right cone.
std::vector<Mid> gate_midpoints(const std::vector<MappedCone>& cones,
                                const MapCenterlineConfig& cfg) {
  std::vector<std::size_t> idx;
  double x0 = 1e18, y0 = 1e18, x1 = -1e18, y1 = -1e18;
  for (std::size_t i = 0; i < cones.size(); ++i) {
    const auto c = cones[i].color;
    if (c != ObservedColor::Left && c != ObservedColor::Right) continue;
    idx.push_back(i);
    x0 = std::min(x0, cones[i].x_m);
    y0 = std::min(y0, cones[i].y_m);
    x1 = std::max(x1, cones[i].x_m);
    y1 = std::max(y1, cones[i].y_m);
  }
  std::vector<Mid> mids;
  if (idx.size() < 3) return mids;
  // Subdiv2D works in float; shift to the cones' corner for precision.
  cv::Subdiv2D sub(cv::Rect2f(-1.0f, -1.0f, static_cast<float>(x1 - x0 + 2.0),
                              static_cast<float>(y1 - y0 + 2.0)));
  std::map<std::pair<float, float>, int> cone_at;  // the inserted float coordinates
  for (const auto i : idx) {
    const cv::Point2f p(static_cast<float>(cones[i].x_m - x0),
                        static_cast<float>(cones[i].y_m - y0));
    sub.insert(p);
    cone_at.emplace(std::make_pair(p.x, p.y), static_cast<int>(i));
  }
  std::vector<cv::Vec4f> edges;
  sub.getEdgeList(edges);
  std::vector<std::pair<int, int>> seen;
  for (const auto& e : edges) {
    const auto ia = cone_at.find({e[0], e[1]}), ib = cone_at.find({e[2], e[3]});
    if (ia == cone_at.end() || ib == cone_at.end()) continue;  // an edge to the outer frame
    int a = ia->second, b = ib->second;
    if (cones[a].color == cones[b].color) continue;
    if (cones[a].color == ObservedColor::Right) std::swap(a, b);  // a left, b right
    if (std::find(seen.begin(), seen.end(), std::make_pair(a, b)) != seen.end()) continue;
    seen.push_back({a, b});
    const double d = std::hypot(cones[a].x_m - cones[b].x_m, cones[a].y_m - cones[b].y_m);
    if (d < cfg.min_pair_distance_m || d > cfg.max_pair_distance_m) continue;
    mids.push_back({0.5 * (cones[a].x_m + cones[b].x_m), 0.5 * (cones[a].y_m + cones[b].y_m),
                    0.5 * d, 0.5 * d, (cones[b].x_m - cones[a].x_m) / d,
                    (cones[b].y_m - cones[a].y_m) / d});
  }
  std::sort(mids.begin(), mids.end(),
            [](const Mid& p, const Mid& q) { return p.x < q.x || (p.x == q.x && p.y < q.y); });
  return mids;
}

}  // namespace

std::optional<MapCenterline> centerline_from_map(const std::vector<MappedCone>& cones, double sx,
                                                 double sy, double syaw,
                                                 const MapCenterlineConfig& cfg) {
  std::vector<Mid> mids = gate_midpoints(cones, cfg);
  if (mids.size() < 4) return std::nullopt;
  const double min_gate_cos = std::cos(cfg.pair_max_skew_rad);
  std::vector<Mid> walk;
  double px = sx, py = sy, heading = syaw, length = 0.0;
  bool closed = false;
  for (std::size_t step = 0; step <= mids.size(); ++step) {  // one more: the closure check
    int best = -1;
    double best_d = 1e18;
    for (std::size_t i = 0; i < mids.size(); ++i) {
      if (mids[i].used) continue;
      const double dx = mids[i].x - px, dy = mids[i].y - py;
      const double d = std::hypot(dx, dy);
      if (d < 1e-6 || d > cfg.max_step_m) continue;
      const double dir = std::atan2(dy, dx);
      if (std::abs(wrap(dir - heading)) > cfg.max_turn_rad) continue;
      // The gate must cross the way ahead, left cone on the left: its
      // left-to-right vector near the right-hand normal of the walk's heading
      // (not of this step, which an off-centre midpoint skews).
      if (mids[i].gx * std::sin(heading) - mids[i].gy * std::cos(heading) < min_gate_cos) continue;
      if (d < best_d) {
        best_d = d;
        best = static_cast<int>(i);
      }
    }
    if (!walk.empty() && length >= cfg.min_lap_m &&
        std::hypot(walk.front().x - px, walk.front().y - py) <= cfg.closure_distance_m &&
        (best < 0 || std::hypot(walk.front().x - px, walk.front().y - py) <= best_d)) {
      closed = true;
      break;
    }
    if (best < 0) break;
    Mid& m = mids[static_cast<std::size_t>(best)];
    m.used = true;
    if (!walk.empty()) {
      length += best_d;
      heading = std::atan2(m.y - py, m.x - px);
    }
    walk.push_back(m);
    px = m.x;
    py = m.y;
  }
  if (!closed || walk.size() < 4) return std::nullopt;
  // Periodic moving average, then resampling along the closed polyline.
  const int n = static_cast<int>(walk.size()), w = std::max(0, cfg.smooth_window);
  std::vector<PathPoint> smooth(n);
  for (int i = 0; i < n; ++i) {
    double x = 0.0, y = 0.0, wl = 0.0, wr = 0.0;
    for (int k = -w; k <= w; ++k) {
      const Mid& m = walk[static_cast<std::size_t>(((i + k) % n + n) % n)];
      x += m.x;
      y += m.y;
      wl += m.wl;
      wr += m.wr;
    }
    const double c = 2.0 * w + 1.0;
    smooth[i] = {x / c, y / c, wl / c, wr / c};
  }
  MapCenterline out;
  out.gates = walk.size();
  double total = 0.0;
  for (int i = 0; i < n; ++i) {
    const auto& a = smooth[i];
    const auto& b = smooth[(i + 1) % n];
    total += std::hypot(b.x_m - a.x_m, b.y_m - a.y_m);
  }
  out.length_m = total;
  const int samples = std::max(4, static_cast<int>(std::round(total / cfg.spacing_m)));
  const double ds = total / samples;
  int seg = 0;
  double seg_start = 0.0;
  for (int k = 0; k < samples; ++k) {
    const double s = k * ds;
    double seg_len = 0.0;
    for (;;) {
      const auto& a = smooth[seg];
      const auto& b = smooth[(seg + 1) % n];
      seg_len = std::hypot(b.x_m - a.x_m, b.y_m - a.y_m);
      if (s <= seg_start + seg_len || seg == n - 1) break;
      seg_start += seg_len;
      ++seg;
    }
    const auto& a = smooth[seg];
    const auto& b = smooth[(seg + 1) % n];
    const double t = seg_len > 1e-9 ? std::clamp((s - seg_start) / seg_len, 0.0, 1.0) : 0.0;
    out.points.push_back({a.x_m + t * (b.x_m - a.x_m), a.y_m + t * (b.y_m - a.y_m),
                          a.width_left_m + t * (b.width_left_m - a.width_left_m),
                          a.width_right_m + t * (b.width_right_m - a.width_right_m)});
  }
  // Widths: to each side's boundary, the segment between the two nearest
  // mapped cones of that side (the gates' half lengths overstate them on the
  // diagonal edges of the triangulation).
  auto side_width = [&](const PathPoint& p, ObservedColor side) {
    int i1 = -1, i2 = -1;
    double d1 = 1e18, d2 = 1e18;
    for (std::size_t i = 0; i < cones.size(); ++i) {
      if (cones[i].color != side) continue;
      const double d = std::hypot(cones[i].x_m - p.x_m, cones[i].y_m - p.y_m);
      if (d < d1) {
        i2 = i1;
        d2 = d1;
        i1 = static_cast<int>(i);
        d1 = d;
      } else if (d < d2) {
        i2 = static_cast<int>(i);
        d2 = d;
      }
    }
    if (i1 < 0) return cfg.max_pair_distance_m;
    if (i2 < 0) return std::min(d1, cfg.max_pair_distance_m);
    const auto& a = cones[static_cast<std::size_t>(i1)];
    const auto& b = cones[static_cast<std::size_t>(i2)];
    const double ex = b.x_m - a.x_m, ey = b.y_m - a.y_m, len2 = ex * ex + ey * ey;
    if (len2 > cfg.max_step_m * cfg.max_step_m || len2 < 1e-12)
      return std::min(d1, cfg.max_pair_distance_m);
    const double t = std::clamp(((p.x_m - a.x_m) * ex + (p.y_m - a.y_m) * ey) / len2, 0.0, 1.0);
    return std::min(std::hypot(a.x_m + t * ex - p.x_m, a.y_m + t * ey - p.y_m),
                    cfg.max_pair_distance_m);
  };
  for (auto& p : out.points) {
    p.width_left_m = side_width(p, ObservedColor::Left);
    p.width_right_m = side_width(p, ObservedColor::Right);
  }
  return out;
}

std::vector<GeoPoint> to_geodetic(const std::vector<PathPoint>& path, double lat0, double lon0) {
  const GeographicLib::LocalCartesian enu(lat0, lon0, 0.0);
  std::vector<GeoPoint> out;
  out.reserve(path.size());
  for (const auto& p : path) {
    double lat = 0.0, lon = 0.0, h = 0.0;
    enu.Reverse(p.x_m, p.y_m, 0.0, lat, lon, h);
    out.push_back({lat, lon});
  }
  return out;
}

std::vector<PathPoint> from_geodetic(const std::vector<GeoPoint>& geo,
                                     const std::vector<PathPoint>& widths_from, double lat0,
                                     double lon0) {
  const GeographicLib::LocalCartesian enu(lat0, lon0, 0.0);
  std::vector<PathPoint> out;
  out.reserve(geo.size());
  for (std::size_t i = 0; i < geo.size(); ++i) {
    double x = 0.0, y = 0.0, z = 0.0;
    enu.Forward(geo[i].lat_deg, geo[i].lon_deg, 0.0, x, y, z);
    PathPoint p;
    p.x_m = x;
    p.y_m = y;
    if (i < widths_from.size()) {
      p.width_left_m = widths_from[i].width_left_m;
      p.width_right_m = widths_from[i].width_right_m;
    }
    out.push_back(p);
  }
  return out;
}

}  // namespace shark::autonomy
