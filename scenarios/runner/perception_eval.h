// What the stack's cone perception (LiDAR or camera) made of the run: each
// new cone frame (body frame at its arrival step) against the true cones from
// the true pose then, one to one within match_radius_m, nearest pairs first. Colour:
// a Left/Right detection is right when the true cone is on that side (orange
// cones by the side of the centerline they stand on); BigOrange when the true
// cone is big orange.
#pragma once

#include <cstddef>
#include <string>
#include <vector>

#include "autonomy/io.h"
#include "sim/world.h"
#include "tracks/track.h"

namespace shark::scenarios {

struct PerceptionSummary {
  std::string cones = "ground_truth";  // the stack's cone source: ground_truth | lidar | camera
  std::size_t frames = 0;              // cone frames the stack made (scans or camera frames)
  double mean_detections = 0.0;        // per frame
  std::size_t matched = 0;             // detections within match radius of a true cone
  std::size_t false_positives = 0;     // detections matching none
  std::size_t coloured = 0;            // matched and given a colour
  std::size_t colour_correct = 0;
  std::size_t coloured_10m = 0;  // ... within 10 m of the car
  std::size_t colour_correct_10m = 0;
  double position_rmse_m = 0.0;    // matched detections
  std::string detector_precision;  // the camera detector's arithmetic ("" without one)
  double colour_accuracy() const {
    return coloured ? static_cast<double>(colour_correct) / coloured : 0.0;
  }
  double colour_accuracy_10m() const {
    return coloured_10m ? static_cast<double>(colour_correct_10m) / coloured_10m : 0.0;
  }
};

// One detection of the last frame as the probe judged it: the true cone it
// was matched to (-1: none, a false positive), whether it carried a colour
// and whether that colour was right, and its range from the car.
struct DetectionVerdict {
  int truth = -1;  // index into the truth vector of on_frame
  bool coloured = false;
  bool correct = false;
  double range_m = 0.0;  // [m] hypot of the body-frame position
};

class PerceptionProbe {
 public:
  PerceptionProbe(const tracks::Track& track, double match_radius_m = 0.5);
  // A new frame: cones in the body frame of the true pose (x, y, yaw).
  void on_frame(const autonomy::ConeObservations& frame, double x_m, double y_m, double yaw_rad,
                const std::vector<sim::ConeStatus>& truth);
  PerceptionSummary summary(const std::string& source) const;
  // The verdicts of the last on_frame, one per detection in frame order
  // (e.g. for accuracy against range, scenarios/fig15.h).
  const std::vector<DetectionVerdict>& last_frame() const { return last_; }

 private:
  const tracks::Track& track_;
  double match_radius_m_;
  PerceptionSummary s_;
  std::size_t detections_ = 0;
  double err2_ = 0.0;
  struct Pair {
    double e2;
    std::size_t d, t;
  };
  std::vector<Pair> pairs_;
  std::vector<char> d_used_, t_used_;
  std::vector<DetectionVerdict> last_;
};

}  // namespace shark::scenarios
