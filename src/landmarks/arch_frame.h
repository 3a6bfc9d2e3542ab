#pragma once
// The template frame of a scan from its geometry alone, without the network: a check of stage 1's
// frame that does not share its blind spots. Seen along the occlusal axis (the scan's axis of
// least spread), the alveolar crest is the lowest tissue along each radius from a point inside
// the arch, and the arch is open behind (the palate ends there, at vault height). The opening
// gives posterior, the vault over the crest gives superior, and the template's crest points are
// then fitted to the crest at their angles about the arch's centre.
#include "mesh/mesh.h"

#include <Eigen/Core>

#include <optional>

namespace cleftplate {

struct ArchFrame {
  Eigen::Matrix4d scan_to_template = Eigen::Matrix4d::Identity();  // rigid, as LandmarkPrediction's
  double opening = 0;  // degrees: the width of the arch's open back, seen from its centre
  double fit = 0;      // mm: RMS of the template's crest points against the crest at their angles
};

/// The frame of `scan` (mm, any pose), or none where no arch open at one end is seen (too little
/// of a jaw, or not a jaw). Deterministic.
std::optional<ArchFrame> geometric_arch_frame(const Mesh& scan);

/// The rotation angle (degrees) between two rigid frames and the distance (mm) between where they
/// put the arch's centre: how far two readings of the frame disagree.
struct FrameDifference {
  double degrees = 0, millimetres = 0;
};
FrameDifference frame_difference(const Eigen::Matrix4d& a, const Eigen::Matrix4d& b);

}  // namespace cleftplate
