#pragma once
// Buccal area extension before registration (thesis §3.2): the buccal handle loop moved outward
// by Δd, the template's stiff vertices fixed, the band between them deformed by ARAP.
#include "anatomy/template.h"
#include "registration/arap.h"

#include <vector>

namespace cleftplate {

class SurfaceLocator;

struct BuccalExtensionOptions {
  double displacement = 0;  // Δd, mm
  int neighbourhood = 9;    // handles whose edge directions are averaged (thesis §3.2.2, step 1)
};

struct BuccalExtension {
  Mesh mesh;                              // the extended template
  std::vector<Eigen::Vector3d> directions;  // d_final per handle (unit)
  ArapResult arap;
};

/// The outward direction of each buccal handle (thesis §3.2.2): the mean direction of the
/// boundary edges within the neighbourhood, crossed with the vertex normal, flipped towards
/// superior-outward (the canonical frame's extension axis).
std::vector<Eigen::Vector3d> buccal_directions(const Template& t, int neighbourhood = 9);

/// Each handle moves Δd from where it was (thesis §3.2.2), on the template's surface in its
/// direction d_final: the thesis steps it along the straight line, which on the curved buccal
/// slope leaves the surface, and the registration then pulls much of it back (0.79 mm of 1 mm and
/// 1.30 mm of 2 mm on the plate test's cast). ARAP carries the band between the handles and the
/// fixed vertices along.
BuccalExtension extend_buccal(const Template& t, const BuccalExtensionOptions& options = {});

/// The end of a walk on a surface (its locator and triangle normals) from `start` (on it) to
/// `distance` mm from it in a straight line, in `direction` projected onto the tangent plane at
/// each step of at most 0.1 mm; it stops where the surface ends.
Eigen::Vector3d walk_on_surface(const Vertices& triangle_normals, const SurfaceLocator& surface, const Eigen::Vector3d& start,
                                const Eigen::Vector3d& direction, double distance);

/// The vertices ARAP keeps in place during the extension: everything but the buccal and outside regions.
std::vector<int> buccal_fixed_vertices(const Template& t);

}  // namespace cleftplate
