#include "registration/nicp.h"

#include "mesh/error.h"
#include "mesh/geometry.h"
#include "mesh/sparse_cholesky.h"
#include "mesh/spatial.h"
#include "mesh/topology.h"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <optional>

namespace cleftplate {

namespace {

using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

/// Which parts of the target lie on its boundary: per triangle edge (opposite corner k) and per vertex.
struct TargetBoundary {
  std::vector<std::array<char, 3>> edge;
  std::vector<char> vertex;
};

TargetBoundary target_boundary(const Mesh& target) {
  const EdgeTopology topology = edge_topology(target);
  TargetBoundary b;
  b.edge.assign(target.num_triangles(), {0, 0, 0});
  b.vertex.assign(target.num_vertices(), 0);
  for (int t = 0; t < target.num_triangles(); ++t)
    for (int k = 0; k < 3; ++k)
      if (topology.is_boundary(topology.triangle_edges[t][k])) {
        b.edge[t][k] = 1;
        b.vertex[target.triangles(t, (k + 1) % 3)] = b.vertex[target.triangles(t, (k + 2) % 3)] = 1;
      }
  return b;
}

bool on_target_boundary(const TargetBoundary& b, const Mesh& target, const SurfacePoint& hit) {
  constexpr double kOnEdge = 1e-6;
  int zeros = 0, corner = -1;
  for (int k = 0; k < 3; ++k)
    if (hit.barycentric[k] < kOnEdge) {
      ++zeros;
      if (b.edge[hit.triangle][k]) return true;
    } else {
      corner = k;
    }
  return zeros == 2 && b.vertex[target.triangles(hit.triangle, corner)];
}

struct Match {
  Eigen::Vector3d point = Eigen::Vector3d::Zero();
  double weight = 0;
  bool angle_rejected = false;
  double agreement = 0;  // source normal · target normal at the match
};

}  // namespace

DeformationQuality deformation_quality(const Mesh& start, const Vertices& deformed, double max_stretch,
                                       std::vector<char>* folded_vertices, const std::vector<char>* faces) {
  auto counts = [&](int f) { return !faces || (*faces)[f]; };
  DeformationQuality q;
  Mesh now = start;
  now.vertices = deformed;
  const Vertices before = triangle_normals(start), after = triangle_normals(now);
  const EdgeTopology topology = edge_topology(start);
  std::vector<char> folded(start.num_triangles(), 0);
  if (folded_vertices) folded_vertices->assign(start.num_vertices(), 0);
  // Neighbours that met at under 60° and now meet at over 100°: the surface folded back there.
  constexpr double kWasSmooth = 0.5, kFolded = -0.17;
  for (int e = 0; e < topology.num_edges(); ++e) {
    const auto& beside = topology.edge_triangles[e];
    bool counted = false;
    for (int f : beside) counted |= counts(f);
    if (!counted) continue;
    if (beside.size() == 2 && before.row(beside[0]).dot(before.row(beside[1])) > kWasSmooth &&
        after.row(beside[0]).dot(after.row(beside[1])) < kFolded)
      folded[beside[0]] = folded[beside[1]] = 1;
    const auto [a, b] = topology.edges[e];
    const double length = (deformed.row(a) - deformed.row(b)).norm(), original = (start.vertex(a) - start.vertex(b)).norm();
    const double ratio = std::max(length, 1e-12) / std::max(original, 1e-12);
    const double stretch = std::max(ratio, 1 / ratio);
    q.max_stretch = std::max(q.max_stretch, stretch);
    if (stretch > max_stretch) {
      ++q.overstretched;
      if (folded_vertices) (*folded_vertices)[a] = (*folded_vertices)[b] = 1;
    }
  }
  for (int f = 0; f < start.num_triangles(); ++f) {
    if (!counts(f)) continue;
    q.flipped += before.row(f).dot(after.row(f)) < 0;
    if (!folded[f]) continue;
    ++q.folds;
    if (folded_vertices)
      for (int c = 0; c < 3; ++c) (*folded_vertices)[start.triangles(f, c)] = 1;
  }
  return q;
}

NicpResult nicp(const NicpProblem& problem, const NicpOptions& options) {
  const Mesh& source = *problem.source;
  const Mesh& target = *problem.target;
  const int n = source.num_vertices();
  if (options.stiffness.size() != options.landmark_weight.size() || options.stiffness.empty())
    throw InputError("NICP needs one landmark weight per stiffness step");
  // Raised where the guard stiffens the template.
  std::vector<double> multiplier = problem.stiffness.empty() ? std::vector<double>(n, 1.0) : problem.stiffness;
  const std::vector<char> no_data = problem.no_data.empty() ? std::vector<char>(n, 0) : problem.no_data;
  std::vector<char> guarded(n, 0);
  const std::vector<char>* watched = problem.guarded_faces.empty() ? nullptr : &problem.guarded_faces;
  const auto source_neighbours = options.guard ? vertex_neighbours(source) : std::vector<std::vector<int>>{};

  const auto setup_start = Clock::now();
  std::optional<SurfaceLocator> own_locator;
  const SurfaceLocator& locator = problem.target_locator ? *problem.target_locator : own_locator.emplace(target);
  Vertices target_normals = vertex_normals(target, NormalWeighting::Area);
  const TargetBoundary boundary = target_boundary(target);
  const EdgeTopology source_edges = edge_topology(source);

  // Unknowns: a 4×3 affine block X_i per vertex (Amberg eq. 8), row index 4i + r.
  const int size = 4 * n;
  const Eigen::Vector4d g(1, 1, 1, options.gamma);
  auto homogeneous = [&](int i) { return Eigen::Vector4d(source.vertices(i, 0), source.vertices(i, 1), source.vertices(i, 2), 1); };
  Eigen::MatrixXd x = Eigen::MatrixXd::Zero(size, 3);  // identity transforms
  for (int i = 0; i < n; ++i) x.block<3, 3>(4 * i, 0).setIdentity();
  Vertices current = source.vertices;
  auto landmark_weight = [&](size_t k) { return problem.landmark_weights.empty() ? 1.0 : problem.landmark_weights[k]; };

  NicpResult result;
  result.timings.setup = seconds_since(setup_start);
  SplitCholesky cholesky;
  std::vector<Match> matches(n);
  std::vector<SurfacePoint> hits(n);
  bool orientation_decided = false;
  int factored_step = -1;                       // the step whose α the factorization holds
  std::vector<double> factored_weight(n, 0.0);  // the match weights it holds
  // A small pull towards the identity keeps the system definite where nothing constrains it.
  constexpr double kTikhonov = 1e-6;

  // Each template vertex's match on the scan, where it is now.
  auto find_matches = [&] {
    Mesh deformed = source;
    deformed.vertices = current;
    const Vertices source_normals = vertex_normals(deformed, NormalWeighting::Area);
    tbb::parallel_for(0, n, [&](int i) {
      Match m;
      // Without a data term, or beyond max_distance, a match would get weight 0: what it
      // is does not matter, and the search for it stops at max_distance.
      if (no_data[i]) {
        matches[i] = m;
        return;
      }
      const Eigen::Vector3d v = current.row(i).transpose();
      // The last iteration's match is near: the search starts from it.
      const std::optional<SurfacePoint> found =
          locator.closest_within(v, options.max_distance, hits[i].triangle < 0 ? nullptr : &hits[i]);
      hits[i] = found.value_or(SurfacePoint{});
      if (!found) {
        matches[i] = m;
        return;
      }
      const SurfacePoint& hit = *found;
      m.point = hit.point;
      if (options.exclude_boundary && on_target_boundary(boundary, target, hit)) {
        matches[i] = m;
        return;
      }
      const Eigen::Vector3d normal = interpolated_normal(target, target_normals, hit);
      const double agreement = normal.dot(source_normals.row(i).transpose());
      m.agreement = agreement;
      // Until the scan's facing is known, both facings count.
      if ((orientation_decided ? agreement : std::abs(agreement)) < options.normal_threshold) {
        matches[i] = m;
        return;
      }
      const Eigen::Vector3d c = hit.point - v;
      if (options.angle_filter && c.norm() >= options.on_surface &&
          std::abs(c.normalized().dot(normal)) < options.angle_threshold) {
        m.angle_rejected = true;
        matches[i] = m;
        return;
      }
      m.weight = 1;
      matches[i] = m;
    });
  };

  for (size_t step = 0; step < options.stiffness.size(); ++step) {
    const double alpha = options.stiffness[step], beta = options.landmark_weight[step];
    const Vertices step_start = current;
    // The matches at the step's start: a step taken again starts from the same template.
    std::vector<Match> start_matches;
    std::vector<SurfacePoint> start_hits;
    for (int attempt = 0;; ++attempt) {
      bool first_pass = true;
      for (int iteration = 0; iteration < options.max_iterations_per_step; ++iteration) {
        auto start = Clock::now();
        if (first_pass && attempt > 0) {
          matches = start_matches;
          hits = start_hits;
        } else {
          find_matches();
          if (!orientation_decided) {
            // The scan's triangles may face the other way round: decide by the majority.
            int agree = 0, disagree = 0;
            for (const Match& m : matches)
              if (m.weight > 0) (m.agreement >= 0 ? agree : disagree)++;
            if (disagree > agree) {
              target_normals = -target_normals;
              result.target_flipped = true;
            }
            orientation_decided = true;
            continue;  // redo the matches with the facing known
          }
          if (first_pass) {
            start_matches = matches;
            start_hits = hits;
          }
        }
        first_pass = false;
        result.timings.correspondences += seconds_since(start);

        // Normal equations AᵀA X = AᵀB of E = E_d + α² E_s + β² E_l, assembled directly. The matrix
        // depends on the matches only through their weights (E_d's rows hold the template's own
        // vertices): within a stiffness step it changes only where a weight changed.
        start = Clock::now();
        Eigen::MatrixXd rhs = Eigen::MatrixXd::Zero(size, 3);
        for (int i = 0; i < n; ++i) {
          const Eigen::Vector4d v = homogeneous(i);
          rhs.block<4, 3>(4 * i, 0) += kTikhonov * Eigen::Matrix<double, 4, 3>::Identity() +
                                       matches[i].weight * matches[i].weight * v * matches[i].point.transpose();
        }
        for (size_t k = 0; k < problem.landmarks.size(); ++k) {
          const auto& [vertex, point] = problem.landmarks[k];
          rhs.block<4, 3>(4 * vertex, 0) += landmark_weight(k) * beta * beta * homogeneous(vertex) * point.transpose();
        }
        std::vector<int> changed;
        if (factored_step == static_cast<int>(step))
          for (int i = 0; i < n; ++i)
            if (matches[i].weight != factored_weight[i]) changed.push_back(i);
        const bool refactor = factored_step != static_cast<int>(step) || static_cast<int>(changed.size()) > options.max_rank_update;
        if (refactor) {
          std::vector<Eigen::Triplet<double>> entries;
          entries.reserve(10 * static_cast<size_t>(n) + 4 * static_cast<size_t>(source_edges.num_edges()));
          std::vector<Eigen::Matrix4d> diagonal(n, kTikhonov * Eigen::Matrix4d::Identity());
          for (int i = 0; i < n; ++i) {
            const Eigen::Vector4d v = homogeneous(i);
            diagonal[i] += matches[i].weight * matches[i].weight * v * v.transpose();
          }
          for (size_t k = 0; k < problem.landmarks.size(); ++k) {
            const int vertex = problem.landmarks[k].first;
            const Eigen::Vector4d v = homogeneous(vertex);
            diagonal[vertex] += landmark_weight(k) * beta * beta * v * v.transpose();
          }
          for (int e = 0; e < source_edges.num_edges(); ++e) {
            const auto [i, j] = source_edges.edges[e];
            const double k = alpha * 0.5 * (multiplier[i] + multiplier[j]);
            for (int r = 0; r < 4; ++r) {
              const double value = k * k * g[r] * g[r];
              diagonal[i](r, r) += value;
              diagonal[j](r, r) += value;
              entries.emplace_back(4 * std::max(i, j) + r, 4 * std::min(i, j) + r, -value);
            }
          }
          for (int i = 0; i < n; ++i)
            for (int r = 0; r < 4; ++r)
              for (int c = 0; c <= r; ++c) entries.emplace_back(4 * i + r, 4 * i + c, diagonal[i](r, c));
          Eigen::SparseMatrix<double> lower(size, size);
          lower.setFromTriplets(entries.begin(), entries.end());
          result.timings.assembly += seconds_since(start);

          // The pattern never changes: CHOLMOD keeps its ordering and symbolic analysis; only the
          // numeric factorization is redone.
          start = Clock::now();
          if (!cholesky.factorize(lower, 4)) throw std::runtime_error("NICP system is not positive definite");
          ++result.factorizations;
          result.timings.factorization += seconds_since(start);
        } else if (!changed.empty()) {
          // w_i² v_i v_iᵀ gained or lost at vertex i: one rank-one term each.
          std::vector<Eigen::Triplet<double>> gained, lost;
          for (int i : changed) {
            const double delta = matches[i].weight * matches[i].weight - factored_weight[i] * factored_weight[i];
            auto& terms = delta > 0 ? gained : lost;
            const Eigen::Vector4d v = std::sqrt(std::abs(delta)) * homogeneous(i);
            const int column = static_cast<int>(terms.size() / 4);
            for (int r = 0; r < 4; ++r) terms.emplace_back(4 * i + r, column, v[r]);
          }
          result.timings.assembly += seconds_since(start);
          start = Clock::now();
          for (const bool add : {true, false}) {
            const auto& terms = add ? gained : lost;
            if (terms.empty()) continue;
            Eigen::SparseMatrix<double> c(size, static_cast<Eigen::Index>(terms.size() / 4));
            c.setFromTriplets(terms.begin(), terms.end());
            if (!cholesky.modify(c, add)) throw std::runtime_error("NICP system is not positive definite");
          }
          ++result.rank_updates;
          result.timings.factorization += seconds_since(start);
        } else {
          result.timings.assembly += seconds_since(start);
        }
        if (refactor) factored_step = static_cast<int>(step);
        for (int i = 0; i < n; ++i) factored_weight[i] = matches[i].weight;
        start = Clock::now();
        x = cholesky.solve(rhs);
        Vertices next(n, 3);
        for (int i = 0; i < n; ++i) next.row(i) = homogeneous(i).transpose() * x.block<4, 3>(4 * i, 0);
        const double moved = (next - current).rowwise().norm().maxCoeff();
        current = std::move(next);
        result.timings.solve += seconds_since(start);
        ++result.iterations;
        if (moved < options.convergence) break;
      }
      if (!options.guard) break;
      const auto guard_start = Clock::now();
      std::vector<char> bad;
      const DeformationQuality quality = deformation_quality(source, current, options.max_stretch, &bad, watched);
      result.timings.guard += seconds_since(guard_start);
      if (quality.folds == 0) break;
      if (attempt >= options.max_backoffs) break;
      // Again from the step's start, stiffer around what folded and the edges then overstretched.
      for (int ring = 0; ring < 2; ++ring) {
        std::vector<char> next = bad;
        for (int v = 0; v < n; ++v)
          if (bad[v])
            for (int w : source_neighbours[v]) next[w] = 1;
        bad.swap(next);
      }
      for (int v = 0; v < n; ++v) {
        if (!bad[v]) continue;
        multiplier[v] *= options.backoff_stiffening;
        guarded[v] = 1;
      }
      current = step_start;
      factored_step = -1;
      ++result.backoffs;
    }
  }
  result.vertices = current;
  result.guarded_vertices = static_cast<int>(std::count(guarded.begin(), guarded.end(), 1));
  result.quality = deformation_quality(source, current, options.max_stretch, nullptr, watched);
  result.matched.resize(n);
  for (int i = 0; i < n; ++i) result.matched[i] = matches[i].weight > 0;
  result.symbolic_analyses = cholesky.analyses();
  for (const Match& m : matches) {
    result.valid_matches += m.weight > 0;
    result.angle_rejected += m.angle_rejected;
  }
  return result;
}

}  // namespace cleftplate
