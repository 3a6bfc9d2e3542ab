// Buccal shrinkage with and without the angular constraint (thesis §3.1, §4.1), over 20 seeds of
// uclp phantoms. Reach = mean distance of the registered buccal handles from the crest, in the
// phantom's healthy frame (mm). Prints one line per seed and the means, for four settings:
// sparse or complete buccal data, boundary matches kept (the thesis's pipeline) or excluded.
#include "anatomy/jaw_model.h"
#include "anatomy/phantom.h"
#include "anatomy/template.h"
#include "registration/register.h"
#include "support/cases.h"

#include <cstdio>
#include <cstdlib>

using namespace cleftplate;

int main(int argc, char** argv) {
  const int seeds = argc > 1 ? std::atoi(argv[1]) : 20;
  const Template t = load_template(default_template_directory(), {CleftType::Uclp, Side::Left});
  for (bool sparse : {true, false})
    for (bool exclude_boundary : {false, true}) {
      std::printf("== %s buccal data, boundary matches %s\n", sparse ? "sparse" : "complete",
                  exclude_boundary ? "excluded" : "kept (thesis pipeline)");
      double total = 0;
      for (int seed = 1; seed <= seeds; ++seed) {
        PhantomOptions options;
        options.diagnosis = {CleftType::Uclp, Side::Left};
        options.seed = 100 + seed;
        options.sparse_buccal = sparse;
        options.noise = 0.03;
        options.triangles = 100000;
        const Phantom p = make_phantom(options);
        RegistrationOptions with;
        with.nicp.exclude_boundary = exclude_boundary;
        RegistrationOptions without = with;
        without.nicp.angle_filter = false;
        const double a = testing::buccal_reach(p, t, register_template(t, p.scan, p.landmarks, with).registered);
        const double b = testing::buccal_reach(p, t, register_template(t, p.scan, p.landmarks, without).registered);
        std::printf("seed %3d: reach with the angular constraint %.3f, without %.3f, gain %+.3f mm\n", seed, a, b, a - b);
        std::fflush(stdout);
        total += a - b;
      }
      std::printf("mean gain %+.3f mm over %d seeds\n", total / seeds, seeds);
    }
}
