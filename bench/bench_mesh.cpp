// Read + clean + AABB build of a 400k-triangle binary STL (goal: ≤ 1 s on 2 cores), and the
// printability check of the same surface.
#include "mesh/clean.h"
#include "mesh/io.h"
#include "mesh/spatial.h"
#include "plate/printability.h"
#include "support/shapes.h"

#include <benchmark/benchmark.h>

#include <cmath>
#include <filesystem>

namespace {
using namespace cleftplate;

/// A wavy height field of n×n cells over 60 mm (2n² triangles), like a dense scan.
Mesh wavy_surface(int n) {
  Mesh mesh = testing::grid(n, 60.0 / n);
  for (int i = 0; i < mesh.num_vertices(); ++i)
    mesh.vertices(i, 2) = 3.0 * std::sin(mesh.vertices(i, 0) / 7.0) * std::cos(mesh.vertices(i, 1) / 5.0);
  return mesh;
}

const std::string& scan_path() {
  static const std::string path = [] {
    const std::string p = (std::filesystem::temp_directory_path() / "cleftplate_bench_400k.stl").string();
    write_mesh(wavy_surface(448), p);  // 401,408 triangles, 20 MB
    return p;
  }();
  return path;
}

void ReadCleanAabb400k(benchmark::State& state) {
  const std::string& path = scan_path();
  for (auto _ : state) {
    Mesh mesh = read_mesh(path);
    clean(mesh);
    SurfaceLocator locator(mesh);
    benchmark::DoNotOptimize(locator.closest({30, 30, 10}).distance);
  }
  state.counters["triangles"] = 401408;
}
BENCHMARK(ReadCleanAabb400k)->Unit(benchmark::kMillisecond)->MinTime(3.0);

void ReadOnly400k(benchmark::State& state) {
  const std::string& path = scan_path();
  for (auto _ : state) benchmark::DoNotOptimize(read_mesh(path).num_vertices());
}
BENCHMARK(ReadOnly400k)->Unit(benchmark::kMillisecond)->MinTime(2.0);

void CheckPrintability400k(benchmark::State& state) {
  // Topology, manifoldness and the self-intersection search on the open surface (no thickness:
  // it is not closed).
  const Mesh mesh = wavy_surface(448);
  for (auto _ : state) benchmark::DoNotOptimize(check_printability(mesh).self_intersections);
}
BENCHMARK(CheckPrintability400k)->Unit(benchmark::kMillisecond)->MinTime(2.0);


/// Closest points on a 150k-triangle surface for 4,000 queries 0.3 mm off it, one thread: from
/// the root, from the answer of a query 0.1 mm away (as NICP's iterations search), and bounded at 4 mm.
void ClosestPoints150k(benchmark::State& state) {
  const Mesh mesh = wavy_surface(274);  // 150,152 triangles
  const SurfaceLocator locator(mesh);
  std::vector<Eigen::Vector3d> queries;
  for (int i = 0; i < mesh.num_vertices(); i += mesh.num_vertices() / 4000)
    queries.push_back(mesh.vertex(i) + Eigen::Vector3d(0.05, -0.04, 0.3));
  std::vector<SurfacePoint> hints;
  for (const auto& q : queries) hints.push_back(locator.closest(q + Eigen::Vector3d(0.1, 0, 0)));
  const int mode = static_cast<int>(state.range(0));
  for (auto _ : state)
    for (size_t k = 0; k < queries.size(); ++k) {
      if (mode == 0) benchmark::DoNotOptimize(locator.closest(queries[k]).distance);
      if (mode == 1) benchmark::DoNotOptimize(locator.closest(queries[k], hints[k]).distance);
      if (mode == 2) benchmark::DoNotOptimize(locator.closest_within(queries[k], 4.0, &hints[k]));
    }
  state.counters["us_per_query"] = benchmark::Counter(static_cast<double>(queries.size()), benchmark::Counter::kIsIterationInvariantRate | benchmark::Counter::kInvert);
}
BENCHMARK(ClosestPoints150k)->Arg(0)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->MinTime(1.0);
}  // namespace

BENCHMARK_MAIN();
