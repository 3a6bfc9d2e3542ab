// How far the buccal extension moves the plate's buccal border, over jaws of different shape:
// noisy 60k uclp casts (seeds 1–8) registered with their truth landmarks, for Δd = 1 and 2 mm.
// "room" is how far (horizontally) the vestibular fold lies beyond the Δd = 0 border: the border
// cannot go past the fold.
//
//   buccal_extension [SEEDS]        (default 8)
#include "anatomy/jaw_model.h"
#include "plate/plate.h"
#include "support/cases.h"

#include <cstdio>
#include <cstdlib>

int main(int argc, char** argv) {
  using namespace cleftplate;
  const int seeds = argc > 1 ? std::atoi(argv[1]) : 8;
  std::printf("| seed | room (mm) | border moved, Δd = 1 mm | Δd = 2 mm |\n");
  std::printf("|------|-----------|-------------------------|-----------|\n");
  for (int seed = 1; seed <= seeds; ++seed) {
    const Phantom phantom = make_phantom(testing::noisy_cast({CleftType::Uclp, Side::Left}, seed));
    const Template t = load_template(default_template_directory(), phantom.diagnosis);
    const JawModel model(phantom.jaw);
    std::vector<Mesh> intaglios;
    std::vector<int> border;
    double room = 0;
    for (double extension : {0.0, 1.0, 2.0}) {
      RegistrationOptions registration;
      registration.buccal_extension = extension;
      const RegistrationResult registered = register_template(t, phantom.scan, phantom.landmarks, registration);
      intaglios.push_back(make_plate(t, registered.registered, phantom.scan).intaglio);
      if (extension != 0) continue;
      border = testing::buccal_border(phantom, t, registered.registered, intaglios.back());
      for (int v : border) room += phantom.jaw.fold_distance - crest_distance(phantom, model, intaglios.back().vertex(v));
      room /= static_cast<double>(std::max<size_t>(1, border.size()));
    }
    std::printf("| %d | %.2f | %.2f | %.2f |\n", seed, room, testing::border_shift(intaglios[0], border, intaglios[1]),
                testing::border_shift(intaglios[0], border, intaglios[2]));
    std::fflush(stdout);
  }
}
