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
  /// `last` > 0 (a multiple of `block`): the last `last` unknowns are eliminated last, in their
  /// order, so that the factorization ends with their Schur complement (trailing_schur_complement).
  bool factorize(const Eigen::SparseMatrix<double>& lower, int block = 1, int last = 0);
  /// Turns the factorization of A into one of A + C Cᵀ (add) or A − C Cᵀ (subtract), at a cost
  /// that grows with C's columns and their reach in the factor, not with the whole factor. C has
  /// A's row count. Returns false when the result is not positive definite.
  bool modify(const Eigen::SparseMatrix<double>& c, bool add);
  /// Solves A x = b for every column of b with the current factorization.
  Eigen::MatrixXd solve(const Eigen::MatrixXd& b) const;
  /// How many symbolic analyses were made (1 while the pattern never changed).
  int analyses() const;
  /// With Layout::Simplicial the factorization is L D Lᵀ without pivoting, which also exists for a
  /// symmetric matrix that is not definite as long as no pivot is zero (factorize then returns
  /// true). How many entries of D are negative: by Sylvester's law of inertia, how many
  /// eigenvalues of the matrix are. Throws logic_error for a supernodal (L Lᵀ) factor.
  int negative_pivots() const;
  /// The two halves of solve, for a factorization P K Pᵀ = L D Lᵀ (D = I when it is L Lᵀ):
  /// y = (L D)⁻¹ P b, then x = Pᵀ L⁻ᵀ y. The unknowns kept last are y's last rows, in their order.
  Eigen::MatrixXd solve_forward(const Eigen::MatrixXd& b) const;
  Eigen::MatrixXd solve_backward(const Eigen::MatrixXd& y) const;
  /// After a factorization with `last` unknowns S kept last (and any modifications since): the
  /// factor's trailing block, L_SS (dense, lower) and D_S. L_SS D_S L_SSᵀ is the Schur complement
  /// K_SS − K_SR K_RR⁻¹ K_RS of the other unknowns R.
  struct TrailingBlock {
    Eigen::MatrixXd l;
    Eigen::VectorXd d;
  };
  TrailingBlock trailing_block() const;

private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// The same interface, with the work on two cores: the unknowns are split by a small separator S
/// (a vertex separator of the blocks' graph, found by METIS) into two halves A and B that do not
/// touch. Each half is factorized with S last, both at once; K's factorization is then completed
/// by the dense Schur complement C = K_SS − K_SA K_AA⁻¹ K_AS − K_SB K_BB⁻¹ K_BS, and modified
/// and solved half by half. A matrix too small to gain, or without a small balanced separator,
/// is factorized whole. The results are those of one factorization, to round-off.
class SplitCholesky {
public:
  SplitCholesky();
  ~SplitCholesky();
  SplitCholesky(const SplitCholesky&) = delete;
  SplitCholesky& operator=(const SplitCholesky&) = delete;

  /// As SparseCholesky::factorize.
  bool factorize(const Eigen::SparseMatrix<double>& lower, int block = 1);
  /// As SparseCholesky::modify. Each column of C must lie within one half and the separator (as a
  /// term of one block does): a column that reaches into both halves is refused (invalid_argument).
  bool modify(const Eigen::SparseMatrix<double>& c, bool add);
  Eigen::MatrixXd solve(const Eigen::MatrixXd& b) const;
  /// How many times a pattern was analysed (1 while it never changed).
  int analyses() const;
  /// Whether the last analysis split the unknowns (else one factorization holds them all).
  bool split() const;

private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace cleftplate
