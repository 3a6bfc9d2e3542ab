// Landmark inference on a 150k-triangle scan, operators included (goal ≤ 1 s on 2 cores), with
// the split into resampling + operators, stage 1, stage 2 and the local stage (its patches'
// operators included). SpectralBasis: the network's 128 eigenpairs of a scan's resampled copy,
// solved whole or in parts at once (laplacian_eigenpairs's `slices`).
#include "anatomy/phantom.h"
#include "landmarks/landmarker.h"
#include "landmarks/operators.h"
#include "mesh/geometry.h"
#include "mesh/laplacian.h"

#include <benchmark/benchmark.h>

namespace {
using namespace cleftplate;

void Landmarks150k(benchmark::State& state) {
  keep_freed_memory();  // as the command line does
  PhantomOptions options;
  options.diagnosis = {CleftType::Uclp, Side::Left};
  options.triangles = 150000;
  options.noise = 0.05;
  options.random_pose = true;
  options.cast_base = state.range(0) != 0;
  const Phantom phantom = make_phantom(options);
  const LandmarkNetwork network = LandmarkNetwork::load(default_network_path());
  StageTimings total;
  int runs = 0;
  for (auto _ : state) {
    const LandmarkPrediction p = network.predict(phantom.scan);
    total.operators += p.timings.operators;
    total.stage1 += p.timings.stage1;
    total.stage2 += p.timings.stage2;
    total.local += p.timings.local;
    ++runs;
  }
  state.counters["operators_ms"] = 1000 * total.operators / runs;
  state.counters["stage1_ms"] = 1000 * total.stage1 / runs;
  state.counters["stage2_ms"] = 1000 * total.stage2 / runs;
  state.counters["local_ms"] = 1000 * total.local / runs;
  state.counters["triangles"] = phantom.scan.num_triangles();
}
BENCHMARK(Landmarks150k)->Arg(0)->Arg(1)->ArgName("cast")->Unit(benchmark::kMillisecond)->MinTime(5.0);

void SpectralBasis(benchmark::State& state) {
  PhantomOptions options;
  options.diagnosis = {CleftType::Uclp, Side::Left};
  options.triangles = 50000;
  options.cast_base = true;
  const Mesh copy = resample_for_network(make_phantom(options).scan);
  const Eigen::VectorXd mass = lumped_mass(copy);
  const Eigen::SparseMatrix<double> laplacian = cotangent_laplacian(copy);
  for (auto _ : state) benchmark::DoNotOptimize(laplacian_eigenpairs(laplacian, mass, 128, static_cast<int>(state.range(0))));
  state.counters["vertices"] = copy.num_vertices();
}
BENCHMARK(SpectralBasis)->Arg(1)->Arg(2)->ArgName("slices")->Unit(benchmark::kMillisecond)->MinTime(2.0);

}  // namespace

BENCHMARK_MAIN();
