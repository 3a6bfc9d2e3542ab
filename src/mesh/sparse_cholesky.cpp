#include "mesh/sparse_cholesky.h"

#include "mesh/error.h"

#include <Eigen/Cholesky>
#include <cholmod.h>
#include <tbb/parallel_invoke.h>

#include <dlfcn.h>

#include <algorithm>
#include <array>
#include <initializer_list>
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

std::mutex& metis_mutex() {
  static std::mutex mutex;
  return mutex;
}

/// The graph of a lower triangle's blocks of `block` consecutive unknowns that share one pattern:
/// its own lower triangle with the diagonal, or (`both_triangles`) both without it, as METIS's
/// bisector takes it.
Eigen::SparseMatrix<double> block_graph(const Eigen::SparseMatrix<double>& lower, int block, bool both_triangles) {
  const int blocks = static_cast<int>(lower.rows()) / block;
  std::vector<Eigen::Triplet<double>> entries;
  for (int j = 0; j < lower.outerSize(); j += block)
    for (Eigen::SparseMatrix<double>::InnerIterator it(lower, j); it; ++it) {
      if (it.row() % block != 0) continue;
      const int row = static_cast<int>(it.row()) / block, column = j / block;
      if (!both_triangles) {
        entries.emplace_back(row, column, 1.0);
      } else if (row != column) {
        entries.emplace_back(row, column, 1.0);
        entries.emplace_back(column, row, 1.0);
      }
    }
  Eigen::SparseMatrix<double> graph(blocks, blocks);
  graph.setFromTriplets(entries.begin(), entries.end());
  graph.makeCompressed();
  return graph;
}

bool same_pattern(const Eigen::SparseMatrix<double>& m, const std::vector<int>& outer, const std::vector<int>& inner) {
  return std::equal(m.outerIndexPtr(), m.outerIndexPtr() + m.outerSize() + 1, outer.begin(), outer.end()) &&
         std::equal(m.innerIndexPtr(), m.innerIndexPtr() + m.nonZeros(), inner.begin(), inner.end());
}

