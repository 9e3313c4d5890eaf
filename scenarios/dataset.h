// Training data for the colour CNN from what the LiDAR pipeline detects on
// random generated tracks (issue 4, `shark dataset colour`), and the drive
// loop that the evaluations share. The car drives each track on ground-truth
// cones + pure pursuit (the data must not depend on the network it trains);
// the LiDAR is stepped with the physics (motion distortion kept) and each
// taken scan goes through the LidarConeDetector, which undoes the motion
// distortion with the car's velocity (the stack uses the EKF's). A sample is
// the detected cones in front of the car within max_range_m, nearest first,
// at most 15, in the body frame at the scan's stamp, labelled by the nearest
// true cone:
//   within match_radius_m: Left -> 1, Right -> 2, orange cones by the side
//   of the centerline they stand on (+ lateral: left);
//   unmatched (false positives): by the side of the centerline the detection
//   is on, so the network learns the layout, not the detector's mistakes.
// Each track gets its own width and cone spacing (ColourDatasetConfig).
// Seeded: same config, same samples (bit for bit).
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "autonomy/perception/lidar/colour_net.h"
#include "autonomy/perception/lidar/lidar_cone_detector.h"
#include "autonomy/perception/lidar/lidar_cone_perception.h"
#include "autonomy/stack.h"
#include "common/rng.h"
#include "sim/cone_sensor.h"
#include "sim/lidar.h"
#include "sim/vehicle.h"
#include "sim/world.h"
#include "tracks/generator.h"
#include "tracks/track.h"

namespace shark::scenarios {

// How a track is driven and scanned.
struct DriveConfig {
  sim::VehicleParams vehicle;
  sim::WorldConfig world;
  sim::ConeSensorConfig cone_sensor;  // ground-truth cones the stack drives on
  autonomy::StackConfig stack;        // mission/localization set by drive_track
  std::string lidar_preset = "vlp16";
  sim::SceneConfig scene;
  int scan_every = 1;           // take every k-th LiDAR revolution (>= 1)
  double time_limit_s = 150.0;  // per track, simulated [s]
  double ready_wait_s = 1.0;    // the stack's Ready wait before it drives [s]
};

// The car's pose (world frame, CoG) at a time.
struct PoseAt {
  double x_m = 0.0, y_m = 0.0, yaw_rad = 0.0;
};

// Drives one lap of track (mission autocross, ground-truth localization) and
// calls on_scan(scan, pose of the car at scan.stamp_s, world) for every
// scan_every-th full revolution while the car is Driving; on_scan returning
// false ends the drive. LiDAR revolutions that are not taken are not cast
// (that is most of the cost): the sensor is started two physics steps before
// a taken revolution and dropped after it. Returns the number of scans given
// to on_scan. Throws std::invalid_argument on a bad config.
using ScanCallback =
    std::function<bool(const autonomy::LidarScan&, const PoseAt&, const sim::World&)>;
int drive_track(const tracks::Track& track, const DriveConfig& cfg, Rng& rng,
                const ScanCallback& on_scan);

// A true cone in the body frame of pose.
struct BodyPoint {
  double x_m = 0.0, y_m = 0.0;
};
BodyPoint to_body(const PoseAt& pose, double wx, double wy);

// Where the car was when the LiDAR fired at the body-frame point (x, y) of a
// scan (the detector leaves motion distortion in: a cone is seen from the
// pose at its azimuth's firing time). The sensor sweeps clockwise from
// looking backwards over one revolution, from pose0 (the stamp) to pose1
// (one period later); the pose is linear in between.
PoseAt pose_at_firing(const PoseAt& pose0, const PoseAt& pose1, const autonomy::SensorMount& mount,
                      double x_m, double y_m);

struct ColourDatasetConfig {
  int tracks = 10;                    // generated tracks, seeds seed .. seed + tracks - 1
  std::uint64_t seed = 1;             // first track seed (also seeds the noise)
  tracks::GeneratorConfig generator;  // its scheme, width and cone spacing are set per track
  // Each track's width and cone spacing are drawn uniformly from these ranges
  // (from the track's seed; equal ends fix them). A network trained on one
  // layout (3.5 m wide, 4.5 m spacing) learns that layout: it coloured the
  // paper's test field (4 m, 4.96 m) badly. The defaults span the rules: width
  // >= 3 m, cone gap <= 5 m (FS rules D 7.1, D 8.2).
  double width_min_m = 3.0, width_max_m = 5.0;      // [m]
  double spacing_min_m = 3.0, spacing_max_m = 5.0;  // along each boundary [m]
  tracks::ColorScheme scheme = tracks::ColorScheme::FSAC;
  int samples_per_track = 0;    // cap per track (0: every taken scan of one lap)
  double max_range_m = 20.0;    // cones farther from the car are left out [m]
  double match_radius_m = 0.5;  // detection -> true cone association [m]
  double min_forward_m = 0.0;   // "in front": body x above this [m]
  DriveConfig drive;
  autonomy::LidarConeDetectorConfig detector;  // its mount is set from the LiDAR preset
  // Worker processes, each taking every jobs-th track (run_track_workers):
  // the same samples in the same order for any count.
  int jobs = 1;
};

struct ColourDatasetStats {
  std::size_t samples = 0;
  std::size_t cones = 0;            // non-padding slots
  std::size_t left = 0, right = 0;  // labels 1 and 2
  std::size_t unmatched = 0;        // detections with no true cone within match_radius_m
  std::size_t empty_scans = 0;      // taken scans with no cone in front (no sample)
  double wall_s = 0.0;              // wall time spent (for samples/s only)
};

// progress(track index done, tracks, samples so far); may be empty.
using DatasetProgress = std::function<void(int, int, std::size_t)>;
// The generator settings of the dataset's i-th track (seed cfg.seed + i):
// cfg.generator with the scheme and that track's drawn width and spacing.
// Throws std::invalid_argument on an empty or reversed range.
tracks::GeneratorConfig dataset_track_generator(const ColourDatasetConfig& cfg, std::uint64_t seed);
std::vector<autonomy::ColourSample> generate_colour_dataset(const ColourDatasetConfig& cfg,
                                                            const DatasetProgress& progress = {},
                                                            ColourDatasetStats* stats = nullptr);

// One sample from the (deskewed) detections of a scan, in the body frame at
// the scan's stamp, where pose is the car's: the cones the CNN takes
// (autonomy::colour_slots) with the labelling above. false if no cone
// qualifies. Exposed for tests.
bool make_colour_sample(const std::vector<autonomy::ConeObservation>& detections,
                        const PoseAt& pose, const tracks::Track& track,
                        const std::vector<sim::ConeStatus>& true_cones,
                        const ColourDatasetConfig& cfg, autonomy::ColourSample& out,
                        std::size_t* unmatched = nullptr);

}  // namespace shark::scenarios
