#pragma once
// Template registration to a scan: [buccal extension] → similarity alignment on the landmarks →
// NICP with the angular constraint.
#include "anatomy/template.h"
#include "registration/buccal_extension.h"
#include "registration/nicp.h"
#include "registration/procrustes.h"

#include <map>
#include <string>
#include <vector>

namespace cleftplate {

struct RegistrationOptions {
  double buccal_extension = 0;  // Δd, mm (0: none)
  int neighbourhood = 9;        // for the extension directions
  bool with_scale = true;       // similarity (true) or rigid alignment
  NicpOptions nicp;
};

/// How far each landmark lies from where the template, aligned to the others, puts it: a
/// landmark that disagrees with the rest is set aside rather than let drag the template.
struct LandmarkAgreement {
  std::map<std::string, double> residual;  // mm, from where the template aligned to the other kept landmarks puts it
  std::map<std::string, double> typical;   // mm, the median of the others' residuals in that alignment
  std::vector<std::string> set_aside;      // in the order found; each with the reason below
  std::vector<std::string> reasons;
  std::vector<std::string> doubtful;  // used, but beyond kDoubtFloor (and the ratio): worth a look
};

/// The landmarks' agreement with the template. A landmark is set aside when it lands on another
/// landmark's point (within a quarter of their distance on the template, which is more than
/// 1 mm): then the one of lower standing goes (incisal, then tuberosities, canines, cleft points).
/// And one is set aside when the template, aligned to the other landmarks alone, puts it more than
/// max(kOutlierFloor, kOutlierRatio × the others' median residual) from where it was given: the
/// one that exceeds its limit most, one at a time, while four remain. Beyond kDoubtFloor (and the
/// ratio) it is kept but called doubtful: a displaced segment of a real cleft lies that far off
/// (the second jaw family has cleft points 13 mm from where the rest put them), a wrong click
/// usually farther.
constexpr double kDoubtFloor = 8.0;     // mm
constexpr double kOutlierFloor = 16.0;  // mm
constexpr double kOutlierRatio = 4.0;
LandmarkAgreement landmark_agreement(const Template& t, const Landmarks& scan_landmarks, bool with_scale = true);

/// The registered template's quality: folds and stretch (nicp.h), how much of each region found
/// the scan, and the landmarks set aside.
struct RegistrationQuality {
  DeformationQuality deformation;
  std::map<std::string, double> region_coverage;  // region name → share of its vertices matched at the end
  int backoffs = 0, guarded_vertices = 0;
  LandmarkAgreement landmarks;
  std::vector<std::string> warnings;  // one sentence each
  std::vector<std::string> review;    // those of them that ask a person to look: the landmarks set aside or doubtful
};

struct RegistrationResult {
  Mesh registered;  // the template deformed onto the scan, scan coordinates, with its properties
  SimilarityTransform alignment;  // template frame → scan
  NicpResult nicp;
  RegistrationQuality quality;
};

/// Registers a template to a scan given landmarks on the scan (names of DESIGN.md §2). Landmarks
/// that disagree with the rest (landmark_agreement) are not used. Throws InputError when fewer
/// than three of the template's landmarks are given. `scan_locator`, when
/// given, is the scan's (else one is built).
RegistrationResult register_template(const Template& t, const Mesh& scan, const Landmarks& scan_landmarks,
                                     const RegistrationOptions& options = {}, const SurfaceLocator* scan_locator = nullptr);

}  // namespace cleftplate
