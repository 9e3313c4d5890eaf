// Camera cone detection (paper §II-C): a detector turns one camera frame
// into image boxes with a class and class probabilities; the ground
// homography (ground_homography.h) then places each box's bottom-edge
// midpoint on the ground. The detector is behind an interface so the stack
// can run the learned YOLO-style network (yolo_detector.h) or none.
#pragma once

#include <array>
#include <vector>

#include "autonomy/io.h"

namespace shark::autonomy {

// Cone classes in the order of render::class_names() and the YOLO label
// files of `shark dataset camera`: 0 blue, 1 yellow, 2 red, 3 orange, 4 big_orange.
inline constexpr int kConeClasses = 5;

struct ImageDetection {
  // Box in pixels, outer pixel edges (image spans [-0.5, W-0.5] x [-0.5, H-0.5]).
  double left_px = 0.0, top_px = 0.0, right_px = 0.0, bottom_px = 0.0;
  int cls = 0;                                    // argmax of class_prob
  double score = 0.0;                             // objectness x class probability of cls, 0..1
  std::array<double, kConeClasses> class_prob{};  // sums to 1
  // The paper's rule: the bottom edge's midpoint is the cone's ground contact.
  double contact_u_px() const { return 0.5 * (left_px + right_px); }
  double contact_v_px() const { return bottom_px; }
};

class ConeDetector {
 public:
  virtual ~ConeDetector() = default;
  // Boxes after confidence threshold and non-maximum suppression, best first.
  virtual std::vector<ImageDetection> detect(const CameraImage& image) = 0;
  // The same on the rows [first_row, height) only, a region of interest
  // (camera_cone_perception.h: the rows below the horizon), with the boxes in
  // full-frame pixels. A detector may look at a few rows more (alignment);
  // one that cannot crop looks at the whole frame, as here.
  virtual std::vector<ImageDetection> detect_rows(const CameraImage& image, int first_row) {
    (void)first_row;
    return detect(image);
  }
  // The arithmetic its network runs in ("f32", "bf16"), "" if it has none.
  virtual const char* precision() const { return ""; }
};

}  // namespace shark::autonomy
