// How well the palatal cleft's planform tells Pierre Robin (U) from an isolated cleft palate (V):
// measure_palatal_cleft on phantoms of both families, casts and intraoral scans, in random poses,
// read in the frame of the phantom's own pose with its truth landmarks. One CSV row per scan,
// then the share read right, wrong and not at all per family and type.
//
//   palatal_cleft_shape [--seeds N] [--first S] [--triangles T]
#include "anatomy/phantom.h"
#include "landmarks/cross_check.h"
#include "support/cases.h"

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <map>
#include <string>

using namespace cleftplate;

int main(int argc, char** argv) {
  int seeds = 20, first = 5000, triangles = 60000;
  for (int i = 1; i + 1 < argc; i += 2) {
    if (!std::strcmp(argv[i], "--seeds")) seeds = std::atoi(argv[i + 1]);
    else if (!std::strcmp(argv[i], "--first")) first = std::atoi(argv[i + 1]);
    else if (!std::strcmp(argv[i], "--triangles")) triangles = std::atoi(argv[i + 1]);
  }
  std::printf("family,type,style,seed,measured,front_width,back_width,length,ratio,reading\n");
  std::map<std::string, std::array<int, 3>> counts;  // right, wrong, not read
  for (const PhantomFamily family : {PhantomFamily::Heightfield, PhantomFamily::Sculpted})
    for (const CleftType type : {CleftType::Cp, CleftType::Prs})
      for (int k = 0; k < seeds; ++k) {
        const bool cast = k % 2 == 0;
        PhantomOptions options = testing::noisy_cast({type, Side::None}, static_cast<std::uint64_t>(first + k), triangles);
        options.family = family;
        options.cast_base = cast;
        options.holes = !cast;
        options.sparse_buccal = !cast && k % 4 == 1;
        const Phantom phantom = make_phantom(options);
        const PalatalCleftShape shape = measure_palatal_cleft(phantom.scan, phantom.pose.inverse(), phantom.landmarks);
        const auto reading = palatal_cleft_reading(shape);
        const std::string key = std::string(family_name(family)) + " " + type_name(type);
        auto& c = counts[key];
        ++c[!reading ? 2 : *reading == type ? 0 : 1];
        std::printf("%s,%s,%s,%d,%d,%.2f,%.2f,%.1f,%.3f,%s\n", family_name(family), type_name(type), cast ? "cast" : "intraoral", first + k,
                    shape.measured, shape.front_width, shape.back_width, shape.length, shape.ratio,
                    !reading ? "none" : type_name(*reading));
      }
  std::printf("\n| family, type | right | wrong | not read |\n|---|---|---|---|\n");
  for (const auto& [key, c] : counts) std::printf("| %s | %d | %d | %d |\n", key.c_str(), c[0], c[1], c[2]);
}
