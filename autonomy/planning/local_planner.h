// Local centerline from observed cones: pairs left/right boundary cones seen
// in the body frame, takes their midpoints, orders them ahead of the car and
// smooths them into a path in world frame.
//   1. cones -> world frame with the state; a short memory (memory_s) bridges
//      frames; a re-seen cone (within merge_radius_m of an entry not already
//      updated by this frame) updates its entry: seen
//      orange once it stays orange, and a boundary cone whose classified side
//      flips keeps the side with more summed evidence (p_left - p_right);
//      orange cones take the side whose boundary passes nearest (cones and
//      the lines from each to its nearest same-side neighbours, up to
//      orange_boundary_span_m apart, a chord past either end). Entries seen
//      in fewer than min_sightings frames are left out of what follows.
//   2. each Left cone pairs with its nearest Right cone (and vice versa) when
//      min_pair_distance <= d <= max_pair_distance and the pair is not skewed
//      (pair_max_skew_rad from the boundary normal); midpoints, deduplicated.
//   3. greedy walk from the car forwards: the nearest midpoint that is ahead,
//      within max_step_m (the first one within max_first_step_m), turns by
//      less than max_turn_rad and whose pair is not reversed (the other leg
//      of a hairpin); where no midpoint fits, an
//      unpaired boundary cone offset towards the inside by the mean half
//      width of this frame's pairs (single_side_offset_m when there are none).
//   4. centripetal Catmull-Rom spline through the walk, resampled every
//      path_spacing_m; widths from the pairs.
#pragma once

#include <utility>
#include <vector>

#include "autonomy/io.h"

namespace shark::autonomy {

struct PlannerConfig {
  double max_pair_distance_m = 6.5;  // left-right cone pairing limit
  double min_pair_distance_m = 2.0;
  double single_side_offset_m = 1.6;  // no pair seen at all: offset from the one boundary [m]
  double max_step_m = 6.0;            // max gap between successive path points
  // Max distance from the car to the walk's first point: a camera that does
  // not see the cones beside the car may see the first pair farther away.
  double max_first_step_m = 6.0;   // [m]
  double path_spacing_m = 0.5;     // resampled path spacing
  double memory_s = 1.0;           // keep cones seen this recently (world frame)
  double pair_max_skew_rad = 0.8;  // max angle of a pair from the boundary normal
  double max_turn_rad = 1.0;       // max heading change between successive walk steps
  double max_range_m = 30.0;       // ignore cones farther than this from the car
  double merge_radius_m = 0.7;     // a re-seen cone within this of a remembered one updates it
  // An orange cone joins the side whose boundary (its cones, and the lines
  // from each to its nearest neighbour of that side either way, up to this
  // far apart, a chord past either end: a start gate's gap) passes nearest.
  double orange_boundary_span_m = 12.0;  // [m]
  // ... unless it was seen as a boundary cone of one side with at least this
  // much summed evidence (p_left - p_right per sighting): then that side. A
  // left or right cone the detector once takes for orange keeps its side
  // (camera-only test field seed 33 with the 60-epoch detector: a left cone
  // past the finish gate, read big orange in one frame, went right, and the
  // left boundary lost it). A gate cone half hidden at the image edge, read
  // both ways (test field seed 12), stays below it and is judged by the
  // boundaries.
  double orange_side_votes = 2.0;
  int max_points = 40;  // walk length cap (midpoints)
  // Frames that must see a cone before the path uses it: 1 takes it at once;
  // 2 keeps out single-frame ghosts (raw camera detections without the map).
  int min_sightings = 1;
  // The frames are already fused (the cone map's cones, each with the colour
  // of all its evidence so far): a re-seen cone takes the frame's colour.
  // Summing the map's colours again frame by frame weighed a cone's first,
  // farthest looks as much as its latest (generated track 13: a left cone
  // the map first saw as right stayed right in the planner for seconds after
  // the map had it left at p_left 0.7-0.8, and hooked the path's end). The
  // stack sets it when the map is on.
  bool fused_input = false;
};

class LocalPlanner {
 public:
  explicit LocalPlanner(const PlannerConfig& cfg) : cfg_(cfg) {}
  // Updates the path from a new cone frame; returns false when no path could be made.
  bool update(const VehicleStateEstimate& state, const ConeObservations& cones);
  const std::vector<PathPoint>& path() const { return path_; }  // world frame, starts near the car

 private:
  PlannerConfig cfg_;
  std::vector<PathPoint> path_;
  struct Remembered {
    double x_m, y_m, stamp_s;
    ObservedColor color;
    double side_votes;  // summed left-minus-right evidence (boundary cones)
    int hits = 1;       // frames that saw it
  };
  std::vector<Remembered> memory_;
  // Per-update work buffers, kept to avoid allocation in the loop.
  struct WorkCone {
    double x, y;
    int side;  // 0 left, 1 right
    bool paired;
    int hits = 1;  // frames that saw it
  };
  struct Node {
    double x, y, tx, ty, wl, wr;  // position, track direction (0 if unknown), widths
    bool used;
  };
  std::vector<WorkCone> cones_;
  std::vector<WorkCone> sides_;  // remembered boundary cones, for the orange cones' sides
  std::vector<std::pair<std::size_t, std::size_t>> chords_;  // sides_ to a neighbour
  std::vector<Node> mids_;
  std::vector<Node> walk_;
  std::vector<PathPoint> fine_;
  std::vector<double> fine_s_;
};

}  // namespace shark::autonomy
