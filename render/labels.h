// Ground-truth boxes of the cones a frame shows, and the YOLO text format.
//
// Visibility comes from the id pass (Renderer::render_ids: every cone drawn
// in a flat colour of its own, the ground occluding): a cone is labelled when
// at least min_visible_px of its pixels survive the depth test. Boxes are in
// the camera model's pixel coordinates (pixel (0, 0) centred at (0, 0)).
// Two boxes are kept: the bounding box of the visible pixels (left = u_min -
// 0.5, right = u_max + 0.5, likewise top/bottom: the outer pixel edges) and
// the box of the whole projected mesh (occlusion ignored, clipped to the
// image). The label's box is one of them (LabelBoxRule). The contact point
// is the label box's bottom-edge midpoint ((left + right) / 2, bottom): the
// paper's labelling rule (§II-C: the bottom-edge midpoint of the box is taken
// as the cone's contact point with the ground).
//
// Why LabelBoxRule::Whole is the default: beyond ~15 m a cone's base plate is
// under a pixel tall, so whether a row of pixel centres falls in it (and the
// visible box has the plate's width, not the narrower body's) is chance: a
// big cone at 25 m is 4 or 7 px wide by that chance. A detector cannot learn
// that jitter, and at IoU >= 0.5 a 4 px box allows about 1 px of error
// (measured: the full-resolution detector's far big orange boxes were 0.8 px
// wider than the visible labels where they matched, 2.7 px where they did
// not). The projected mesh's box is exact, so a cone no other cone hides gets
// it (the ground hides nothing: the camera's ground is flat). A cone with a
// nearer cone's pixel inside its projected box keeps the visible box, which
// is then what the picture shows of it (a gate's rear cone: a sliver).
//
// YOLO format: one line "class cx cy w h" per box, normalised by the image
// size with the image spanning [0, 1] edge to edge: cx = ((left + right) / 2
// + 0.5) / width, w = (right - left) / width, likewise y. Classes are the
// ConeColor values: 0 blue, 1 yellow, 2 red, 3 orange, 4 big_orange.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "render/camera.h"
#include "render/renderer.h"
#include "render/scene.h"

namespace shark::render {

// The box a label carries (see the top of this file).
enum class LabelBoxRule {
  Visible,  // the bounding box of the visible pixels
  Whole,    // the projected mesh's box, unless a nearer cone shows inside it: then Visible
  Amodal,   // the projected mesh's box always, hidden parts included
};

struct LabelConfig {
  LabelBoxRule boxes = LabelBoxRule::Whole;
  int min_visible_px = 12;      // fewer visible pixels: no label
  bool label_knocked = true;    // label cones lying on their side
  double max_range_m = 1000.0;  // [m] no label beyond this camera-to-cone distance
};
void validate(const LabelConfig& c);
// "visible" / "whole" / "amodal"; parse_label_box_rule throws std::invalid_argument on
// another name.
const char* label_box_rule_name(LabelBoxRule r);
LabelBoxRule parse_label_box_rule(const std::string& name);

struct Box {
  double left = 0.0, top = 0.0, right = 0.0, bottom = 0.0;  // pixel edges
  double width() const { return right - left; }
  double height() const { return bottom - top; }
};

struct ConeLabel {
  std::size_t cone = 0;         // index into Scene::cones
  int cls = 0;                  // ConeColor value
  Box box;                      // the label's box (LabelConfig::boxes)
  Box visible;                  // visible pixels
  Box projected;                // whole mesh, clipped to the image
  bool hidden_by_cone = false;  // a nearer cone's pixel lies inside `projected`
  int visible_px = 0;
  Eigen::Vector2d contact_px = Eigen::Vector2d::Zero();  // bottom-edge midpoint of `box`
  Eigen::Vector2d ground_px = Eigen::Vector2d::Zero();   // projected base centre (may be hidden)
  double range_m = 0.0;    // camera to the cone's base centre, on the ground
  bool truncated = false;  // the projected mesh leaves the image
};

// Labels from an id pass of `scene` rendered with `camera` for the car at
// `car`. Cones are in index order.
std::vector<ConeLabel> label_cones(const Scene& scene, const CameraModel& camera,
                                   const tracks::Pose2& car, const IdImage& ids,
                                   const LabelConfig& cfg = {});

// Bounding box of the cone's projected mesh vertices (no clipping, no
// occlusion); false if any vertex is behind the camera.
bool projected_box(const SceneCone& cone, const CameraModel& camera, const tracks::Pose2& car,
                   Box& out);

// Class names in class order (for classes.txt).
const std::vector<std::string>& class_names();

struct YoloBox {
  int cls = 0;
  double cx = 0.0, cy = 0.0, w = 0.0, h = 0.0;  // normalised
};
YoloBox to_yolo(const ConeLabel& l, int width, int height);
// Writes one line per label ("%d %.6f %.6f %.6f %.6f"); throws std::runtime_error
// if the file cannot be written.
void write_yolo(const std::string& path, const std::vector<ConeLabel>& labels, int width,
                int height);
// Reads a YOLO label file; throws std::runtime_error naming the file and line
// on a malformed line.
std::vector<YoloBox> read_yolo(const std::string& path);
void write_class_list(const std::string& path);

}  // namespace shark::render
