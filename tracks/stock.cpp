#include "tracks/stock.h"

#include <cmath>
#include <numbers>
#include <stdexcept>

#include <Eigen/Dense>

#include "tracks/geometry.h"

namespace shark::tracks {

using geom::Vec2;

namespace {

constexpr double kPi = std::numbers::pi;
constexpr double kSpacing = 0.5;  // centerline sample spacing [m]

// Paper Fig. 12 test field: a circle of 15 m centerline radius, 4 m wide, 19
// cone pairs (94.2 m / 19 = 4.96 m apart), driven counter-clockwise so the Left
// cones are the inner ring. Centre (0, 15): the start line is at the origin,
// crossed heading +x.
Track test_field(ColorScheme scheme) {
  constexpr double R = 15.0, half = 2.0;
  constexpr int pairs = 19;
  const Vec2 centre(0.0, R);
  std::vector<CenterlinePoint> raw;
  const int dense = 2000;
  for (int k = 0; k < dense; ++k) {
    const double phi = -kPi / 2.0 + 2.0 * kPi * k / dense;
    CenterlinePoint p;
    p.x_m = centre.x() + R * std::cos(phi);
    p.y_m = centre.y() + R * std::sin(phi);
    p.width_left_m = half;
    p.width_right_m = half;
    raw.push_back(p);
  }
  Track t;
  t.name = "test_field";
  t.kind = TrackKind::Loop;
  t.scheme = scheme;
  t.centerline = resample_centerline(raw, true, kSpacing);
  t.centerline_closed = true;
  // Pair 0 stands on the start line; its place is taken by two big orange
  // cones per side, 0.3 m before and after the line.
  for (ConeRole role : {ConeRole::Left, ConeRole::Right}) {
    const double r = role == ConeRole::Left ? R - half : R + half;
    for (int k = 1; k < pairs; ++k) {
      const double phi = -kPi / 2.0 + 2.0 * kPi * k / pairs;
      t.cones.push_back({centre.x() + r * std::cos(phi), centre.y() + r * std::sin(phi), role});
    }
  }
  for (double r : {R - half, R + half})
    for (double ds : {-0.3, 0.3}) {
      const double phi = -kPi / 2.0 + ds / r;
      t.cones.push_back(
          {centre.x() + r * std::cos(phi), centre.y() + r * std::sin(phi), ConeRole::BigOrange});
    }
  // Start 3 m before the line, on the centerline, tangent to it.
  const double phi0 = -kPi / 2.0 - 3.0 / R;
  t.start = {centre.x() + R * std::cos(phi0), centre.y() + R * std::sin(phi0), phi0 + kPi / 2.0};
  t.start_finish.a = Vec2(0.0, half + 1.0);
  t.start_finish.b = Vec2(0.0, -half - 1.0);
  return t;
}

// FS acceleration (D5): 75 m from the start line (x = 0) to the finish gate,
// 3 m wide, cones every 5 m, big orange at both lines, then a 100 m stop zone
// marked with small orange cones. The car starts 2 m behind the line.
Track acceleration(ColorScheme scheme) {
  constexpr double half = 1.5, finish = 75.0, stop = 100.0, behind = 5.0;
  Track t;
  t.name = "acceleration";
  t.kind = TrackKind::Acceleration;
  t.scheme = scheme;
  t.stop_zone_m = stop;
  std::vector<CenterlinePoint> raw(2);
  raw[0].x_m = -behind;
  raw[1].x_m = finish + stop;
  for (auto& p : raw) p.width_left_m = p.width_right_m = half;
  t.centerline = resample_centerline(raw, false, kSpacing);
  t.centerline_closed = false;
  for (ConeRole role : {ConeRole::Left, ConeRole::Right}) {
    const double y = role == ConeRole::Left ? half : -half;
    for (double x = 5.0; x < finish - 1.0; x += 5.0) t.cones.push_back({x, y, role});
  }
  for (double x0 : {0.0, finish})
    for (double y : {half, -half})
      for (double dx : {-0.3, 0.3}) t.cones.push_back({x0 + dx, y, ConeRole::BigOrange});
  for (double y : {half, -half})
    for (double x = finish + 5.0; x <= finish + stop + 1e-9; x += 5.0)
      t.cones.push_back({x, y, ConeRole::SmallOrange});
  // Close the end of the stop zone.
  for (double y : {-0.5, 0.5}) t.cones.push_back({finish + stop, y, ConeRole::SmallOrange});
  t.start = {-2.0, 0.0, 0.0};
  t.start_finish.a = Vec2(finish, half + 1.0);
  t.start_finish.b = Vec2(finish, -half - 1.0);
  Gate start_line;
  start_line.a = Vec2(0.0, half + 1.0);
  start_line.b = Vec2(0.0, -half - 1.0);
  t.sectors.push_back(start_line);
  return t;
}

// FS skidpad: circle centres 18.25 m apart, inner diameter 15.25 m, 3 m lane,
// so the centerline radius is 9.125 m. Cars drive along +x through the
// crossing point (origin); right circle centre (0, -9.125), left (0, +9.125).
// Roles as seen by the driver: on the right circle (clockwise) the outer ring
// is on the left, the inner ring on the right; on the left circle
// (counter-clockwise) the inner ring is on the left, the outer on the right.
// So Left = right-circle outer + left-circle inner, which is also FSG's blue.
Track skidpad(ColorScheme scheme) {
  constexpr double rc = 9.125, rin = 7.625, rout = 10.625, half = 1.5;
  const Vec2 cr(0.0, -rc), cl(0.0, rc);
  Track t;
  t.name = "skidpad";
  t.kind = TrackKind::Skidpad;
  t.scheme = scheme;
  t.centerline = geom::skidpad_route(Vec2(0, 0), Vec2(1, 0), rc, 15.0, 20.0, half, kSpacing);
  t.centerline_closed = false;
  // Ring cones in driving order: right circle clockwise from its top,
  // left circle counter-clockwise from its bottom.
  auto ring = [&](const Vec2& c, double r, int n, double phi0, double sign, const Vec2& other,
                  ConeRole role) {
    for (int k = 0; k < n; ++k) {
      const double phi = phi0 + sign * 2.0 * kPi * k / n;
      const Vec2 p = c + r * Vec2(std::cos(phi), std::sin(phi));
      // Outer-ring cones inside the other circle's lane would block it.
      if ((p - other).norm() < rout + 0.5) continue;
      t.cones.push_back({p.x(), p.y(), role});
    }
  };
  ring(cr, rout, 16, kPi / 2.0, -1.0, cl, ConeRole::Left);
  ring(cl, rin, 16, -kPi / 2.0, +1.0, Vec2(1e9, 1e9), ConeRole::Left);
  ring(cr, rin, 16, kPi / 2.0, -1.0, Vec2(1e9, 1e9), ConeRole::Right);
  ring(cl, rout, 16, -kPi / 2.0, +1.0, cr, ConeRole::Right);
  // Entry and exit lanes.
  for (double x : {-15.0, -10.0, 10.0, 15.0, 20.0})
    for (double y : {half, -half}) t.cones.push_back({x, y, ConeRole::SmallOrange});
  for (double y : {-0.5, 0.5}) t.cones.push_back({20.0, y, ConeRole::SmallOrange});
  // Timing line at the crossing point.
  for (double x : {-1.3, 1.3})
    for (double y : {2.0, -2.0}) t.cones.push_back({x, y, ConeRole::BigOrange});
  t.start = {-12.0, 0.0, 0.0};
  t.start_finish.a = Vec2(0.0, half);
  t.start_finish.b = Vec2(0.0, -half);
  return t;
}

// Autocross layouts from straights and arcs. Each element: length and
// curvature; the two straights marked `free` get the lengths that close the
// loop (a 2x2 linear solve), so a layout is a short list.
struct Piece {
  double length_m;
  double radius_m;  // 0 = straight; + left turn, - right turn
  double turn_deg;  // arcs: turn angle (length then follows)
  bool free;
};

Track from_pieces(const std::string& name, std::vector<Piece> pieces, ColorScheme scheme) {
  // Headings along the pieces do not depend on the straight lengths, so the
  // end point is linear in the two free lengths.
  auto end_point = [&](const std::vector<Piece>& ps) {
    Vec2 p(0, 0);
    double h = 0.0;
    for (const auto& pc : ps) {
      if (pc.radius_m == 0.0) {
        p += pc.length_m * Vec2(std::cos(h), std::sin(h));
      } else {
        const double dh = pc.turn_deg * kPi / 180.0 * (pc.radius_m > 0 ? 1.0 : -1.0);
        const double r = pc.radius_m;
        // Arc: centre to the left (r > 0) or right.
        const Vec2 c = p + r * Vec2(-std::sin(h), std::cos(h));
        h += dh;
        p = c - r * Vec2(-std::sin(h), std::cos(h));
      }
    }
    return std::pair<Vec2, double>(p, h);
  };
  std::vector<std::size_t> fi;
  for (std::size_t i = 0; i < pieces.size(); ++i)
    if (pieces[i].free) fi.push_back(i);
  if (fi.size() != 2) throw std::logic_error("layout needs two free straights");
  for (auto i : fi) pieces[i].length_m = 0.0;
  const Vec2 base = end_point(pieces).first;
  Eigen::Matrix2d A;
  for (int k = 0; k < 2; ++k) {
    auto ps = pieces;
    ps[fi[static_cast<std::size_t>(k)]].length_m = 1.0;
    A.col(k) = end_point(ps).first - base;
  }
  const Vec2 len = A.colPivHouseholderQr().solve(-base);
  if (len.x() < 0.0 || len.y() < 0.0)
    throw std::logic_error("layout " + name + " does not close with positive straights");
  pieces[fi[0]].length_m = len.x();
  pieces[fi[1]].length_m = len.y();
  // Dense samples along the pieces.
  std::vector<CenterlinePoint> raw;
  Vec2 p(0, 0);
  double h = 0.0;
  const double step = 0.05;
  auto push = [&](const Vec2& q) {
    CenterlinePoint c;
    c.x_m = q.x();
    c.y_m = q.y();
    c.width_left_m = c.width_right_m = 1.75;
    raw.push_back(c);
  };
  for (const auto& pc : pieces) {
    if (pc.radius_m == 0.0) {
      const int n = std::max(1, static_cast<int>(std::ceil(pc.length_m / step)));
      const Vec2 d(std::cos(h), std::sin(h));
      for (int k = 0; k < n; ++k) push(p + (pc.length_m * k / n) * d);
      p += pc.length_m * d;
    } else {
      const double r = pc.radius_m;
      const double dh = pc.turn_deg * kPi / 180.0 * (r > 0 ? 1.0 : -1.0);
      const Vec2 c = p + r * Vec2(-std::sin(h), std::cos(h));
      const int n = std::max(1, static_cast<int>(std::ceil(std::abs(r * dh) / step)));
      for (int k = 0; k < n; ++k) {
        const double hk = h + dh * k / n;
        push(c - r * Vec2(-std::sin(hk), std::cos(hk)));
      }
      h += dh;
      p = c - r * Vec2(-std::sin(h), std::cos(h));
    }
  }
  const auto cl = resample_centerline(raw, true, kSpacing);
  return geom::track_from_loop(name, cl, 4.0, scheme, 6.0);
}

Track autocross(const std::string& name, ColorScheme scheme) {
  // S = straight (length), A = arc (radius, turn deg; + left).
  auto S = [](double len, bool free = false) { return Piece{len, 0.0, 0.0, free}; };
  auto A = [](double r, double deg) { return Piece{0.0, r, deg, false}; };
  std::vector<Piece> ps;
  if (name == "autocross_a") {
    // Counter-clockwise: long straights, then an S of two 7 m hairpins.
    ps = {S(0, true), A(20, 90),  S(0, true), A(10, 90), S(30), A(7, 180),
          S(10),      A(-7, 180), S(30),      A(12, 90), S(20), A(15, 90)};
  } else if (name == "autocross_b") {
    // Clockwise: a slalom on the first straight, a double hairpin at the bottom.
    ps = {S(0, true), A(12, 30),  A(-12, 60), A(12, 30), S(15),
          A(-12, 90), S(0, true), A(-10, 90), S(35),     A(-7, 180),
          A(7, 180),  S(20),      A(-12, 90), S(10),     A(-12, 90)};
  } else {
    // Counter-clockwise: a decreasing-radius corner, a chicane, a long straight.
    ps = {S(0, true), A(30, 45), A(15, 45), A(8, 90),   S(30),     A(-10, 45),
          A(10, 45),  S(15),     A(14, 45), S(0, true), A(12, 135)};
  }
  return from_pieces(name, ps, scheme);
}

}  // namespace

std::vector<std::string> stock_track_names() {
  return {"test_field", "acceleration", "skidpad", "autocross_a", "autocross_b", "autocross_c"};
}

Track stock_track(const std::string& name, ColorScheme scheme) {
  if (name == "test_field") return test_field(scheme);
  if (name == "acceleration") return acceleration(scheme);
  if (name == "skidpad") return skidpad(scheme);
  if (name == "autocross_a" || name == "autocross_b" || name == "autocross_c")
    return autocross(name, scheme);
  std::string known;
  for (const auto& n : stock_track_names()) known += (known.empty() ? "" : ", ") + n;
  throw std::runtime_error("unknown stock track '" + name + "' (known: " + known + ")");
}

}  // namespace shark::tracks
