#pragma once
// Marching tetrahedra: the zero level set of a scalar field sampled on a regular lattice.
#include "mesh/mesh.h"

#include <vector>

namespace cleftplate {

/// The surface where the field changes sign, on the lattice of nodes lo + h·(i, j, k), 0 ≤ i ≤ n.x()
/// (and so on), whose values are given x fastest, then y, then z. Six tetrahedra per cube around
/// its main diagonal, so that neighbouring cubes agree on every face: the surface is closed and
/// manifold where the field is positive on the lattice's border, and no two of its triangles cross
/// (each lies in its own tetrahedron). Negative is inside; the triangles face outward. No value
/// may be exactly zero (nudge them off zero first).
Mesh march(const Eigen::Vector3d& lo, double h, const Eigen::Vector3i& n, const std::vector<double>& values);

}  // namespace cleftplate
