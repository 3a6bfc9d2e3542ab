#pragma once
// The geometric operators DiffusionNet runs on (Sharp et al., "DiffusionNet: Discretization
// Agnostic Learning on Surfaces", TOG 2022, §3–4): a resampled copy of the scan, its cotangent
// Laplacian and lumped mass, the first k generalized eigenpairs L φ = λ M φ, per-vertex tangent
// frames and the tangent-plane gradient operator, and the heat kernel signature.
#include "mesh/mesh.h"
#include "mesh/spatial.h"

#include <Eigen/Core>
#include <Eigen/Sparse>

#include <vector>

namespace cleftplate {

struct ResampleOptions {
  int target_vertices = 4500;  // vertices of the network's copy of the scan
  int min_component_vertices = 60;  // smaller pieces (scan debris) are dropped
  bool delaunay_flips = true;  // better-shaped triangles (the network's operators need them; a view does not)
};

/// A copy of `scan` with about `target_vertices` evenly spread vertices: vertex clustering on a
/// regular grid (Rossignac & Borrel 1993), the cell size found from the surface area, each cell's
/// vertex at the area-weighted mean of the scan vertices in it; then duplicate, degenerate and
/// non-manifold triangles removed, orientation made consistent and edges flipped towards
/// Delaunay. O(n) in the scan size. Throws InputError when nothing of the scan survives.
Mesh resample_for_network(const Mesh& scan, const ResampleOptions& options = {});

struct Eigenpairs {
  Eigen::VectorXd values;   // k eigenvalues λ, ascending, 1/mm²
  Eigen::MatrixXd vectors;  // n × k eigenvectors, M-orthonormal (φᵀ M φ = I)
};

/// The k smallest eigenpairs of L φ = λ M φ (Spectra, shift-invert about a small negative shift
/// so that L − σM is positive definite and one CHOLMOD factorization serves every iteration).
/// `mass` is the lumped mass diagonal. `slices` > 1: the spectrum is cut into that many parts,
/// solved at once on as many cores (Lanczos's cost grows with the square of the pairs it holds),
/// the cuts placed by counting the eigenvalues below them (Sylvester's inertia); the same pairs
/// to the solver's tolerance, the basis of a (nearly) repeated eigenvalue not necessarily the
/// same. Throws InputError when the solver does not converge.
Eigenpairs laplacian_eigenpairs(const Eigen::SparseMatrix<double>& laplacian, const Eigen::VectorXd& mass, int k,
                               int slices = 1);

/// Per-vertex tangent frames and the tangent-plane gradient of a per-vertex function
/// (DiffusionNet §4.2: a weighted least-squares fit over the one-ring, in each vertex's frame).
struct TangentGradient {
  Vertices normals;   // unit, area weighted, facing as the triangles
  Vertices basis_x;   // unit, tangent
  Vertices basis_y;   // normal × basis_x
  Eigen::SparseMatrix<double> grad_x;  // n × n: (∇f)_i · basis_x_i
  Eigen::SparseMatrix<double> grad_y;  // n × n: (∇f)_i · basis_y_i
};
TangentGradient tangent_gradient(const Mesh& mesh);

/// Heat kernel signature (Sun, Ovsjanikov & Guibas 2009): h(x, t) = Σ_i exp(−λ_i t) φ_i(x)², one
/// column per diffusion time t (mm²). Each column is divided by its mass-weighted mean, so that the
/// features do not depend on the scan's total area.
Eigen::MatrixXd heat_kernel_signature(const Eigenpairs& eigenpairs, const Eigen::VectorXd& mass,
                                      const std::vector<double>& times);
/// 16 times, log-spaced from 0.5 to 400 mm² (diffusion lengths √(4t) of about 1.4 to 40 mm).
std::vector<double> default_hks_times();

/// Approximate geodesic distances (mm) from a surface point to every vertex: Dijkstra on the
/// edges, started from the corners of the point's triangle. Vertices further than `max_distance`
/// get +∞.
Eigen::VectorXd geodesic_distances(const Mesh& mesh, const SurfacePoint& source, double max_distance);
/// The same with the per-vertex incident triangles (vertex_triangles(mesh)) computed once by the
/// caller, for many sources on one mesh.
Eigen::VectorXd geodesic_distances(const Mesh& mesh, const std::vector<std::vector<int>>& incident,
                                   const SurfacePoint& source, double max_distance);

/// Everything the network needs of one scan.
struct NetworkOperators {
  Mesh mesh;                 // the resampled copy (scan coordinates)
  Eigen::VectorXd mass;      // lumped mass, mm²
  Eigenpairs eigenpairs;
  TangentGradient gradient;
  Eigen::MatrixXd hks;       // n × 16
};

struct OperatorOptions {
  ResampleOptions resample;
  int eigenpairs = 128;  // k: the spectral basis of the learned diffusion
  int spectrum_slices = 2;  // laplacian_eigenpairs's parts, one per core
};

/// Resample, Laplacian, mass, eigenpairs, frames, gradient and HKS for `scan`.
NetworkOperators compute_network_operators(const Mesh& scan, const OperatorOptions& options = {});

/// The local stage's view of a scan around one point: the triangles within `radius` mm of
/// `centre` (all three corners) that are connected to the one nearest it, resampled with cells of
/// about `cell` mm, and the operators of that copy (no HKS). Throws InputError when too little of
/// the scan lies there.
struct PatchOptions {
  double radius = 7.0;  // mm
  double cell = 0.45;   // mm: the copy's vertex spacing, finer than the whole scan's copy
  int eigenpairs = 48;
};
NetworkOperators compute_patch_operators(const Mesh& scan, const Eigen::Vector3d& centre,
                                         const PatchOptions& options = {});

}  // namespace cleftplate
