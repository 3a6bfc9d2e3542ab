// Plates over many jaws, beyond the test seeds: noisy 60k casts of seeds 1–N for uclp (left),
// bclp, cp and prs, registered with their truth landmarks. For each: printable, the deepest point
// of the intaglio inside the tissue or of tissue standing through it (whole intaglio), and the
// ridge fit median.
//
//   plate_sweep [SEEDS]        (default 5)
#include "plate/plate.h"
#include "support/cases.h"

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <numeric>

int main(int argc, char** argv) {
  using namespace cleftplate;
  const int seeds = argc > 1 ? std::atoi(argv[1]) : 5;
  std::printf("| type | seed | printable | deepest (mm) | ridge fit median (mm) |\n");
  std::printf("|------|------|-----------|--------------|-----------------------|\n");
  double worst = 0;
  for (const CleftType type : {CleftType::Uclp, CleftType::Bclp, CleftType::Cp, CleftType::Prs})
    for (int seed = 1; seed <= seeds; ++seed) {
      const auto c = testing::register_phantom(testing::noisy_cast(make_diagnosis(type, type == CleftType::Uclp ? Side::Left : Side::None), seed));
      const ScanIndex index(c.phantom.scan);
      const Plate plate = make_plate(c.t, c.registration.registered, c.phantom.scan, PlateOptions{}, &index);
      std::vector<int> all(plate.intaglio.num_vertices());
      std::iota(all.begin(), all.end(), 0);
      const std::vector<int> ridge = region_vertices(plate.intaglio, Region::Ridge);
      const PlateFit fit = measure_fit(plate.intaglio, all, c.phantom.scan, &index);
      worst = std::max(worst, fit.max_penetration);
      std::printf("| %s | %d | %s | %.3f | %.3f |\n", type_name(type), seed, plate.checks.printable ? "yes" : "no",
                  fit.max_penetration, measure_fit(plate.intaglio, ridge, c.phantom.scan, &index).median);
      std::fflush(stdout);
    }
  std::printf("deepest over all: %.3f mm\n", worst);
}