/// A fill-reducing ordering of a matrix whose unknowns come in blocks of `block` consecutive ones
/// with one pattern: METIS on the graph of the blocks, each block then kept together. Ordering
/// the block graph (block² times fewer edges) is much faster than ordering the matrix, and as good.
std::vector<int> block_ordering(const Eigen::SparseMatrix<double>& lower, int block, cholmod_common& common) {
  const int blocks = static_cast<int>(lower.rows()) / block;
  const Eigen::SparseMatrix<double> graph = block_graph(lower, block, false);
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
  int last = 0;  // unknowns kept last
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

bool SparseCholesky::factorize(const Eigen::SparseMatrix<double>& lower, int block, int last) {
  Eigen::SparseMatrix<double> m = lower.triangularView<Eigen::Lower>();
  m.makeCompressed();
  Impl& d = *impl_;
  if (last < 0 || last > m.rows() || (last > 0 && (block < 1 || last % block != 0 || m.rows() % block != 0)))
    throw std::invalid_argument("SparseCholesky::factorize: the unknowns kept last must be whole blocks");
  const bool same = m.rows() == d.size && last == d.last && same_pattern(m, d.outer, d.inner);
  cholmod_sparse a = view(m, -1);
  if (!same) {
    // METIS keeps its random state in globals: two orderings computed at once in two threads would
    // interfere and give orderings (and round-off) that depend on thread timing.
    const std::lock_guard lock(metis_mutex());
    if (d.symbolic) cholmod_free_factor(&d.symbolic, &d.common);
    if (last > 0) {
      // The others ordered among themselves, then the last ones as they are.
      const Eigen::Index rest = m.rows() - last;
      std::vector<int> perm;
      if (rest > 0) {
        Eigen::SparseMatrix<double> leading = m.topLeftCorner(rest, rest);
        leading.makeCompressed();
        perm = block_ordering(leading, block, d.common);
      }
      for (Eigen::Index k = rest; k < m.rows(); ++k) perm.push_back(static_cast<int>(k));
      d.common.method[0].ordering = CHOLMOD_GIVEN;
      d.symbolic = cholmod_analyze_p(&a, perm.data(), nullptr, 0, &d.common);
      // The elimination tree's postorder keeps the last ones last as a rule (they are its top);
      // where it would not, the given order stands as it is.
      auto kept_last = [&] {
        const int* p = static_cast<const int*>(d.symbolic->Perm);
        for (Eigen::Index k = rest; k < m.rows(); ++k)
          if (p[k] != k) return false;
        return true;
      };
      if (d.symbolic && !kept_last()) {
        cholmod_free_factor(&d.symbolic, &d.common);
        d.common.postorder = 0;
        d.symbolic = cholmod_analyze_p(&a, perm.data(), nullptr, 0, &d.common);
        d.common.postorder = 1;
        if (d.symbolic && !kept_last()) throw std::logic_error("CHOLMOD did not keep the given unknowns last");
      }
      d.common.method[0].ordering = CHOLMOD_METIS;
    } else if (block > 1 && m.rows() % block == 0) {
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
    d.last = last;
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

namespace {
/// cholmod_solve's `systems` in turn, from b.
Eigen::MatrixXd cholmod_solves(cholmod_factor* factor, cholmod_common& common, std::initializer_list<int> systems,
                               const Eigen::MatrixXd& b) {
  Eigen::MatrixXd result = b;
  for (int system : systems) {
    cholmod_dense view_b{};
    view_b.nrow = static_cast<size_t>(result.rows());
    view_b.ncol = static_cast<size_t>(result.cols());
    view_b.nzmax = static_cast<size_t>(result.size());
    view_b.d = static_cast<size_t>(result.rows());
    view_b.x = result.data();
    view_b.xtype = CHOLMOD_REAL;
    view_b.dtype = CHOLMOD_DOUBLE;
    cholmod_dense* x = cholmod_solve(system, factor, &view_b, &common);
    if (!x) throw std::runtime_error("CHOLMOD could not solve (out of memory?)");
    result = Eigen::Map<const Eigen::MatrixXd>(static_cast<const double*>(x->x), result.rows(), result.cols());
    cholmod_free_dense(&x, &common);
  }
  return result;
}
}  // namespace

Eigen::MatrixXd SparseCholesky::solve_forward(const Eigen::MatrixXd& b) const {
  Impl& d = *impl_;
  if (!d.ok) throw std::logic_error("SparseCholesky::solve_forward without a successful factorization");
  return cholmod_solves(d.factor, d.common, {CHOLMOD_P, CHOLMOD_LD}, b);
}

Eigen::MatrixXd SparseCholesky::solve_backward(const Eigen::MatrixXd& y) const {
  Impl& d = *impl_;
  if (!d.ok) throw std::logic_error("SparseCholesky::solve_backward without a successful factorization");
  return cholmod_solves(d.factor, d.common, {CHOLMOD_Lt, CHOLMOD_Pt}, y);
}

Eigen::MatrixXd SparseCholesky::solve(const Eigen::MatrixXd& b) const {
  Impl& d = *impl_;
  if (!d.ok) throw std::logic_error("SparseCholesky::solve without a successful factorization");
  return cholmod_solves(d.factor, d.common, {CHOLMOD_A}, b);
}

int SparseCholesky::analyses() const { return impl_->analyses; }

int SparseCholesky::negative_pivots() const {
  const Impl& d = *impl_;
  if (!d.ok) throw std::logic_error("SparseCholesky::negative_pivots without a successful factorization");
  const cholmod_factor& f = *d.factor;
  if (f.is_super || f.is_ll) throw std::logic_error("SparseCholesky::negative_pivots needs an L D Lᵀ factor");
  // Each column of a simplicial L D Lᵀ factor starts with its entry of D.
  const int* column = static_cast<const int*>(f.p);
  const double* values = static_cast<const double*>(f.x);
  int negative = 0;
  for (size_t j = 0; j < f.n; ++j) negative += values[column[j]] < 0;
  return negative;
}

SparseCholesky::TrailingBlock SparseCholesky::trailing_block() const {
  const Impl& d = *impl_;
  if (!d.ok) throw std::logic_error("SparseCholesky::trailing_block without a successful factorization");
  const cholmod_factor& f = *d.factor;
  const int n = static_cast<int>(f.n), first = n - d.last;
  // The last unknowns are the factor's last columns (factorize keeps them so).
  TrailingBlock block{Eigen::MatrixXd::Zero(d.last, d.last), Eigen::VectorXd::Ones(d.last)};
  const double* x = static_cast<const double*>(f.x);
  if (f.is_super) {
    const int* super = static_cast<const int*>(f.super);
    const int* pi = static_cast<const int*>(f.pi);
    const int* px = static_cast<const int*>(f.px);
    const int* rows = static_cast<const int*>(f.s);
    for (size_t s = 0; s < f.nsuper; ++s) {
      const int k1 = super[s], k2 = super[s + 1], nsrow = pi[s + 1] - pi[s];
      for (int j = std::max(k1, first); j < k2; ++j)
        for (int r = j - k1; r < nsrow; ++r)
          block.l(rows[pi[s] + r] - first, j - first) = x[px[s] + static_cast<size_t>(j - k1) * nsrow + r];
    }
  } else {
    const int* p = static_cast<const int*>(f.p);
    const int* count = static_cast<const int*>(f.nz);
    const int* rows = static_cast<const int*>(f.i);
    for (int j = first; j < n; ++j)
      for (int k = p[j]; k < p[j] + count[j]; ++k) {
        if (rows[k] == j && !f.is_ll) {
          block.d[j - first] = x[k];  // L D Lᵀ: the diagonal holds D, L's is 1
          block.l(j - first, j - first) = 1;
        } else {
          block.l(rows[k] - first, j - first) = x[k];
        }
      }
  }
  return block;
}

// ---------------------------------------------------------------------------------------------

namespace {
/// Below this many unknowns one factorization is quicker than two halves and their coupling.
constexpr Eigen::Index kSplitFrom = 6000;
/// A separator larger than this share of the blocks, or a half smaller, and the matrix stays whole.
constexpr double kLargestSeparator = 0.1, kSmallestHalf = 0.25;
}  // namespace

struct SplitCholesky::Impl {
  SparseCholesky whole;
  std::array<SparseCholesky, 2> half;
  bool split = false;
  int analyses = 0;
  int block = 1;
  std::vector<int> outer, inner;  // the analysed pattern (of the lower triangle)
  Eigen::Index size = -1;
  // Per unknown: its part (0, 1: a half; 2: the separator) and its index there. In each half's
  // matrix the half's own unknowns come first, then the separator's.
  std::vector<int> part, index;
  std::array<std::vector<int>, 2> own;  // each half's unknowns
  std::vector<int> separator;
  std::array<Eigen::SparseMatrix<double>, 2> matrix;  // each half's lower triangle, pattern fixed
  std::array<std::vector<int>, 2> position;  // per nonzero of K: where it goes in each half (−1: not there)
  std::vector<std::array<int, 3>> separator_entries;  // K's entries within S: row, column (in S), nonzero
  Eigen::MatrixXd coupling;  // K_SS − (K_SS in half 0) − (K_SS in half 1): −K_SS, then S's own modifications
  std::array<SparseCholesky::TrailingBlock, 2> trailing;  // each half's factor's block for S
  std::array<Eigen::MatrixXd, 2> schur;                   // each half's Schur complement in S: L_SS D_S L_SSᵀ
  Eigen::LLT<Eigen::MatrixXd> completion;                 // of C = coupling + schur[0] + schur[1]
  bool ok = false;

  int separator_size() const { return static_cast<int>(separator.size()); }
  void take_trailing_block(int h) {
    trailing[static_cast<size_t>(h)] = half[static_cast<size_t>(h)].trailing_block();
    const auto& [l, d] = trailing[static_cast<size_t>(h)];
    const Eigen::MatrixXd scaled = l * d.cwiseSqrt().asDiagonal();  // D > 0: the factorization succeeded
    Eigen::MatrixXd& product = schur[static_cast<size_t>(h)];
    product = Eigen::MatrixXd::Zero(l.rows(), l.rows());
    product.selfadjointView<Eigen::Lower>().rankUpdate(scaled);
    product.triangularView<Eigen::StrictlyUpper>() = product.transpose();
  }
  bool complete() {
    completion.compute(coupling + schur[0] + schur[1]);
    return completion.info() == Eigen::Success;
  }
  void analyse(const Eigen::SparseMatrix<double>& m);
};

void SplitCholesky::Impl::analyse(const Eigen::SparseMatrix<double>& m) {
  split = false;
  size = m.rows();
  outer.assign(m.outerIndexPtr(), m.outerIndexPtr() + m.outerSize() + 1);
  inner.assign(m.innerIndexPtr(), m.innerIndexPtr() + m.nonZeros());
  ++analyses;
  if (m.rows() < kSplitFrom || m.rows() % block != 0) return;
  const int blocks = static_cast<int>(m.rows()) / block;
  const Eigen::SparseMatrix<double> graph = block_graph(m, block, true);
  std::vector<int> block_part(static_cast<size_t>(blocks));
  {
    cholmod_common common{};
    cholmod_start(&common);
    common.print = 0;
    common.error_handler = nullptr;
    cholmod_sparse g = view(graph, 0);
    const std::lock_guard lock(metis_mutex());
    const long found = cholmod_metis_bisector(&g, nullptr, nullptr, block_part.data(), &common);
    cholmod_finish(&common);
    if (found < 0) return;
  }
  std::array<int, 3> count = {0, 0, 0};
  for (int p : block_part) ++count[static_cast<size_t>(p)];
  if (count[2] == 0 || count[2] > kLargestSeparator * blocks || std::min(count[0], count[1]) < kSmallestHalf * blocks) return;

  part.assign(static_cast<size_t>(size), 0);
  index.assign(static_cast<size_t>(size), 0);
  own = {};
  separator.clear();
  for (int b = 0; b < blocks; ++b)
    for (int r = 0; r < block; ++r) {
      const int u = block * b + r, p = block_part[static_cast<size_t>(b)];
      auto& list = p == 2 ? separator : own[static_cast<size_t>(p)];
      part[static_cast<size_t>(u)] = p;
      index[static_cast<size_t>(u)] = static_cast<int>(list.size());
      list.push_back(u);
    }
  const int s = separator_size();
  // Each half's pattern: its own unknowns, then the separator's; a nonzero of K between the halves
  // would mean the separator does not separate (it cannot, from the graph): then whole. Each
  // entry holds the index of K's nonzero it comes from, to find where it lands once compressed
  // (no two land on one place).
  std::array<std::vector<Eigen::Triplet<double>>, 2> half_entries;
  separator_entries.clear();
  auto local = [&](int u, int h) { return part[static_cast<size_t>(u)] == 2 ? static_cast<int>(own[static_cast<size_t>(h)].size()) + index[static_cast<size_t>(u)] : index[static_cast<size_t>(u)]; };
  int nonzero = 0;
  for (int j = 0; j < m.outerSize(); ++j)
    for (Eigen::SparseMatrix<double>::InnerIterator it(m, j); it; ++it, ++nonzero) {
      const int i = static_cast<int>(it.row()), pi = part[static_cast<size_t>(i)], pj = part[static_cast<size_t>(j)];
      if (pi != 2 && pj != 2 && pi != pj) return;
      for (int h = 0; h < 2; ++h) {
        if ((pi != 2 && pi != h) || (pj != 2 && pj != h)) continue;
        const int a = local(i, h), b = local(j, h);
        half_entries[static_cast<size_t>(h)].emplace_back(std::max(a, b), std::min(a, b), static_cast<double>(nonzero));
      }
      if (pi == 2 && pj == 2) separator_entries.push_back({index[static_cast<size_t>(i)], index[static_cast<size_t>(j)], nonzero});
    }
  for (int h = 0; h < 2; ++h) {
    const int n = static_cast<int>(own[static_cast<size_t>(h)].size()) + s;
    Eigen::SparseMatrix<double>& sub = matrix[static_cast<size_t>(h)];
    sub.resize(n, n);
    sub.setFromTriplets(half_entries[static_cast<size_t>(h)].begin(), half_entries[static_cast<size_t>(h)].end());
    sub.makeCompressed();
    std::vector<int>& where = position[static_cast<size_t>(h)];
    where.assign(static_cast<size_t>(m.nonZeros()), -1);
    for (int k = 0; k < static_cast<int>(sub.nonZeros()); ++k) where[static_cast<size_t>(sub.valuePtr()[k])] = k;
  }
  split = true;
}

SplitCholesky::SplitCholesky() : impl_(std::make_unique<Impl>()) {}
SplitCholesky::~SplitCholesky() = default;

bool SplitCholesky::factorize(const Eigen::SparseMatrix<double>& lower, int block) {
  Eigen::SparseMatrix<double> m = lower.triangularView<Eigen::Lower>();
  m.makeCompressed();
  Impl& d = *impl_;
  const bool same = m.rows() == d.size && block == d.block && same_pattern(m, d.outer, d.inner);
  if (!same) {
    d.block = block;
    d.analyse(m);
  }
  if (!d.split) return d.ok = d.whole.factorize(m, block);

  const int s = d.separator_size();
  const double* values = m.valuePtr();
  for (int h = 0; h < 2; ++h) {
    double* into = d.matrix[static_cast<size_t>(h)].valuePtr();
    const std::vector<int>& where = d.position[static_cast<size_t>(h)];
    for (size_t k = 0; k < where.size(); ++k)
      if (where[k] >= 0) into[where[k]] = values[k];
  }
  // K_SS is in both halves' matrices: the coupling takes it off once.
  d.coupling = Eigen::MatrixXd::Zero(s, s);
  for (const auto& [i, j, nonzero] : d.separator_entries) {
    d.coupling(i, j) -= values[nonzero];
    if (i != j) d.coupling(j, i) -= values[nonzero];
  }
  std::array<bool, 2> ok = {false, false};
  auto factorize_half = [&](int h) {
    ok[static_cast<size_t>(h)] = d.half[static_cast<size_t>(h)].factorize(d.matrix[static_cast<size_t>(h)], block, s);
    if (ok[static_cast<size_t>(h)]) d.take_trailing_block(h);
  };
  tbb::parallel_invoke([&] { factorize_half(0); }, [&] { factorize_half(1); });
  d.ok = ok[0] && ok[1] && d.complete();
  return d.ok;
}

bool SplitCholesky::modify(const Eigen::SparseMatrix<double>& c, bool add) {
  Impl& d = *impl_;
  if (!d.ok) throw std::logic_error("SplitCholesky::modify before a successful factorize");
  if (!d.split) return d.ok = d.whole.modify(c, add);
  if (c.rows() != d.size) throw std::invalid_argument("SplitCholesky::modify: C has the wrong row count");
  // Each column to the half it reaches (with the separator's rows), or to the separator alone.
  std::array<std::vector<Eigen::Triplet<double>>, 2> terms;
  std::array<int, 2> columns = {0, 0};
  for (int j = 0; j < c.outerSize(); ++j) {
    int h = -1;
    for (Eigen::SparseMatrix<double>::InnerIterator it(c, j); it; ++it) {
      const int p = d.part[static_cast<size_t>(it.row())];
      if (p == 2 || it.value() == 0) continue;
      if (h >= 0 && h != p) throw std::invalid_argument("SplitCholesky::modify: a column reaches into both halves");
      h = p;
    }
    if (h < 0) {
      Eigen::VectorXd v = Eigen::VectorXd::Zero(d.separator_size());
      for (Eigen::SparseMatrix<double>::InnerIterator it(c, j); it; ++it) v[d.index[static_cast<size_t>(it.row())]] = it.value();
      d.coupling += (add ? 1.0 : -1.0) * v * v.transpose();
      continue;
    }
    const int own = static_cast<int>(d.own[static_cast<size_t>(h)].size());
    for (Eigen::SparseMatrix<double>::InnerIterator it(c, j); it; ++it) {
      const int u = static_cast<int>(it.row());
      const int row = d.part[static_cast<size_t>(u)] == 2 ? own + d.index[static_cast<size_t>(u)] : d.index[static_cast<size_t>(u)];
      terms[static_cast<size_t>(h)].emplace_back(row, columns[static_cast<size_t>(h)], it.value());
    }
    ++columns[static_cast<size_t>(h)];
  }
  std::array<bool, 2> ok = {true, true};
  auto modify_half = [&](int h) {
    if (columns[static_cast<size_t>(h)] == 0) return;
    Eigen::SparseMatrix<double> local(d.matrix[static_cast<size_t>(h)].rows(), columns[static_cast<size_t>(h)]);
    local.setFromTriplets(terms[static_cast<size_t>(h)].begin(), terms[static_cast<size_t>(h)].end());
    ok[static_cast<size_t>(h)] = d.half[static_cast<size_t>(h)].modify(local, add);
    if (ok[static_cast<size_t>(h)]) d.take_trailing_block(h);
  };
  tbb::parallel_invoke([&] { modify_half(0); }, [&] { modify_half(1); });
  d.ok = ok[0] && ok[1] && d.complete();
  return d.ok;
}

Eigen::MatrixXd SplitCholesky::solve(const Eigen::MatrixXd& b) const {
  const Impl& d = *impl_;
  if (!d.ok) throw std::logic_error("SplitCholesky::solve without a successful factorization");
  if (!d.split) return d.whole.solve(b);
  const int s = d.separator_size();
  const Eigen::Index columns = b.cols();
  // Eliminating the halves: C x_S = b_S − K_SA K_AA⁻¹ b_A − K_SB K_BB⁻¹ b_B. A half's matrix
  // [K_AA K_AS; K_SA K_SS] is factorized as L D Lᵀ with S last; its forward solve of [b_A; 0]
  // ends in y_S with K_SA K_AA⁻¹ b_A = −L_SS D_S y_S. Its backward solve of y with y_S
  // replaced by L_SSᵀ x_S gives x_A.
  std::array<Eigen::MatrixXd, 2> y;
  auto forward = [&](int h) {
    const std::vector<int>& own = d.own[static_cast<size_t>(h)];
    Eigen::MatrixXd rhs = Eigen::MatrixXd::Zero(static_cast<Eigen::Index>(own.size()) + s, columns);
    for (size_t k = 0; k < own.size(); ++k) rhs.row(static_cast<Eigen::Index>(k)) = b.row(own[k]);
    y[static_cast<size_t>(h)] = d.half[static_cast<size_t>(h)].solve_forward(rhs);
  };
  tbb::parallel_invoke([&] { forward(0); }, [&] { forward(1); });
  Eigen::MatrixXd rhs_s(s, columns);
  for (int k = 0; k < s; ++k) rhs_s.row(k) = b.row(d.separator[static_cast<size_t>(k)]);
  for (int h = 0; h < 2; ++h) {
    const auto& [l, diagonal] = d.trailing[static_cast<size_t>(h)];
    rhs_s += l.triangularView<Eigen::Lower>() * (diagonal.asDiagonal() * y[static_cast<size_t>(h)].bottomRows(s));
  }
  const Eigen::MatrixXd x_s = d.completion.solve(rhs_s);
  Eigen::MatrixXd x(b.rows(), columns);
  for (int k = 0; k < s; ++k) x.row(d.separator[static_cast<size_t>(k)]) = x_s.row(k);
  auto backward = [&](int h) {
    const std::vector<int>& own = d.own[static_cast<size_t>(h)];
    Eigen::MatrixXd& z = y[static_cast<size_t>(h)];
    z.bottomRows(s) = d.trailing[static_cast<size_t>(h)].l.transpose().triangularView<Eigen::Upper>() * x_s;
    const Eigen::MatrixXd solved = d.half[static_cast<size_t>(h)].solve_backward(z);
    for (size_t k = 0; k < own.size(); ++k) x.row(own[k]) = solved.row(static_cast<Eigen::Index>(k));
  };
  tbb::parallel_invoke([&] { backward(0); }, [&] { backward(1); });
  return x;
}

int SplitCholesky::analyses() const { return impl_->analyses; }
bool SplitCholesky::split() const { return impl_->split; }

}  // namespace cleftplate
