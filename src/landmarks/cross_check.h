#pragma once
// A check of the network's diagnosis that does not come from the network: the alveolar crest read
// from the geometry alone, as the lowest tissue around the arch in the template frame of the
// network's fit, and each alveolar cleft as a gap in it (the crest rising into a notch, or missing).
#include "anatomy/cleft.h"
#include "mesh/mesh.h"

#include <Eigen/Core>

#include <string>
#include <vector>

namespace cleftplate {

struct RidgeGap {
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();  // between the crest ends beside it, scan coordinates
  Side side = Side::None;  // the patient's
  double depth = 0;        // mm above the neighbouring crest (into the notch)
  double width = 0;        // mm along the arch
};

struct RidgeCheck {
  bool measured = false;       // enough of the arch was seen to read the crest
  std::vector<RidgeGap> gaps;  // alveolar clefts, the patient's right first
  /// Whether the gaps contradict a diagnosis: a gap where it has no cleft of the ridge (cp, prs, or
  /// the other side of a uclp). Fewer gaps than clefts is no contradiction: a cleft may be bridged
  /// at the crest or too shallow to tell.
  bool contradicts = false;
  std::string summary;         // one line for reports
};

/// Reads the crest of `scan` (mm) in the frame `scan_to_template` (rigid, scan → canonical
/// template frame, as LandmarkPrediction::scan_to_template), within 6 mm of the arch through the
/// crest landmarks found (tuberosities, canines, incisal point, scan coordinates; with fewer than
/// three, anywhere), and sets `contradicts` against `diagnosis`.
RidgeCheck check_ridge(const Mesh& scan, const Eigen::Matrix4d& scan_to_template, const CleftDiagnosis& diagnosis,
                       const Landmarks& landmarks);

/// The contradiction test alone, for gaps already found.
bool gaps_contradict(const std::vector<RidgeGap>& gaps, const CleftDiagnosis& diagnosis);

/// Whether the gaps are evidence enough to overrule the diagnosis (LandmarkNetwork::cross_check):
/// gaps of kMinOverrulingWidth or wider contradict it. An alveolar cleft's notch is that wide
/// where it is over a millimetre deep (held-out sculpted jaws: 1.6-6.9 mm); a bubble or a lobe's
/// edge in the crest is narrower (0.5 mm on a Pierre Robin cast that was read as uclp).
inline constexpr double kMinOverrulingWidth = 1.0;  // mm
bool gaps_overrule(const std::vector<RidgeGap>& gaps, const CleftDiagnosis& diagnosis);

}  // namespace cleftplate
