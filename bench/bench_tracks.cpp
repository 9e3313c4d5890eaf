// Track generation and the rules check. Target: >= 100 valid tracks/s on one core.
#include <benchmark/benchmark.h>

#include "tracks/generator.h"
#include "tracks/rules.h"
#include "tracks/stock.h"

namespace {

void BM_GenerateTrack(benchmark::State& state) {
  std::uint64_t seed = 0;
  for (auto _ : state) {
    auto t = shark::tracks::generate_track(seed++);
    benchmark::DoNotOptimize(t);
  }
  state.counters["tracks_per_s"] =
      benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_GenerateTrack)->Unit(benchmark::kMillisecond);

void BM_CheckRules(benchmark::State& state) {
  const auto t = shark::tracks::stock_track("autocross_a");
  for (auto _ : state) {
    auto v = shark::tracks::check_rules(t);
    benchmark::DoNotOptimize(v);
  }
}
BENCHMARK(BM_CheckRules)->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();
