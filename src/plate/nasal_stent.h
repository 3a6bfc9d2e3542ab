#pragma once
// The nasal stent (DESIGN.md §4): a tube from the plate's anterior flange on the cleft side that
// bends up into the nostril and ends in a nasal bulb, fused onto the plate by a boolean union.
#include "mesh/mesh.h"

#include <Eigen/Core>

namespace cleftplate {

/// The stent's shape. `length` runs from the bulb's radius plus 2 mm up to 40 mm.
struct NasalStentOptions {
  double length = 12.0;        // mm, along the centre curve from its start in the flange to the bulb centre
  double elevation = 55.0;     // degrees, the tube's initial rise above the occlusal plane towards superior (0–90)
  double tube_diameter = 3.0;  // mm, the narrowest part of the stent (2.5–6)
  double bulb_diameter = 6.0;  // mm, the nasal bulb (larger than the tube, at most 12)
  int segments = 24;           // around the tube and the bulb (8–256)
};

/// Throws InputError, with the range, for options no stent can be made of.
void check_nasal_stent_options(const NasalStentOptions& options);

/// Where and how the stent leaves the plate, in scan coordinates.
struct NasalStentSite {
  Eigen::Vector3d base = Eigen::Vector3d::Zero();       // inside the anterior flange, midway through its thickness
  Eigen::Vector3d anterior = Eigen::Vector3d::UnitY();  // unit, out of the mouth
  Eigen::Vector3d superior = Eigen::Vector3d::UnitZ();  // unit, towards the nose
  double flange_thickness = 2.0;                        // mm, the plate's thickness through `base`
};

/// The site on a plate's anterior flange beside a cleft.
/// - in `plate_solid`: the closed, outward-oriented plate;
/// - in `cleft_medial`, `cleft_lateral`: the two cleft landmarks at the ridge on the stent's side;
/// - in `anterior`, `superior`: the patient's directions (`superior` is made orthogonal to `anterior`).
/// Returns the point midway through the plate's thickness, along the inward surface normal, at the
/// plate's most anterior surface nearest the landmarks' midpoint: first on the line through the
/// midpoint along `anterior`, otherwise on the nearest parallel line up to 8 mm away.
/// Throws InputError when the directions are degenerate, when the plate has no material within
/// 8 mm of that line, or when the plate is open there.
NasalStentSite nasal_stent_site(const Mesh& plate_solid, const Eigen::Vector3d& cleft_medial,
                                const Eigen::Vector3d& cleft_lateral, const Eigen::Vector3d& anterior,
                                const Eigen::Vector3d& superior);

/// The stent as one closed, manifold, outward-oriented, self-intersection-free shell: a circular
/// tube swept along a planar centre curve in the anterior–superior plane through `site.base`,
/// leaving at `elevation` above anterior and bending at constant curvature until it points
/// superior (less where that would bend it tighter than three tube radii), then straight into a
/// sphere of `bulb_diameter` whose centre lies `length` along the curve. The polygons circumscribe
/// the nominal circles, so the tube is nowhere narrower than `tube_diameter`. The tube starts with a hemispherical cap inside the flange; the curve starts at
/// `site.base`, moved anteriorly just enough that the cap stays 0.25 mm inside the flange's tissue
/// side, so that the union with the plate overlaps without reaching the tissue.
/// Throws InputError on options out of range or degenerate site directions.
Mesh make_nasal_stent(const NasalStentSite& site, const NasalStentOptions& options = {});

/// Boolean union by CGAL corefinement with exact predicates.
/// - in `a`, `b`: closed, manifold, self-intersection-free triangle meshes that bound a volume.
/// Returns the union, outward oriented, without per-vertex properties.
/// Throws InputError naming the input that is open, non-manifold, self-intersecting or inward
/// facing, or when the union is not a manifold or self-intersects once rounded to doubles.
Mesh fuse_union(const Mesh& a, const Mesh& b);

}  // namespace cleftplate
