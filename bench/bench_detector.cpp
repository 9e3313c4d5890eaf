// Camera cone detector inference per 640 x 480 frame on one thread (issue 5
// target <= 15 ms per frame on one core): YoloConeDetector::detect (resize to
// the network input, forward pass, decode, per-class NMS) on a rendered frame
// of a held-out generated track, and the forward pass alone (raw_output),
// both with the default fused inference (YoloDetectorConfig::fused_inference).
// BM_DetectorFrameRoi: detect_rows() on the rows below the horizon as the
// stack runs it (CameraPerceptionConfig::detector_roi with the shipped
// calibration), /1 with the far band pass (YoloDetectorConfig::far_band_rows
// 40), /0 without (the default); the second argument: the network's
// arithmetic (0 auto, 1 f32, 2 bf16; DetectorPrecision); the third: 1 = with
// the test-time flip (YoloDetectorConfig::flip_tta); the fourth: 2 = the far
// band zoomed 2x (far_band_zoom; rows 48, context 16, no blur, score scale 1:
// scenarios/camera_cones_test_field.yaml), 3 = that with the band's own flip
// (far_band_flip), 1 = neither. The model: $SHARK_DETECTOR_MODEL, else
// autonomy/models/cone_detector.pt (the full-resolution one:
// SHARK_DETECTOR_MODEL=autonomy/models/cone_detector_full_res.pt; it has no
// band pass, so /1/0 is /0/0 for it).
#include <benchmark/benchmark.h>

#include <cstdlib>
#include <string>

#include "autonomy/perception/vision/camera_cone_perception.h"
#include "autonomy/perception/vision/yolo_detector.h"
#include "render/renderer.h"
#include "scenarios/camera_dataset.h"

namespace {

std::string model_path() {
  const char* env = std::getenv("SHARK_DETECTOR_MODEL");
  return env != nullptr ? env : SHARK_SOURCE_DIR "/autonomy/models/cone_detector.pt";
}

shark::autonomy::CameraImage frame() {
  shark::scenarios::CameraDatasetConfig cfg;
  const shark::tracks::Track track = shark::tracks::generate_track(1000000, cfg.generator);
  shark::Rng rng(7);
  const shark::scenarios::DatasetPose pose = shark::scenarios::draw_pose(track, cfg, rng);
  shark::render::Scene scene;
  scene.look = shark::render::draw_appearance(cfg.appearance, rng);
  scene.cones = shark::render::cones_from_track(track);
  shark::render::OsMesaRenderer renderer(cfg.camera);
  return renderer.render(scene, pose.car, 0.0);
}

void BM_DetectorFrame(benchmark::State& state) {
  const shark::autonomy::CameraImage img = frame();
  shark::autonomy::YoloConeDetector det(model_path());
  std::size_t boxes = 0;
  for (auto _ : state) {
    const auto d = det.detect(img);
    boxes = d.size();
    benchmark::DoNotOptimize(d.data());
  }
  state.counters["boxes"] = static_cast<double>(boxes);
  state.counters["input_w"] = det.arch().input_w;
  state.counters["input_h"] = det.arch().input_h;
}

// state.range(0): 1 = with the far band (far_band_rows 40, the measured
// best), 0 = without (the default).
void BM_DetectorFrameRoi(benchmark::State& state) {
  const shark::autonomy::CameraImage img = frame();
  shark::autonomy::YoloDetectorConfig cfg;
  cfg.far_band_rows = state.range(0) == 1 ? 40 : 0;
  cfg.precision = static_cast<shark::autonomy::DetectorPrecision>(state.range(1));
  cfg.flip_tta = state.range(2) == 1;
  if (state.range(3) >= 2) {  // the zoomed far band, as camera_cones_test_field runs it
    cfg = shark::autonomy::with_zoomed_far_band(cfg);
    cfg.far_band_flip = state.range(3) == 3;
  }
  shark::autonomy::YoloConeDetector det(model_path(), cfg);
  const shark::autonomy::GroundHomography h = shark::autonomy::GroundHomography::load(
      SHARK_SOURCE_DIR "/autonomy/models/camera_default_calibration.yaml");
  const int first_row = shark::autonomy::detector_roi_first_row(
      h, shark::autonomy::CameraPerceptionConfig{}.roi_margin_px);
  std::size_t boxes = 0;
  for (auto _ : state) {
    const auto d = det.detect_rows(img, first_row);
    boxes = d.size();
    benchmark::DoNotOptimize(d.data());
  }
  state.counters["boxes"] = static_cast<double>(boxes);
  state.counters["bf16"] = std::string(det.precision()) == "bf16";
  state.counters["first_row"] = det.window_first_row(img.height, first_row);
  state.counters["band_rows"] = det.band_rows(img.width, img.height, first_row).second -
                                det.band_rows(img.width, img.height, first_row).first;
}

void BM_DetectorForwardOnly(benchmark::State& state) {
  const shark::autonomy::CameraImage img = frame();
  shark::autonomy::YoloConeDetector det(model_path());
  for (auto _ : state) {
    const auto raw = det.raw_output(img);
    benchmark::DoNotOptimize(raw.data());
  }
}

}  // namespace

BENCHMARK(BM_DetectorFrame)->Unit(benchmark::kMillisecond)->MinTime(2.0);
BENCHMARK(BM_DetectorFrameRoi)
    ->Args({1, 0, 0, 1})
    ->Args({0, 0, 0, 1})
    ->Args({0, 1, 0, 1})
    ->Args({0, 2, 0, 1})
    ->Args({0, 0, 1, 1})
    ->Args({0, 0, 0, 2})
    ->Args({0, 0, 0, 3})
    ->Unit(benchmark::kMillisecond)
    ->MinTime(2.0);
BENCHMARK(BM_DetectorForwardOnly)->Unit(benchmark::kMillisecond)->MinTime(2.0);
BENCHMARK_MAIN();
