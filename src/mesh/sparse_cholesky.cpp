#include "mesh/sparse_cholesky.h"

#include "mesh/error.h"

#include <cholmod.h>

#include <dlfcn.h>

#include <cstring>
#include <mutex>
#include <vector>

namespace cleftplate {

namespace {

/// A CHOLMOD view (no copy) of a compressed column-major Eigen matrix; stype −1: the lower
/// triangle of a symmetric matrix, 0: unsymmetric.
cholmod_sparse view(const Eigen::SparseMatrix<double>& m, int stype) {
  cholmod_sparse s{};
  s.nrow = static_cast<size_t>(m.rows());
  s.ncol = static_cast<size_t>(m.cols());
  s.nzmax = static_cast<size_t>(m.nonZeros());
  s.p = const_cast<int*>(m.outerIndexPtr());
  s.i = const_cast<int*>(m.innerIndexPtr());
  s.x = const_cast<double*>(m.valuePtr());
  s.stype = stype;
  s.itype = CHOLMOD_INT;
  s.xtype = CHOLMOD_REAL;
  s.dtype = CHOLMOD_DOUBLE;
  s.sorted = 1;
  s.packed = 1;
  return s;
}

/// The supernodal factorization calls BLAS on small blocks, where OpenBLAS's own threads cost more
/// than they give (and make the round-off depend on the machine's core count): one thread.
void single_threaded_blas() {
  static std::once_flag once;
  std::call_once(once, [] {
    using SetThreads = void (*)(int);
    if (auto set = reinterpret_cast<SetThreads>(dlsym(RTLD_DEFAULT, "openblas_set_num_threads"))) set(1);
  });
}

/// A fill-reducing ordering of a matrix whose unknowns come in blocks of `block` consecutive ones
/// with one pattern: METIS on the graph of the blocks, each block then kept together. Ordering
/// the block graph (block² times fewer edges) is much faster than ordering the matrix, and as good.
std::vector<int> block_ordering(const Eigen::SparseMatrix<double>& lower, int block, cholmod_common& common) {
  const int blocks = static_cast<int>(lower.rows()) / block;
  std::vector<Eigen::Triplet<double>> entries;
  for (int j = 0; j < lower.outerSize(); j += block)
    for (Eigen::SparseMatrix<double>::InnerIterator it(lower, j); it; ++it)
      if (it.row() % block == 0) entries.emplace_back(static_cast<int>(it.row()) / block, j / block, 1.0);
  Eigen::SparseMatrix<double> graph(blocks, blocks);
  graph.setFromTriplets(entries.begin(), entries.end());
  graph.makeCompressed();
  cholmod_sparse a = view(graph, -1);
  std::vector<int> order(static_cast<size_t>(blocks));
  if (!cholmod_metis(&a, nullptr, 0, 1, order.data(), &common))
    throw std::runtime_error("METIS could not order a matrix (out of memory?)");
  std::vector<int> perm(static_cast<size_t>(lower.rows()));
  for (int k = 0; k < blocks; ++k)
    for (int r = 0; r < block; ++r) perm[static_cast<size_t>(block * k + r)] = block * order[static_cast<size_t>(k)] + r;
  return perm;
}

}  // namespace

struct SparseCholesky::Impl {
  cholmod_common common{};
  cholmod_factor* symbolic = nullptr;  // the analysis, kept to start each factorization from
  cholmod_factor* factor = nullptr;    // the current numeric factorization
  std::vector<int> outer, inner;       // the analysed pattern
  Eigen::Index size = -1;
  int analyses = 0;
  bool ok = false;

