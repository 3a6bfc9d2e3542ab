// NICP of a template against a 150k-triangle phantom (goal ≤ 2 s on 2 cores) and the buccal
// extension (goal ≤ 0.2 s). Prints the per-iteration split of NICP.
#include "anatomy/phantom.h"
#include "anatomy/template.h"
#include "registration/buccal_extension.h"
#include "registration/register.h"

#include <benchmark/benchmark.h>

namespace {
using namespace cleftplate;

void Nicp150k(benchmark::State& state) {
  PhantomOptions options;
  options.diagnosis = {CleftType::Uclp, Side::Left};
  options.triangles = 150000;
  options.noise = 0.05;
  options.random_pose = true;
  const Phantom phantom = make_phantom(options);
  const Template t = load_template(default_template_directory(), options.diagnosis);
  NicpTimings total;
  int solves = 0, runs = 0;
  for (auto _ : state) {
    const RegistrationResult r = register_template(t, phantom.scan, phantom.landmarks);
    total.correspondences += r.nicp.timings.correspondences;
    total.assembly += r.nicp.timings.assembly;
    total.factorization += r.nicp.timings.factorization;
    total.solve += r.nicp.timings.solve;
    solves += r.nicp.iterations;
    ++runs;
  }
  const double per = 1000.0 / std::max(solves, 1);
  state.counters["solves"] = static_cast<double>(solves) / runs;
  state.counters["corr_ms_per_it"] = total.correspondences * per;
  state.counters["asm_ms_per_it"] = total.assembly * per;
  state.counters["fact_ms_per_it"] = total.factorization * per;
  state.counters["solve_ms_per_it"] = total.solve * per;
}
BENCHMARK(Nicp150k)->Unit(benchmark::kMillisecond)->MinTime(5.0);

void BuccalExtension2mm(benchmark::State& state) {
  const Template t = load_template(default_template_directory(), {CleftType::Uclp, Side::Left});
  for (auto _ : state) benchmark::DoNotOptimize(extend_buccal(t, {2.0, 9}).mesh.num_vertices());
}
BENCHMARK(BuccalExtension2mm)->Unit(benchmark::kMillisecond)->MinTime(2.0);
}  // namespace

BENCHMARK_MAIN();
