// The car's monocular camera: intrinsics, lens distortion, mount on the car
// and the projections between the world, the camera and the image.
//
// Pinhole model with Brown-Conrady distortion as OpenCV writes it (the
// calibration the paper's team would get from cv::calibrateCamera):
//   camera optical frame: x right, y down, z forward (along the lens axis);
//   x' = X / Z, y' = Y / Z, r^2 = x'^2 + y'^2,
//   x'' = x' (1 + k1 r^2 + k2 r^4) + 2 p1 x' y' + p2 (r^2 + 2 x'^2),
//   y'' = y' (1 + k1 r^2 + k2 r^4) + p1 (r^2 + 2 y'^2) + 2 p2 x' y',
//   u = fx x'' + cx, v = fy y'' + cy.
// Pixel coordinates: (0, 0) is the centre of the top-left pixel (OpenCV), so
// the image spans [-0.5, width - 0.5] x [-0.5, height - 0.5].
//
// The mount is a SensorMount in the body frame (x forward, y left, z up from
// the ground under the CoG); its attitude R = Rz(yaw) Ry(pitch) Rx(roll)
// turns the sensor frame (REP-103: x along the lens axis, y left, z up) into
// the body frame, so a positive pitch looks down. The car is a 3-DoF model:
// body roll and pitch are not simulated, the body frame sits on flat ground.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <optional>

#include "autonomy/io.h"
#include "tracks/track.h"

namespace shark::render {

struct CameraConfig {
  int width_px = 640;
  int height_px = 480;
  double hfov_rad = 1.2217304763960306;  // 70 deg horizontal; used when fx_px == 0
  double fx_px = 0.0;                    // [px] focal length; 0: from hfov_rad
  double fy_px = 0.0;                    // [px] 0: = fx (square pixels)
  double cx_px = -1.0;                   // [px] principal point; < 0: (width - 1) / 2
  double cy_px = -1.0;                   // [px] < 0: (height - 1) / 2
  double k1 = 0.0, k2 = 0.0;             // radial distortion (OpenCV)
  double p1 = 0.0, p2 = 0.0;             // tangential distortion (OpenCV)
  // On top of the main hoop, where FS teams put a monocular camera to see
  // over the nose: 0.2 m behind the CoG, 1.15 m above the ground, 4 deg down.
  autonomy::SensorMount mount{-0.2, 0.0, 1.15, 0.0, 0.06981317007977318, 0.0};
  double rate_hz = 10.0;        // [Hz] frames per second
  double near_m = 0.05;         // [m] closest rendered depth
  double far_m = 1000.0;        // [m] farthest rendered depth (the ground reaches 900 m)
  double gain = 1.0;            // sensor exposure gain (multiplies the scene's exposure)
  double noise_sigma_dn = 1.0;  // [DN] read noise, 1-sigma per channel (8-bit levels)
  // [px] cones whose bounding sphere spans fewer pixels (diameter at the
  // focal length) are drawn with the far mesh (kConeSegmentsFar); 0: never.
  // Off by default: at 16 px it saved ~0.1-0.2 ms a frame but the shipped
  // detector's held-out mAP went 0.749 -> 0.746 (it was trained without it).
  double lod_px = 0.0;
};

// Throws std::invalid_argument naming the field.
void validate(const CameraConfig& cfg);

class CameraModel {
 public:
  explicit CameraModel(const CameraConfig& cfg);  // validates

  const CameraConfig& config() const { return cfg_; }
  int width() const { return cfg_.width_px; }
  int height() const { return cfg_.height_px; }
  double fx() const { return fx_; }
  double fy() const { return fy_; }
  double cx() const { return cx_; }
  double cy() const { return cy_; }
  bool has_distortion() const;

  // Body frame -> camera optical frame.
  const Eigen::Isometry3d& body_to_camera() const { return body_to_cam_; }
  // World frame -> camera optical frame for the car at `car` (CoG pose).
  Eigen::Isometry3d world_to_camera(const tracks::Pose2& car) const;

  // Normalised image coordinates (x', y') -> distorted (x'', y'') and back
  // (fixed-point iteration, as cv::undistortPoints).
  Eigen::Vector2d distort(const Eigen::Vector2d& xn) const;
  Eigen::Vector2d undistort(const Eigen::Vector2d& xd) const;

  // Pixel of a point in the optical frame; nullopt if it is not in front of
  // the camera (z <= near_m). The pixel may lie outside the image.
  std::optional<Eigen::Vector2d> project_camera(const Eigen::Vector3d& pc) const;
  std::optional<Eigen::Vector2d> project_world(const Eigen::Vector3d& pw,
                                               const tracks::Pose2& car) const;
  std::optional<Eigen::Vector2d> project_body(const Eigen::Vector3d& pb) const;
  bool in_image(const Eigen::Vector2d& uv) const;

  // Unit ray through pixel (u, v) in the optical frame.
  Eigen::Vector3d pixel_ray(double u, double v) const;
  struct Ray {
    Eigen::Vector3d origin;
    Eigen::Vector3d dir;  // unit
  };
  Ray world_ray(double u, double v, const tracks::Pose2& car) const;
  // Where the ray through (u, v) meets the flat ground z = 0, in the world
  // frame; nullopt if it points at or above the horizon.
  std::optional<Eigen::Vector2d> pixel_to_ground(double u, double v,
                                                 const tracks::Pose2& car) const;

  // The OpenGL projection matrix of this pinhole for a canvas of w x h pixels
  // whose principal point is (cx, cy) (the image's own by default; a larger
  // canvas serves as the source of the distortion warp). Built so that a
  // point projecting to pixel (u, v) lands on the centre of that pixel of the
  // canvas read top-down: u = x_win - 0.5, v = h - y_win - 0.5. Eye frame =
  // optical frame with y and z negated (OpenGL looks down -z, y up).
  Eigen::Matrix4d gl_projection(int canvas_w, int canvas_h, double canvas_cx,
                                double canvas_cy) const;
  Eigen::Matrix4d gl_projection() const { return gl_projection(width(), height(), cx_, cy_); }

 private:
  CameraConfig cfg_;
  double fx_, fy_, cx_, cy_;
  Eigen::Isometry3d body_to_cam_;
};

// Camera pose in the body frame (sensor frame -> body), from the mount.
Eigen::Isometry3d mount_to_body(const autonomy::SensorMount& m);

}  // namespace shark::render
