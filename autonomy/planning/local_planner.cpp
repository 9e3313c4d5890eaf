#include "autonomy/planning/local_planner.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include "common/math.h"

namespace shark::autonomy {

namespace {

bool is_orange(ObservedColor c) {
  return c == ObservedColor::SmallOrange || c == ObservedColor::BigOrange;
}

}  // namespace

bool LocalPlanner::update(const VehicleStateEstimate& state, const ConeObservations& frame) {
  const double c = std::cos(state.yaw_rad), s = std::sin(state.yaw_rad);
  const double now = frame.stamp_s;

  // 1. Memory in world frame: forget old cones, merge re-seen ones.
  // Cones far away or well behind are dropped too, so memory stays small.
  const double keep2 = (cfg_.max_range_m + 10.0) * (cfg_.max_range_m + 10.0);
  std::erase_if(memory_, [&](const Remembered& m) {
    const double dx = m.x_m - state.x_m, dy = m.y_m - state.y_m;
    return m.stamp_s < now - cfg_.memory_s || dx * dx + dy * dy > keep2 || c * dx + s * dy < -5.0;
  });
  const double merge2 = cfg_.merge_radius_m * cfg_.merge_radius_m;
  const auto boundary = [](ObservedColor k) {
    return k == ObservedColor::Left || k == ObservedColor::Right;
  };
  for (const ConeObservation& o : frame.cones) {
    if (o.color == ObservedColor::Unknown) continue;
    const double wx = state.x_m + c * o.x_m - s * o.y_m;
    const double wy = state.y_m + s * o.x_m + c * o.y_m;
    // Evidence for the left side: the classifier's p_left - p_right, or +-1
    // for a colour given without probabilities.
    const double vote = o.p_left + o.p_right > 0.0       ? o.p_left - o.p_right
                        : o.color == ObservedColor::Left ? 1.0
                                                         : -1.0;
    bool merged = false;
    for (Remembered& m : memory_) {
      const double dx = m.x_m - wx, dy = m.y_m - wy;
      // Two cones of one frame are two cones (big orange ones stand 0.6 m apart).
      if (m.stamp_s == now || dx * dx + dy * dy >= merge2) continue;
      // The same cone seen again.
      m.x_m = wx, m.y_m = wy, m.stamp_s = now;
      ++m.hits;
      if (boundary(o.color)) m.side_votes += vote;
      if (cfg_.fused_input) {
        m.color = o.color;
      } else if (is_orange(o.color)) {
        m.color = o.color;  // orange is told by size, surer than a side guess
      } else if (boundary(m.color) && m.color != o.color) {
        // The classifier changed its mind: the side with more evidence wins.
        m.color = m.side_votes >= 0.0 ? ObservedColor::Left : ObservedColor::Right;
      }
      merged = true;
      break;
    }
    if (!merged) memory_.push_back({wx, wy, now, o.color, boundary(o.color) ? vote : 0.0});
  }

  // Working set: cones near the car and not well behind it.
  cones_.clear();
  auto body_x = [&](double x, double y) { return c * (x - state.x_m) + s * (y - state.y_m); };
  auto body_y = [&](double x, double y) { return -s * (x - state.x_m) + c * (y - state.y_m); };
  const double range2 = cfg_.max_range_m * cfg_.max_range_m;
  for (const Remembered& m : memory_) {
    const double dx = m.x_m - state.x_m, dy = m.y_m - state.y_m;
    if (m.hits < cfg_.min_sightings) continue;
    if (dx * dx + dy * dy > range2 || body_x(m.x_m, m.y_m) < -3.0) continue;
    if (m.color == ObservedColor::Left) cones_.push_back({m.x_m, m.y_m, 0, false, m.hits});
    if (m.color == ObservedColor::Right) cones_.push_back({m.x_m, m.y_m, 1, false, m.hits});
  }
  // Orange cones join the side whose boundary passes nearest: the distance
  // to a boundary cone, or to the line from one to its nearest neighbour of
  // the same side either way (at most orange_boundary_span_m apart),
  // extended by one chord past either end: a gate's orange cones stand in a
  // gap of their boundary, whose far end may be out of sight. Only
  // neighbours: a longer chord of a bend, extended, crosses the track. All
  // remembered boundary cones count, those up to 5 m behind the car too. The
  // nearest single cone misled at a gate, where a misplaced cone of the
  // other side can stand nearer than the gap's ends (camera_cones_test_field
  // seed 9). One standing next to a boundary cone is ignored; with no
  // boundary within max_pair_distance_m, the car's side; one seen as a
  // boundary cone with orange_side_votes of evidence, that side.
  sides_.clear();
  chords_.clear();
  const bool any_orange = std::any_of(memory_.begin(), memory_.end(),
                                      [](const Remembered& m) { return is_orange(m.color); });
  for (const Remembered& m : memory_)
    if (any_orange && boundary(m.color) && m.hits >= cfg_.min_sightings)
      sides_.push_back({m.x_m, m.y_m, m.color == ObservedColor::Left ? 0 : 1, false});
  const double span2 = cfg_.orange_boundary_span_m * cfg_.orange_boundary_span_m;
  // The nearest same-side cone of sides_[i] within the span (sides_.size()
  // if none), only among those on the far side of (fx, fy) when given.
  auto neighbour = [&](std::size_t i, double fx, double fy) {
    const WorkCone& a = sides_[i];
    std::size_t best = sides_.size();
    double best_d2 = span2;
    for (std::size_t j = 0; j < sides_.size(); ++j) {
      const WorkCone& b = sides_[j];
      const double ex = b.x - a.x, ey = b.y - a.y, d2 = ex * ex + ey * ey;
      if (j == i || b.side != a.side || d2 <= 1e-12 || d2 > best_d2) continue;
      if ((fx != 0.0 || fy != 0.0) && ex * fx + ey * fy >= 0.0) continue;
      best_d2 = d2;
      best = j;
    }
    return best;
  };
  for (std::size_t i = 0; i < sides_.size(); ++i) {
    const std::size_t first = neighbour(i, 0.0, 0.0);
    if (first == sides_.size()) continue;
    chords_.push_back({i, first});
    const std::size_t second =
        neighbour(i, sides_[first].x - sides_[i].x, sides_[first].y - sides_[i].y);
    if (second != sides_.size()) chords_.push_back({i, second});
  }
  for (const Remembered& m : memory_) {
    if (!is_orange(m.color) || m.hits < cfg_.min_sightings) continue;
    const double dx = m.x_m - state.x_m, dy = m.y_m - state.y_m;
    if (dx * dx + dy * dy > range2 || body_x(m.x_m, m.y_m) < -3.0) continue;
    double nearest = std::numeric_limits<double>::infinity();
    double to_side[2] = {nearest, nearest};
    for (const WorkCone& a : sides_) {
      const double d = norm2d(a.x - m.x_m, a.y - m.y_m);
      nearest = std::min(nearest, d);
      to_side[a.side] = std::min(to_side[a.side], d);
    }
    for (const auto& [i, j] : chords_) {
      const WorkCone& a = sides_[i];
      const double ux = sides_[j].x - a.x, uy = sides_[j].y - a.y, len2 = ux * ux + uy * uy;
      // The nearest point of the chord extended by one chord each way: a
      // cone just past an extension's end is still measured (to that end)
      // rather than dropped, so no cone flips side on a few millimetres.
      const double t = std::clamp(((m.x_m - a.x) * ux + (m.y_m - a.y) * uy) / len2, -1.0, 2.0);
      to_side[a.side] =
          std::min(to_side[a.side], norm2d(a.x + t * ux - m.x_m, a.y + t * uy - m.y_m));
    }
    if (nearest < 0.8) continue;
    int side = to_side[0] <= to_side[1] ? 0 : 1;
    if (std::min(to_side[0], to_side[1]) > cfg_.max_pair_distance_m)
      side = body_y(m.x_m, m.y_m) >= 0.0 ? 0 : 1;
    if (std::abs(m.side_votes) >= cfg_.orange_side_votes) side = m.side_votes > 0.0 ? 0 : 1;
    cones_.push_back({m.x_m, m.y_m, side, false, m.hits});
  }

  // 2. Pairs: each cone with its nearest cone of the other side.
  mids_.clear();
  for (std::size_t i = 0; i < cones_.size(); ++i) {
    std::size_t best_j = cones_.size();
    double best = std::numeric_limits<double>::infinity();
    for (std::size_t j = 0; j < cones_.size(); ++j) {
      if (cones_[j].side == cones_[i].side) continue;
      const double d = norm2d(cones_[j].x - cones_[i].x, cones_[j].y - cones_[i].y);
      if (d < best) best = d, best_j = j;
    }
    if (best_j == cones_.size() || best < cfg_.min_pair_distance_m ||
        best > cfg_.max_pair_distance_m)
      continue;
    // A cone whose partner is unseen would pair diagonally with the next one:
    // the pair must cross the boundary (tangent = nearest same-side cone) at
    // no more than pair_max_skew_rad from its normal.
    {
      const WorkCone& a = cones_[i];
      double nb = 7.0, tx = 0.0, ty = 0.0;
      for (const WorkCone& o : cones_) {
        if (o.side != a.side || &o == &a) continue;
        const double d = norm2d(o.x - a.x, o.y - a.y);
        if (d > 1e-6 && d < nb) nb = d, tx = (o.x - a.x) / d, ty = (o.y - a.y) / d;
      }
      const double px = (cones_[best_j].x - a.x) / best, py = (cones_[best_j].y - a.y) / best;
      if (std::abs(px * tx + py * ty) > std::sin(cfg_.pair_max_skew_rad)) continue;
    }
    cones_[i].paired = cones_[best_j].paired = true;
    const WorkCone& l = cones_[i].side == 0 ? cones_[i] : cones_[best_j];
    const WorkCone& r = cones_[i].side == 0 ? cones_[best_j] : cones_[i];
    const double mx = 0.5 * (l.x + r.x), my = 0.5 * (l.y + r.y);
    bool dup = false;
    for (const Node& m : mids_) dup = dup || norm2d(m.x - mx, m.y - my) < 1.0;
    if (dup) continue;
    // Track direction: L - R turned by -90 deg (left cone on the left).
    const double lx = l.x - r.x, ly = l.y - r.y, len = norm2d(lx, ly);
    mids_.push_back({mx, my, ly / len, -lx / len, 0.5 * len, 0.5 * len, false});
  }

  // One-side offset: the half width seen in this frame's pairs, else the default.
  double offset = cfg_.single_side_offset_m;
  if (!mids_.empty()) {
    double sum = 0.0;
    for (const Node& m : mids_) sum += m.wl;
    offset = sum / static_cast<double>(mids_.size());
  }

  // 3. Greedy walk from the car.
  walk_.clear();
  double cx = state.x_m, cy = state.y_m, dx = c, dy = s;
  const double cos_turn = std::cos(cfg_.max_turn_rad);
  while (static_cast<int>(walk_.size()) < cfg_.max_points) {
    const bool first = walk_.empty();
    // The first point may sit beside or just behind the car (from memory).
    const double min_progress = first ? -1.5 : 0.3;
    const double max_step = first ? cfg_.max_first_step_m : cfg_.max_step_m;
    Node* best = nullptr;
    double best_d = std::numeric_limits<double>::infinity();
    for (Node& m : mids_) {
      if (m.used) continue;
      const double ex = m.x - cx, ey = m.y - cy, d = norm2d(ex, ey);
      const double progress = ex * dx + ey * dy;
      if (d > max_step || progress < min_progress || d >= best_d) continue;
      const bool turn_ok = (first && d < 2.0) || progress > cos_turn * d;
      if (!turn_ok || m.tx * dx + m.ty * dy < 0.0) continue;
      best = &m;
      best_d = d;
    }
    Node single{};
    if (best == nullptr) {
      // One side only: offset an unpaired boundary cone towards the inside.
      for (const WorkCone& k : cones_) {
        if (k.paired) continue;
        double tx = dx, ty = dy, nb = std::numeric_limits<double>::infinity();
        // The boundary's direction there: towards the nearest same-side cone
        // within 7 m, not one a single frame showed beside a cone seen more
        // often (LiDAR test field seed 50: a one-frame ghost 1.1 m outside a
        // left cone set its tangent across the lane and the offset point on
        // the left boundary, and the car left the track).
        const int min_hits = std::min(k.hits, 2);
        for (const WorkCone& o : cones_) {
          if (&o == &k || o.side != k.side || o.hits < min_hits) continue;
          const double d = norm2d(o.x - k.x, o.y - k.y);
          if (d > 1e-6 && d < 7.0 && d < nb) nb = d, tx = (o.x - k.x) / d, ty = (o.y - k.y) / d;
        }
        if (tx * dx + ty * dy < 0.0) tx = -tx, ty = -ty;
        const double sgn = k.side == 0 ? -1.0 : 1.0;  // left cone: inside is to the right
        const double px = k.x - sgn * ty * offset;
        const double py = k.y + sgn * tx * offset;
        const double ex = px - cx, ey = py - cy, d = norm2d(ex, ey);
        const double progress = ex * dx + ey * dy;
        if (d > max_step || progress < std::max(min_progress, 0.3) || d >= best_d) continue;
        if (progress < cos_turn * d) continue;
        bool near_used = false;
        for (const Node& w : walk_) near_used = near_used || norm2d(w.x - px, w.y - py) < 1.0;
        if (near_used) continue;
        single = {px, py, tx, ty, offset, offset, false};
        best_d = d;
      }
      if (!std::isfinite(best_d)) break;
      best = &single;
    }
    best->used = true;
    if (!first || best_d >= 2.0) {
      dx = (best->x - cx) / best_d;
      dy = (best->y - cy) / best_d;
    } else if (best->tx != 0.0 || best->ty != 0.0) {
      dx = best->tx;
      dy = best->ty;
    }
    cx = best->x;
    cy = best->y;
    walk_.push_back(*best);
  }

  path_.clear();
  if (walk_.size() < 2) return false;

  // 4. Spline through the walk, sampled finely, then resampled by arc length.
  fine_.clear();
  fine_s_.clear();
  const std::size_t nw = walk_.size();
  for (std::size_t i = 0; i + 1 < nw; ++i) {
    double p[4][2];
    p[1][0] = walk_[i].x, p[1][1] = walk_[i].y;
    p[2][0] = walk_[i + 1].x, p[2][1] = walk_[i + 1].y;
    // Phantom end points by quadratic extrapolation, so the end segments keep
    // the walk's curvature instead of flattening to a chord.
    auto wx = [&](std::size_t j) { return walk_[j].x; };
    auto wy = [&](std::size_t j) { return walk_[j].y; };
    if (i > 0) {
      p[0][0] = wx(i - 1), p[0][1] = wy(i - 1);
    } else if (nw >= 3) {
      p[0][0] = 3 * wx(0) - 3 * wx(1) + wx(2), p[0][1] = 3 * wy(0) - 3 * wy(1) + wy(2);
    } else {
      p[0][0] = 2 * p[1][0] - p[2][0], p[0][1] = 2 * p[1][1] - p[2][1];
    }
    if (i + 2 < nw) {
      p[3][0] = wx(i + 2), p[3][1] = wy(i + 2);
    } else if (nw >= 3) {
      p[3][0] = 3 * wx(i + 1) - 3 * wx(i) + wx(i - 1);
      p[3][1] = 3 * wy(i + 1) - 3 * wy(i) + wy(i - 1);
    } else {
      p[3][0] = 2 * p[2][0] - p[1][0], p[3][1] = 2 * p[2][1] - p[1][1];
    }
    const double len = norm2d(p[2][0] - p[1][0], p[2][1] - p[1][1]);
    const int m = std::max(2, static_cast<int>(std::ceil(len / 0.1)));
    for (int j = (i == 0 ? 0 : 1); j <= m; ++j) {
      const double u = static_cast<double>(j) / m;
      double q[2];
      catmull_rom(p, u, q);
      const double wl = walk_[i].wl + u * (walk_[i + 1].wl - walk_[i].wl);
      const double wr = walk_[i].wr + u * (walk_[i + 1].wr - walk_[i].wr);
      const double sc =
          fine_.empty() ? 0.0
                        : fine_s_.back() + norm2d(q[0] - fine_.back().x_m, q[1] - fine_.back().y_m);
      fine_.push_back({q[0], q[1], wl, wr});
      fine_s_.push_back(sc);
    }
  }
  const double total = fine_s_.back();
  std::size_t k = 0;
  for (double sp = 0.0; sp <= total + 1e-9; sp += cfg_.path_spacing_m) {
    while (k + 2 < fine_.size() && fine_s_[k + 1] < sp) ++k;
    const double span = fine_s_[k + 1] - fine_s_[k];
    const double w = span > 1e-12 ? std::clamp((sp - fine_s_[k]) / span, 0.0, 1.0) : 0.0;
    const PathPoint& a = fine_[k];
    const PathPoint& b = fine_[k + 1];
    path_.push_back({a.x_m + w * (b.x_m - a.x_m), a.y_m + w * (b.y_m - a.y_m),
                     a.width_left_m + w * (b.width_left_m - a.width_left_m),
                     a.width_right_m + w * (b.width_right_m - a.width_right_m)});
  }
  return path_.size() >= 2;
}

}  // namespace shark::autonomy
