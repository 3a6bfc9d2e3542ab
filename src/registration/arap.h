#pragma once
// As-rigid-as-possible surface deformation (Sorkine & Alexa 2007): a precompute/solve split, so
// that one factorization serves every solve with the same constrained vertices.
#include "mesh/mesh.h"
#include "mesh/sparse_cholesky.h"

#include <memory>
#include <vector>

namespace cleftplate {

struct ArapData {
  Mesh rest;                                // the undeformed mesh
  std::vector<std::vector<std::pair<int, double>>> neighbours;  // cotangent weight of each edge ij
  std::vector<int> constrained;             // handle and fixed vertices, in the caller's order
  std::vector<int> free_index;              // per vertex: its row among the free vertices, or −1
  std::vector<int> free_vertices;
  Eigen::SparseMatrix<double> free_free;     // L restricted to free × free
  Eigen::SparseMatrix<double> free_constrained;  // L restricted to free × constrained
  std::shared_ptr<SparseCholesky> factor;   // of free_free
};

/// Precomputes for a rest mesh and the vertices whose positions will be prescribed (handles and
/// fixed vertices alike). Cotangent weights (ARAP eq. 4), clamped at a small positive value so
/// that every local/global iteration lowers the energy. Throws InputError when no vertex is
/// constrained.
ArapData arap_precompute(const Mesh& rest, const std::vector<int>& constrained);

struct ArapOptions {
  int max_iterations = 50;
  double relative_tolerance = 1e-10;  // stop when the energy falls by less than this fraction
};

struct ArapResult {
  Vertices vertices;
  std::vector<double> energy;  // after each iteration
};

/// Deforms with the constrained vertices at `positions` (one row per entry of
/// data.constrained): alternates SVD rotations (local) and the prefactored solve (global).
ArapResult arap_solve(const ArapData& data, const Vertices& positions, const ArapOptions& options = {});

}  // namespace cleftplate
