#pragma once
// Fairing: values over part of a mesh filled in as smoothly as possible from the rest.
#include "mesh/mesh.h"

#include <vector>

namespace cleftplate {

enum class FairingWeights {
  Cotangent,  // the cotangent Laplacian and lumped mass of the operator mesh: geometry-aware
  Uniform,    // the graph Laplacian: robust where the operator mesh itself is folded
};

/// Bi-Laplacian fill (minimises ∫|Δf|²): the rows of `values` marked `unknown` are replaced, the
/// others are the boundary condition. Returns the filled values. Throws InputError when an
/// unknown part touches no known vertex.
Eigen::MatrixXd biharmonic_fill(const Mesh& operator_mesh, const Eigen::MatrixXd& values, const std::vector<char>& unknown,
                                FairingWeights weights = FairingWeights::Cotangent);

}  // namespace cleftplate
