#pragma once
// The plate as a volume: every point within half the thickness of its mid-surface, meshed by
// marching tetrahedra. Closed, manifold and free of self-intersections whatever the surface it
// comes from does (folds, tight bends of the outline, spikes), at the cost of a denser mesh and
// the rim's shape: a half round about the mid-surface's outline.
#include "mesh/mesh.h"

#include <functional>

namespace cleftplate {

struct SolidShell {
  Mesh solid;     // outward oriented
  Mesh intaglio;  // the triangles of `solid` on the tissue side, with the source's vertex properties
  std::vector<int> intaglio_vertices;  // for each intaglio vertex, its vertex in `solid`
  double spacing = 0;  // mm, of the lattice it was marched on
};

/// The shell `thickness` thick on the oral side of `intaglio` (an open surface facing the oral
/// side), the mid-surface being the intaglio moved half the thickness along `directions` (unit,
/// per vertex). The lattice spacing is `spacing` mm, coarsened if the box would need more than
/// 40 million nodes. The tissue side lies on the intaglio where the intaglio bends less sharply
/// than half the thickness; it takes the intaglio's vertex properties from the closest corner.
///
/// `keep_out`, when given, is a second field, positive where the plate may not go (inside the
/// tissue): the shell is the part of the volume where it is negative too (the larger of the two
/// fields is marched), so the plate does not enter the tissue even where the intaglio did.
///
/// `seam`, when given, marks the intaglio's vertices where pieces of it meet and overlap (per
/// vertex): a boundary edge between two seam vertices, and a seam vertex, are no part of the
/// outline, so what lies nearest to them is tissue side, not rim.
SolidShell solidify(const Mesh& intaglio, const Vertices& directions, double thickness, double spacing = 0.4,
                    const std::function<double(const Eigen::Vector3d&)>& keep_out = {},
                    const std::vector<char>* seam = nullptr);

}  // namespace cleftplate
