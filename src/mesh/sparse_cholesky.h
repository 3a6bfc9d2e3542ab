#pragma once
// The project's one sparse Cholesky: CHOLMOD (supernodal) behind a small interface that keeps the
// symbolic analysis while the sparsity pattern stays the same, and that can modify a factorization
// by a low-rank term instead of computing it again.
#include <Eigen/Core>
#include <Eigen/Sparse>

#include <memory>

namespace cleftplate {

class SparseCholesky {
public:
  /// Supernodal: dense kernels on blocks of columns, for factorizations that are solved against a
  /// few right-hand sides (and modified). Simplicial: one column at a time, for a factor that is
  /// solved against many single vectors in turn (an eigen-solver's), where the supernodal solve's
  /// small dense calls cost more than they give.
  enum class Layout { Supernodal, Simplicial };
  explicit SparseCholesky(Layout layout = Layout::Supernodal);
  ~SparseCholesky();
  SparseCholesky(const SparseCholesky&) = delete;
  SparseCholesky& operator=(const SparseCholesky&) = delete;

  /// Factorizes the symmetric positive definite matrix whose lower triangle is `lower` (entries
  /// above the diagonal are ignored). The ordering and symbolic factorization of the previous call
  /// are reused when `lower` has the same pattern. Returns false when the matrix is not positive
  /// definite. `block` > 1: the unknowns come in blocks of that many consecutive ones that share
  /// one pattern (an affine map per vertex, say); the ordering is then found on the blocks' graph.
  bool factorize(const Eigen::SparseMatrix<double>& lower, int block = 1);
  /// Turns the factorization of A into one of A + C Cᵀ (add) or A − C Cᵀ (subtract), at a cost
  /// that grows with C's columns and their reach in the factor, not with the whole factor. C has
  /// A's row count. Returns false when the result is not positive definite.
  bool modify(const Eigen::SparseMatrix<double>& c, bool add);
  /// Solves A x = b for every column of b with the current factorization.
  Eigen::MatrixXd solve(const Eigen::MatrixXd& b) const;
  /// How many symbolic analyses were made (1 while the pattern never changed).
  int analyses() const;

private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace cleftplate
