// Labelled camera frames for training the cone detector (issue 5, `shark
// dataset camera`): random generated tracks (seeds seed .. seed + tracks - 1),
// on each the car placed at frames_per_track poses along the centerline (arc
// length uniform), a little off it (lateral offset uniform in +-lateral_max_m,
// kept 0.5 m inside the boundaries) with heading noise N(0, heading_sigma_rad)
// about the path's heading; per frame a fresh appearance (render/scene.h
// AppearanceRanges: sun, ground, sky, exposure, noise) and cone variation
// (tint, knocked over, moved). Each frame: DIR/images/<stem>.png and YOLO
// labels DIR/labels/<stem>.txt (render/labels.h), stem t<track seed>_f<frame>;
// DIR/classes.txt; DIR/train.txt and DIR/val.txt (image paths relative to DIR;
// the last val_tracks tracks form the validation split, so a model is
// checked on tracks it has not seen); DIR/manifest.json (seed, counts, the
// camera, per track and per image: pose, appearance, box count).
// Seeded: a track's frames depend only on its seed and the config, bit for
// bit (PNG bytes included).
#pragma once

#include <cstdint>
#include <functional>
#include <string>

#include "render/camera.h"
#include "render/labels.h"
#include "render/scene.h"
#include "tracks/generator.h"
#include "tracks/track.h"

namespace shark::scenarios {

struct CameraDatasetConfig {
  int tracks = 10;            // generated tracks
  int frames_per_track = 20;  // poses per track
  std::uint64_t seed = 1;     // first track seed
  tracks::ColorScheme scheme = tracks::ColorScheme::FSAC;
  tracks::GeneratorConfig generator;  // its scheme is set from `scheme`
  render::CameraConfig camera;
  render::AppearanceRanges appearance;
  render::LabelConfig labels;
  double lateral_max_m = 0.6;  // [m] largest offset from the centerline
  // > 0: every pose within this arc length before the start line (the
  // start/finish gate's big orange cones ahead) instead of along the whole
  // lap [m]; 0: the whole lap
  double near_start_m = 0.0;
  double heading_sigma_rad = 0.08;  // [rad] 1-sigma heading about the path's
  int val_tracks = 0;               // last tracks listed in val.txt instead of train.txt
  int png_compression = 1;          // zlib level 0..9
};
void validate(const CameraDatasetConfig& cfg);

struct CameraDatasetStats {
  std::size_t images = 0;
  std::size_t boxes = 0;
  std::size_t per_class[5] = {0, 0, 0, 0, 0};  // by render::class_names() order
  std::size_t empty_images = 0;                // frames without a labelled cone
  double wall_s = 0.0;                         // wall time (for images/s only)
};

// progress(images done, images in all); may be empty. Creates out_dir.
// Throws std::invalid_argument on a bad config, std::runtime_error on a file
// that cannot be written.
using CameraDatasetProgress = std::function<void(std::size_t, std::size_t)>;
CameraDatasetStats write_camera_dataset(const CameraDatasetConfig& cfg, const std::string& out_dir,
                                        const CameraDatasetProgress& progress = {});

// The pose of frame `frame` on a track (exposed for tests): what the dataset
// draws from rng, in order.
struct DatasetPose {
  tracks::Pose2 car;
  double s_m = 0.0;
  double lateral_m = 0.0;
  double heading_error_rad = 0.0;
};
DatasetPose draw_pose(const tracks::Track& track, const CameraDatasetConfig& cfg, Rng& rng);

}  // namespace shark::scenarios
