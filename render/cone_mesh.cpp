#include "render/cone_mesh.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <stdexcept>

namespace shark::render {

namespace {

constexpr double kPi = std::numbers::pi;

std::uint8_t to_u8(double v) {
  return static_cast<std::uint8_t>(std::lround(std::clamp(v, 0.0, 1.0) * 255.0));
}

// Local-frame points of the convex hull that can touch the ground when the
// cone tilts: the plate's corners and the cap rim.
std::vector<Eigen::Vector3d> hull_points(const ConeDims& d) {
  std::vector<Eigen::Vector3d> p;
  for (double z : {0.0, d.plate_height_m})
    for (double sx : {-1.0, 1.0})
      for (double sy : {-1.0, 1.0}) p.emplace_back(sx * d.plate_half_m, sy * d.plate_half_m, z);
  for (int i = 0; i < kConeSegments; ++i) {
    const double a = 2.0 * kPi * i / kConeSegments;
    p.emplace_back(d.top_radius_m * std::cos(a), d.top_radius_m * std::sin(a), d.height_m);
  }
  return p;
}

struct Builder {
  Eigen::Matrix3d rot;
  Eigen::Vector3d trans;
  std::uint8_t id[4];
  std::vector<MeshVertex>& verts;
  std::vector<std::uint32_t>& idx;

