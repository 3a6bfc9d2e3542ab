#include "mesh/laplacian.h"

#include "mesh/geometry.h"
#include "support/shapes.h"

#include <gtest/gtest.h>

namespace cleftplate {
namespace {

TEST(Laplacian, ConstantsInKernelAndSymmetric) {
  const Mesh sphere = testing::icosphere(7.0, 3);
  const Eigen::SparseMatrix<double> L = cotangent_laplacian(sphere);
  const Eigen::VectorXd ones = Eigen::VectorXd::Ones(sphere.num_vertices());
  EXPECT_LT((L * ones).cwiseAbs().maxCoeff(), 1e-10);
  const Eigen::SparseMatrix<double> asymmetry = L - Eigen::SparseMatrix<double>(L.transpose());
  EXPECT_LT(asymmetry.coeffs().cwiseAbs().maxCoeff(), 1e-12);
  // Positive semi-definite: the Dirichlet energy of any function is non-negative.
  const Eigen::VectorXd x = sphere.vertices.col(0) + sphere.vertices.col(1).cwiseProduct(sphere.vertices.col(2));
  EXPECT_GT(x.dot(L * x), 0);
}

TEST(Laplacian, MassSumsToAreaAndMeanCurvatureOfSphere) {
  const double r = 7.0;
  const Mesh sphere = testing::icosphere(r, 4);
  const Eigen::VectorXd mass = lumped_mass(sphere);
  EXPECT_NEAR(mass.sum(), surface_area(sphere), 1e-9);
  // L x = 2 H n dA: on a sphere of radius r, integrated over the sphere, |L x| sums to (2/r)·area,
  // and at every vertex it points along the outward normal. (Pointwise, the barycentric mass is
  // too crude at the icosahedron's valence-5 vertices to compare one vertex alone.)
  const Eigen::SparseMatrix<double> L = cotangent_laplacian(sphere);
  const Eigen::MatrixXd lx = L * sphere.vertices;
  double integrated = 0;
  for (int i = 0; i < sphere.num_vertices(); ++i) {
    const Eigen::Vector3d hn = lx.row(i).transpose();
    integrated += hn.norm();
    EXPECT_GT(hn.normalized().dot(sphere.vertex(i).normalized()), 0.999);
  }
  EXPECT_NEAR(integrated / mass.sum(), 2.0 / r, 0.01 * 2.0 / r);
}

TEST(Laplacian, FlatGridHasZeroCurvatureInside) {
  const Mesh grid = testing::grid(6, 1.5);
  const Eigen::SparseMatrix<double> L = cotangent_laplacian(grid);
  const Eigen::MatrixXd lx = L * grid.vertices;
  // Linear functions are harmonic at interior vertices.
  for (int j = 1; j < 6; ++j)
    for (int i = 1; i < 6; ++i) EXPECT_LT(lx.row(j * 7 + i).norm(), 1e-12);
}

}  // namespace
}  // namespace cleftplate
