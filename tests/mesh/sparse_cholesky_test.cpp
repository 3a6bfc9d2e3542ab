#include "mesh/sparse_cholesky.h"

#include "mesh/laplacian.h"
#include "support/shapes.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>

namespace cleftplate {
namespace {

/// K = L ⊗ I₄ + blockdiag(D_i), D_i = I + v_i v_iᵀ: the structure of the NICP system (a 4×4 block
/// per vertex of a sphere), as its lower triangle.
Eigen::SparseMatrix<double> block_system(const Mesh& mesh, std::vector<Eigen::Vector4d>& v) {
  const Eigen::SparseMatrix<double> laplacian = cotangent_laplacian(mesh);
  const int n = mesh.num_vertices();
  std::mt19937 random(5);
  std::normal_distribution<double> normal;
  v.resize(n);
  std::vector<Eigen::Triplet<double>> entries;
  for (int i = 0; i < n; ++i) {
    v[i] = Eigen::Vector4d(normal(random), normal(random), normal(random), 1);
    const Eigen::Matrix4d d = Eigen::Matrix4d::Identity() + v[i] * v[i].transpose();
    for (int r = 0; r < 4; ++r)
      for (int c = 0; c <= r; ++c) entries.emplace_back(4 * i + r, 4 * i + c, d(r, c));
  }
  for (int j = 0; j < laplacian.outerSize(); ++j)
    for (Eigen::SparseMatrix<double>::InnerIterator it(laplacian, j); it; ++it)
      if (it.row() >= j)
        for (int r = 0; r < 4; ++r) entries.emplace_back(4 * static_cast<int>(it.row()) + r, 4 * j + r, it.value());
  Eigen::SparseMatrix<double> lower(4 * n, 4 * n);
  lower.setFromTriplets(entries.begin(), entries.end());
  return lower;
}

Eigen::SparseMatrix<double> full(const Eigen::SparseMatrix<double>& lower) {
  Eigen::SparseMatrix<double> upper = lower.transpose();
  Eigen::SparseMatrix<double> diagonal = lower.triangularView<Eigen::Lower>();
  diagonal = Eigen::SparseMatrix<double>(diagonal.diagonal().asDiagonal());
  return lower + upper - diagonal;
}

double relative_residual(const Eigen::SparseMatrix<double>& lower, const Eigen::MatrixXd& x, const Eigen::MatrixXd& b) {
  return (full(lower) * x - b).norm() / b.norm();
}

/// The lower triangle of K − L Lᵀ + G Gᵀ.
Eigen::SparseMatrix<double> modified_lower(const Eigen::SparseMatrix<double>& k, const Eigen::SparseMatrix<double>& lose,
                                           const Eigen::SparseMatrix<double>& gain) {
  const Eigen::SparseMatrix<double> modified = full(k) - lose * Eigen::SparseMatrix<double>(lose.transpose()) +
                                               gain * Eigen::SparseMatrix<double>(gain.transpose());
  return modified.triangularView<Eigen::Lower>();
}

/// The rank-one terms √w v_i v_iᵀ (4 rows of vertex i each) as the columns of C.
Eigen::SparseMatrix<double> vertex_terms(Eigen::Index rows, const std::vector<int>& vertices, const std::vector<Eigen::Vector4d>& v,
                                         double weight) {
  std::vector<Eigen::Triplet<double>> entries;
  for (size_t c = 0; c < vertices.size(); ++c)
    for (int r = 0; r < 4; ++r) entries.emplace_back(4 * vertices[c] + r, static_cast<int>(c), std::sqrt(weight) * v[vertices[c]][r]);
  Eigen::SparseMatrix<double> c(rows, static_cast<Eigen::Index>(vertices.size()));
  c.setFromTriplets(entries.begin(), entries.end());
  return c;
}

TEST(SparseCholesky, SolvesAndKeepsItsAnalysisInBothOrderings) {
  const Mesh sphere = testing::icosphere(5.0, 3);
  std::vector<Eigen::Vector4d> v;
  const Eigen::SparseMatrix<double> k = block_system(sphere, v);
  const Eigen::MatrixXd b = Eigen::MatrixXd::Random(k.rows(), 3);
  for (int block : {1, 4}) {
    SparseCholesky cholesky;
    ASSERT_TRUE(cholesky.factorize(k, block));
    EXPECT_LT(relative_residual(k, cholesky.solve(b), b), 1e-12) << "block " << block;
    // The same pattern with other values: no new analysis.
    const Eigen::SparseMatrix<double> k2 = 2.0 * k;
    ASSERT_TRUE(cholesky.factorize(k2, block));
    EXPECT_LT(relative_residual(k2, cholesky.solve(b), b), 1e-12);
    EXPECT_EQ(cholesky.analyses(), 1);
  }
}

TEST(SparseCholesky, RankUpdatesGiveTheFactorizationOfTheModifiedMatrix) {
  const Mesh sphere = testing::icosphere(5.0, 3);
  std::vector<Eigen::Vector4d> v;
  const Eigen::SparseMatrix<double> k = block_system(sphere, v);
  const Eigen::MatrixXd b = Eigen::MatrixXd::Random(k.rows(), 3);
  SparseCholesky cholesky;
  ASSERT_TRUE(cholesky.factorize(k, 4));
  // Remove v_i v_iᵀ at some vertices, add 3 v_j v_jᵀ at others.
  const std::vector<int> removed = {0, 7, 40, 41, 100}, added = {3, 50, 51, 160};
  const Eigen::SparseMatrix<double> lose = vertex_terms(k.rows(), removed, v, 1.0), gain = vertex_terms(k.rows(), added, v, 3.0);
  ASSERT_TRUE(cholesky.modify(lose, false));
  ASSERT_TRUE(cholesky.modify(gain, true));
  const Eigen::SparseMatrix<double> modified = modified_lower(k, lose, gain);
  const Eigen::MatrixXd x = cholesky.solve(b);
  EXPECT_LT(relative_residual(modified, x, b), 1e-11);
  SparseCholesky fresh;
  ASSERT_TRUE(fresh.factorize(modified, 4));
  EXPECT_LT((fresh.solve(b) - x).cwiseAbs().maxCoeff(), 1e-9 * x.cwiseAbs().maxCoeff());
  // The unmodified matrix is still there to be factorized again.
  ASSERT_TRUE(cholesky.factorize(k, 4));
  EXPECT_LT(relative_residual(k, cholesky.solve(b), b), 1e-12);
}

TEST(SparseCholesky, ReportsAMatrixThatIsNotPositiveDefinite) {
  const Mesh sphere = testing::icosphere(5.0, 2);
  std::vector<Eigen::Vector4d> v;
  const Eigen::SparseMatrix<double> k = block_system(sphere, v);
  Eigen::SparseMatrix<double> indefinite = k;
  indefinite.coeffRef(8, 8) = -50;
  SparseCholesky cholesky;
  EXPECT_FALSE(cholesky.factorize(indefinite, 4));
  ASSERT_TRUE(cholesky.factorize(k, 4));
  // Taking away far more than the matrix holds at one unknown.
  Eigen::SparseMatrix<double> c(k.rows(), 1);
  c.insert(12, 0) = 100;
  EXPECT_FALSE(cholesky.modify(c, false));
}

TEST(SparseCholesky, SimplicialNegativePivotsCountTheEigenvaluesBelowZero) {
  // The path graph's Laplacian with a Dirichlet end, tridiag(−1, 2, −1): eigenvalues
  // 2 − 2 cos(jπ / (n + 1)), j = 1 … n. Shifted by c, as many are negative as lie below c.
  const int n = 200;
  const double pi = std::acos(-1.0);
  std::vector<double> eigenvalues;
  for (int j = 1; j <= n; ++j) eigenvalues.push_back(2 - 2 * std::cos(j * pi / (n + 1)));
  SparseCholesky cholesky(SparseCholesky::Layout::Simplicial);
  for (const double c : {-0.5, 0.013, 0.6, 1.01, 2.7, 3.99, 4.5}) {
    std::vector<Eigen::Triplet<double>> entries;
    for (int i = 0; i < n; ++i) {
      entries.emplace_back(i, i, 2 - c);
      if (i > 0) entries.emplace_back(i, i - 1, -1);
    }
    Eigen::SparseMatrix<double> lower(n, n);
    lower.setFromTriplets(entries.begin(), entries.end());
    ASSERT_TRUE(cholesky.factorize(lower)) << c;  // L D Lᵀ needs no definiteness
    const auto below = std::count_if(eigenvalues.begin(), eigenvalues.end(), [&](double l) { return l < c; });
    EXPECT_EQ(cholesky.negative_pivots(), below) << c;
    // And it solves the indefinite system.
    const Eigen::VectorXd b = Eigen::VectorXd::LinSpaced(n, -1, 1);
    EXPECT_LT(relative_residual(lower, cholesky.solve(b), b), 1e-9) << c;
  }
  // On an eigenvalue (j = 67: 2 − 2 cos(π/3) = 1) a pivot is zero, and the factorization fails.
  std::vector<Eigen::Triplet<double>> singular;
  for (int i = 0; i < n; ++i) {
    singular.emplace_back(i, i, 1.0);
    if (i > 0) singular.emplace_back(i, i - 1, -1);
  }
  Eigen::SparseMatrix<double> lower(n, n);
  lower.setFromTriplets(singular.begin(), singular.end());
  EXPECT_FALSE(cholesky.factorize(lower));
  SparseCholesky supernodal;
  ASSERT_TRUE(supernodal.factorize(Eigen::SparseMatrix<double>(Eigen::VectorXd::Ones(4).asDiagonal())));
  EXPECT_THROW(supernodal.negative_pivots(), std::logic_error);
}

TEST(SplitCholesky, TwoHalvesAndTheirSeparatorSolveAsOneFactorizationDoes) {
  const Mesh sphere = testing::icosphere(5.0, 4);  // 2562 vertices: 10,248 unknowns
  std::vector<Eigen::Vector4d> v;
  const Eigen::SparseMatrix<double> k = block_system(sphere, v);
  const Eigen::MatrixXd b = Eigen::MatrixXd::Random(k.rows(), 3);
  SplitCholesky split;
  ASSERT_TRUE(split.factorize(k, 4));
  EXPECT_TRUE(split.split());
  SparseCholesky whole;
  ASSERT_TRUE(whole.factorize(k, 4));
  const Eigen::MatrixXd x = split.solve(b);
  EXPECT_LT(relative_residual(k, x, b), 1e-12);
  EXPECT_LT((x - whole.solve(b)).cwiseAbs().maxCoeff(), 1e-10 * x.cwiseAbs().maxCoeff());
  // Other values, the same pattern: no new analysis.
  const Eigen::SparseMatrix<double> k2 = 3.0 * k;
  ASSERT_TRUE(split.factorize(k2, 4));
  EXPECT_LT(relative_residual(k2, split.solve(b), b), 1e-12);
  EXPECT_EQ(split.analyses(), 1);
}

TEST(SplitCholesky, ModificationsInEitherHalfAndInTheSeparatorGiveTheModifiedMatrix) {
  const Mesh sphere = testing::icosphere(5.0, 4);
  std::vector<Eigen::Vector4d> v;
  const Eigen::SparseMatrix<double> k = block_system(sphere, v);
  const Eigen::MatrixXd b = Eigen::MatrixXd::Random(k.rows(), 3);
  SplitCholesky split;
  ASSERT_TRUE(split.factorize(k, 4));
  ASSERT_TRUE(split.split());
  // Every 7th vertex loses its term and every 11th gains 2 more: on a sphere split in two by a
  // ring of vertices, these reach both halves and the ring.
  std::vector<int> removed, added;
  for (int i = 0; i < sphere.num_vertices(); i += 7) removed.push_back(i);
  for (int i = 3; i < sphere.num_vertices(); i += 11) added.push_back(i);
  const Eigen::SparseMatrix<double> lose = vertex_terms(k.rows(), removed, v, 1.0), gain = vertex_terms(k.rows(), added, v, 2.0);
  ASSERT_TRUE(split.modify(lose, false));
  ASSERT_TRUE(split.modify(gain, true));
  const Eigen::SparseMatrix<double> modified = modified_lower(k, lose, gain);
  const Eigen::MatrixXd x = split.solve(b);
  EXPECT_LT(relative_residual(modified, x, b), 1e-11);
  SparseCholesky fresh;
  ASSERT_TRUE(fresh.factorize(modified, 4));
  EXPECT_LT((fresh.solve(b) - x).cwiseAbs().maxCoeff(), 1e-9 * x.cwiseAbs().maxCoeff());
  // Taking away far more than the matrix holds, anywhere, is reported.
  for (int vertex : {0, 1000, 2561}) {
    SplitCholesky again;
    ASSERT_TRUE(again.factorize(k, 4));
    Eigen::SparseMatrix<double> c(k.rows(), 1);
    c.insert(4 * vertex, 0) = 100;
    EXPECT_FALSE(again.modify(c, false)) << "vertex " << vertex;
  }
  // A term that couples the two halves cannot be split: refused, whatever the halves are.
  Eigen::SparseMatrix<double> across(k.rows(), 1);
  for (int i = 0; i < sphere.num_vertices(); ++i) across.insert(4 * i, 0) = 0.01;
  EXPECT_THROW(split.modify(across, true), std::invalid_argument);
}

TEST(SplitCholesky, ASmallOrIndefiniteMatrix) {
  const Mesh small = testing::icosphere(5.0, 2);  // 162 vertices: factorized whole
  std::vector<Eigen::Vector4d> v;
  const Eigen::SparseMatrix<double> k = block_system(small, v);
  const Eigen::MatrixXd b = Eigen::MatrixXd::Random(k.rows(), 2);
  SplitCholesky split;
  ASSERT_TRUE(split.factorize(k, 4));
  EXPECT_FALSE(split.split());
  EXPECT_LT(relative_residual(k, split.solve(b), b), 1e-12);
  const Mesh large = testing::icosphere(5.0, 4);
  Eigen::SparseMatrix<double> indefinite = block_system(large, v);
  indefinite.coeffRef(8, 8) = -50;
  EXPECT_FALSE(split.factorize(indefinite, 4));
  EXPECT_THROW(split.solve(b), std::logic_error);
}

}  // namespace
}  // namespace cleftplate
