// The plate stage alone (cut, bridge, seating, shell, repairs, checks), for the committed template
// (about 4,500 vertices) and for one built at about 10,000 vertices, on a noisy uclp cast and a
// bclp cast registered with their truth landmarks, and for the committed template on a sculpted
// uclp cast whose plate is made as a volume. Median of 3 runs each; how the plate was made, its
// share of the tissue side within ±10% of the thickness, and what that measure costs alone.
//
//   bench_plate [TRIANGLES]        (default 150000)
#include "anatomy/phantom.h"
#include "anatomy/template.h"
#include "plate/plate.h"
#include "registration/register.h"

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

int main(int argc, char** argv) {
  using namespace cleftplate;
  const int triangles = argc > 1 ? std::atoi(argv[1]) : 150000;
  if (argc > 2 || triangles < 2000 || triangles > 2000000) {
    std::fprintf(stderr, "usage: bench_plate [TRIANGLES]   (2000 to 2000000; default 150000)\n");
    return 2;
  }
  std::printf("| scan | template vertices | plate stage (median of 3) | printable | self-intersections | made as | thickness within ±10% "
              "(its measure alone) |\n");
  std::printf("|------|-------------------|---------------------------|-----------|--------------------|---------|"
              "------------------------------------|\n");
  // The plate stage on one scan and template, the median of 3 runs.
  const auto time_plate = [](const Phantom& phantom, const Template& t, const char* label) {
    const RegistrationResult r = register_template(t, phantom.scan, phantom.landmarks, RegistrationOptions{});
    std::vector<double> seconds;
    Plate plate;
    for (int run = 0; run < 3; ++run) {
      const auto start = std::chrono::steady_clock::now();
      plate = make_plate(t, r.registered, phantom.scan, PlateOptions{});
      seconds.push_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
    }
    std::sort(seconds.begin(), seconds.end());
    // The plate stage measures its thickness share once (a shell under kThicknessGoal is made
    // as a volume too): what that measure costs alone.
    const auto measure = std::chrono::steady_clock::now();
    const double within = thickness_within(plate, PlateOptions{}.thickness);
    const double measure_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - measure).count();
    const std::string made = !plate.from_volume ? "shell"
                             : "volume (" + plate.volume_because + (plate.spanned_beside_bridge ? "; spanned beside the bridge)" : ")");
    std::printf("| %s %dk cast | %d | %.2f s | %s | %d | %s | %.1f%% (%.3f s) |\n", label, phantom.scan.num_triangles() / 1000,
                t.mesh.num_vertices(), seconds[1], plate.checks.printable ? "yes" : "no", plate.checks.self_intersections,
                made.c_str(), 100 * within, measure_seconds);
    std::fflush(stdout);
  };
  // A noisy cast in a random pose at the benchmark's triangle count.
  const auto cast = [&](PhantomFamily family, const CleftDiagnosis& diagnosis, std::uint64_t seed) {
    PhantomOptions options;
    options.family = family;
    options.diagnosis = diagnosis;
    options.seed = seed;
    options.cast_base = true;
    options.noise = 0.05;
    options.random_pose = true;
    options.triangles = triangles;
    return make_phantom(options);
  };
  for (const CleftDiagnosis diagnosis : {CleftDiagnosis{CleftType::Uclp, Side::Left}, CleftDiagnosis{CleftType::Bclp, Side::None}}) {
    const Phantom phantom = cast(PhantomFamily::Heightfield, diagnosis, 31);
    // Edge 0.485 mm: about 10,000 vertices (the remeshing gives a little less than (0.78 / 0.485)² times 4,500).
    for (const double edge : {kTemplateEdge, 0.485}) {
      const Template t = edge == kTemplateEdge ? load_template(default_template_directory(), diagnosis)
                                               : build_template(diagnosis.type, edge);
      time_plate(phantom, t, type_name(diagnosis.type));
    }
  }
  // A plate made as a volume: the sculpted uclp cast of the robustness sweep's seed 176 (at this
  // triangle count).
  const CleftDiagnosis uclp{CleftType::Uclp, Side::Left};
  time_plate(cast(PhantomFamily::Sculpted, uclp, 176), load_template(default_template_directory(), uclp), "sculpted uclp");
}