  std::uint32_t add(const Eigen::Vector3d& p, const Eigen::Vector3d& n, const Rgb& c) {
    const Eigen::Vector3d pw = rot * p + trans;
    const Eigen::Vector3d nw = rot * n;
    MeshVertex v{};
    for (int k = 0; k < 3; ++k) {
      v.p[k] = static_cast<float>(pw[k]);
      v.n[k] = static_cast<float>(nw[k]);
      v.c[k] = to_u8(c[k]);
      v.id[k] = id[k];
    }
    v.c[3] = 255;
    v.id[3] = 255;
    verts.push_back(v);
    return static_cast<std::uint32_t>(verts.size() - 1);
  }
  void tri(std::uint32_t a, std::uint32_t b, std::uint32_t c) {
    idx.push_back(a);
    idx.push_back(b);
    idx.push_back(c);
  }
  // A planar quad a b c d, counter-clockwise seen from outside.
  void quad(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& c,
            const Eigen::Vector3d& d, const Eigen::Vector3d& n, const Rgb& col) {
    const std::uint32_t i0 = add(a, n, col), i1 = add(b, n, col), i2 = add(c, n, col),
                        i3 = add(d, n, col);
    tri(i0, i1, i2);
    tri(i0, i2, i3);
  }
};

Rgb tinted(const Rgb& c, const Rgb& t) { return {c[0] * t[0], c[1] * t[1], c[2] * t[2]}; }

}  // namespace

Eigen::Matrix4d cone_pose(const SceneCone& cone) {
  const ConeDims& d = cone_dims(cone.color);
  const Eigen::Matrix3d r = (Eigen::AngleAxisd(cone.yaw_rad, Eigen::Vector3d::UnitZ()) *
                             Eigen::AngleAxisd(cone.tilt_rad, Eigen::Vector3d::UnitY()))
                                .toRotationMatrix();
  double zmin = 0.0;
  if (cone.tilt_rad != 0.0) {
    zmin = std::numeric_limits<double>::infinity();
    for (const Eigen::Vector3d& p : hull_points(d)) zmin = std::min(zmin, (r * p).z());
  }
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m.topLeftCorner<3, 3>() = r;
  m.topRightCorner<3, 1>() = Eigen::Vector3d(cone.x_m, cone.y_m, -zmin);
  return m;
}

void append_cone_mesh(const SceneCone& cone, std::uint32_t id, std::vector<MeshVertex>& verts,
                      std::vector<std::uint32_t>& indices, int segments) {
  if (segments < 3) throw std::invalid_argument("append_cone_mesh: segments must be >= 3");
  const ConeDims& d = cone_dims(cone.color);
  const Eigen::Matrix4d m = cone_pose(cone);
  Builder b{m.topLeftCorner<3, 3>(),
            m.topRightCorner<3, 1>(),
            {static_cast<std::uint8_t>(id & 0xFF), static_cast<std::uint8_t>((id >> 8) & 0xFF),
             static_cast<std::uint8_t>((id >> 16) & 0xFF), 255},
            verts,
            indices};
  const Rgb body = tinted(body_rgb(cone.color), cone.tint);
  const Rgb stripe = tinted(stripe_rgb(cone.color), cone.tint);

  // Plate: top, bottom, four sides.
  const double s = d.plate_half_m, ph = d.plate_height_m;
  using V = Eigen::Vector3d;
  b.quad(V(-s, -s, ph), V(s, -s, ph), V(s, s, ph), V(-s, s, ph), V::UnitZ(), body);
  b.quad(V(-s, -s, 0), V(-s, s, 0), V(s, s, 0), V(s, -s, 0), -V::UnitZ(), body);
  b.quad(V(s, -s, 0), V(s, s, 0), V(s, s, ph), V(s, -s, ph), V::UnitX(), body);
  b.quad(V(-s, s, 0), V(-s, -s, 0), V(-s, -s, ph), V(-s, s, ph), -V::UnitX(), body);
  b.quad(V(s, s, 0), V(-s, s, 0), V(-s, s, ph), V(s, s, ph), V::UnitY(), body);
  b.quad(V(-s, -s, 0), V(s, -s, 0), V(s, -s, ph), V(-s, -s, ph), -V::UnitY(), body);

  // Body: bands between the stripe edges, each its own pair of rings (the
  // colour changes at the edge).
  std::vector<double> edges{0.0};
  std::vector<bool> is_stripe;
  for (int k = 0; k < d.bands; ++k) {
    edges.push_back(d.band_lo[k]);
    is_stripe.push_back(false);
    edges.push_back(d.band_hi[k]);
    is_stripe.push_back(true);
  }
  edges.push_back(1.0);
  is_stripe.push_back(false);
  const double body_h = d.height_m - ph;
  const double slope = std::atan2(d.bottom_radius_m - d.top_radius_m, body_h);
  const double nc = std::cos(slope), nz = std::sin(slope);
  for (std::size_t band = 0; band + 1 < edges.size(); ++band) {
    const double f0 = edges[band], f1 = edges[band + 1];
    const double z0 = ph + f0 * body_h, z1 = ph + f1 * body_h;
    const double r0 = d.bottom_radius_m + f0 * (d.top_radius_m - d.bottom_radius_m);
    const double r1 = d.bottom_radius_m + f1 * (d.top_radius_m - d.bottom_radius_m);
    const Rgb& col = is_stripe[band] ? stripe : body;
    const std::uint32_t first = static_cast<std::uint32_t>(verts.size());
    for (int i = 0; i < segments; ++i) {
      const double a = 2.0 * kPi * i / segments;
      const double ca = std::cos(a), sa = std::sin(a);
      const V n(nc * ca, nc * sa, nz);
      b.add(V(r0 * ca, r0 * sa, z0), n, col);
      b.add(V(r1 * ca, r1 * sa, z1), n, col);
    }
    for (int i = 0; i < segments; ++i) {
      const std::uint32_t j = (i + 1) % segments;
      const std::uint32_t lo0 = first + 2 * i, hi0 = lo0 + 1;
      const std::uint32_t lo1 = first + 2 * j, hi1 = lo1 + 1;
      b.tri(lo0, lo1, hi1);
      b.tri(lo0, hi1, hi0);
    }
  }
  // Cap: a fan.
  const std::uint32_t centre = b.add(V(0, 0, d.height_m), V::UnitZ(), body);
  for (int i = 0; i < segments; ++i) {
    const double a = 2.0 * kPi * i / segments;
    b.add(V(d.top_radius_m * std::cos(a), d.top_radius_m * std::sin(a), d.height_m), V::UnitZ(),
          body);
  }
  for (int i = 0; i < segments; ++i) b.tri(centre, centre + 1 + i, centre + 1 + (i + 1) % segments);
}

std::vector<Eigen::Vector3d> cone_mesh_points(const SceneCone& cone) {
  std::vector<MeshVertex> v;
  std::vector<std::uint32_t> idx;
  append_cone_mesh(cone, 0, v, idx);
  std::vector<Eigen::Vector3d> out;
  out.reserve(v.size());
  for (const MeshVertex& m : v) out.emplace_back(m.p[0], m.p[1], m.p[2]);
  return out;
}

}  // namespace shark::render
