// `shark dataset camera` throughput: labelled images per second of
// scenarios::write_camera_dataset (render + id pass + labels + PNG + YOLO
// files + manifest, generated tracks included) on 640 x 480 frames; issue 5
// target >= 100 labelled images/s. PNG at zlib level 1 (Huffman only, the
// dataset's default) and level 0 (stored), to show what the encoding costs.
#include <benchmark/benchmark.h>

#include <filesystem>

#include "scenarios/camera_dataset.h"

namespace {

void dataset(benchmark::State& state, int png_level) {
  const auto dir = std::filesystem::temp_directory_path() / "shark_bench_camera_dataset";
  shark::scenarios::CameraDatasetConfig cfg;
  cfg.tracks = 1;
  cfg.frames_per_track = 100;
  cfg.png_compression = png_level;
  std::size_t images = 0;
  for (auto _ : state) {
    const auto st = shark::scenarios::write_camera_dataset(cfg, dir.string());
    images += st.images;
    cfg.seed += 1;  // another track each round
  }
  std::filesystem::remove_all(dir);
  state.counters["images_per_s"] =
      benchmark::Counter(static_cast<double>(images), benchmark::Counter::kIsRate);
}
void BM_DatasetCameraPng1(benchmark::State& s) { dataset(s, 1); }
void BM_DatasetCameraPng0(benchmark::State& s) { dataset(s, 0); }

}  // namespace

BENCHMARK(BM_DatasetCameraPng1)->Unit(benchmark::kSecond)->UseRealTime()->Iterations(3);
BENCHMARK(BM_DatasetCameraPng0)->Unit(benchmark::kSecond)->UseRealTime()->Iterations(3);
BENCHMARK_MAIN();