  explicit Impl(Layout layout) {
    cholmod_start(&common);
    // Nested dissection suits mesh graphs better than minimum degree: less fill.
    common.nmethods = 1;
    common.method[0].ordering = CHOLMOD_METIS;
    common.postorder = 1;
    common.supernodal = layout == Layout::Supernodal ? CHOLMOD_SUPERNODAL : CHOLMOD_SIMPLICIAL;
    common.print = 0;
    // Larger supernodes than CHOLMOD's default (4, 16, 48 columns): a little more fill, but the
    // dense kernels run on bigger blocks (the NICP factorization: about 115 → 70 ms).
    common.nrelax[0] = 16;
    common.nrelax[1] = 64;
    common.nrelax[2] = 192;
    common.error_handler = nullptr;
  }
  ~Impl() {
    if (factor) cholmod_free_factor(&factor, &common);
    if (symbolic) cholmod_free_factor(&symbolic, &common);
    cholmod_finish(&common);
  }
};

SparseCholesky::SparseCholesky(Layout layout) : impl_(std::make_unique<Impl>(layout)) { single_threaded_blas(); }
SparseCholesky::~SparseCholesky() = default;

bool SparseCholesky::factorize(const Eigen::SparseMatrix<double>& lower, int block) {
  Eigen::SparseMatrix<double> m = lower.triangularView<Eigen::Lower>();
  m.makeCompressed();
  Impl& d = *impl_;
  const bool same = m.rows() == d.size &&
                    std::equal(m.outerIndexPtr(), m.outerIndexPtr() + m.outerSize() + 1, d.outer.begin(), d.outer.end()) &&
                    std::equal(m.innerIndexPtr(), m.innerIndexPtr() + m.nonZeros(), d.inner.begin(), d.inner.end());
  cholmod_sparse a = view(m, -1);
  if (!same) {
    // METIS keeps its random state in globals: two orderings computed at once in two threads would
    // interfere and give orderings (and round-off) that depend on thread timing.
    static std::mutex metis;
    std::lock_guard lock(metis);
    if (d.symbolic) cholmod_free_factor(&d.symbolic, &d.common);
    if (block > 1 && m.rows() % block == 0) {
      std::vector<int> perm = block_ordering(m, block, d.common);
      d.common.method[0].ordering = CHOLMOD_GIVEN;
      d.symbolic = cholmod_analyze_p(&a, perm.data(), nullptr, 0, &d.common);
      d.common.method[0].ordering = CHOLMOD_METIS;
    } else {
      d.symbolic = cholmod_analyze(&a, &d.common);
    }
    if (!d.symbolic) throw std::runtime_error("CHOLMOD could not analyse a matrix (out of memory?)");
    d.outer.assign(m.outerIndexPtr(), m.outerIndexPtr() + m.outerSize() + 1);
    d.inner.assign(m.innerIndexPtr(), m.innerIndexPtr() + m.nonZeros());
    d.size = m.rows();
    ++d.analyses;
  }
  // A modified factor is simplicial; each factorization starts again from the supernodal analysis.
  if (d.factor) cholmod_free_factor(&d.factor, &d.common);
  d.factor = cholmod_copy_factor(d.symbolic, &d.common);
  if (!d.factor) throw std::runtime_error("CHOLMOD could not copy a factor (out of memory?)");
  cholmod_factorize(&a, d.factor, &d.common);
  d.ok = d.common.status == CHOLMOD_OK && d.factor->minor == d.factor->n;
  return d.ok;
}

bool SparseCholesky::modify(const Eigen::SparseMatrix<double>& c, bool add) {
  Impl& d = *impl_;
  if (!d.ok) throw std::logic_error("SparseCholesky::modify before a successful factorize");
  if (c.rows() != d.size) throw std::invalid_argument("SparseCholesky::modify: C has the wrong row count");
  if (c.cols() == 0) return true;
  // The factor is of P A Pᵀ: C's rows are permuted the same way, into sorted columns.
  const int* perm = static_cast<const int*>(d.factor->Perm);
  std::vector<int> inverse(static_cast<size_t>(d.size));
  for (int k = 0; k < d.size; ++k) inverse[static_cast<size_t>(perm[k])] = k;
  std::vector<Eigen::Triplet<double>> entries;
  entries.reserve(static_cast<size_t>(c.nonZeros()));
  for (int j = 0; j < c.outerSize(); ++j)
    for (Eigen::SparseMatrix<double>::InnerIterator it(c, j); it; ++it)
      entries.emplace_back(inverse[static_cast<size_t>(it.row())], j, it.value());
  Eigen::SparseMatrix<double> permuted(c.rows(), c.cols());
  permuted.setFromTriplets(entries.begin(), entries.end());
  permuted.makeCompressed();
  cholmod_sparse view_c = view(permuted, 0);
  cholmod_updown(add ? 1 : 0, &view_c, d.factor, &d.common);
  d.ok = d.common.status == CHOLMOD_OK && d.factor->minor == d.factor->n;
  // The modified factor is L D Lᵀ (simplicial: each column starts with its entry of D), which a
  // downdate can leave with D ≤ 0 without complaint: positive definite only while D > 0.
  const int* column = static_cast<const int*>(d.factor->p);
  const double* values = static_cast<const double*>(d.factor->x);
  for (size_t j = 0; d.ok && j < d.factor->n; ++j) d.ok = values[column[j]] > 0;
  return d.ok;
}

Eigen::MatrixXd SparseCholesky::solve(const Eigen::MatrixXd& b) const {
  Impl& d = *impl_;
  if (!d.ok) throw std::logic_error("SparseCholesky::solve without a successful factorization");
  Eigen::MatrixXd rhs = b;
  cholmod_dense view_b{};
  view_b.nrow = static_cast<size_t>(rhs.rows());
  view_b.ncol = static_cast<size_t>(rhs.cols());
  view_b.nzmax = static_cast<size_t>(rhs.size());
  view_b.d = static_cast<size_t>(rhs.rows());
  view_b.x = rhs.data();
  view_b.xtype = CHOLMOD_REAL;
  view_b.dtype = CHOLMOD_DOUBLE;
  cholmod_dense* x = cholmod_solve(CHOLMOD_A, d.factor, &view_b, &d.common);
  if (!x) throw std::runtime_error("CHOLMOD could not solve (out of memory?)");
  Eigen::MatrixXd result = Eigen::Map<const Eigen::MatrixXd>(static_cast<const double*>(x->x), rhs.rows(), rhs.cols());
  cholmod_free_dense(&x, &d.common);
  return result;
}

int SparseCholesky::analyses() const { return impl_->analyses; }

}  // namespace cleftplate
