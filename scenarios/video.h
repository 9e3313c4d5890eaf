// `shark run … --video`: what the stack did, as a user debugging a lap wants
// to see it first. A StepObserver (scenarios/runner/runner.h) draws, at a
// fixed rate of SIMULATION time (not every physics step, not wall time):
// - video_topdown.<ext>: a view that follows the true car (heading up, the
//   car in the lower third) with the true cones (rings, in their true
//   colours; DOO cones crossed), the mapped cones (dots, in the map's colour
//   belief), the planned path, the MPC's predicted trajectory, the true car
//   (filled box) and the estimated pose (outline), the car's trail, a text
//   overlay (time, speed, steering, AS state, laps, status, localization,
//   map, MPC, DOO cones so far), a scale bar, a legend and a north-up
//   overview of the whole track;
// - video_camera.<ext> (scenario with a camera): every camera frame with the
//   detector's boxes of THAT frame (class colour and score; below the
//   perception's min_score thinner and dimmer). The stack gets a frame at its
//   next step, so a frame is held until StackDiagnostics::camera_frames says
//   the stack processed it.
// Content is deterministic (a function of the simulation state only); the
// container bytes depend on the encoder. Codecs (Debian 12's OpenCV 4.6 with
// FFmpeg; all read back with cv::VideoCapture here): mp4v in .mp4 (default:
// ~3 ms a 960 x 720 frame), avc1 = H.264 in .mp4 (smallest files, plays in
// browsers, ~5x the encoding time), MJPG in .avi (large files).
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>

#include "autonomy/io.h"
#include "scenarios/runner/runner.h"
#include "scenarios/scenario.h"
#include "tracks/track.h"

namespace shark::scenarios {

enum class VideoCodec : std::uint8_t { Mp4v, Avc1, Mjpg };
const char* to_string(VideoCodec c);  // "mp4v" | "avc1" | "mjpg"
// Throws std::invalid_argument naming the accepted values.
VideoCodec parse_video_codec(const std::string& name);
const char* video_extension(VideoCodec c);  // "mp4" | "avi"

struct VideoConfig {
  double fps = 20.0;                    // [1/s] top-down frames per second of simulation time
  VideoCodec codec = VideoCodec::Mp4v;  // both videos
  int width_px = 960;                   // [px] top-down frame (even, for the encoders)
  int height_px = 720;                  // [px]
  double view_width_m = 50.0;           // [m] ground width of the follow view (37.5 m high)
  double car_from_bottom = 1.0 / 3.0;   // car's height in the view, fraction from the bottom
  bool heading_up = true;               // the view turns with the car; false: north up
  int overview_px = 220;                // [px] side of the whole-track inset (0: none)
  double trail_s = 5.0;                 // [s] the car's past path drawn (0: none)
  double scale_bar_m = 10.0;            // [m]
  bool camera = true;                   // video_camera.<ext> when the scenario has a camera
};
// Throws std::invalid_argument naming the field.
void validate(const VideoConfig& cfg);

class VideoRecorder {
 public:
  // Opens out_dir/video_topdown.<ext> and, when cfg.camera and the scenario's
  // camera is enabled, out_dir/video_camera.<ext> (the folder must exist).
  // track: the scenario's track (make_track(scenario)). Throws
  // std::invalid_argument on a bad config and std::runtime_error naming the
  // file when a writer cannot be opened.
  VideoRecorder(const VideoConfig& cfg, const Scenario& scenario, const tracks::Track& track,
                const std::string& out_dir);
  ~VideoRecorder();  // finish()
  VideoRecorder(const VideoRecorder&) = delete;
  VideoRecorder& operator=(const VideoRecorder&) = delete;

  // For RunOptions::observe / simulate(); refers to this recorder, which
  // must outlive the run. Never throws and never stops the run: an encoder
  // error stops the recording (error() says why).
  StepObserver observer();
  // Writes the camera frame still held (without boxes if the stack never
  // processed it) and closes the files. Idempotent.
  void finish();

  const std::string& topdown_path() const;
  const std::string& camera_path() const;  // "" without a camera video
  std::size_t topdown_frames() const;
  std::size_t camera_frames() const;
  // Spent drawing and encoding (measured only, never read by the run; not
  // reproducible): steady-clock wall time, and the process's CPU time
  // (std::clock, encoder threads included) in the same spans.
  double wall_time_s() const;
  double cpu_time_s() const;
  const std::string& error() const;  // "" unless writing failed

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

struct VideoInfo {
  int frames = 0;  // frames decoded
  int width = 0, height = 0;
  double fps = 0.0;  // the container's rate
};
// Decodes a video frame by frame (RGB, rows top first) through
// cv::VideoCapture, for tests and checks. Throws std::runtime_error naming
// the file when it cannot be opened.
VideoInfo read_video(
    const std::string& path,
    const std::function<void(int index, const autonomy::CameraImage& rgb)>& each = {});

}  // namespace shark::scenarios
