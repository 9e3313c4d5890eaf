// Small planar geometry helpers shared by the tracks module (internal: not
// used outside tracks/).
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <vector>

#include "tracks/track.h"

namespace shark::tracks::geom {

using Vec2 = Eigen::Vector2d;

inline double cross(const Vec2& a, const Vec2& b) { return a.x() * b.y() - a.y() * b.x(); }

// Closest point on segment ab to p; t in [0, 1] is the parameter along ab.
Vec2 closest_on_segment(const Vec2& a, const Vec2& b, const Vec2& p, double* t = nullptr);

// Distance from p to a polyline (closed: the last point connects to the first).
double distance_to_polyline(const std::vector<Vec2>& line, bool closed, const Vec2& p);

// Closest point on a polyline (closed: including the closing segment).
Vec2 closest_on_polyline(const std::vector<Vec2>& line, bool closed, const Vec2& p);

// Proper or touching intersection of segments ab and cd; *where receives the point.
bool segments_intersect(const Vec2& a, const Vec2& b, const Vec2& c, const Vec2& d,
                        Vec2* where = nullptr);

// Length of a polyline (closed: including the closing segment).
double polyline_length(const std::vector<Vec2>& line, bool closed);

// Points every `spacing` metres along a polyline (the last spacing adjusted so
// the points are evenly spread); closed: the closing segment is included and the
// first point is not repeated at the end.
std::vector<Vec2> sample_polyline(const std::vector<Vec2>& line, bool closed, double spacing);

// The left (side = +1) or right (side = -1) boundary of a centerline: each
// point moved by its width along the normal.
std::vector<Vec2> offset_curve(const std::vector<CenterlinePoint>& cl, bool closed, int side);

// A closed loop that is a smooth centerline: builds the full track (cones on
// both boundaries every <= cone_spacing, two big orange cones per side at the
// start line at s = 0, start pose start_back_m behind the line, start/finish gate).
Track track_from_loop(const std::string& name, const std::vector<CenterlinePoint>& centerline,
                      double cone_spacing_m, ColorScheme scheme, double start_back_m);

// Skidpad route in a local frame: crossing point X, driving direction d (unit),
// centerline radius r: entry lane, right circle twice (clockwise), left circle
// twice (counter-clockwise), exit lane. Widths set to half_width on both sides.
std::vector<CenterlinePoint> skidpad_route(const Vec2& X, const Vec2& d, double r, double entry_m,
                                           double exit_m, double half_width, double spacing_m);

// A gate across the centerline at the point nearest to arc length s (half
// length: widths plus margin).
Gate gate_at(const std::vector<CenterlinePoint>& cl, double s_m, double margin_m);

}  // namespace shark::tracks::geom
