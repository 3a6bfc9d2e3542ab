#pragma once
// Whether a scan has the shape of an upper jaw at all, from its geometry alone (no network): seen
// along its occlusal axis, an upper jaw covers a solid footprint (the palate fills the arch) and
// its tissue side holds a wide concavity (the vault inside the ridge). A sphere, a box or a flat
// plate has no concavity; an arch without a palate (a lower jaw) has a hollow footprint. Any pose:
// the occlusal axis is taken as the scan's axis of least spread (a jaw is flatter than it is wide
// or deep), looked along both ways.
#include "mesh/mesh.h"

#include <Eigen/Core>

#include <string>

namespace cleftplate {

struct JawShape {
  bool upper_jaw = false;
  // The better of the two views along that axis (an open scan may show more concavity from
  // behind: the back of its ridge is a trough).
  Eigen::Vector3d view = Eigen::Vector3d::UnitZ();  // direction of view, scan coordinates
  double concave_fraction = 0;  // of the footprint, cells 2 mm or more behind the convex envelope
  double deepest_concavity = 0; // mm, the 99th percentile of the cells' depth behind the envelope
  double solidity = 0;          // footprint area over its convex hull's
  double hollow_area = 0;       // mm², inside the hull farther than 5 mm from any surface
  std::string why;              // when not a jaw: what is missing
};

/// The jaw-shape test on a scan in mm (any pose, 1,000 to 2,000,000 triangles).
JawShape assess_jaw_shape(const Mesh& scan);

}  // namespace cleftplate
