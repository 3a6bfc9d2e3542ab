// End to end: the automatic design of a plate from a scan file, per stage, with the peak memory.
// One size per run (the peak memory is the process's):
//
//   bench_design TRIANGLES [cast|intraoral]
//
// The goal at 150k triangles on 2 cores: at most 5 s and 2 GiB.
#include "anatomy/phantom.h"
#include "mesh/clean.h"
#include "mesh/io.h"
#include "pipeline/design.h"

#include <sys/resource.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>

int main(int argc, char** argv) {
  using namespace cleftplate;
  using Clock = std::chrono::steady_clock;
  const int triangles = argc > 1 ? std::atoi(argv[1]) : 150000;
  const bool cast = argc > 2 && !std::strcmp(argv[2], "cast");
  PhantomOptions options;
  options.diagnosis = {CleftType::Uclp, Side::Left};
  options.seed = 5;
  options.triangles = triangles;
  options.noise = 0.05;
  options.random_pose = true;
  options.cast_base = cast;
  const std::string path = (std::filesystem::temp_directory_path() / "cleftplate_bench_design.stl").string();
  write_mesh(make_phantom(options).scan, path);

  const auto start = Clock::now();
  Mesh scan = read_mesh(path);
  clean(scan);
  const double load = std::chrono::duration<double>(Clock::now() - start).count();
  const DesignResult r = design_plate(scan, DesignOptions{});
  const double total = std::chrono::duration<double>(Clock::now() - start).count();
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  std::printf("| %9d | %-9s | %5.2f | %9.2f | %12.2f | %5.2f | %6.2f | %5.2f | %8.0f | %s |\n", scan.num_triangles(),
              cast ? "cast" : "intraoral", load, r.timings.landmarks, r.timings.registration, r.timings.plate,
              r.timings.checks, total, usage.ru_maxrss / 1024.0, r.plate.checks.printable ? "printable" : "NOT printable");
  std::filesystem::remove(path);
  return 0;
}
