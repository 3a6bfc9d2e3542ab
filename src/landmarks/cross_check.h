#pragma once
// A check of the network's diagnosis that does not come from the network: the alveolar crest read
// from the geometry alone, as the lowest tissue around the arch in the template frame of the
// network's fit, and each alveolar cleft as a gap in it (the crest rising into a notch, or missing).
#include "anatomy/cleft.h"
#include "mesh/mesh.h"

#include <Eigen/Core>

#include <optional>
#include <string>
#include <vector>

namespace cleftplate {

/// mm, template frame (origin between the tuberosities): a point inside the arch, between the
/// tuberosities and the incisal point. The crest's angles are measured about it, and a reading of
/// the arch back to front is turned half round about it.
inline const Eigen::Vector3d kArchCentre(0, 10, 0);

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

/// The diagnosis that the gaps give on their own, where the network has no say: a cleft of the
/// ridge on each side that has a gap of kMinGapsAloneWidth or wider (uclp of that side, or bclp);
/// none without such a gap. Twice the width that lets the gaps choose among the network's classes:
/// a network trained on the first family read a Pierre Robin phantom of its own family with a
/// gap 1.9 mm wide and 2.0 mm deep beside the canine (heightfield held-out scan 29); the notches
/// of the sculpted jaws that it misread were 2.2 mm wide and wider (200 scans).
inline constexpr double kMinGapsAloneWidth = 2.0;  // mm
std::optional<CleftDiagnosis> diagnosis_of_gaps(const std::vector<RidgeGap>& gaps);

/// The planform of a cleft of the palate alone (cp, prs), read from the geometry: its width along
/// its axis, from the apex (the cleft_apex landmark) back to the end of the palate. A Pierre Robin
/// cleft is U-shaped: round at its apex and about as wide half way back as at the back. An
/// isolated cleft palate is V-shaped: it widens all the way back, about half as wide half way.
struct PalatalCleftShape {
  bool measured = false;
  double front_width = 0;  // mm, the median width 30–50% of the way back from the apex
  double back_width = 0;   // mm, the median width 75–90% of the way back
  double length = 0;       // mm, from the apex to the end of the palate along the axis
  double ratio = 0;        // front_width / back_width
  bool contradicts = false;  // it read the other of cp and prs than the network, sure of its own (LandmarkNetwork::cross_check)
  std::string summary;     // one line for reports
};

/// Reads it from `scan` in the frame `scan_to_template` (as check_ridge), with the axis from the
/// cleft_apex landmark towards the midpoint of the tuberosities. Not measured without those
/// landmarks, or where the palate behind the apex is too short or its cleft cannot be seen.
PalatalCleftShape measure_palatal_cleft(const Mesh& scan, const Eigen::Matrix4d& scan_to_template, const Landmarks& landmarks);

/// The shape's reading: U (prs), V (cp), or none when the ratio lies between kVShapedBelow and
/// kUShapedAbove, or above kUShapedBelow (a cleft that narrows towards the back is neither: its
/// back was misread).
inline constexpr double kVShapedBelow = 0.62;
inline constexpr double kUShapedAbove = 0.78;
inline constexpr double kUShapedBelow = 1.3;
std::optional<CleftType> palatal_cleft_reading(const PalatalCleftShape& shape);

}  // namespace cleftplate
