#include "mesh/sparse_cholesky.h"

#include <Eigen/CholmodSupport>

#include <mutex>
#include <vector>

namespace cleftplate {

struct SparseCholesky::Impl {
  Eigen::CholmodSimplicialLLT<Eigen::SparseMatrix<double>, Eigen::Lower> solver;
  std::vector<Eigen::SparseMatrix<double>::StorageIndex> outer, inner;
  Eigen::Index size = -1;
  int analyses = 0;
  bool ok = false;
};

SparseCholesky::SparseCholesky() : impl_(std::make_unique<Impl>()) {
  // Nested dissection suits mesh graphs better than minimum degree: less fill.
  cholmod_common& common = impl_->solver.cholmod();
  common.nmethods = 1;
  common.method[0].ordering = CHOLMOD_METIS;
  common.postorder = 1;
}
SparseCholesky::~SparseCholesky() = default;

bool SparseCholesky::factorize(const Eigen::SparseMatrix<double>& a) {
  Eigen::SparseMatrix<double> m = a;
  m.makeCompressed();
  const bool same = m.rows() == impl_->size &&
                    std::equal(m.outerIndexPtr(), m.outerIndexPtr() + m.outerSize() + 1, impl_->outer.begin(), impl_->outer.end()) &&
                    std::equal(m.innerIndexPtr(), m.innerIndexPtr() + m.nonZeros(), impl_->inner.begin(), impl_->inner.end());
  if (!same) {
    // METIS keeps its random state in globals: two orderings computed at once in two threads would
    // interfere and give orderings (and round-off) that depend on thread timing.
    static std::mutex metis;
    std::lock_guard lock(metis);
    impl_->solver.analyzePattern(m);
    impl_->outer.assign(m.outerIndexPtr(), m.outerIndexPtr() + m.outerSize() + 1);
    impl_->inner.assign(m.innerIndexPtr(), m.innerIndexPtr() + m.nonZeros());
    impl_->size = m.rows();
    ++impl_->analyses;
  }
  impl_->solver.factorize(m);
  impl_->ok = impl_->solver.info() == Eigen::Success;
  return impl_->ok;
}

Eigen::MatrixXd SparseCholesky::solve(const Eigen::MatrixXd& b) const { return impl_->solver.solve(b); }

int SparseCholesky::analyses() const { return impl_->analyses; }

}  // namespace cleftplate
