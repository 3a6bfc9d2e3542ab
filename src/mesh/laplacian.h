#pragma once
// Discrete Laplace–Beltrami operator: cotangent stiffness matrix and lumped mass.
#include "mesh/mesh.h"

#include <Eigen/Sparse>

namespace cleftplate {

/// Cotangent Laplacian (Pinkall & Polthier 1993; Meyer et al. 2003): symmetric positive
/// semi-definite, L_ij = -(cot α_ij + cot β_ij)/2 for an edge ij, L_ii = -Σ_j L_ij, so L·1 = 0
/// and xᵀLx is the Dirichlet energy. Boundary edges have one cotangent.
Eigen::SparseMatrix<double> cotangent_laplacian(const Mesh& mesh);

/// Lumped (barycentric) mass: a third of the area of each incident triangle, mm².
Eigen::VectorXd lumped_mass(const Mesh& mesh);

}  // namespace cleftplate
