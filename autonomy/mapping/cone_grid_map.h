// The cone map (paper §II-D): an occupancy grid in the world frame whose
// cells hold the log-odds S of "a cone stands here", updated with every cone
// detection of the LiDAR and camera pipelines (eq. 12-17):
//   S_t = S_{t-1} + lomeas,   lomeas = log(p(z | s=1) / p(z | s=0)),
// plus a colour belief per cell fused from the classifiers' probabilities;
// cones are extracted from the grid as blobs of occupied cells.
//
// Our reading of the paper's update, made concrete:
// - A detection at world (x, y) with position covariance P adds
//   lomeas = hit_log_odds × g(cell) to the cells around it, g the Gaussian
//   footprint exp(-d^T P^-1 d / 2) (P floored at footprint_sigma_min_m and
//   capped at footprint_sigma_max_m), so a sharp detection counts in one or
//   two cells and a vague one spreads out. Along an axis whose std sigma
//   exceeds the cap the footprint is cut to the cap and its height scaled by
//   cap / sigma (the density a Gaussian that wide has at its centre, relative
//   to one at the cap): a camera box 19 m ahead (0.8 m std along the ray) is
//   not as sure of its cells as one at 12 m. Without that, a car crawling to
//   its stop ~19 m short of a cone (generated track 18, FSAC) put five frames
//   of the same one-pixel-off box 0.75 m short of the cone, where no sensor
//   misses cells (the camera beyond 15 m, the LiDAR beyond 12 m): a ghost.
// - Negative evidence (lomeas = miss_log_odds < 0): an occupied cell inside
//   the sensor's view (range, bearing) that no detection of this frame can
//   explain loses log-odds, so a ghost fades. A detection explains the cells
//   of its own footprint (within footprint_cutoff_sigma) and those within
//   miss_clear_radius_m of it (a cone's own cells, the position noise). A
//   fixed 0.6 m radius, as before, kept the tails of a cone's vague camera
//   footprints 0.4-0.75 m along the ray from ever being missed by the
//   LiDAR frames that saw the cone sharp: generated track 18's one ghost,
//   0.75 m beside a true cone (2026-12-13).
// - S is clamped to [min_log_odds, max_log_odds] so the map stays able to
//   change its mind.
// - Colour: each cell sums, weighted by its footprint, the evidence of the
//   detection's class: p_left, p_right from the colour CNN or the detector's
//   class probabilities, and orange / big orange as certain classes. The
//   CNN's votes from where the LiDAR cannot tell a big cone from a small one
//   (ConeObservation::size_known false) are kept apart: they tell the side,
//   not orange from not.
// - Blobs: 8-connected cells with S >= occupied_log_odds whose S sum to at
//   least min_blob_log_odds (so a cone is the evidence of a few detections,
//   wherever it sits on the cells); position = the cells' centroid weighted
//   by S, covariance from the weighted spread plus the cell's own
//   (cell^2 / 12); colour: orange (small or big, the larger) when the orange
//   evidence outweighs the boundary classes' that could tell them apart,
//   else the side with the more summed evidence, the CNN's from afar included. A blob wider than
//   split_extent_m is split in two by 2-means when the halves stand
//   min_cone_separation_m apart with a valley (S below 0.8 of the lower peak)
//   between them and the lower peak at least half the higher (a weaker half
//   is the other's bumpy tail); a big orange blob without these tests: big
//   orange cones stand in pairs (the timing lines' 0.6 m pairs), and S at its
//   clamp over both leaves no valley (the pairs were one cone each, 2 of a
//   track's cones missed).
//
// Memory: the grid is stored in square tiles made on first touch, so it
// grows with the area near the cones, not with the bounding box of the track
// (a 500 m track: a few hundred tiles of 32 x 32 cells).
#pragma once

#include <array>
#include <cstdint>
#include <unordered_map>
#include <unordered_set>
#include <vector>

#include "autonomy/io.h"

