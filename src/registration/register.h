#pragma once
// Template registration to a scan: [buccal extension] → similarity alignment on the landmarks →
// NICP with the angular constraint.
#include "anatomy/template.h"
#include "registration/buccal_extension.h"
#include "registration/nicp.h"
#include "registration/procrustes.h"

namespace cleftplate {

struct RegistrationOptions {
  double buccal_extension = 0;  // Δd, mm (0: none)
  int neighbourhood = 9;        // for the extension directions
  bool with_scale = true;       // similarity (true) or rigid alignment
  NicpOptions nicp;
};

struct RegistrationResult {
  Mesh registered;  // the template deformed onto the scan, scan coordinates, with its properties
  SimilarityTransform alignment;  // template frame → scan
  NicpResult nicp;
};

/// Registers a template to a scan given landmarks on the scan (names of DESIGN.md §2). Throws
/// InputError when fewer than three of the template's landmarks are given. `scan_locator`, when
/// given, is the scan's (else one is built).
RegistrationResult register_template(const Template& t, const Mesh& scan, const Landmarks& scan_landmarks,
                                     const RegistrationOptions& options = {}, const SurfaceLocator* scan_locator = nullptr);

}  // namespace cleftplate
