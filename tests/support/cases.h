#pragma once
// Phantoms registered with their truth landmarks: the starting point of registration and plate tests.
#include "anatomy/phantom.h"
#include "anatomy/template.h"
#include "registration/register.h"

namespace cleftplate::testing {

struct RegisteredPhantom {
  Phantom phantom;
  Template t;
  RegistrationResult registration;
};

/// The phantom of these options, its type's template, and the template registered with the
/// phantom's truth landmarks.
RegisteredPhantom register_phantom(const PhantomOptions& options, const RegistrationOptions& registration = {});

/// A cast in a random pose with 0.05 mm noise: the standard hard case of the tests.
PhantomOptions noisy_cast(const CleftDiagnosis& diagnosis, std::uint64_t seed, int triangles = 60000);

/// Mean distance of the registered buccal handles from the crest, in the phantom's healthy frame
/// (mm): how far the plate border reaches up the buccal slope.
double buccal_reach(const Phantom& phantom, const Template& t, const Mesh& registered);

}  // namespace cleftplate::testing
