#pragma once
// The project's one sparse Cholesky: CHOLMOD (supernodal) behind a small interface that keeps the
// symbolic analysis while the sparsity pattern stays the same.
#include <Eigen/Core>
#include <Eigen/Sparse>

#include <memory>

namespace cleftplate {

class SparseCholesky {
public:
  SparseCholesky();
  ~SparseCholesky();
  SparseCholesky(const SparseCholesky&) = delete;
  SparseCholesky& operator=(const SparseCholesky&) = delete;

  /// Factorizes a symmetric positive definite matrix. The ordering and symbolic factorization of
  /// the previous call are reused when `a` has the same pattern. Returns false when the matrix is
  /// not positive definite.
  bool factorize(const Eigen::SparseMatrix<double>& a);
  /// Solves A x = b for every column of b with the last factorization.
  Eigen::MatrixXd solve(const Eigen::MatrixXd& b) const;
  /// How many symbolic analyses were made (1 while the pattern never changed).
  int analyses() const;

private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace cleftplate
