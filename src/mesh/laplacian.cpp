#include "mesh/laplacian.h"

#include <Eigen/Geometry>

#include <vector>

namespace cleftplate {

Eigen::SparseMatrix<double> cotangent_laplacian(const Mesh& mesh) {
  const int n = mesh.num_vertices();
  std::vector<Eigen::Triplet<double>> entries;
  entries.reserve(12 * static_cast<size_t>(mesh.num_triangles()));
  for (int t = 0; t < mesh.num_triangles(); ++t) {
    for (int k = 0; k < 3; ++k) {
      // The corner k is opposite the edge (i, j); its cotangent weights that edge.
      const int i = mesh.triangles(t, (k + 1) % 3), j = mesh.triangles(t, (k + 2) % 3);
      const Eigen::Vector3d u = mesh.vertex(i) - mesh.vertex(mesh.triangles(t, k));
      const Eigen::Vector3d v = mesh.vertex(j) - mesh.vertex(mesh.triangles(t, k));
      const double sine = u.cross(v).norm();
      if (!(sine > 0)) continue;  // degenerate corner: contributes nothing rather than infinity
      const double half_cot = 0.5 * u.dot(v) / sine;
      entries.emplace_back(i, j, -half_cot);
      entries.emplace_back(j, i, -half_cot);
      entries.emplace_back(i, i, half_cot);
      entries.emplace_back(j, j, half_cot);
    }
  }
  Eigen::SparseMatrix<double> laplacian(n, n);
  laplacian.setFromTriplets(entries.begin(), entries.end());
  return laplacian;
}

Eigen::VectorXd lumped_mass(const Mesh& mesh) {
  Eigen::VectorXd mass = Eigen::VectorXd::Zero(mesh.num_vertices());
  for (int t = 0; t < mesh.num_triangles(); ++t) {
    const Eigen::Vector3d a = mesh.vertex(mesh.triangles(t, 0));
    const double third = (mesh.vertex(mesh.triangles(t, 1)) - a).cross(mesh.vertex(mesh.triangles(t, 2)) - a).norm() / 6.0;
    for (int k = 0; k < 3; ++k) mass[mesh.triangles(t, k)] += third;
  }
  return mass;
}

}  // namespace cleftplate
