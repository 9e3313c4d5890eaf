// The whole track's centerline from the cone map, once the first lap has
// closed it (paper §II-D/E: after the first lap the MPC follows the mapped
// track's centerline with a speed profile from its curvature).
//   1. Delaunay triangulation of the mapped boundary cones (OpenCV's
//      Subdiv2D); every edge joining a left and a right cone whose length is
//      within [min_pair_distance_m, max_pair_distance_m] gives a midpoint
//      with the half widths to either cone. Orange cones take no part.
//   2. A walk from the start pose along its heading: the nearest unused
//      midpoint ahead within max_step_m whose direction turns by less than
//      max_turn_rad (so the walk does not jump across a hairpin) and whose
//      gate crosses the way ahead with its left cone on the left (within
//      pair_max_skew_rad of the walk heading's normal: a gate made of two cones of
//      one side, one of them miscoloured, runs along the way and is skipped).
//      Where no gate fits within max_step_m the walk looks again up to
//      bridge_step_m with the same tests: the start line's big orange cones
//      make no gates and stand in a gap of up to ~8 m between boundary cones
//      (FSO20, the stock and generated layouts), as does a missed pair. The
//      gate test keeps a bridged step off the other leg of a hairpin, whose
//      gates have their left cone on the wrong side.
//   3. Lap closure: the walk is a lap when, after at least min_lap_m, its
//      first point lies within closure_distance_m, within max_turn_rad of
//      its heading and nearer than any unused midpoint ahead (the gap over
//      the start line's orange cones is bridged so).
//   4. A closed centripetal Catmull-Rom spline through the walk, resampled
//      every spacing_m, each point re-centred between the two boundaries,
//      then a Savitzky-Golay filter (+-smooth_m); widths to each side's
//      boundary. A boundary between two cones is the blend of the arcs
//      through them and the next cone of the side either way (a chord would
//      lie a sagitta inside a bend's boundary).
// And the paper's round trip of the map through geodetic coordinates
// (GeographicLib's local tangent plane at the track origin).
#pragma once

#include <optional>
#include <vector>

#include "autonomy/io.h"
#include "autonomy/mapping/cone_grid_map.h"

namespace shark::autonomy {

struct MapCenterlineConfig {
  double min_pair_distance_m = 2.0;  // [m] left-right edge length accepted as a gate
  double max_pair_distance_m = 6.5;  // [m]
  double max_step_m = 6.0;           // [m] largest gap between midpoints along the walk
  double bridge_step_m = 12.0;       // [m] ... where no gate lies within max_step_m
  double first_step_max_m = 15.0;    // [m] from the start pose (the start line's orange
                                     // cones make no gates)
  double max_turn_rad = 1.0;         // [rad] largest heading change from one step to the next
  double pair_max_skew_rad = 0.9;    // [rad] largest angle of a gate from the heading's normal
                                     // (diagonal gates of the triangulation reach ~0.8)
  double closure_distance_m = 12.0;  // [m] back this close to the first midpoint, heading
                                     // to it, nothing nearer ahead: a lap (bridges the
                                     // start line's orange cones)
  double min_lap_m = 40.0;           // [m] shortest lap accepted
  double spacing_m = 0.5;            // [m] resampled spacing
  double smooth_m = 4.0;             // [m] Savitzky-Golay half window along the line
};

struct MapCenterline {
  std::vector<PathPoint> points;  // world frame, closed (the last joins the first)
  double length_m = 0.0;
  std::size_t gates = 0;  // midpoints the walk used
};

// nullopt when the mapped cones do not (yet) close a lap.
std::optional<MapCenterline> centerline_from_map(const std::vector<MappedCone>& cones,
                                                 double start_x_m, double start_y_m,
                                                 double start_yaw_rad,
                                                 const MapCenterlineConfig& cfg = {});

struct GeoPoint {
  double lat_deg = 0.0, lon_deg = 0.0;
};
// World (local east-north) -> WGS84 and back at the given origin (altitude 0).
std::vector<GeoPoint> to_geodetic(const std::vector<PathPoint>& path, double origin_lat_deg,
                                  double origin_lon_deg);
std::vector<PathPoint> from_geodetic(const std::vector<GeoPoint>& geo,
                                     const std::vector<PathPoint>& widths_from,
                                     double origin_lat_deg, double origin_lon_deg);

}  // namespace shark::autonomy