namespace shark::autonomy {

struct ConeMapConfig {
  double cell_m = 0.1;                  // [m] grid resolution (the paper: 0.1 m)
  int tile_cells = 32;                  // cells per tile side
  double hit_log_odds = 1.2;            // lomeas at the centre of a detection's footprint
  double miss_log_odds = -0.4;          // lomeas for an occupied cell in view with no detection
  double min_log_odds = -2.0;           // clamp
  double max_log_odds = 8.0;            // clamp
  double occupied_log_odds = 0.6;       // S at which a cell belongs to a cone blob
  double min_blob_log_odds = 4.0;       // a blob is a cone when its cells' S sum to this
                                        // (one detection adds ~2.7: a one-off stays out)
  double footprint_sigma_min_m = 0.06;  // [m] detection footprint std floor
  double footprint_sigma_max_m = 0.4;   // [m] ... and cap
  double footprint_cutoff_sigma = 2.5;  // footprint radius in std
  double miss_clear_radius_m = 0.3;     // [m] a detection this close (or whose footprint covers
                                        // the cell) keeps a cell from a miss
  double split_extent_m = 0.55;         // [m] a blob wider than this may be two cones ...
  double min_cone_separation_m = 0.35;  // [m] ... split when its halves stand this far apart
};

// A cone as the map has it (world frame).
struct MappedCone {
  double x_m = 0.0, y_m = 0.0;
  double var_x_m2 = 0.0, var_y_m2 = 0.0, cov_xy_m2 = 0.0;
  ObservedColor color = ObservedColor::Unknown;
  double p_left = 0.0, p_right = 0.0;  // normalised colour belief of the boundary classes
  double peak_log_odds = 0.0;
  double mass = 0.0;  // the blob's summed log-odds
  int cells = 0;
};

// The sensor's field of view for the miss update (pose in world frame).
struct MapView {
  double x_m = 0.0, y_m = 0.0, yaw_rad = 0.0;
  double min_range_m = 1.0;
  double max_range_m = 12.0;     // only cells the detector reliably sees there
  double half_fov_rad = 3.1416;  // pi: all around (LiDAR)
  // The detections' p_left / p_right tell the side of the track from the
  // layout (the LiDAR's colour CNN), not the cone's colour (ConeGridMap).
  bool side_from_layout = false;
};

class ConeGridMap {
 public:
  explicit ConeGridMap(const ConeMapConfig& cfg = {});

  // One detection frame, already in the world frame (x_m, y_m world;
  // covariance world). Never throws.
  void integrate(const std::vector<ConeObservation>& world_cones, const MapView& view);

  // Cones within `radius_m` of (x, y) (radius <= 0: all), ordered by x then y.
  std::vector<MappedCone> cones(double x_m = 0.0, double y_m = 0.0, double radius_m = 0.0) const;

  double log_odds(double x_m, double y_m) const;  // 0 for cells never touched
  std::size_t tiles() const { return tiles_.size(); }
  std::size_t memory_bytes() const;
  const ConeMapConfig& config() const { return cfg_; }

  // The occupied and coloured cells as an image like the paper's Fig. 9
  // (rows from the north edge; RGB): background white, cells with S >=
  // occupied_log_odds in their colour class (left red / right black for FSAC
  // as the paper; the caller picks the palette), lighter with lower S.
  struct Raster {
    int width = 0, height = 0;
    double x0_m = 0.0, y1_m = 0.0;          // world coordinates of the top-left corner
    std::vector<float> log_odds;            // row-major, height x width
    std::vector<std::uint8_t> color_class;  // 0 none, 1 left, 2 right, 3 orange, 4 big orange
  };
  Raster raster() const;

 private:
  // left, right, small orange, big orange (what the camera's classes and the
  // LiDAR's height test say), then left, right by the colour CNN (layout).
  static constexpr int kClasses = 6;
  struct Tile {
    std::vector<float> s;                             // log-odds per cell
    std::vector<std::array<float, kClasses>> colour;  // colour evidence per cell
  };
  using Key = std::int64_t;
  static Key key(std::int32_t tx, std::int32_t ty) {
    return (static_cast<std::int64_t>(tx) << 32) ^ static_cast<std::uint32_t>(ty);
  }
  Tile& tile(std::int32_t tx, std::int32_t ty);
  const Tile* find_tile(std::int32_t tx, std::int32_t ty) const;
  MappedCone make_cone(const std::vector<Key>& cells) const;
  // The colour of summed evidence (a blob's or a cell's), and the boundary
  // classes' normalised belief when it is Left or Right.
  static ObservedColor colour_of(const std::array<double, kClasses>& col, double* p_left = nullptr,
                                 double* p_right = nullptr);
  std::int32_t cell_index(double v) const;
  float* cell(std::int32_t cx, std::int32_t cy, std::array<float, kClasses>** colour);
  const float* cell(std::int32_t cx, std::int32_t cy,
                    const std::array<float, kClasses>** colour) const;

  ConeMapConfig cfg_;
  std::unordered_map<Key, Tile> tiles_;
  // Cells with S > 0 (world cell keys), for the miss update and extraction.
  std::unordered_set<Key> active_;
  std::vector<Key> scratch_;
  // One detection's footprint (integrate()): centre, inverse covariance,
  // reach, height and colour evidence.
  struct Footprint {
    double x = 0.0, y = 0.0;
    double ia = 0.0, ib = 0.0, id = 0.0;
    double radius = 0.0;
    double height = 0.0;
    std::array<float, kClasses> colour{};
  };
  std::vector<Footprint> footprints_;
};

}  // namespace shark::autonomy
