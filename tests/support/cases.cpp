#include "support/cases.h"

#include "anatomy/jaw_model.h"

namespace cleftplate::testing {

RegisteredPhantom register_phantom(const PhantomOptions& options, const RegistrationOptions& registration) {
  RegisteredPhantom c;
  c.phantom = make_phantom(options);
  c.t = load_template(default_template_directory(), options.diagnosis);
  c.registration = register_template(c.t, c.phantom.scan, c.phantom.landmarks, registration);
  return c;
}

PhantomOptions noisy_cast(const CleftDiagnosis& diagnosis, std::uint64_t seed, int triangles) {
  PhantomOptions options;
  options.diagnosis = diagnosis;
  options.seed = seed;
  options.cast_base = true;
  options.random_pose = true;
  options.noise = 0.05;
  options.triangles = triangles;
  return options;
}

double buccal_reach(const Phantom& phantom, const Template& t, const Mesh& registered) {
  const JawModel model(phantom.jaw);
  double sum = 0;
  for (int v : t.buccal_handles) sum += crest_distance(phantom, model, registered.vertex(v));
  return sum / static_cast<double>(t.buccal_handles.size());
}

}  // namespace cleftplate::testing
