// The camera model: projection and back-projection agree, distortion
// inverts, the OpenGL matrix maps points to the pixels the model gives, and
// the mount points the lens where it says.
#include <gtest/gtest.h>

#include <cmath>

#include "common/rng.h"
#include "render/camera.h"

namespace {

using shark::render::CameraConfig;
using shark::render::CameraModel;

CameraConfig distorted() {
  CameraConfig c;
  c.k1 = -0.08;
  c.k2 = 0.01;
  c.p1 = 0.001;
  c.p2 = -0.0005;
  return c;
}

TEST(CameraModel, IntrinsicsFromFieldOfView) {
  const CameraModel cam{CameraConfig{}};
  EXPECT_NEAR(cam.fx(), 320.0 / std::tan(0.5 * 1.2217304763960306), 1e-9);
  EXPECT_DOUBLE_EQ(cam.fy(), cam.fx());
  EXPECT_DOUBLE_EQ(cam.cx(), 319.5);
  EXPECT_DOUBLE_EQ(cam.cy(), 239.5);
}

TEST(CameraModel, DistortionInverts) {
  const CameraModel cam{distorted()};
  for (double x = -0.7; x <= 0.7; x += 0.1)
    for (double y = -0.5; y <= 0.5; y += 0.1) {
      const Eigen::Vector2d xn(x, y);
      const Eigen::Vector2d back = cam.undistort(cam.distort(xn));
      EXPECT_NEAR(back.x(), x, 1e-9);
      EXPECT_NEAR(back.y(), y, 1e-9);
    }
  // Barrel distortion pulls a corner point inwards.
  EXPECT_LT(cam.distort({0.6, 0.4}).norm(), Eigen::Vector2d(0.6, 0.4).norm());
}

TEST(CameraModel, ProjectAndBackProjectAgree) {
  const CameraModel cam{distorted()};
  shark::Rng rng(3);
  const shark::tracks::Pose2 car{12.0, -4.0, 0.7};
  for (int i = 0; i < 200; ++i) {
    // Points in front of the car, on and above the ground.
    const double fwd = rng.uniform(2.0, 40.0), left = rng.uniform(-0.5, 0.5) * fwd;
    const Eigen::Vector3d pw(car.x_m + std::cos(car.yaw_rad) * fwd - std::sin(car.yaw_rad) * left,
                             car.y_m + std::sin(car.yaw_rad) * fwd + std::cos(car.yaw_rad) * left,
                             rng.uniform(0.0, 1.0));
    const auto uv = cam.project_world(pw, car);
    ASSERT_TRUE(uv);
    const CameraModel::Ray ray = cam.world_ray(uv->x(), uv->y(), car);
    const Eigen::Vector3d to_p = (pw - ray.origin).normalized();
    EXPECT_LT((to_p - ray.dir).norm(), 1e-9);
    if (pw.z() == 0.0) continue;
    const Eigen::Vector3d ground(pw.x(), pw.y(), 0.0);
    const auto g = cam.project_world(ground, car);
    ASSERT_TRUE(g);
    const auto back = cam.pixel_to_ground(g->x(), g->y(), car);
    ASSERT_TRUE(back);
    EXPECT_NEAR(back->x(), pw.x(), 1e-6);
    EXPECT_NEAR(back->y(), pw.y(), 1e-6);
  }
  // Behind the camera: no pixel; above the horizon: no ground point.
  EXPECT_FALSE(cam.project_body({-5.0, 0.0, 0.5}));
  EXPECT_FALSE(cam.pixel_to_ground(320.0, 0.0, car));
}

TEST(CameraModel, GlProjectionMatchesThePinhole) {
  const CameraModel cam{CameraConfig{}};
  const Eigen::Matrix4d p = cam.gl_projection();
  shark::Rng rng(5);
  for (int i = 0; i < 100; ++i) {
    const Eigen::Vector3d pc(rng.uniform(-3, 3), rng.uniform(-2, 2), rng.uniform(1, 50));
    const Eigen::Vector4d eye(pc.x(), -pc.y(), -pc.z(), 1.0);
    const Eigen::Vector4d clip = p * eye;
    const double nx = clip.x() / clip.w(), ny = clip.y() / clip.w(), nz = clip.z() / clip.w();
    // Window coordinates -> pixel, rows counted from the top.
    const double u = (nx + 1.0) * 0.5 * cam.width() - 0.5;
    const double v = cam.height() - (ny + 1.0) * 0.5 * cam.height() - 0.5;
    const auto uv = cam.project_camera(pc);
    ASSERT_TRUE(uv);
    EXPECT_NEAR(u, uv->x(), 1e-9);
    EXPECT_NEAR(v, uv->y(), 1e-9);
    EXPECT_GT(nz, -1.0);
    EXPECT_LT(nz, 1.0);
  }
}

TEST(CameraModel, MountPointsTheLens) {
  CameraConfig c;
  c.mount = {0.3, 0.1, 1.2, 0.0, 0.1, 0.2};  // pitched down 0.1, yawed left 0.2
  const CameraModel cam{c};
  // A point on the lens axis projects to the principal point.
  const double d = 7.0;
  const Eigen::Vector3d axis(std::cos(0.1) * std::cos(0.2), std::cos(0.1) * std::sin(0.2),
                             -std::sin(0.1));
  const auto uv = cam.project_body(Eigen::Vector3d(0.3, 0.1, 1.2) + d * axis);
  ASSERT_TRUE(uv);
  EXPECT_NEAR(uv->x(), cam.cx(), 1e-9);
  EXPECT_NEAR(uv->y(), cam.cy(), 1e-9);
  // Left of the axis is left in the image, up is up.
  const auto left = cam.project_body(Eigen::Vector3d(0.3, 0.1, 1.2) + d * axis +
                                     Eigen::Vector3d(-std::sin(0.2), std::cos(0.2), 0.0));
  const auto up =
      cam.project_body(Eigen::Vector3d(0.3, 0.1, 1.2) + d * axis + Eigen::Vector3d(0.0, 0.0, 0.5));
  ASSERT_TRUE(left && up);
  EXPECT_LT(left->x(), cam.cx() - 10.0);
  EXPECT_LT(up->y(), cam.cy() - 10.0);
}

TEST(CameraModel, RejectsBadConfig) {
  CameraConfig c;
  c.width_px = 0;
  EXPECT_THROW(CameraModel{c}, std::invalid_argument);
  c = CameraConfig{};
  c.hfov_rad = 0.0;
  EXPECT_THROW(CameraModel{c}, std::invalid_argument);
  c = CameraConfig{};
  c.mount.z_m = -1.0;
  EXPECT_THROW(CameraModel{c}, std::invalid_argument);
  c = CameraConfig{};
  c.k1 = 5.0;
  EXPECT_THROW(CameraModel{c}, std::invalid_argument);
  c = CameraConfig{};
  c.far_m = c.near_m;
  EXPECT_THROW(CameraModel{c}, std::invalid_argument);
}

}  // namespace
