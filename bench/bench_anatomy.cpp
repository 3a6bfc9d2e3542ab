// Phantom generation (goal: a 150k-triangle phantom in under 1 s on these 2 cores) and template
// construction.
#include "anatomy/phantom.h"
#include "anatomy/template.h"

#include <benchmark/benchmark.h>

namespace {
using namespace cleftplate;

void Phantom150k(benchmark::State& state) {
  PhantomOptions options;
  options.diagnosis = {static_cast<CleftType>(state.range(0)), state.range(0) == 0 ? Side::Left : Side::None};
  options.triangles = 150000;
  options.noise = 0.05;
  options.cast_base = state.range(1) != 0;
  std::uint64_t seed = 1;
  for (auto _ : state) {
    options.seed = seed++;
    benchmark::DoNotOptimize(make_phantom(options).scan.num_triangles());
  }
}
BENCHMARK(Phantom150k)->ArgsProduct({{0, 1, 2, 3}, {0, 1}})->ArgNames({"type", "cast"})->Unit(benchmark::kMillisecond);

void TemplateBuild(benchmark::State& state) {
  for (auto _ : state) benchmark::DoNotOptimize(build_template(CleftType::Bclp).plate_faces.size());
}
BENCHMARK(TemplateBuild)->Unit(benchmark::kMillisecond);
}  // namespace

BENCHMARK_MAIN();
