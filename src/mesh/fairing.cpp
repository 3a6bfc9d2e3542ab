#include "mesh/fairing.h"

#include "mesh/error.h"
#include "mesh/laplacian.h"
#include "mesh/topology.h"

#include <Eigen/SparseCholesky>

namespace cleftplate {

namespace {
Eigen::SparseMatrix<double> graph_laplacian(const Mesh& mesh) {
  std::vector<Eigen::Triplet<double>> entries;
  for (const auto& [a, b] : edge_topology(mesh).edges) {
    entries.emplace_back(a, b, -1.0);
    entries.emplace_back(b, a, -1.0);
    entries.emplace_back(a, a, 1.0);
    entries.emplace_back(b, b, 1.0);
  }
  Eigen::SparseMatrix<double> L(mesh.num_vertices(), mesh.num_vertices());
  L.setFromTriplets(entries.begin(), entries.end());
  return L;
}
}  // namespace

Eigen::MatrixXd biharmonic_fill(const Mesh& operator_mesh, const Eigen::MatrixXd& values, const std::vector<char>& unknown,
                                FairingWeights weights) {
  const int n = operator_mesh.num_vertices();
  const bool uniform = weights == FairingWeights::Uniform;
  const Eigen::SparseMatrix<double> L = uniform ? graph_laplacian(operator_mesh) : cotangent_laplacian(operator_mesh);
  const Eigen::VectorXd mass = uniform ? Eigen::VectorXd::Ones(n) : lumped_mass(operator_mesh);
  Eigen::VectorXd inverse_mass(n);
  for (int i = 0; i < n; ++i) inverse_mass[i] = 1.0 / std::max(mass[i], 1e-12);
  const Eigen::SparseMatrix<double> bilaplacian = L * inverse_mass.asDiagonal() * L;
  std::vector<int> index(n, -1), unknowns;
  for (int i = 0; i < n; ++i)
    if (unknown[i]) {
      index[i] = static_cast<int>(unknowns.size());
      unknowns.push_back(i);
    }
  Eigen::MatrixXd filled = values;
  if (unknowns.empty()) return filled;
  std::vector<Eigen::Triplet<double>> a;
  Eigen::MatrixXd b = Eigen::MatrixXd::Zero(static_cast<Eigen::Index>(unknowns.size()), values.cols());
  for (int col = 0; col < bilaplacian.outerSize(); ++col)
    for (Eigen::SparseMatrix<double>::InnerIterator it(bilaplacian, col); it; ++it) {
      const int row = static_cast<int>(it.row());
      if (index[row] < 0) continue;
      if (index[col] >= 0) a.emplace_back(index[row], index[col], it.value());
      else b.row(index[row]) -= it.value() * values.row(col);
    }
  Eigen::SparseMatrix<double> A(b.rows(), b.rows());
  A.setFromTriplets(a.begin(), a.end());
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> solver(A);
  if (solver.info() != Eigen::Success) throw InputError("fairing failed: a region to fill touches no fixed vertex");
  const Eigen::MatrixXd x = solver.solve(b);
  for (size_t k = 0; k < unknowns.size(); ++k) filled.row(unknowns[k]) = x.row(static_cast<Eigen::Index>(k));
  return filled;
}

}  // namespace cleftplate
