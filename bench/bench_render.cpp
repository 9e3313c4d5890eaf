// Camera frames per second (OsMesaRenderer, 640 x 480, llvmpipe with
// LP_NUM_THREADS=0, one core) over the benchmarks' 300-cone scene (two rings
// of 150 cones around a 15 m circle, every 10th inner cone a big one, the car
// on the centreline), and the cost of the label pass and of PNG encoding.
// cone_triangles: the near meshes of all cones; drawn_triangles: those of
// the last frame (cones in view, far ones coarse, surely back-facing ones and
// those that cover no pixel centre out).
// Issue 5 targets: >= 400 frames/s rendering; >= 100 labelled images/s for
// `shark dataset camera` (bench_camera_dataset measures the command's loop).
#include <benchmark/benchmark.h>

#include "bench/ring_track.h"
#include "render/image_io.h"
#include "render/labels.h"
#include "render/renderer.h"

namespace {

using namespace shark;

struct Setup {
  tracks::Track track = bench::ring_track(300, 10);
  render::Scene scene;
  render::CameraConfig cfg;
  explicit Setup(bool noise) {
    scene.cones = render::cones_from_track(track);
    if (!noise) {
      cfg.noise_sigma_dn = 0.0;
      scene.look.noise_sigma_dn = 0.0;
    }
  }
};

// Frames of the scene; the car creeps along the circle so no two frames are
// the same view (the cone buffer stays: the cones do not change).
void frames(
    benchmark::State& state, bool noise, bool pixel_cull = true,
    render::OsMesaRenderer::BackgroundFill bg = render::OsMesaRenderer::BackgroundFill::Cpu) {
  Setup s(noise);
  render::OsMesaRenderer r(s.cfg);
  r.set_pixel_cull(pixel_cull);
  r.set_background_fill(bg);
  tracks::Pose2 car = s.track.start;
  double t = 0.0;
  r.render(s.scene, car, t);  // llvmpipe compiles its shader variants on first use
  for (auto _ : state) {
    car.yaw_rad += 0.001;
    const autonomy::CameraImage img = r.render(s.scene, car, t);
    t += 0.1;
    benchmark::DoNotOptimize(img.rgb.data());
  }
  state.counters["frames_per_s"] =
      benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
  state.counters["cone_triangles"] = static_cast<double>(r.cone_triangles());
  state.counters["drawn_triangles"] = static_cast<double>(r.drawn_cone_triangles());
}
void BM_Render300Cones(benchmark::State& s) { frames(s, false); }
void BM_Render300ConesNoise(benchmark::State& s) { frames(s, true); }
// Every facing triangle drawn, also those that cover no pixel centre (the
// same pixels): what the renderer's pixel cull saves.
void BM_Render300ConesNoPixelCull(benchmark::State& s) { frames(s, false, false); }
// The ground and the sky drawn by GL (the sky within 1 DN of the CPU's, the
// ground the same but for llvmpipe's texel-edge flips on ~1 % of its
// pixels): what filling them on the CPU saves.
void BM_Render300ConesGlBackground(benchmark::State& s) {
  frames(s, false, true, render::OsMesaRenderer::BackgroundFill::Gl);
}

// The id pass alone, and id pass + label extraction.
void BM_IdPass300Cones(benchmark::State& state) {
  Setup s(false);
  render::OsMesaRenderer r(s.cfg);
  render::IdImage ids;
  r.render_ids(s.scene, s.track.start, ids);
  for (auto _ : state) {
    r.render_ids(s.scene, s.track.start, ids);
    benchmark::DoNotOptimize(ids.id.data());
  }
}
void BM_Labels300Cones(benchmark::State& state) {
  Setup s(false);
  render::OsMesaRenderer r(s.cfg);
  render::IdImage ids;
  std::size_t n = 0;
  r.render_ids(s.scene, s.track.start, ids);
  for (auto _ : state) {
    r.render_ids(s.scene, s.track.start, ids);
    const auto labels = render::label_cones(s.scene, r.camera(), s.track.start, ids);
    n += labels.size();
  }
  state.counters["labels_per_frame"] =
      static_cast<double>(n) / static_cast<double>(state.iterations());
}

// A new scene every frame (cone buffer rebuilt): what the dataset does.
void BM_LabelledFrameNewScene(benchmark::State& state) {
  Setup s(true);
  render::OsMesaRenderer r(s.cfg);
  render::IdImage ids;
  Rng rng(7);
  const render::AppearanceRanges ranges;
  r.render(s.scene, s.track.start, 0.0);
  r.render_ids(s.scene, s.track.start, ids);
  for (auto _ : state) {
    render::Scene scene;
    scene.cones = render::cones_from_track(s.track);
    render::vary_cones(scene.cones, ranges, rng);
    scene.look = render::draw_appearance(ranges, rng);
    const autonomy::CameraImage img = r.render(scene, s.track.start, 0.0);
    r.render_ids(scene, s.track.start, ids);
    const auto labels = render::label_cones(scene, r.camera(), s.track.start, ids);
    benchmark::DoNotOptimize(img.rgb.data());
    benchmark::DoNotOptimize(labels.data());
  }
  state.counters["frames_per_s"] =
      benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}

// PNG encoding of one rendered (noisy) frame: zlib level, Huffman-only strategy.
void BM_EncodePng(benchmark::State& state) {
  Setup s(true);
  render::OsMesaRenderer r(s.cfg);
  const autonomy::CameraImage img = r.render(s.scene, s.track.start, 0.0);
  std::size_t bytes = 0;
  for (auto _ : state) {
    const auto png = render::encode_png(img, static_cast<int>(state.range(0)), state.range(1) != 0);
    bytes = png.size();
  }
  state.counters["bytes"] = static_cast<double>(bytes);
}

}  // namespace

BENCHMARK(BM_Render300Cones)->Unit(benchmark::kMillisecond)->MinTime(2.0);
BENCHMARK(BM_Render300ConesNoise)->Unit(benchmark::kMillisecond)->MinTime(2.0);
BENCHMARK(BM_Render300ConesNoPixelCull)->Unit(benchmark::kMillisecond)->MinTime(2.0);
BENCHMARK(BM_Render300ConesGlBackground)->Unit(benchmark::kMillisecond)->MinTime(2.0);
BENCHMARK(BM_IdPass300Cones)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Labels300Cones)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_LabelledFrameNewScene)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_EncodePng)
    ->Args({0, 0})
    ->Args({1, 0})
    ->Args({1, 1})
    ->Args({6, 0})
    ->Unit(benchmark::kMillisecond);
BENCHMARK_MAIN();
