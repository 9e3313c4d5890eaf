// Camera frames from a Scene: an OSMesa (Mesa llvmpipe, CPU, headless)
// renderer behind an interface, and a null renderer for runs without a
// camera.
//
// OsMesaRenderer draws, in one OSMesa context of its own (compatibility
// profile, GLSL 1.30):
//   sky      a full-screen pass, horizon -> zenith gradient by the view ray's
//            elevation (sqrt), plus a glow around the sun;
//   ground   flat z = 0, a 1800 m square centred under the camera, textured
//            with a tileable value-noise fBm (made once per renderer) sampled
//            at two scales; the frame's ground_seed places it (offset,
//            rotation), ground_texture_m scales it, ground_contrast and
//            ground_rgb tone it; Lambert lit;
//   cones    one vertex + index buffer for all cones (rebuilt only when the
//            cone list changes), per-vertex Lambert: colour (ambient + sun
//            max(0, n . l)), lights scaled by exposure x camera gain.
// No shadows. Then, on the CPU: the distortion warp (cv::remap from a larger
// pinhole canvas, only when the camera has distortion) and sensor noise
// (approximately Gaussian, Irwin-Hall of three uniforms per channel from a
// counter-based hash seeded by the frame's noise_seed and stamp; sigma =
// hypot(camera noise, scene noise)).
// llvmpipe rasterises in the calling thread with LP_NUM_THREADS=0, which the
// constructor sets unless the environment already has it: one thread, same
// scene, same pixels.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "autonomy/io.h"
#include "render/camera.h"
#include "render/scene.h"
#include "tracks/track.h"

namespace shark::render {

// Per pixel, row-major from the top-left: 0 = no cone, else cone index + 1
// into Scene::cones.
struct IdImage {
  int width = 0;
  int height = 0;
  std::vector<std::uint32_t> id;
};

class Renderer {
 public:
  virtual ~Renderer() = default;
  // The frame the camera takes with the car (CoG) at `car`.
  virtual autonomy::CameraImage render(const Scene& scene, const tracks::Pose2& car,
                                       double stamp_s) = 0;
  // Which cone each pixel shows, same geometry as render() (the ground
  // occludes, the sky does not); false if this renderer draws nothing.
  virtual bool render_ids(const Scene& scene, const tracks::Pose2& car, IdImage& out) = 0;
  virtual const CameraModel& camera() const = 0;
};

// Draws nothing: an empty image (width = height = 0) with the stamp.
class NullRenderer final : public Renderer {
 public:
  explicit NullRenderer(const CameraConfig& cfg) : camera_(cfg) {}
  autonomy::CameraImage render(const Scene&, const tracks::Pose2&, double stamp_s) override;
  bool render_ids(const Scene&, const tracks::Pose2&, IdImage& out) override;
  const CameraModel& camera() const override { return camera_; }

 private:
  CameraModel camera_;
};

class OsMesaRenderer final : public Renderer {
 public:
  // Throws std::runtime_error if no OSMesa context can be made.
  explicit OsMesaRenderer(const CameraConfig& cfg);
  ~OsMesaRenderer() override;
  OsMesaRenderer(const OsMesaRenderer&) = delete;
  OsMesaRenderer& operator=(const OsMesaRenderer&) = delete;

  autonomy::CameraImage render(const Scene& scene, const tracks::Pose2& car,
                               double stamp_s) override;
  bool render_ids(const Scene& scene, const tracks::Pose2& car, IdImage& out) override;
  const CameraModel& camera() const override { return camera_; }
  // Triangles of all cones' near meshes (for the benchmark's record), and
  // those the last frame drew (the cones in view, far ones at the far mesh).
  std::size_t cone_triangles() const;
  std::size_t drawn_cone_triangles() const;
  // Leave out cone triangles that cover no pixel centre (on by default; the
  // pixels are the same either way: for tests and benchmarks).
  void set_pixel_cull(bool on);
  // Who draws the ground and the sky. Cpu (the default): GL draws the
  // markers and cones on an empty canvas, the CPU fills the rest with the
  // ground and the sky as their programs would draw them (the sky within
  // 1 DN; the ground's nearest texel the same but where llvmpipe's float
  // sampling point lies within rounding of a texel edge; docs/camera.md);
  // CpuBaseline the same without AVX2 (the bytes of Cpu); Gl: GL draws both.
  // For tests and benchmarks.
  enum class BackgroundFill { Cpu, CpuBaseline, Gl };
  void set_background_fill(BackgroundFill how);

 private:
  struct Impl;
  CameraModel camera_;
  std::unique_ptr<Impl> impl_;
};

// "osmesa" or "null"; throws std::invalid_argument on another name.
std::unique_ptr<Renderer> make_renderer(const std::string& kind, const CameraConfig& cfg);

}  // namespace shark::render
