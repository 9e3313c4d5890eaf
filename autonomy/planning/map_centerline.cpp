#include "autonomy/planning/map_centerline.h"

#include <GeographicLib/LocalCartesian.hpp>
#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <opencv2/imgproc.hpp>

#include "common/math.h"

namespace shark::autonomy {

namespace {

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
    // The start line's orange cones make no gates: the first step may reach
    // further; a gap with no gate (the start line again, a missed pair) is
    // bridged by a second, longer look.
    const double reach[2] = {walk.empty() ? cfg.first_step_max_m : cfg.max_step_m,
                             std::max(cfg.bridge_step_m, cfg.max_step_m)};
    for (int look = 0; look < 2 && best < 0; ++look) {
      for (std::size_t i = 0; i < mids.size(); ++i) {
        if (mids[i].used) continue;
        const double dx = mids[i].x - px, dy = mids[i].y - py;
        const double d = std::hypot(dx, dy);
        if (d < 1e-6 || d > reach[look]) continue;
        const double dir = std::atan2(dy, dx);
        if (std::abs(wrap_angle(dir - heading)) > cfg.max_turn_rad) continue;
        // The gate must cross the way ahead, left cone on the left: its
        // left-to-right vector near the right-hand normal of the walk's heading
        // (not of this step, which an off-centre midpoint skews).
        if (mids[i].gx * std::sin(heading) - mids[i].gy * std::cos(heading) < min_gate_cos)
          continue;
        if (d < best_d) {
          best_d = d;
          best = static_cast<int>(i);
        }
      }
    }
    if (!walk.empty() && length >= cfg.min_lap_m) {
      // Back at the first gate, heading towards it, with nothing nearer ahead.
      const double fx = walk.front().x - px, fy = walk.front().y - py;
      const double fd = std::hypot(fx, fy);
      if (fd <= cfg.closure_distance_m &&
          std::abs(wrap_angle(std::atan2(fy, fx) - heading)) <= cfg.max_turn_rad &&
          (best < 0 || fd <= best_d)) {
        closed = true;
        break;
      }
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
  // A closed centripetal Catmull-Rom spline through the walk (interpolating:
  // unlike an average it does not pull the line inwards in a bend), then
  // resampling along it.
  const int n = static_cast<int>(walk.size());
  constexpr int kSub = 8;
  std::vector<PathPoint> smooth;
  smooth.reserve(static_cast<std::size_t>(n) * kSub);
  auto at = [&](int i) -> const Mid& { return walk[static_cast<std::size_t>(((i % n) + n) % n)]; };
  for (int i = 0; i < n; ++i) {
    const Mid &p0 = at(i - 1), &p1 = at(i), &p2 = at(i + 1), &p3 = at(i + 2);
    auto knot = [](const Mid& a, const Mid& b) {
      return std::max(1e-6, std::sqrt(std::hypot(b.x - a.x, b.y - a.y)));
    };
    const double t0 = 0.0, t1 = t0 + knot(p0, p1), t2 = t1 + knot(p1, p2), t3 = t2 + knot(p2, p3);
    for (int k = 0; k < kSub; ++k) {
      const double t = t1 + (t2 - t1) * k / kSub;
      auto lerp = [](double a, double b, double ta, double tb, double tt) {
        return (tb - tt) / (tb - ta) * a + (tt - ta) / (tb - ta) * b;
      };
      // Barry-Goldman pyramid.
      auto eval = [&](double v0, double v1, double v2, double v3) {
        const double a1 = lerp(v0, v1, t0, t1, t), a2 = lerp(v1, v2, t1, t2, t),
                     a3 = lerp(v2, v3, t2, t3, t);
        const double b1 = lerp(a1, a2, t0, t2, t), b2 = lerp(a2, a3, t1, t3, t);
        return lerp(b1, b2, t1, t2, t);
      };
      const double u = static_cast<double>(k) / kSub;
      smooth.push_back({eval(p0.x, p1.x, p2.x, p3.x), eval(p0.y, p1.y, p2.y, p3.y),
                        p1.wl + u * (p2.wl - p1.wl), p1.wr + u * (p2.wr - p1.wr)});
    }
  }
  MapCenterline out;
  out.gates = walk.size();
  const int ns = static_cast<int>(smooth.size());
  double total = 0.0;
  for (int i = 0; i < ns; ++i) {
    const auto& a = smooth[i];
    const auto& b = smooth[(i + 1) % ns];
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
      const auto& b = smooth[(seg + 1) % ns];
      seg_len = std::hypot(b.x_m - a.x_m, b.y_m - a.y_m);
      if (s <= seg_start + seg_len || seg == ns - 1) break;
      seg_start += seg_len;
      ++seg;
    }
    const auto& a = smooth[seg];
    const auto& b = smooth[(seg + 1) % ns];
    const double t = seg_len > 1e-9 ? std::clamp((s - seg_start) / seg_len, 0.0, 1.0) : 0.0;
    out.points.push_back({a.x_m + t * (b.x_m - a.x_m), a.y_m + t * (b.y_m - a.y_m),
                          a.width_left_m + t * (b.width_left_m - a.width_left_m),
                          a.width_right_m + t * (b.width_right_m - a.width_right_m)});
  }
  // Widths: to each side's boundary through the nearest mapped cones of that
  // side (the gates' half lengths overstate them on the diagonal edges of the
  // triangulation) that lie on that side of the line (direction tx, ty): a
  // miscoloured cone across the track does not count; an orange cone counts
  // for the side it is on. Between the two nearest cones a and b the boundary
  // is a blend of two arcs, each through a, b and the next cone of the side
  // beyond a or beyond b (weighted by where p lies between a and b): the
  // chord alone lies a sagitta inside a bend's boundary (the test field's
  // 4.5 m spacing on its 13 m inner ring: 0.20 m at the middle, on the 17 m
  // outer ring with 5.9 m spacing 0.26 m), which put the centerline up to
  // 0.23 m inside the bend. An arc needs its three cones kMinArcSpacingM
  // apart (the start line's big orange pairs, 0.6 m apart, would tilt it by
  // their few cm of map error) and a sagitta within 0.5 m of the chord's (not
  // three cones of two legs of a hairpin); else the chord.
  constexpr double kMinArcSpacingM = 1.5;
  const double reach2 = 4.0 * cfg.max_step_m * cfg.max_step_m;
  const auto dist2 = [&](int i, int j) {
    const auto& u = cones[static_cast<std::size_t>(i)];
    const auto& v = cones[static_cast<std::size_t>(j)];
    return (u.x_m - v.x_m) * (u.x_m - v.x_m) + (u.y_m - v.y_m) * (u.y_m - v.y_m);
  };
  std::vector<int> same;  // this side's cones (and the orange ones on it)
  std::vector<int> here;  // of them, those on this side of the line
  auto side_width = [&](const PathPoint& p, double tx, double ty, ObservedColor side) {
    same.clear();
    here.clear();
    int i1 = -1;
    double d1 = 1e18;
    const double sign = side == ObservedColor::Left ? 1.0 : -1.0;
    for (std::size_t i = 0; i < cones.size(); ++i) {
      // Orange cones (the start line's) bound the side they stand on.
      const bool orange = cones[i].color == ObservedColor::SmallOrange ||
                          cones[i].color == ObservedColor::BigOrange;
      if (cones[i].color != side && !orange) continue;
      const bool this_side =
          sign * (tx * (cones[i].y_m - p.y_m) - ty * (cones[i].x_m - p.x_m)) > 0.0;
      // An arc's third cone may lie beyond the line (an outer boundary curves
      // across the tangent); an orange one only on this side (the start
      // line's other orange cones bound the other side).
      if (this_side || !orange) same.push_back(static_cast<int>(i));
      if (!this_side) continue;
      here.push_back(static_cast<int>(i));
      const double d = std::hypot(cones[i].x_m - p.x_m, cones[i].y_m - p.y_m);
      if (d < d1) {
        i1 = static_cast<int>(i);
        d1 = d;
      }
    }
    if (i1 < 0) return cfg.max_pair_distance_m;
    // The chord's other end: the nearest cone on the far side of p along the
    // line from the nearest one, so that the chord passes p (the start line's
    // big orange pair, 0.6 m apart, are each other's nearest: their chord
    // ends short of a point 2 m on, which read 2.6 m wide), else the second
    // nearest.
    int i2 = -1, i2_any = -1;
    double d2 = 1e18, d2_any = 1e18;
    const double along1 = tx * (cones[static_cast<std::size_t>(i1)].x_m - p.x_m) +
                          ty * (cones[static_cast<std::size_t>(i1)].y_m - p.y_m);
    for (const int k : here) {
      if (k == i1) continue;
      const auto& c = cones[static_cast<std::size_t>(k)];
      const double d = std::hypot(c.x_m - p.x_m, c.y_m - p.y_m);
      if (d < d2_any) {
        i2_any = k;
        d2_any = d;
      }
      if ((tx * (c.x_m - p.x_m) + ty * (c.y_m - p.y_m)) * along1 < 0.0 && d < d2) {
        i2 = k;
        d2 = d;
      }
    }
    if (i2 < 0 || dist2(i1, i2) > reach2) i2 = i2_any;
    if (i2 < 0) return std::min(d1, cfg.max_pair_distance_m);
    const auto& a = cones[static_cast<std::size_t>(i1)];
    const auto& b = cones[static_cast<std::size_t>(i2)];
    const double ex = b.x_m - a.x_m, ey = b.y_m - a.y_m, len2 = ex * ex + ey * ey;
    // Two neighbours of one boundary, or neighbours across one missed cone.
    if (len2 > reach2 || len2 < 1e-12) return std::min(d1, cfg.max_pair_distance_m);
    const double t = std::clamp(((p.x_m - a.x_m) * ex + (p.y_m - a.y_m) * ey) / len2, 0.0, 1.0);
    const double chord = std::hypot(a.x_m + t * ex - p.x_m, a.y_m + t * ey - p.y_m);
    const double min2 = kMinArcSpacingM * kMinArcSpacingM;
    if (len2 < min2) return std::min(chord, cfg.max_pair_distance_m);
    // The nearest cone of the side beyond `end`, away from `other`.
    const auto beyond = [&](int end, int other) {
      const auto& e = cones[static_cast<std::size_t>(end)];
      const auto& o = cones[static_cast<std::size_t>(other)];
      int best = -1;
      double best2 = reach2;
      for (const int k : same) {
        if (k == end || k == other) continue;
        const auto& c = cones[static_cast<std::size_t>(k)];
        if ((c.x_m - e.x_m) * (o.x_m - e.x_m) + (c.y_m - e.y_m) * (o.y_m - e.y_m) >= 0.0) continue;
        const double q = dist2(k, end);
        if (q >= min2 && q < best2) {
          best2 = q;
          best = k;
        }
      }
      return best;
    };
    // Distance from p to the circle through a, b and cone k (NaN: no arc).
    const auto arc = [&](int k) {
      const double nan = std::numeric_limits<double>::quiet_NaN();
      if (k < 0) return nan;
      const auto& c = cones[static_cast<std::size_t>(k)];
      const double fx = c.x_m - a.x_m, fy = c.y_m - a.y_m;
      const double den = 2.0 * (ex * fy - ey * fx);
      if (std::abs(den) < 1e-9) return chord;  // straight
      const double f2 = fx * fx + fy * fy;
      const double ox = (fy * len2 - ey * f2) / den, oy = (ex * f2 - fx * len2) / den;
      const double radius = std::hypot(ox, oy);
      const double d = std::abs(std::hypot(p.x_m - a.x_m - ox, p.y_m - a.y_m - oy) - radius);
      return radius >= 3.0 && std::abs(d - chord) <= 0.5 ? d : nan;
    };
    const double da = arc(beyond(i1, i2)), db = arc(beyond(i2, i1));
    double width = chord;
    if (!std::isnan(da) && !std::isnan(db))
      width = (1.0 - t) * da + t * db;
    else if (!std::isnan(da))
      width = da;
    else if (!std::isnan(db))
      width = db;
    return std::min(width, cfg.max_pair_distance_m);
  };
  // Re-centre each point between the two boundaries (the midpoint of a
  // diagonal gate lies a chord's sagitta inside the bend: a zig-zag that
  // reads as curvature), then smooth, then the final widths.
  const int np = static_cast<int>(out.points.size());
  for (int pass = 0; pass < 2; ++pass) {
    std::vector<PathPoint> moved = out.points;
    for (int i = 0; i < np; ++i) {
      const PathPoint& prev = out.points[static_cast<std::size_t>((i + np - 1) % np)];
      const PathPoint& next = out.points[static_cast<std::size_t>((i + 1) % np)];
      const double tx = next.x_m - prev.x_m, ty = next.y_m - prev.y_m;
      const double tn = std::hypot(tx, ty);
      if (tn < 1e-9) continue;
      const PathPoint& p = out.points[static_cast<std::size_t>(i)];
      const double shift = 0.5 * (side_width(p, tx, ty, ObservedColor::Left) -
                                  side_width(p, tx, ty, ObservedColor::Right));
      moved[i].x_m = p.x_m - ty / tn * shift;  // left normal (-ty, tx)
      moved[i].y_m = p.y_m + tx / tn * shift;
    }
    out.points.swap(moved);
  }
  // What is left is the boundary polygons' own ripple (a chord of a bend
  // lies a sagitta inside it), a few cm at the cone spacing, which would read
  // as curvature. A Savitzky-Golay filter (local quadratic least squares,
  // Savitzky & Golay 1964) over +-smooth_m of arc removes it and, unlike a
  // plain average, keeps a bend's radius to second order.
  const int m = static_cast<int>(std::round(cfg.smooth_m / cfg.spacing_m));
  if (m > 0 && np > 2 * m + 1) {
    const double den = (2.0 * m + 1.0) * (4.0 * m * m + 4.0 * m - 3.0);
    std::vector<double> w(static_cast<std::size_t>(2 * m + 1));
    for (int k = -m; k <= m; ++k)
      w[static_cast<std::size_t>(k + m)] =
          (3.0 * (3.0 * m * m + 3.0 * m - 1.0) - 15.0 * k * k) / den;
    std::vector<PathPoint> sm = out.points;
    for (int i = 0; i < np; ++i) {
      double x = 0.0, y = 0.0;
      for (int k = -m; k <= m; ++k) {
        const PathPoint& q = out.points[static_cast<std::size_t>(((i + k) % np + np) % np)];
        x += w[static_cast<std::size_t>(k + m)] * q.x_m;
        y += w[static_cast<std::size_t>(k + m)] * q.y_m;
      }
      sm[i].x_m = x;
      sm[i].y_m = y;
    }
    out.points.swap(sm);
  }
  for (int i = 0; i < np; ++i) {
    const PathPoint& prev = out.points[static_cast<std::size_t>((i + np - 1) % np)];
    const PathPoint& next = out.points[static_cast<std::size_t>((i + 1) % np)];
    PathPoint& p = out.points[static_cast<std::size_t>(i)];
    const double tx = next.x_m - prev.x_m, ty = next.y_m - prev.y_m;
    p.width_left_m = side_width(p, tx, ty, ObservedColor::Left);
    p.width_right_m = side_width(p, tx, ty, ObservedColor::Right);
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
