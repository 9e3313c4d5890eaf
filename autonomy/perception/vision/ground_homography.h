// The paper's perspective transform (§II-C, eq. 10-11): a 3 x 3 matrix that
// takes the pixel of a cone's bottom-edge midpoint to its place on the flat
// ground, in the car's body frame (REP-103: x forward, y left, origin the
// CoG on the ground).
//
// The paper writes it with row vectors, [x', y', w'] = [u, v, w] A (eq. 10),
// x = x'/w', y = y'/w' (eq. 11), w = 1. Here H = A^T acts on column vectors:
//   [x', y', w']^T = H [u, v, 1]^T,  (x, y) = (x'/w', y'/w').
// H is fixed only up to scale; it is kept with unit Frobenius norm and the
// sign that gives w' > 0 at the bottom-centre pixel of the image (the ground
// just in front of the camera), so w' <= 0 means at or above the horizon.
// (h33 = 1 would not do: h33 is w' at pixel (0, 0), above the horizon.)
//
// Four pixel/ground pairs give H exactly (cv::getPerspectiveTransform, the
// paper's four marked points); more give the least-squares fit
// (cv::findHomography, all points, no RANSAC). A homography maps straight
// lines to straight lines, which a lens with distortion does not: the
// homography is made and used on undistorted pixels. The intrinsics the
// calibration was made with (including k1 k2 p1 p2, OpenCV's model as in
// render/camera.h) are stored with it; image_to_ground() undistorts the
// pixel first when they are non-zero.
//
// File (OpenCV FileStorage YAML, the format calibration tools write; the
// "%YAML:1.0" first line is required):
//   homography: [h11, h12, h13, h21, h22, h23, h31, h32, h33]   row-major
//   image_width_px, image_height_px, fx_px, fy_px, cx_px, cy_px, k1, k2, p1, p2
//   camera_x_m, camera_y_m, camera_z_m, camera_yaw_rad   where the camera
//       sits (body frame): the cone-base correction needs the viewing ray
//   points: [{u_px, v_px, x_m, y_m}, ...]   the pairs H was made from
//   source: "..."   free text (how it was made)
// Every key is required except source; unknown or repeated keys, wrong types
// and a matrix that does not map the stored points back (within 0.25 m + 5 %
// of their range: a least-squares fit leaves residuals, a typo does not) are
// errors.
#pragma once

#include <Eigen/Core>
#include <optional>
#include <string>
#include <vector>

#include "autonomy/io.h"

namespace shark::autonomy {

// The camera the homography belongs to (pixel frame of render/camera.h:
// pixel (0, 0) is the centre of the top-left pixel).
struct HomographyCamera {
  int width_px = 640;
  int height_px = 480;
  double fx_px = 457.0, fy_px = 457.0;            // [px] focal lengths
  double cx_px = 319.5, cy_px = 239.5;            // [px] principal point
  double k1 = 0.0, k2 = 0.0, p1 = 0.0, p2 = 0.0;  // OpenCV distortion
  // Camera position and heading in the body frame [m, rad] (only the
  // direction of the viewing ray on the ground is taken from these).
  double x_m = -0.2, y_m = 0.0, z_m = 1.15, yaw_rad = 0.0;
  bool has_distortion() const { return k1 != 0.0 || k2 != 0.0 || p1 != 0.0 || p2 != 0.0; }
};

struct GroundPointPair {
  double u_px = 0.0, v_px = 0.0;  // measured pixel (as in the image, distorted)
  double x_m = 0.0, y_m = 0.0;    // ground point, body frame
};

class GroundHomography {
 public:
  // From >= 4 pixel/ground pairs (pixels as measured in the image; they are
  // undistorted with `camera` before the fit). Throws std::invalid_argument
  // on fewer than 4 pairs, non-finite values, or degenerate points (three
  // collinear, or a fit that does not map the points to the front side).
  static GroundHomography fit(const std::vector<GroundPointPair>& pairs,
                              const HomographyCamera& camera, std::string source = "");
  // From a matrix (row-major meaning as above); normalised as above.
  // Throws std::invalid_argument if it is singular or not finite.
  GroundHomography(const Eigen::Matrix3d& h, const HomographyCamera& camera,
                   std::vector<GroundPointPair> pairs = {}, std::string source = "");

  // Throws std::runtime_error naming the file (and key) on any problem.
  static GroundHomography load(const std::string& path);
  // Throws std::runtime_error if the file cannot be written.
  void save(const std::string& path) const;

  // Ground point (body frame) of the pixel (u, v) as seen in the image
  // (undistorted first if the camera has distortion); nullopt at or above
  // the horizon or for non-finite input. Never throws.
  std::optional<Eigen::Vector2d> image_to_ground(double u_px, double v_px) const;
  // d(x, y)/d(u, v) at the pixel (central differences of image_to_ground
  // over +-0.25 px, so the distortion is included); nullopt like above.
  std::optional<Eigen::Matrix2d> jacobian(double u_px, double v_px) const;
  // Pixel (as it appears in the image, distorted) of a ground point;
  // nullopt if the point is behind the camera's horizon line.
  std::optional<Eigen::Vector2d> ground_to_image(double x_m, double y_m) const;
  // The horizon's highest row: the smallest v (as in the image) at which a
  // pixel sees the ground, over the image's columns (within 0.01 px). A point
  // lower than the camera above flat ground, such as every part of a cone
  // standing on it, appears below the horizon line (the image of the plane
  // through the camera parallel to the ground, w' = 0), so at or below this
  // row. -0.5 (the top edge) when the ground reaches it; nullopt when no
  // pixel sees the ground. Never throws.
  std::optional<double> horizon_top_px() const;
  // Undistorted pixel of a measured one (identity without distortion).
  Eigen::Vector2d undistort_pixel(double u_px, double v_px) const;

  const Eigen::Matrix3d& matrix() const { return h_; }             // H (column-vector convention)
  Eigen::Matrix3d paper_matrix() const { return h_.transpose(); }  // A of eq. 10
  const HomographyCamera& camera() const { return camera_; }
  const std::vector<GroundPointPair>& pairs() const { return pairs_; }
  const std::string& source() const { return source_; }

 private:
  Eigen::Matrix3d h_;
  Eigen::Matrix3d h_inv_;
  HomographyCamera camera_;
  std::vector<GroundPointPair> pairs_;
  std::string source_;
};

// A bright mark in a camera image (calibration targets painted on the
// ground, `shark calibrate camera`): a connected component (8-neighbour) of
// the pixels whose every channel is >= threshold_dn.
struct MarkBlob {
  Eigen::Vector2d centroid_px = Eigen::Vector2d::Zero();  // mean pixel centre
  int area_px = 0;
  int left = 0, top = 0, width = 0, height = 0;  // bounding box [px]
};
// Components of at least min_px pixels that do not touch the image border
// (the sky does), largest first (OpenCV threshold + connected components).
// Throws std::invalid_argument on an image whose size does not match its data.
std::vector<MarkBlob> find_mark_blobs(const CameraImage& img, int threshold_dn, int min_px);

// A cone's base centre from its contact point (the box's bottom-edge
// midpoint mapped by H): that pixel shows the base plate's front edge, the
// plate point nearest the camera in its forward direction, so the centre
// lies base_offset_m (half the plate, cone aligned with the view) further in
// that direction, i.e. base_offset_m / cos(bearing) further along the
// viewing ray from the camera (bearing from the camera's heading, capped at
// 60 deg). Never throws.
Eigen::Vector2d base_centre_from_contact(const Eigen::Vector2d& contact,
                                         const HomographyCamera& camera, double base_offset_m);

}  // namespace shark::autonomy
