// Read + clean + AABB build of a 400k-triangle binary STL (goal: ≤ 1 s on 2 cores), and the
// printability check of the same surface.
#include "mesh/clean.h"
#include "mesh/io.h"
#include "mesh/spatial.h"
#include "plate/printability.h"

#include <benchmark/benchmark.h>

#include <cmath>
#include <filesystem>

namespace {
using namespace cleftplate;

/// A wavy height field of n×n cells over 60 mm (2n² triangles), like a dense scan.
Mesh wavy_surface(int n) {
  Mesh mesh;
  mesh.vertices.resize((n + 1) * (n + 1), 3);
  for (int j = 0; j <= n; ++j)
    for (int i = 0; i <= n; ++i) {
      const double x = 60.0 * i / n, y = 60.0 * j / n;
      mesh.vertices.row(j * (n + 1) + i) << x, y, 3.0 * std::sin(x / 7.0) * std::cos(y / 5.0);
    }
  mesh.triangles.resize(2 * n * n, 3);
  int t = 0;
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      const int a = j * (n + 1) + i, b = a + 1, c = a + n + 1, d = c + 1;
      mesh.triangles.row(t++) << a, b, d;
      mesh.triangles.row(t++) << a, d, c;
    }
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
}  // namespace

BENCHMARK_MAIN();
