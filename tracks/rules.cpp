#include "tracks/rules.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>

#include "tracks/geometry.h"

namespace shark::tracks {

using geom::Vec2;

namespace {

std::string fmt(const char* f, double a, double b, double c) {
  char buf[256];
  std::snprintf(buf, sizeof buf, f, a, b, c);
  return buf;
}

// One boundary as the check sees it: the cones of its role in order, with the
// big orange cones that stand on it (within 1 m of a gap between two of its
// cones, e.g. at the start line) put in between.
std::vector<Vec2> boundary_with_markers(const Track& t, ConeRole side, bool closed) {
  std::vector<Vec2> b = t.boundary(side);
  if (b.size() < 2) return b;
  const std::size_t n = b.size();
  const std::size_t segs = closed ? n : n - 1;
  std::vector<std::vector<std::pair<double, Vec2>>> inserts(segs);
  for (const auto& c : t.cones) {
    if (c.role != ConeRole::BigOrange) continue;
    const Vec2 p(c.x_m, c.y_m);
    double best = 1.0;
    std::size_t bi = segs;
    double bt = 0.0;
    for (std::size_t i = 0; i < segs; ++i) {
      double u = 0.0;
      const Vec2 q = geom::closest_on_segment(b[i], b[(i + 1) % n], p, &u);
      const double d = (q - p).norm();
      if (d < best && u > 0.0 && u < 1.0) {
        best = d;
        bi = i;
        bt = u;
      }
    }
    if (bi < segs) inserts[bi].emplace_back(bt, p);
  }
  std::vector<Vec2> out;
  for (std::size_t i = 0; i < n; ++i) {
    out.push_back(b[i]);
    if (i < segs) {
      auto& ins = inserts[i];
      std::sort(ins.begin(), ins.end(),
                [](const auto& x, const auto& y) { return x.first < y.first; });
      for (const auto& [u, p] : ins) out.push_back(p);
    }
  }
  return out;
}

// Runs of consecutive bad samples become one violation at the worst sample.
// bad(i) tells whether sample i violates; score(i) how badly (larger = worse).
void merge_runs(std::size_t n, bool wrap, const std::function<bool(std::size_t)>& bad,
                const std::function<double(std::size_t)>& score,
                const std::function<void(std::size_t)>& emit) {
  if (n == 0) return;
  std::vector<bool> b(n);
  bool all = true;
  for (std::size_t i = 0; i < n; ++i) {
    b[i] = bad(i);
    all = all && b[i];
  }
  if (all) {
    std::size_t w = 0;
    for (std::size_t i = 1; i < n; ++i)
      if (score(i) > score(w)) w = i;
    emit(w);
    return;
  }
  // Start after a good sample so a run across the wrap stays one run.
  std::size_t start = 0;
  if (wrap)
    while (b[start]) ++start;
  for (std::size_t k = 0; k < n; ++k) {
    const std::size_t i = (start + k) % n;
    if (!b[i]) continue;
    std::size_t w = i, len = 0;
    while (len < n && b[(i + len) % n] && (wrap || i + len < n)) {
      if (score((i + len) % n) > score(w)) w = (i + len) % n;
      ++len;
    }
    emit(w);
    k += len - 1;
  }
}

}  // namespace

std::vector<Violation> check_rules(const Track& t, const RulesConfig& cfg) {
  std::vector<Violation> out;
  const auto& cl = t.centerline;
  const bool closed = t.centerline_closed;
  const bool loop = t.kind == TrackKind::Loop;
  const std::size_t n = cl.size();
  if (n < 2) {
    out.push_back({"centerline", 0, 0, 0, 0, 0, "track has no centerline"});
    return out;
  }
  constexpr double kTol = 1e-6;  // exact-at-limit layouts (a 3.0 m lane) pass

  // Width: from the centerline widths.
  merge_runs(
      n, closed,
      [&](std::size_t i) {
        return cl[i].width_left_m + cl[i].width_right_m < cfg.min_width_m - kTol;
      },
      [&](std::size_t i) { return -(cl[i].width_left_m + cl[i].width_right_m); },
      [&](std::size_t i) {
        const double w = cl[i].width_left_m + cl[i].width_right_m;
        out.push_back({"min_width", cl[i].s_m, cl[i].x_m, cl[i].y_m, w, cfg.min_width_m,
                       fmt("track %.2f m wide, %.2f m below the minimum %.2f m", w,
                           cfg.min_width_m - w, cfg.min_width_m)});
      });

  // Cone gaps along each boundary (skidpad rings are not one chain each: skipped).
  if (t.kind != TrackKind::Skidpad) {
    for (ConeRole side : {ConeRole::Left, ConeRole::Right}) {
      const auto b = boundary_with_markers(t, side, closed);
      const std::size_t m = b.size();
      if (m < 2) continue;
      const std::size_t segs = closed ? m : m - 1;
      auto gap = [&](std::size_t i) { return (b[(i + 1) % m] - b[i]).norm(); };
      for (std::size_t i = 0; i < segs; ++i) {
        const double g = gap(i);
        if (g <= cfg.max_cone_gap_m + kTol) continue;
        const Vec2 mid = 0.5 * (b[i] + b[(i + 1) % m]);
        const auto pr = project(cl, closed, mid);
        out.push_back({"max_cone_gap", pr.s_m, mid.x(), mid.y(), g, cfg.max_cone_gap_m, ""});
        char buf[200];
        std::snprintf(buf, sizeof buf,
                      "%s boundary: cones %.2f m apart, %.2f m over the maximum %.2f m",
                      to_string(side), g, g - cfg.max_cone_gap_m, cfg.max_cone_gap_m);
        out.back().message = buf;
      }
    }
  }

  if (!loop) return out;  // the remaining limits are for autocross/trackdrive loops

  // Hairpins: outer diameter = 2 (1/|kappa| + width on the outside of the turn).
  auto outer_d = [&](std::size_t i) {
    const double k = std::abs(cl[i].curvature_1pm);
    if (k < 1e-9) return 1e18;
    const double w_out = cl[i].curvature_1pm > 0 ? cl[i].width_right_m : cl[i].width_left_m;
    return 2.0 * (1.0 / k + w_out);
  };
  merge_runs(
      n, closed,
      [&](std::size_t i) { return outer_d(i) < cfg.min_hairpin_outer_diameter_m - kTol; },
      [&](std::size_t i) { return -outer_d(i); },
      [&](std::size_t i) {
        const double d = outer_d(i);
        out.push_back(
            {"hairpin", cl[i].s_m, cl[i].x_m, cl[i].y_m, d, cfg.min_hairpin_outer_diameter_m,
             fmt("corner outer diameter %.2f m, %.2f m below the minimum %.2f m", d,
                 cfg.min_hairpin_outer_diameter_m - d, cfg.min_hairpin_outer_diameter_m)});
      });

  // Straights: runs of |kappa| below the straight threshold.
  {
    const double ds = t.length_m() / static_cast<double>(n);
    auto straight = [&](std::size_t i) {
      return std::abs(cl[i].curvature_1pm) < cfg.straight_curvature_1pm;
    };
    std::vector<bool> st(n);
    bool all = true;
    for (std::size_t i = 0; i < n; ++i) {
      st[i] = straight(i);
      all = all && st[i];
    }
    std::size_t start = 0;
    if (!all)
      while (st[start]) ++start;
    for (std::size_t k = 0; k < n; ++k) {
      const std::size_t i = (start + k) % n;
      if (!st[i]) continue;
      std::size_t len = 0;
      while (len < n && st[(i + len) % n] && (closed || i + len < n)) ++len;
      const double L = static_cast<double>(len) * ds;
      if (L > cfg.max_straight_m + kTol) {
        const auto& p = cl[i];
        char buf[200];
        std::snprintf(buf, sizeof buf,
                      "straight of %.1f m from s = %.1f m, %.1f m over the maximum %.1f m", L,
                      p.s_m, L - cfg.max_straight_m, cfg.max_straight_m);
        out.push_back({"max_straight", p.s_m, p.x_m, p.y_m, L, cfg.max_straight_m, buf});
      }
      k += len - 1;
    }
  }

  if (cfg.check_lap_length) {
    const double L = t.length_m();
    const auto& p = cl[0];
    if (L < cfg.min_lap_length_m - kTol)
      out.push_back({"lap_length", 0.0, p.x_m, p.y_m, L, cfg.min_lap_length_m,
                     fmt("lap %.1f m, %.1f m short of the minimum %.1f m", L,
                         cfg.min_lap_length_m - L, cfg.min_lap_length_m)});
    if (L > cfg.max_lap_length_m + kTol)
      out.push_back({"lap_length", 0.0, p.x_m, p.y_m, L, cfg.max_lap_length_m,
                     fmt("lap %.1f m, %.1f m over the maximum %.1f m", L, L - cfg.max_lap_length_m,
                         cfg.max_lap_length_m)});
  }

  // Self-intersection: each boundary polygon with itself, and left with right.
  {
    const auto L = boundary_with_markers(t, ConeRole::Left, true);
    const auto R = boundary_with_markers(t, ConeRole::Right, true);
    std::vector<Vec2> hits;
    auto self = [&](const std::vector<Vec2>& b) {
      const std::size_t m = b.size();
      for (std::size_t i = 0; i < m; ++i)
        for (std::size_t j = i + 2; j < m; ++j) {
          if (i == 0 && j + 1 == m) continue;  // adjacent through the closing segment
          Vec2 w;
          if (geom::segments_intersect(b[i], b[(i + 1) % m], b[j], b[(j + 1) % m], &w))
            hits.push_back(w);
        }
    };
    self(L);
    self(R);
    for (std::size_t i = 0; i < L.size(); ++i)
      for (std::size_t j = 0; j < R.size(); ++j) {
        Vec2 w;
        if (geom::segments_intersect(L[i], L[(i + 1) % L.size()], R[j], R[(j + 1) % R.size()], &w))
          hits.push_back(w);
      }
    // One report per place (crossings within 5 m of one another are one).
    std::vector<Vec2> places;
    for (const auto& h : hits) {
      bool near = false;
      for (const auto& q : places) near = near || (q - h).norm() < 5.0;
      if (!near) places.push_back(h);
    }
    for (const auto& w : places) {
      const auto pr = project(cl, closed, w);
      out.push_back({"self_intersection", pr.s_m, w.x(), w.y(), 1.0, 0.0,
                     fmt("boundaries cross at (%.2f, %.2f) m, s = %.1f m", w.x(), w.y(), pr.s_m)});
    }
  }
  return out;
}

}  // namespace shark::tracks
