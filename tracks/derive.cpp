// Centerline from boundary cones, for files that carry only cones.
#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <stdexcept>
#include <string>

#include "common/math.h"
#include "tracks/geometry.h"
#include "tracks/track.h"

namespace shark::tracks {

using geom::Vec2;

namespace {

double sq(double v) { return v * v; }

// Orders points into a path: greedy nearest neighbour from `first`, then 2-opt
// moves until no segment pair can be uncrossed/shortened. Cones of one boundary
// are a few metres apart while the other boundary is another list, so this
// recovers the boundary order whatever order the file listed them in.
std::vector<Vec2> chain(const std::vector<Vec2>& pts, std::size_t first, bool closed) {
  const std::size_t n = pts.size();
  std::vector<std::size_t> order;
  std::vector<bool> used(n, false);
  order.push_back(first);
  used[first] = true;
  for (std::size_t k = 1; k < n; ++k) {
    const Vec2& cur = pts[order.back()];
    std::size_t best = n;
    double bd = std::numeric_limits<double>::infinity();
    for (std::size_t j = 0; j < n; ++j) {
      if (used[j]) continue;
      const double d = (pts[j] - cur).squaredNorm();
      if (d < bd) {
        bd = d;
        best = j;
      }
    }
    used[best] = true;
    order.push_back(best);
  }
  auto P = [&](std::size_t i) -> const Vec2& { return pts[order[i % n]]; };
  for (int pass = 0; pass < 100; ++pass) {
    bool improved = false;
    const std::size_t imax = closed ? n : (n >= 2 ? n - 2 : 0);
    for (std::size_t i = 0; i < imax; ++i) {
      for (std::size_t j = i + 2; j < n; ++j) {
        if (closed && i == 0 && j + 1 == n) continue;
        // Reverse order[i+1..j]: replaces edges (i,i+1),(j,j+1) by (i,j),(i+1,j+1).
        const bool open_tail = !closed && j + 1 == n;
        const double before =
            (P(i) - P(i + 1)).norm() + (open_tail ? 0.0 : (P(j) - P(j + 1)).norm());
        const double after =
            (P(i) - P(j)).norm() + (open_tail ? 0.0 : (P(i + 1) - P(j + 1)).norm());
        if (after < before - 1e-9) {
          std::reverse(order.begin() + static_cast<long>(i) + 1,
                       order.begin() + static_cast<long>(j) + 1);
          improved = true;
        }
      }
    }
    if (!improved) break;
  }
  std::vector<Vec2> out;
  out.reserve(n);
  for (auto i : order) out.push_back(pts[i]);
  return out;
}

std::size_t nearest_index(const std::vector<Vec2>& pts, const Vec2& p) {
  std::size_t best = 0;
  for (std::size_t i = 1; i < pts.size(); ++i)
    if ((pts[i] - p).squaredNorm() < (pts[best] - p).squaredNorm()) best = i;
  return best;
}

double min_distance(const std::vector<Vec2>& pts, const Vec2& p) {
  double best = std::numeric_limits<double>::infinity();
  for (const auto& q : pts) best = std::min(best, (q - p).squaredNorm());
  return std::sqrt(best);
}

// Algebraic (Kasa) circle fit: minimises sum (x^2 + y^2 + D x + E y + F)^2.
Vec2 fit_circle_centre(const std::vector<Vec2>& pts) {
  Eigen::MatrixXd A(static_cast<long>(pts.size()), 3);
  Eigen::VectorXd b(static_cast<long>(pts.size()));
  for (std::size_t i = 0; i < pts.size(); ++i) {
    const auto r = static_cast<long>(i);
    A(r, 0) = pts[i].x();
    A(r, 1) = pts[i].y();
    A(r, 2) = 1.0;
    b(r) = -(sq(pts[i].x()) + sq(pts[i].y()));
  }
  const Eigen::Vector3d sol = A.colPivHouseholderQr().solve(b);
  return Vec2(-sol(0) / 2.0, -sol(1) / 2.0);
}

void derive_skidpad(Track& track, const std::vector<Vec2>& boundary, double spacing_m) {
  const Vec2 p0(track.start.x_m, track.start.y_m);
  const Vec2 dir(std::cos(track.start.yaw_rad), std::sin(track.start.yaw_rad));
  std::vector<Vec2> left_group, right_group;
  for (const auto& c : boundary)
    (geom::cross(dir, c - p0) > 0.0 ? left_group : right_group).push_back(c);
  if (left_group.size() < 3 || right_group.size() < 3)
    throw std::runtime_error("skidpad '" + track.name +
                             "': need cones of both circles on either side of the start heading");
  const Vec2 cl = fit_circle_centre(left_group);
  const Vec2 cr = fit_circle_centre(right_group);
  // Rings are concentric: split distances to the centre into inner and outer.
  auto radii = [](const std::vector<Vec2>& g, const Vec2& c, double* rin, double* rout) {
    double lo = std::numeric_limits<double>::infinity(), hi = 0.0;
    for (const auto& p : g) {
      lo = std::min(lo, (p - c).norm());
      hi = std::max(hi, (p - c).norm());
    }
    const double mid = 0.5 * (lo + hi);
    double si = 0, so = 0;
    int ni = 0, no = 0;
    for (const auto& p : g) {
      const double r = (p - c).norm();
      if (r < mid)
        si += r, ++ni;
      else
        so += r, ++no;
    }
    *rin = ni ? si / ni : lo;
    *rout = no ? so / no : hi;
  };
  double rin_l, rout_l, rin_r, rout_r;
  radii(left_group, cl, &rin_l, &rout_l);
  radii(right_group, cr, &rin_r, &rout_r);
  const double rin = 0.5 * (rin_l + rin_r);
  const double rout = 0.5 * (rout_l + rout_r);
  if (!(rout - rin > 1.0))
    throw std::runtime_error("skidpad '" + track.name + "': cannot tell inner from outer rings");
  const double rc = 0.5 * (rin + rout);
  const double hw = 0.5 * (rout - rin);
  const Vec2 X = 0.5 * (cl + cr);
  const Vec2 axis = (cl - cr).normalized();
  const Vec2 d(axis.y(), -axis.x());  // left normal of d is the axis to the left circle
  const double entry = std::max(5.0, (X - p0).dot(d) + 3.0);
  double exit = 20.0;
  double ahead = 0.0;
  for (const auto& c : track.cones) {
    const Vec2 p(c.x_m, c.y_m);
    if (std::abs(geom::cross(d, p - X)) < 3.0) ahead = std::max(ahead, (p - X).dot(d));
  }
  if (ahead > 5.0) exit = std::clamp(ahead, 10.0, 40.0);
  track.centerline = geom::skidpad_route(X, d, rc, entry, exit, hw, spacing_m);
  track.centerline_closed = false;
  if ((track.start_finish.a - track.start_finish.b).norm() < 1e-9) {
    const Vec2 n(-d.y(), d.x());
    track.start_finish.a = X + hw * n;
    track.start_finish.b = X - hw * n;
  }
}

// A boundary through its chained cones as a curve, not their polygon: a
// centripetal Catmull-Rom spline through them sampled about every
// `spacing` m (open: the end segments extended by reflection). A chord
// lies a sagitta inside a bend's boundary (FSO20's 4-5 m bends with cones
// ~2.5 m apart: ~0.15 m), which put the derived centerline that far towards
// the inside boundary; the generated and stock tracks, which carry their
// centerlines, place their cones on smooth boundaries.
std::vector<Vec2> smooth_boundary(const std::vector<Vec2>& pts, bool closed, double spacing) {
  const std::size_t n = pts.size();
  if (n < 3) return pts;
  auto at = [&](long i) -> Vec2 {
    if (closed)
      return pts[static_cast<std::size_t>(((i % static_cast<long>(n)) + static_cast<long>(n)) %
                                          static_cast<long>(n))];
    if (i < 0) return 2.0 * pts[0] - pts[1];
    if (i >= static_cast<long>(n)) return 2.0 * pts[n - 1] - pts[n - 2];
    return pts[static_cast<std::size_t>(i)];
  };
  std::vector<Vec2> out;
  const long segments = static_cast<long>(closed ? n : n - 1);
  for (long i = 0; i < segments; ++i) {
    const Vec2 q[4] = {at(i - 1), at(i), at(i + 1), at(i + 2)};
    const double p[4][2] = {
        {q[0].x(), q[0].y()}, {q[1].x(), q[1].y()}, {q[2].x(), q[2].y()}, {q[3].x(), q[3].y()}};
    const int k = std::max(1, static_cast<int>(std::ceil((q[2] - q[1]).norm() / spacing)));
    for (int j = 0; j < k; ++j) {
      double r[2];
      catmull_rom(p, static_cast<double>(j) / k, r);
      out.emplace_back(r[0], r[1]);
    }
  }
  if (!closed) out.push_back(pts[n - 1]);
  return out;
}

std::vector<CenterlinePoint> to_points(const std::vector<Vec2>& v) {
  std::vector<CenterlinePoint> out(v.size());
  for (std::size_t i = 0; i < v.size(); ++i) {
    out[i].x_m = v[i].x();
    out[i].y_m = v[i].y();
  }
  return out;
}

}  // namespace

void derive_centerline(Track& track, double spacing_m) {
  std::vector<Vec2> L, R;
  for (const auto& c : track.cones) {
    if (c.role == ConeRole::Left) L.emplace_back(c.x_m, c.y_m);
    if (c.role == ConeRole::Right) R.emplace_back(c.x_m, c.y_m);
  }
  if (L.size() < 2 || R.size() < 2)
    throw std::runtime_error("track '" + track.name + "': cannot derive a centerline from " +
                             std::to_string(L.size()) + " left and " + std::to_string(R.size()) +
                             " right cones (need at least 2 each)");
  if (track.kind == TrackKind::Skidpad) {
    std::vector<Vec2> all = L;
    all.insert(all.end(), R.begin(), R.end());
    derive_skidpad(track, all, spacing_m);
    return;
  }
  const bool closed = track.kind == TrackKind::Loop;
  // Orange markers stand on the boundaries (big ones at the line, small ones
  // along an acceleration stop zone): give each to the nearer side.
  std::vector<Vec2> Lx = L, Rx = R;
  // Acceleration is straight: orange cones count as boundary only where they
  // stand in line with a boundary (not the wall closing the stop zone).
  Vec2 axis_c(0, 0), axis_d(1, 0);
  double half_width = 0.0;
  if (track.kind == TrackKind::Acceleration) {
    std::vector<Vec2> all = L;
    all.insert(all.end(), R.begin(), R.end());
    for (const auto& p : all) axis_c += p;
    axis_c /= static_cast<double>(all.size());
    Eigen::Matrix2d C = Eigen::Matrix2d::Zero();
    for (const auto& p : all) C += (p - axis_c) * (p - axis_c).transpose();
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> es(C);
    axis_d = es.eigenvectors().col(1).normalized();
    for (const auto& p : all) half_width += std::abs(geom::cross(axis_d, p - axis_c));
    half_width /= static_cast<double>(all.size());
  }
  for (const auto& c : track.cones) {
    const bool use = c.role == ConeRole::BigOrange ||
                     (c.role == ConeRole::SmallOrange && track.kind == TrackKind::Acceleration);
    if (!use) continue;
    const Vec2 p(c.x_m, c.y_m);
    if (track.kind == TrackKind::Acceleration &&
        std::abs(std::abs(geom::cross(axis_d, p - axis_c)) - half_width) > 0.5)
      continue;
    (min_distance(L, p) <= min_distance(R, p) ? Lx : Rx).push_back(p);
  }
  const Vec2 p0(track.start.x_m, track.start.y_m);
  const Vec2 dir(std::cos(track.start.yaw_rad), std::sin(track.start.yaw_rad));
  auto first_of = [&](const std::vector<Vec2>& pts) {
    if (closed) return nearest_index(pts, p0);
    std::size_t best = 0;  // open: the cone furthest behind along the start heading
    for (std::size_t i = 1; i < pts.size(); ++i)
      if ((pts[i] - p0).dot(dir) < (pts[best] - p0).dot(dir)) best = i;
    return best;
  };
  const std::vector<Vec2> left = smooth_boundary(chain(Lx, first_of(Lx), closed), closed, 0.25);
  const std::vector<Vec2> right = smooth_boundary(chain(Rx, first_of(Rx), closed), closed, 0.25);
  // Midpoints from the longer boundary (the outer one in a corner, where the
  // inner boundary's nearest points bunch together).
  const bool left_ref = geom::polyline_length(left, closed) >= geom::polyline_length(right, closed);
  const std::vector<Vec2>& ref = left_ref ? left : right;
  const std::vector<Vec2>& other = left_ref ? right : left;
  std::vector<Vec2> mids;
  for (const auto& p : geom::sample_polyline(ref, closed, 0.25))
    mids.push_back(0.5 * (p + geom::closest_on_polyline(other, closed, p)));
  // Drive so the left cones are on the left.
  {
    const auto coarse = resample_centerline(to_points(mids), closed, 1.0);
    int votes = 0;
    for (const auto& p : L) votes += project(coarse, closed, p).lateral_m > 0.0 ? 1 : -1;
    for (const auto& p : R) votes += project(coarse, closed, p).lateral_m < 0.0 ? 1 : -1;
    if (votes < 0) std::reverse(mids.begin(), mids.end());
  }
  if (closed) {
    // s = 0 at the start/finish line: the gate, else the big cones, else the car.
    Vec2 anchor = p0;
    std::vector<Vec2> bigs;
    for (const auto& c : track.cones)
      if (c.role == ConeRole::BigOrange) bigs.emplace_back(c.x_m, c.y_m);
    if ((track.start_finish.a - track.start_finish.b).norm() > 1e-9) {
      anchor = 0.5 * (track.start_finish.a + track.start_finish.b);
    } else if (!bigs.empty()) {
      anchor =
          std::accumulate(bigs.begin(), bigs.end(), Vec2(0, 0)) / static_cast<double>(bigs.size());
    }
    std::rotate(mids.begin(), mids.begin() + static_cast<long>(nearest_index(mids, anchor)),
                mids.end());
  } else if (mids.size() >= 2) {
    // Cover the start pose when the car stands behind the first cones.
    const Vec2 u = (mids[1] - mids[0]).normalized();
    const double along = (p0 - mids[0]).dot(u);
    if (along < 0.0) mids.insert(mids.begin(), Vec2(mids[0] + (along - 2.0) * u));
  }
  auto cl = resample_centerline(to_points(mids), closed, 0.5);
  // Smooth what the closest-point midpoints leave: two [1 2 1]/4 passes
  // (Gaussian-like, sigma ~0.5 m; they pull a bend of radius R in by about
  // sigma^2 / 2R, 2.5 cm at 5 m). Eight (sigma ~1 m) smoothed the polygon's
  // cone-to-cone corners while the boundaries were polygons.
  for (int pass = 0; pass < 2; ++pass) {
    std::vector<CenterlinePoint> next = cl;
    const std::size_t n = cl.size();
    for (std::size_t i = 0; i < n; ++i) {
      if (!closed && (i == 0 || i + 1 == n)) continue;
      const auto& a = cl[(i + n - 1) % n];
      const auto& b = cl[(i + 1) % n];
      next[i].x_m = 0.25 * a.x_m + 0.5 * cl[i].x_m + 0.25 * b.x_m;
      next[i].y_m = 0.25 * a.y_m + 0.5 * cl[i].y_m + 0.25 * b.y_m;
    }
    cl = std::move(next);
  }
  cl = resample_centerline(cl, closed, spacing_m);
  // Open ends: beyond the last cone of a boundary, the width is the distance
  // to that boundary's end segment extended (the lane goes on straight).
  auto width = [&](const std::vector<Vec2>& b, const Vec2& q) {
    const double d = geom::distance_to_polyline(b, closed, q);
    if (closed || b.size() < 2) return d;
    const std::size_t m = b.size();
    for (const auto& [a, e] : {std::pair(b[1], b[0]), std::pair(b[m - 2], b[m - 1])}) {
      const Vec2 u = (e - a).normalized();
      if ((q - e).dot(u) > 0.0) return std::min(d, std::abs(geom::cross(u, q - e)));
    }
    return d;
  };
  for (auto& p : cl) {
    const Vec2 q(p.x_m, p.y_m);
    p.width_left_m = width(left, q);
    p.width_right_m = width(right, q);
  }
  track.centerline = std::move(cl);
  track.centerline_closed = closed;
}

}  // namespace shark::tracks
