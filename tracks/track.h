// Track model: boundary cones, start pose, gates, centerline and geodetic
// origin. A Track is built once (stock, file, generator) and then only read.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

namespace shark::tracks {

// What a cone means on the track; the colour a camera would see follows from
// the track's ColorScheme (see cone_color()).
enum class ConeRole {
  Left,         // left boundary
  Right,        // right boundary
  SmallOrange,  // entry/exit lanes, skidpad/acceleration markings
  BigOrange,    // start/finish and timekeeping marker cones
};

enum class ColorScheme {
  FSAC,  // left red, right blue (paper); orange cones as in FSG
  FSG,   // left blue, right yellow, small orange, big orange
};

enum class ConeColor { Blue, Yellow, Red, Orange, BigOrange };

// How a mission uses the layout.
enum class TrackKind {
  Loop,          // closed circuit: FSAC, autocross, trackdrive
  Acceleration,  // open straight, finish gate, stop zone
  Skidpad,       // figure of eight
};

struct Cone {
  double x_m = 0.0;
  double y_m = 0.0;
  ConeRole role = ConeRole::Left;
};

struct Pose2 {
  double x_m = 0.0;
  double y_m = 0.0;
  double yaw_rad = 0.0;  // counter-clockwise from +x (east)
};

// A gate is a line segment the car's reference point crosses.
struct Gate {
  Eigen::Vector2d a = Eigen::Vector2d::Zero();
  Eigen::Vector2d b = Eigen::Vector2d::Zero();
};

struct GeoOrigin {
  double lat_deg = 39.9575;  // a test field near Beijing (the paper's team)
  double lon_deg = 116.3087;
  double alt_m = 50.0;
};

// Reference path sampled at even arc length. For loops it is the closed
// centerline; for skidpad it is the full driven route (entry, right circle x2,
// left circle x2, exit) unrolled; for acceleration the straight plus stop zone.
struct CenterlinePoint {
  double s_m = 0.0;
  double x_m = 0.0;
  double y_m = 0.0;
  double heading_rad = 0.0;
  double curvature_1pm = 0.0;  // signed, + = turning left
  double width_left_m = 0.0;   // distance from centerline to left boundary
  double width_right_m = 0.0;  // distance from centerline to right boundary
};

struct Track {
  std::string name;
  TrackKind kind = TrackKind::Loop;
  ColorScheme scheme = ColorScheme::FSAC;
  std::vector<Cone> cones;  // every cone: boundaries in driving order, then the rest
  Pose2 start;
  Gate start_finish;          // loop: start/finish line; acceleration/skidpad: finish gate
  std::vector<Gate> sectors;  // timing gates inside a lap (may be empty)
  std::vector<CenterlinePoint> centerline;
  bool centerline_closed = true;  // last point connects back to the first
  double stop_zone_m = 0.0;       // acceleration: length of the stop zone after the finish
  GeoOrigin origin;

  double length_m() const;  // centerline length (closed: including the closing segment)
  std::vector<Eigen::Vector2d> boundary(
      ConeRole side) const;  // cone positions of one side, in order
};

ConeColor cone_color(ConeRole role, ColorScheme scheme);
const char* to_string(ConeRole role);
const char* to_string(ColorScheme scheme);
const char* to_string(TrackKind kind);
const char* to_string(ConeColor color);

// Nearest point of the reference path to p: arc length, signed lateral offset
// (+ left of the path), and the index of the segment start. Linear scan; use
// CenterlineTracker in loops.
struct PathProjection {
  double s_m = 0.0;
  double lateral_m = 0.0;
  double heading_rad = 0.0;
  double width_left_m = 0.0;
  double width_right_m = 0.0;
  std::size_t segment = 0;
};
PathProjection project(const std::vector<CenterlinePoint>& path, bool closed,
                       const Eigen::Vector2d& p);
// Searches only a window around the previous segment (the car moves
// continuously), falling back to a full scan when the window result is far.
PathProjection project_near(const std::vector<CenterlinePoint>& path, bool closed,
                            const Eigen::Vector2d& p, std::size_t hint, std::size_t window = 40);

// Fills s, heading, curvature of a centerline whose x, y (and widths) are set,
// resampling it to an even spacing. closed: the polyline is a loop.
std::vector<CenterlinePoint> resample_centerline(const std::vector<CenterlinePoint>& raw,
                                                 bool closed, double spacing_m);

// Derives the centerline and widths from the boundary cones (for imported
// files that only carry cones). Throws std::runtime_error if the boundaries
// cannot be paired.
void derive_centerline(Track& track, double spacing_m = 0.5);

}  // namespace shark::tracks
