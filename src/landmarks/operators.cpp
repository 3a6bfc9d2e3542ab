#include "landmarks/operators.h"

#include "mesh/clean.h"
#include "mesh/error.h"
#include "mesh/geometry.h"
#include "mesh/laplacian.h"
#include "mesh/remesh.h"
#include "mesh/sparse_cholesky.h"
#include "mesh/topology.h"

#include <Eigen/Dense>
#include <Spectra/MatOp/SparseSymMatProd.h>
#include <Spectra/SymGEigsShiftSolver.h>

#include <algorithm>
#include <array>
#include <map>
#include <cmath>
#include <limits>
#include <numeric>
#include <optional>
#include <queue>

#include <tbb/parallel_for.h>

namespace cleftplate {
namespace {

/// One clustering pass with cells of size `cell`: the clustered mesh, cleaned.
Mesh cluster_vertices(const Mesh& scan, const Eigen::VectorXd& vertex_area, double cell) {
  const BoundingBox box = bounding_box(scan);
  const Eigen::Array3d cells = (box.extent().array() / cell).floor() + 1;
  const auto key_of = [&](int v) {
    const Eigen::Array3d c = ((scan.vertex(v) - box.min).array() / cell).floor().min(cells - 1);
    return static_cast<std::int64_t>(c[0]) +
           static_cast<std::int64_t>(cells[0]) * (static_cast<std::int64_t>(c[1]) + static_cast<std::int64_t>(cells[1]) * static_cast<std::int64_t>(c[2]));
  };
  const int n = scan.num_vertices();
  std::vector<std::int64_t> keys(n);
  for (int v = 0; v < n; ++v) keys[v] = key_of(v);
  std::vector<std::int64_t> sorted = keys;
  std::sort(sorted.begin(), sorted.end());
  sorted.erase(std::unique(sorted.begin(), sorted.end()), sorted.end());
  std::vector<int> cluster(n);
  for (int v = 0; v < n; ++v)
    cluster[v] = static_cast<int>(std::lower_bound(sorted.begin(), sorted.end(), keys[v]) - sorted.begin());

  const int clusters = static_cast<int>(sorted.size());
  Vertices sum = Vertices::Zero(clusters, 3);
  Eigen::VectorXd weight = Eigen::VectorXd::Zero(clusters);
  for (int v = 0; v < n; ++v) {
    // An unreferenced vertex has no area; it still gets a little weight so no cluster is empty.
    const double w = vertex_area[v] + 1e-12;
    sum.row(cluster[v]) += w * scan.vertices.row(v);
    weight[cluster[v]] += w;
  }
  Mesh coarse;
  coarse.vertices = sum.array().colwise() / weight.array();
  // Each cell triple collects the area vectors of the scan triangles that map onto it. A coarse
  // triangle is kept with the winding of that sum, and only when its own normal agrees with it:
  // clustering folds some triangles over their neighbours, and those are dropped here.
  std::map<std::array<int, 3>, Eigen::Vector3d> faces;
  for (int t = 0; t < scan.num_triangles(); ++t) {
    std::array<int, 3> f{cluster[scan.triangles(t, 0)], cluster[scan.triangles(t, 1)], cluster[scan.triangles(t, 2)]};
    if (f[0] == f[1] || f[1] == f[2] || f[0] == f[2]) continue;
    const Eigen::Vector3d a = scan.vertex(scan.triangles(t, 0));
    const Eigen::Vector3d area_vector =
        0.5 * (scan.vertex(scan.triangles(t, 1)) - a).cross(scan.vertex(scan.triangles(t, 2)) - a);
    std::sort(f.begin(), f.end());
    auto [it, inserted] = faces.try_emplace(f, Eigen::Vector3d::Zero());
    it->second += area_vector;
  }
  std::vector<Eigen::Vector3i> kept;
  kept.reserve(faces.size());
  for (const auto& [f, area_vector] : faces) {
    const Eigen::Vector3d a = coarse.vertex(f[0]);
    const Eigen::Vector3d normal = (coarse.vertex(f[1]) - a).cross(coarse.vertex(f[2]) - a);
    const double agreement = normal.dot(area_vector);
    if (std::abs(agreement) < 0.05 * normal.norm() * area_vector.norm()) continue;  // edge-on
    kept.push_back(agreement > 0 ? Eigen::Vector3i(f[0], f[1], f[2]) : Eigen::Vector3i(f[0], f[2], f[1]));
  }
  coarse.triangles.resize(static_cast<int>(kept.size()), 3);
  for (size_t t = 0; t < kept.size(); ++t) coarse.triangles.row(static_cast<int>(t)) = kept[t].transpose();
  return coarse;
}

/// Keeps at most two triangles on each edge, one for each direction of travel: the first met.
void remove_nonmanifold_edges(Mesh& mesh) {
  std::map<std::pair<int, int>, int> directed;  // (from, to) → triangles using it
  std::vector<int> kept;
  for (int t = 0; t < mesh.num_triangles(); ++t) {
    bool free = true;
    for (int k = 0; k < 3 && free; ++k) {
      const int i = mesh.triangles(t, k), j = mesh.triangles(t, (k + 1) % 3);
      free = directed[{i, j}] == 0;
    }
    if (!free) continue;
    for (int k = 0; k < 3; ++k) ++directed[{mesh.triangles(t, k), mesh.triangles(t, (k + 1) % 3)}];
    kept.push_back(t);
  }
  if (static_cast<int>(kept.size()) != mesh.num_triangles()) mesh = submesh_by_triangles(mesh, kept);
}

/// Duplicate and degenerate triangles, non-manifold fans and small pieces removed; oriented.
void tidy(Mesh& mesh, int min_component_vertices) {
  CleanOptions options;
  options.min_triangle_area = 1e-6;
  options.orient = false;  // the clustering gave each triangle the scan's facing
  clean(mesh, options);
  remove_nonmanifold_edges(mesh);
  remove_nonmanifold_fans(mesh);
  int count = 0;
  const auto labels = connected_components(mesh, &count);
  if (count > 1) {
    std::vector<int> label_of_vertex(mesh.num_vertices(), -1);
    for (int t = 0; t < mesh.num_triangles(); ++t)
      for (int k = 0; k < 3; ++k) label_of_vertex[mesh.triangles(t, k)] = labels[t];
    std::vector<int> size(count, 0);
    for (int label : label_of_vertex)
      if (label >= 0) ++size[label];
    std::vector<int> kept;
    for (int t = 0; t < mesh.num_triangles(); ++t)
      if (size[labels[t]] >= min_component_vertices) kept.push_back(t);
    mesh = submesh_by_triangles(mesh, kept);
  }
  clean(mesh, options);
}

/// (L − σM)⁻¹ for Spectra, through one CHOLMOD L D Lᵀ factorization, which also counts the
/// eigenvalues of L φ = λ M φ below σ (its negative pivots).
class ShiftInvertOperator {
public:
  using Scalar = double;
  ShiftInvertOperator(const Eigen::SparseMatrix<double>& laplacian, const Eigen::VectorXd& mass)
      : laplacian_(laplacian), mass_(mass), rhs_(mass.size(), 1) {}
  Eigen::Index rows() const { return laplacian_.rows(); }
  Eigen::Index cols() const { return laplacian_.cols(); }
  /// False where a pivot is zero: σ is (nearly) an eigenvalue.
  bool factorize(double sigma) {
    Eigen::SparseMatrix<double> shifted = laplacian_;
    for (int i = 0; i < shifted.rows(); ++i) shifted.coeffRef(i, i) -= sigma * mass_[i];
    factorized_ = cholesky_.factorize(shifted);
    shift_ = sigma;
    return factorized_;
  }
  int eigenvalues_below() const { return cholesky_.negative_pivots(); }
  /// Spectra's call: the factorization made already at σ is kept.
  void set_shift(double sigma) {
    if (factorized_ && sigma == shift_) return;
    if (!factorize(sigma)) throw InputError("the scan's Laplacian is singular after the shift: is the surface degenerate?");
  }
  void perform_op(const double* x_in, double* y_out) const {
    rhs_ = Eigen::Map<const Eigen::VectorXd>(x_in, rows());
    Eigen::Map<Eigen::VectorXd>(y_out, rows()) = cholesky_.solve(rhs_);
  }

private:
  const Eigen::SparseMatrix<double>& laplacian_;
  const Eigen::VectorXd& mass_;
  SparseCholesky cholesky_{SparseCholesky::Layout::Simplicial};  // solved against one vector at a time
  bool factorized_ = false;
  double shift_ = 0;
  mutable Eigen::MatrixXd rhs_;
};

/// One part of the spectrum: the `count` eigenpairs nearest `shift`, with the shift-invert
/// operator about it.
struct SpectrumSlice {
  std::unique_ptr<ShiftInvertOperator> op;
  double shift = 0;
  int count = 0;
};

std::optional<Eigenpairs> solve_slice(SpectrumSlice& slice, const Eigen::SparseMatrix<double>& mass_matrix) {
  const int n = static_cast<int>(mass_matrix.rows());
  // A Krylov space 2.5 times the pairs wanted: fewer restarts than twice (2 for 144 pairs of a
  // 4,200-vertex mesh), each costlier, about 10% less in all.
  const int ncv = std::min(n, slice.count * 5 / 2 + 1);
  Spectra::SparseSymMatProd<double> bop(mass_matrix);
  Spectra::SymGEigsShiftSolver<ShiftInvertOperator, Spectra::SparseSymMatProd<double>, Spectra::GEigsMode::ShiftInvert>
      solver(*slice.op, bop, slice.count, ncv, slice.shift);
  solver.init();
  solver.compute(Spectra::SortRule::LargestMagn, 1000, 1e-8, Spectra::SortRule::SmallestAlge);
  if (solver.info() != Spectra::CompInfo::Successful) return std::nullopt;
  return Eigenpairs{solver.eigenvalues(), solver.eigenvectors()};
}

/// A cut c with about `target` eigenvalues below it: placed by counting them (Sylvester's inertia,
/// one factorization of L − cM a count), from `guess` and then by Weyl's law, N(λ) ∝ λ, scaled
/// by each count. The cut and its count, within `close_enough` of the target; nullopt after a few
/// counts that do not get there.
std::optional<std::pair<double, int>> place_cut(const Eigen::SparseMatrix<double>& laplacian, const Eigen::VectorXd& mass,
                                                double guess, int target, int close_enough) {
  ShiftInvertOperator op(laplacian, mass);
  double cut = guess;
  for (int attempt = 0; attempt < 6; ++attempt) {
    if (!op.factorize(cut)) {
      cut *= 1 + 1e-6;  // on an eigenvalue: step off it
      continue;
    }
    const int count = op.eigenvalues_below();
    if (std::abs(count - target) <= close_enough) return std::pair{cut, count};
    cut *= static_cast<double>(target) / std::max(count, 1);
  }
  return std::nullopt;
}

/// At least the first `k` eigenpairs (up to `wanted`) in `slices` parts found at once, each on its
/// own core, the parts' bounds placed by place_cut. The first part holds the pairs nearest a shift
/// below λ₀; each other the pairs nearest the middle of its bounds, which are exactly those within
/// them. nullopt where the bounds cannot be placed or a part's answer does not lie within its
/// bounds (a pair missed): the caller solves it whole.
std::optional<Eigenpairs> sliced_eigenpairs(const Eigen::SparseMatrix<double>& laplacian, const Eigen::VectorXd& mass,
                                            const Eigen::SparseMatrix<double>& mass_matrix, double bottom_shift, int k,
                                            int wanted, int slices) {
  const double weyl = 4 * std::acos(-1.0) / mass.sum();  // λ per eigenvalue below it
  // Each part's upper bound: the first `share` pairs, the next, …, and the last at least k in all.
  const double share = static_cast<double>(wanted) / slices;
  const int close_enough = std::max(2, static_cast<int>(share / 4));
  std::vector<double> bound{bottom_shift};
  std::vector<int> below{0};
  for (int s = 1; s <= slices; ++s) {
    // The last bound: k and a few (no pair can be missed at the end of a part, as it can at the
    // end of a whole solve, whence its `wanted`), within half of wanted's margin.
    const int last = (k + wanted) / 2;
    const int target = s < slices ? static_cast<int>(std::lround(s * share)) : last;
    const double guess = s == 1 ? weyl * target : bound.back() * target / below.back();
    const auto cut = place_cut(laplacian, mass, guess, target, s < slices ? close_enough : last - k);
    if (!cut || cut->second - below.back() < close_enough) return std::nullopt;
    bound.push_back(cut->first);
    below.push_back(cut->second);
  }
  std::vector<std::optional<Eigenpairs>> found(static_cast<size_t>(slices));
  tbb::parallel_for(0, slices, [&](int s) {
    SpectrumSlice part{std::make_unique<ShiftInvertOperator>(laplacian, mass),
                       s == 0 ? bottom_shift : 0.5 * (bound[s] + bound[s + 1]), below[s + 1] - below[s]};
    if (part.op->factorize(part.shift)) found[s] = solve_slice(part, mass_matrix);
  });
  const int n = static_cast<int>(laplacian.rows());
  Eigenpairs pairs;
  pairs.values.resize(below.back());
  pairs.vectors.resize(n, below.back());
  for (int s = 0; s < slices; ++s) {
    if (!found[s]) return std::nullopt;
    const Eigen::VectorXd& values = found[s]->values;
    const int count = below[s + 1] - below[s];
    if (values.size() != count || (s > 0 && values.minCoeff() <= bound[s]) || values.maxCoeff() >= bound[s + 1])
      return std::nullopt;
    pairs.values.segment(below[s], count) = values;
    pairs.vectors.middleCols(below[s], count) = found[s]->vectors;
  }
  return pairs;
}

}  // namespace

Mesh resample_for_network(const Mesh& scan, const ResampleOptions& options) {
  if (scan.num_triangles() == 0) throw InputError("the scan has no triangles");
  const Eigen::VectorXd vertex_area = lumped_mass(scan);
  const double area = vertex_area.sum();
  if (!(area > 0)) throw InputError("the scan has no surface area");
  // A grid cell of size h holds about (h/spacing)² vertices of a surface crossing it; start from the
  // spacing that would give the target on a flat surface, then correct once by the count reached.
  double cell = std::sqrt(area / options.target_vertices);
  Mesh coarse = cluster_vertices(scan, vertex_area, cell);
  if (coarse.num_vertices() > 0) {
    cell *= std::sqrt(static_cast<double>(coarse.num_vertices()) / options.target_vertices);
    coarse = cluster_vertices(scan, vertex_area, cell);
  }
  tidy(coarse, options.min_component_vertices);
  if (coarse.num_vertices() < 100)
    throw InputError("the scan is too small or too fragmented to find landmarks on (fewer than 100 vertices remain)");
  if (options.delaunay_flips) {
    FlipOptions flips;
    flips.max_normal_change_degrees = 30;
    delaunay_flips(coarse, flips);
  }
  return coarse;
}

Eigenpairs laplacian_eigenpairs(const Eigen::SparseMatrix<double>& laplacian, const Eigen::VectorXd& mass, int k,
                               int slices) {
  const int n = static_cast<int>(laplacian.rows());
  k = std::min(k, n - 2);
  if (k < 1) throw InputError("too few vertices for a spectral basis");
  // A small relative regularisation, as in the reference DiffusionNet (L + εI), keeps the
  // factorization definite on meshes with several components.
  Eigen::SparseMatrix<double> regularised = laplacian;
  const double epsilon = 1e-8 * mass.mean();
  for (int i = 0; i < n; ++i) regularised.coeffRef(i, i) += epsilon;
  Eigen::SparseMatrix<double> mass_matrix(n, n);
  std::vector<Eigen::Triplet<double>> diagonal;
  for (int i = 0; i < n; ++i) diagonal.emplace_back(i, i, mass[i]);
  mass_matrix.setFromTriplets(diagonal.begin(), diagonal.end());

  const double sigma = -0.01 / mass.mean();  // below 0 = λ₀: L − σM is positive definite
  // Lanczos can miss one member of a (nearly) repeated eigenvalue at the end of the wanted range;
  // a few pairs more than asked, then the first k, keeps the basis complete.
  const int wanted = std::min(n - 2, k + std::max(8, k / 8));
  // Parts of under 32 pairs gain less than their counts and factorizations cost.
  slices = std::clamp(slices, 1, std::max(1, wanted / 32));
  std::optional<Eigenpairs> found;
  if (slices > 1) found = sliced_eigenpairs(regularised, mass, mass_matrix, sigma, k, wanted, slices);
  if (!found) {
    SpectrumSlice whole{std::make_unique<ShiftInvertOperator>(regularised, mass), sigma, wanted};
    found = solve_slice(whole, mass_matrix);
  }
  if (!found) throw InputError("the eigen-decomposition of the scan's Laplacian did not converge");
  Eigenpairs pairs;
  pairs.values = found->values.head(k);
  pairs.vectors = found->vectors.leftCols(k);
  // Spectra returns them sorted as asked (smallest first); clamp the tiny negatives of λ₀.
  pairs.values = pairs.values.cwiseMax(0.0);
  // Fix each eigenvector's sign (the largest-magnitude entry positive) so results are reproducible.
  for (int j = 0; j < pairs.vectors.cols(); ++j) {
    Eigen::Index at = 0;
    pairs.vectors.col(j).cwiseAbs().maxCoeff(&at);
    if (pairs.vectors(at, j) < 0) pairs.vectors.col(j) *= -1;
  }
  return pairs;
}

TangentGradient tangent_gradient(const Mesh& mesh) {
  const int n = mesh.num_vertices();
  TangentGradient g;
  g.normals = vertex_normals(mesh, NormalWeighting::Area);
  g.basis_x.resize(n, 3);
  g.basis_y.resize(n, 3);
  const auto neighbours = vertex_neighbours(mesh);
  std::vector<Eigen::Triplet<double>> gx, gy;
  for (int i = 0; i < n; ++i) {
    Eigen::Vector3d normal = g.normals.row(i).transpose();
    if (!(normal.norm() > 0.5)) normal = Eigen::Vector3d::UnitZ();
    // The frame's x axis: the first neighbour's edge projected on the tangent plane (any choice
    // works: the network is invariant to the frame's rotation).
    Eigen::Vector3d x = Eigen::Vector3d::UnitX();
    if (!neighbours[i].empty()) x = mesh.vertex(neighbours[i].front()) - mesh.vertex(i);
    x -= x.dot(normal) * normal;
    if (x.norm() < 1e-12) x = normal.unitOrthogonal();
    x.normalize();
    const Eigen::Vector3d y = normal.cross(x);
    g.basis_x.row(i) = x.transpose();
    g.basis_y.row(i) = y.transpose();
    const auto& ring = neighbours[i];
    if (ring.empty()) continue;
    // Least squares: min Σ_j (e_ijᵀ g − (f_j − f_i))², edges in the tangent plane's coordinates;
    // g = (EᵀE + εI)⁻¹ Eᵀ (f_ring − f_i).
    Eigen::MatrixXd edges(static_cast<int>(ring.size()), 2);
    for (size_t j = 0; j < ring.size(); ++j) {
      const Eigen::Vector3d e = mesh.vertex(ring[j]) - mesh.vertex(i);
      edges(static_cast<int>(j), 0) = e.dot(x);
      edges(static_cast<int>(j), 1) = e.dot(y);
    }
    Eigen::Matrix2d normal_matrix = edges.transpose() * edges;
    normal_matrix += 1e-8 * normal_matrix.trace() * Eigen::Matrix2d::Identity();
    const Eigen::MatrixXd solve = normal_matrix.inverse() * edges.transpose();  // 2 × ring
    double row_sum_x = 0, row_sum_y = 0;
    for (size_t j = 0; j < ring.size(); ++j) {
      gx.emplace_back(i, ring[j], solve(0, static_cast<int>(j)));
      gy.emplace_back(i, ring[j], solve(1, static_cast<int>(j)));
      row_sum_x += solve(0, static_cast<int>(j));
      row_sum_y += solve(1, static_cast<int>(j));
    }
    gx.emplace_back(i, i, -row_sum_x);
    gy.emplace_back(i, i, -row_sum_y);
  }
  g.grad_x.resize(n, n);
  g.grad_y.resize(n, n);
  g.grad_x.setFromTriplets(gx.begin(), gx.end());
  g.grad_y.setFromTriplets(gy.begin(), gy.end());
  return g;
}

std::vector<double> default_hks_times() {
  std::vector<double> times(16);
  const double first = std::log(0.5), last = std::log(400.0);
  for (int i = 0; i < 16; ++i) times[i] = std::exp(first + (last - first) * i / 15.0);
  return times;
}

Eigen::MatrixXd heat_kernel_signature(const Eigenpairs& eigenpairs, const Eigen::VectorXd& mass,
                                      const std::vector<double>& times) {
  const Eigen::MatrixXd squared = eigenpairs.vectors.array().square();
  Eigen::MatrixXd decay(eigenpairs.values.size(), static_cast<int>(times.size()));
  for (size_t c = 0; c < times.size(); ++c)
    decay.col(static_cast<int>(c)) = (-eigenpairs.values.array() * times[c]).exp();
  Eigen::MatrixXd hks = squared * decay;
  const double total_mass = mass.sum();
  for (int c = 0; c < hks.cols(); ++c) {
    const double mean = mass.dot(hks.col(c)) / total_mass;
    if (mean > 0) hks.col(c) /= mean;
  }
  return hks;
}

namespace {

/// The distance at c through the triangle (a, b, c) from a planar wavefront that reaches a at
/// d_a and b at d_b (Kimmel & Sethian 1998, the unfolded-source update); +∞ when the front's
/// ray to c does not pass through the edge ab.
double triangle_update(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& c, double da, double db) {
  const Eigen::Vector3d ab = b - a;
  const double l = ab.norm();
  if (!(l > 0) || std::abs(da - db) >= l) return std::numeric_limits<double>::infinity();
  const Eigen::Vector3d ex = ab / l;
  const Eigen::Vector3d ac = c - a;
  const double cx = ac.dot(ex), cy = (ac - cx * ex).norm();
  // The virtual source s = (sx, −sy) on the far side of ab: |s − a| = da, |s − b| = db.
  const double sx = (da * da - db * db + l * l) / (2 * l);
  const double sy2 = da * da - sx * sx;
  if (sy2 < 0) return std::numeric_limits<double>::infinity();
  const double sy = std::sqrt(sy2);
  // Where the segment s → c crosses the line of ab.
  const double t = sy / (sy + cy);
  const double cross = sx + t * (cx - sx);
  if (cross < 0 || cross > l) return std::numeric_limits<double>::infinity();
  return std::hypot(cx - sx, cy + sy);
}

}  // namespace

Eigen::VectorXd geodesic_distances(const Mesh& mesh, const SurfacePoint& source, double max_distance) {
  return geodesic_distances(mesh, vertex_triangles(mesh), source, max_distance);
}

Eigen::VectorXd geodesic_distances(const Mesh& mesh, const std::vector<std::vector<int>>& incident,
                                   const SurfacePoint& source, double max_distance) {
  const int n = mesh.num_vertices();
  const double infinity = std::numeric_limits<double>::infinity();
  Eigen::VectorXd distance = Eigen::VectorXd::Constant(n, infinity);
  std::vector<char> done(n, 0);
  using Entry = std::pair<double, int>;
  std::priority_queue<Entry, std::vector<Entry>, std::greater<>> queue;
  const auto offer = [&](int v, double d) {
    if (d < distance[v]) {
      distance[v] = d;
      queue.emplace(d, v);
    }
  };
  for (int k = 0; k < 3; ++k) {
    const int v = mesh.triangles(source.triangle, k);
    offer(v, (mesh.vertex(v) - source.point).norm());
  }
  while (!queue.empty()) {
    const auto [d, v] = queue.top();
    queue.pop();
    if (done[v] || d > distance[v]) continue;
    done[v] = 1;
    if (d > max_distance) break;
    // Edge (Dijkstra) updates, and across each triangle whose second corner is already final:
    // the latter makes the distances exact on a plane instead of edge-path lengths.
    for (int t : incident[v]) {
      for (int k = 0; k < 3; ++k) {
        const int w = mesh.triangles(t, k);
        if (w == v || done[w]) continue;
        offer(w, d + (mesh.vertex(w) - mesh.vertex(v)).norm());
        const int other = mesh.triangles(t, 0) + mesh.triangles(t, 1) + mesh.triangles(t, 2) - v - w;
        if (done[other])
          offer(w, triangle_update(mesh.vertex(v), mesh.vertex(other), mesh.vertex(w), d, distance[other]));
      }
    }
  }
  for (int v = 0; v < n; ++v)
    if (distance[v] > max_distance) distance[v] = infinity;
  return distance;
}

namespace {

/// The mass, eigenpairs and gradient of the resampled copy in `ops.mesh`.
void add_operators(NetworkOperators& ops, int eigenpairs, int spectrum_slices) {
  ops.mass = lumped_mass(ops.mesh);
  ops.eigenpairs = laplacian_eigenpairs(cotangent_laplacian(ops.mesh), ops.mass, eigenpairs, spectrum_slices);
  ops.gradient = tangent_gradient(ops.mesh);
}

}  // namespace

NetworkOperators compute_network_operators(const Mesh& scan, const OperatorOptions& options) {
  NetworkOperators ops;
  ops.mesh = resample_for_network(scan, options.resample);
  add_operators(ops, options.eigenpairs, options.spectrum_slices);
  ops.hks = heat_kernel_signature(ops.eigenpairs, ops.mass, default_hks_times());
  return ops;
}

NetworkOperators compute_patch_operators(const Mesh& scan, const Eigen::Vector3d& centre, const PatchOptions& options) {
  const double r2 = options.radius * options.radius;
  std::vector<int> inside;
  int nearest = -1;
  double nearest_distance = std::numeric_limits<double>::infinity();
  for (int t = 0; t < scan.num_triangles(); ++t) {
    bool in = true;
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    for (int k = 0; k < 3; ++k) {
      const Eigen::Vector3d p = scan.vertex(scan.triangles(t, k));
      in = in && (p - centre).squaredNorm() <= r2;
      sum += p;
    }
    if (!in) continue;
    const double d = (sum / 3 - centre).squaredNorm();
    if (d < nearest_distance) nearest_distance = d, nearest = static_cast<int>(inside.size());
    inside.push_back(t);
  }
  if (nearest < 0) throw InputError("the scan has no surface around a landmark");
  Mesh patch = submesh_by_triangles(scan, inside);
  patch.properties.clear();
  const std::vector<int> labels = connected_components(patch);
  std::vector<int> kept;
  for (int t = 0; t < patch.num_triangles(); ++t)
    if (labels[t] == labels[nearest]) kept.push_back(t);
  patch = submesh_by_triangles(patch, kept);

  NetworkOperators ops;
  ResampleOptions resample;
  resample.target_vertices = std::max(100, static_cast<int>(lumped_mass(patch).sum() / (options.cell * options.cell)));
  resample.min_component_vertices = 30;
  ops.mesh = resample_for_network(patch, resample);
  add_operators(ops, options.eigenpairs, 1);  // the patches themselves run side by side
  return ops;
}

}  // namespace cleftplate
