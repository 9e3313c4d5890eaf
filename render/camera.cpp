#include "render/camera.h"

#include <cmath>
#include <stdexcept>
#include <string>

namespace shark::render {

namespace {

bool finite_all(std::initializer_list<double> v) {
  for (double x : v)
    if (!std::isfinite(x)) return false;
  return true;
}

}  // namespace

void validate(const CameraConfig& c) {
  auto bad = [](const std::string& what) { throw std::invalid_argument("CameraConfig: " + what); };
  if (c.width_px < 16 || c.width_px > 8192) bad("width_px must be in 16..8192");
  if (c.height_px < 16 || c.height_px > 8192) bad("height_px must be in 16..8192");
  if (c.fx_px == 0.0) {
    if (!(c.hfov_rad > 0.01 && c.hfov_rad < 3.0)) bad("hfov_rad must be in (0.01, 3.0)");
  } else if (!(c.fx_px > 0.0 && std::isfinite(c.fx_px))) {
    bad("fx_px must be > 0 (or 0: from hfov_rad)");
  }
  if (!(c.fy_px >= 0.0 && std::isfinite(c.fy_px))) bad("fy_px must be >= 0 (0: = fx)");
  if (!finite_all({c.cx_px, c.cy_px, c.k1, c.k2, c.p1, c.p2})) bad("non-finite intrinsics");
  if (c.cx_px >= c.width_px || c.cy_px >= c.height_px) bad("principal point outside the image");
  if (std::abs(c.k1) > 2.0 || std::abs(c.k2) > 2.0 || std::abs(c.p1) > 0.1 || std::abs(c.p2) > 0.1)
    bad("distortion out of range (|k1|,|k2| <= 2, |p1|,|p2| <= 0.1)");
  const auto& m = c.mount;
  if (!finite_all({m.x_m, m.y_m, m.z_m, m.roll_rad, m.pitch_rad, m.yaw_rad}))
    bad("non-finite mount");
  if (!(m.z_m > 0.0 && m.z_m < 5.0)) bad("mount.z_m must be in (0, 5) m");
  if (!(c.rate_hz > 0.0 && c.rate_hz <= 200.0)) bad("rate_hz must be in (0, 200]");
  if (!(c.near_m > 0.0 && c.far_m > 10.0 * c.near_m && std::isfinite(c.far_m)))
    bad("need 0 < near_m and far_m > 10 near_m (finite)");
  if (!(c.gain > 0.0 && c.gain <= 10.0)) bad("gain must be in (0, 10]");
  if (!(c.noise_sigma_dn >= 0.0 && c.noise_sigma_dn <= 50.0))
    bad("noise_sigma_dn must be in [0, 50]");
  if (!(c.lod_px >= 0.0 && std::isfinite(c.lod_px))) bad("lod_px must be >= 0 (finite)");
}

Eigen::Isometry3d mount_to_body(const autonomy::SensorMount& m) {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.linear() = (Eigen::AngleAxisd(m.yaw_rad, Eigen::Vector3d::UnitZ()) *
                Eigen::AngleAxisd(m.pitch_rad, Eigen::Vector3d::UnitY()) *
                Eigen::AngleAxisd(m.roll_rad, Eigen::Vector3d::UnitX()))
                   .toRotationMatrix();
  t.translation() = Eigen::Vector3d(m.x_m, m.y_m, m.z_m);
  return t;
}

CameraModel::CameraModel(const CameraConfig& cfg) : cfg_(cfg) {
  validate(cfg_);
  fx_ = cfg_.fx_px > 0.0 ? cfg_.fx_px : 0.5 * cfg_.width_px / std::tan(0.5 * cfg_.hfov_rad);
  fy_ = cfg_.fy_px > 0.0 ? cfg_.fy_px : fx_;
  cx_ = cfg_.cx_px >= 0.0 ? cfg_.cx_px : 0.5 * (cfg_.width_px - 1);
  cy_ = cfg_.cy_px >= 0.0 ? cfg_.cy_px : 0.5 * (cfg_.height_px - 1);
  // Sensor frame (x lens axis, y left, z up) -> optical frame (x right,
  // y down, z forward).
  Eigen::Matrix3d sensor_to_optical;
  sensor_to_optical << 0, -1, 0, 0, 0, -1, 1, 0, 0;
  Eigen::Isometry3d s2o = Eigen::Isometry3d::Identity();
  s2o.linear() = sensor_to_optical;
  body_to_cam_ = s2o * mount_to_body(cfg_.mount).inverse();
}

bool CameraModel::has_distortion() const {
  return cfg_.k1 != 0.0 || cfg_.k2 != 0.0 || cfg_.p1 != 0.0 || cfg_.p2 != 0.0;
}

Eigen::Isometry3d CameraModel::world_to_camera(const tracks::Pose2& car) const {
  Eigen::Isometry3d body_to_world = Eigen::Isometry3d::Identity();
  body_to_world.linear() = Eigen::AngleAxisd(car.yaw_rad, Eigen::Vector3d::UnitZ()).matrix();
  body_to_world.translation() = Eigen::Vector3d(car.x_m, car.y_m, 0.0);
  return body_to_cam_ * body_to_world.inverse();
}

Eigen::Vector2d CameraModel::distort(const Eigen::Vector2d& xn) const {
  const double x = xn.x(), y = xn.y();
  const double r2 = x * x + y * y;
  const double radial = 1.0 + cfg_.k1 * r2 + cfg_.k2 * r2 * r2;
  return {x * radial + 2.0 * cfg_.p1 * x * y + cfg_.p2 * (r2 + 2.0 * x * x),
          y * radial + cfg_.p1 * (r2 + 2.0 * y * y) + 2.0 * cfg_.p2 * x * y};
}

Eigen::Vector2d CameraModel::undistort(const Eigen::Vector2d& xd) const {
  if (!has_distortion()) return xd;
  Eigen::Vector2d x = xd;
  // Fixed point x = (xd - tangential(x)) / radial(x); converges for the mild
  // lenses validate() admits.
  for (int it = 0; it < 20; ++it) {
    const double r2 = x.squaredNorm();
    const double radial = 1.0 + cfg_.k1 * r2 + cfg_.k2 * r2 * r2;
    const double tx = 2.0 * cfg_.p1 * x.x() * x.y() + cfg_.p2 * (r2 + 2.0 * x.x() * x.x());
    const double ty = cfg_.p1 * (r2 + 2.0 * x.y() * x.y()) + 2.0 * cfg_.p2 * x.x() * x.y();
    const Eigen::Vector2d next((xd.x() - tx) / radial, (xd.y() - ty) / radial);
    if ((next - x).squaredNorm() < 1e-24) return next;
    x = next;
  }
  return x;
}

std::optional<Eigen::Vector2d> CameraModel::project_camera(const Eigen::Vector3d& pc) const {
  if (!(pc.z() > cfg_.near_m)) return std::nullopt;
  const Eigen::Vector2d xd = distort(Eigen::Vector2d(pc.x() / pc.z(), pc.y() / pc.z()));
  return Eigen::Vector2d(fx_ * xd.x() + cx_, fy_ * xd.y() + cy_);
}

std::optional<Eigen::Vector2d> CameraModel::project_world(const Eigen::Vector3d& pw,
                                                          const tracks::Pose2& car) const {
  return project_camera(world_to_camera(car) * pw);
}

std::optional<Eigen::Vector2d> CameraModel::project_body(const Eigen::Vector3d& pb) const {
  return project_camera(body_to_cam_ * pb);
}

bool CameraModel::in_image(const Eigen::Vector2d& uv) const {
  return uv.x() >= -0.5 && uv.x() <= cfg_.width_px - 0.5 && uv.y() >= -0.5 &&
         uv.y() <= cfg_.height_px - 0.5;
}

Eigen::Vector3d CameraModel::pixel_ray(double u, double v) const {
  const Eigen::Vector2d xn = undistort(Eigen::Vector2d((u - cx_) / fx_, (v - cy_) / fy_));
  return Eigen::Vector3d(xn.x(), xn.y(), 1.0).normalized();
}

CameraModel::Ray CameraModel::world_ray(double u, double v, const tracks::Pose2& car) const {
  const Eigen::Isometry3d cam_to_world = world_to_camera(car).inverse();
  return {cam_to_world.translation(), cam_to_world.linear() * pixel_ray(u, v)};
}

std::optional<Eigen::Vector2d> CameraModel::pixel_to_ground(double u, double v,
                                                            const tracks::Pose2& car) const {
  const Ray r = world_ray(u, v, car);
  if (!(r.dir.z() < -1e-9)) return std::nullopt;
  const double t = -r.origin.z() / r.dir.z();
  return Eigen::Vector2d(r.origin.x() + t * r.dir.x(), r.origin.y() + t * r.dir.y());
}

Eigen::Matrix4d CameraModel::gl_projection(int w, int h, double ccx, double ccy) const {
  // ndc_x = 2 (u + 0.5) / w - 1 with u = fx X/Z + cx and eye (X, -Y, -Z);
  // ndc_y = 1 - 2 (v + 0.5) / h with v = fy Y/Z + cy.
  const double n = cfg_.near_m, f = cfg_.far_m;
  Eigen::Matrix4d p = Eigen::Matrix4d::Zero();
  p(0, 0) = 2.0 * fx_ / w;
  p(0, 2) = 1.0 - 2.0 * (ccx + 0.5) / w;
  p(1, 1) = 2.0 * fy_ / h;
  p(1, 2) = 2.0 * (ccy + 0.5) / h - 1.0;
  p(2, 2) = -(f + n) / (f - n);
  p(2, 3) = -2.0 * f * n / (f - n);
  p(3, 2) = -1.0;
  return p;
}

}  // namespace shark::render
