// Triangle meshes of the cones as the renderer draws them (and the label
// code projects them): plate as a box, the body as a frustum split into
// coloured bands at the stripes, a flat cap. kConeSegments around.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "render/scene.h"

namespace shark::render {

constexpr int kConeSegments = 16;
// The renderer's far level of detail: this many segments around (the
// polygon's corners are every other corner of the near mesh's).
constexpr int kConeSegmentsFar = 8;

// 32 bytes: what the vertex buffer holds.
struct MeshVertex {
  float p[3];          // world position [m]
  float n[3];          // unit normal
  std::uint8_t c[4];   // reflectance RGBA
  std::uint8_t id[4];  // id colour: id = r | g << 8 | b << 16 (0 = no cone)
};
static_assert(sizeof(MeshVertex) == 32);

// Appends the mesh of `cone` (world frame) with the id colour of `id`,
// `segments` (>= 3) around.
void append_cone_mesh(const SceneCone& cone, std::uint32_t id, std::vector<MeshVertex>& verts,
                      std::vector<std::uint32_t>& indices, int segments = kConeSegments);

// The mesh vertices of the cone (world frame), for projected extents.
std::vector<Eigen::Vector3d> cone_mesh_points(const SceneCone& cone);

// The cone's local frame (base centre on the ground, z up) -> world,
// tilt and yaw included; the lowest point of a tilted cone touches z = 0.
Eigen::Matrix4d cone_pose(const SceneCone& cone);

}  // namespace shark::render
