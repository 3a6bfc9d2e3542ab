// NICP of a template against a 150k-triangle phantom (goal ≤ 0.9 s on 2 cores) and the buccal
// extension (goal ≤ 0.2 s). Prints the per-iteration split of NICP.
#include "anatomy/phantom.h"
#include "anatomy/template.h"
#include "registration/buccal_extension.h"
#include "mesh/spatial.h"
#include "registration/register.h"

#include <benchmark/benchmark.h>

#include <optional>

namespace {
using namespace cleftplate;

/// `indexed`: the scan's closest-point structure built once beforehand, as a design does (it serves
/// the network, the registration and the plate stage); otherwise each registration builds its own.
void register_150k(benchmark::State& state, bool indexed) {
  PhantomOptions options;
  options.diagnosis = {CleftType::Uclp, Side::Left};
  options.triangles = 150000;
  options.noise = 0.05;
  options.random_pose = true;
  const Phantom phantom = make_phantom(options);
  const Template t = load_template(default_template_directory(), options.diagnosis);
  const std::optional<SurfaceLocator> locator = indexed ? std::optional<SurfaceLocator>(phantom.scan) : std::nullopt;
  NicpTimings total;
  int solves = 0, runs = 0, factorizations = 0;
  for (auto _ : state) {
    const RegistrationResult r = register_template(t, phantom.scan, phantom.landmarks, {}, locator ? &*locator : nullptr);
    total.correspondences += r.nicp.timings.correspondences;
    total.assembly += r.nicp.timings.assembly;
    total.factorization += r.nicp.timings.factorization;
    total.solve += r.nicp.timings.solve;
    total.setup += r.nicp.timings.setup;
    total.guard += r.nicp.timings.guard;
    solves += r.nicp.iterations;
    factorizations += r.nicp.factorizations;
    ++runs;
  }
  const double per = 1000.0 / std::max(solves, 1);
  state.counters["solves"] = static_cast<double>(solves) / runs;
  state.counters["corr_ms_per_it"] = total.correspondences * per;
  state.counters["asm_ms_per_it"] = total.assembly * per;
  state.counters["fact_ms_per_it"] = total.factorization * per;
  state.counters["solve_ms_per_it"] = total.solve * per;
  state.counters["setup_ms"] = 1000.0 * total.setup / runs;
  state.counters["guard_ms"] = 1000.0 * total.guard / runs;
  state.counters["factorizations"] = static_cast<double>(factorizations) / runs;
}
void Nicp150k(benchmark::State& state) { register_150k(state, false); }
void Nicp150kIndexed(benchmark::State& state) { register_150k(state, true); }
BENCHMARK(Nicp150k)->Unit(benchmark::kMillisecond)->MinTime(5.0);
BENCHMARK(Nicp150kIndexed)->Unit(benchmark::kMillisecond)->MinTime(5.0);

void BuccalExtension2mm(benchmark::State& state) {
  const Template t = load_template(default_template_directory(), {CleftType::Uclp, Side::Left});
  for (auto _ : state) benchmark::DoNotOptimize(extend_buccal(t, {2.0, 9}).mesh.num_vertices());
}
BENCHMARK(BuccalExtension2mm)->Unit(benchmark::kMillisecond)->MinTime(2.0);
}  // namespace

BENCHMARK_MAIN();
