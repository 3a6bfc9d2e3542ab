#include "registration/arap.h"

#include "mesh/error.h"

#include <Eigen/SVD>

#include <cmath>
#include <map>

namespace cleftplate {

ArapData arap_precompute(const Mesh& rest, const std::vector<int>& constrained) {
  if (constrained.empty()) throw InputError("ARAP needs at least one constrained vertex");
  ArapData d;
  d.rest = rest;
  d.constrained = constrained;
  const int n = rest.num_vertices();
  // Cotangent weights per edge, summed over its (one or two) triangles.
  std::vector<std::map<int, double>> weight(n);
  double total = 0;
  int count = 0;
  for (int t = 0; t < rest.num_triangles(); ++t)
    for (int k = 0; k < 3; ++k) {
      const int i = rest.triangles(t, (k + 1) % 3), j = rest.triangles(t, (k + 2) % 3);
      const Eigen::Vector3d u = rest.vertex(i) - rest.vertex(rest.triangles(t, k));
      const Eigen::Vector3d v = rest.vertex(j) - rest.vertex(rest.triangles(t, k));
      const double s = u.cross(v).norm();
      const double half_cot = s > 0 ? 0.5 * u.dot(v) / s : 0;
      weight[i][j] += half_cot;
      weight[j][i] += half_cot;
      total += std::abs(half_cot);
      ++count;
    }
  const double floor = 1e-3 * total / std::max(count, 1);
  d.neighbours.resize(n);
  for (int i = 0; i < n; ++i)
    for (const auto& [j, w] : weight[i]) d.neighbours[i].push_back({j, std::max(w, floor)});

  std::vector<int> constrained_index(n, -1);
  for (size_t c = 0; c < constrained.size(); ++c) constrained_index[constrained[c]] = static_cast<int>(c);
  d.free_index.assign(n, -1);
  for (int i = 0; i < n; ++i)
    if (constrained_index[i] < 0) {
      d.free_index[i] = static_cast<int>(d.free_vertices.size());
      d.free_vertices.push_back(i);
    }
  std::vector<Eigen::Triplet<double>> ff, fc;
  for (int i : d.free_vertices) {
    const int row = d.free_index[i];
    double diagonal = 0;
    for (const auto& [j, w] : d.neighbours[i]) {
      diagonal += w;
      if (d.free_index[j] >= 0) ff.emplace_back(row, d.free_index[j], -w);
      else fc.emplace_back(row, constrained_index[j], -w);
    }
    ff.emplace_back(row, row, diagonal);
  }
  const auto free_count = static_cast<Eigen::Index>(d.free_vertices.size());
  d.free_free.resize(free_count, free_count);
  d.free_free.setFromTriplets(ff.begin(), ff.end());
  d.free_constrained.resize(free_count, static_cast<Eigen::Index>(constrained.size()));
  d.free_constrained.setFromTriplets(fc.begin(), fc.end());
  d.factor = std::make_shared<SparseCholesky>();
  if (free_count > 0) {
    const Eigen::SparseMatrix<double> lower = d.free_free.triangularView<Eigen::Lower>();
    if (!d.factor->factorize(lower))
      throw InputError("ARAP: a part of the mesh has no constrained vertex (the system is singular)");
  }
  return d;
}

ArapResult arap_solve(const ArapData& d, const Vertices& positions, const ArapOptions& options) {
  const Mesh& rest = d.rest;
  const int n = rest.num_vertices();
  ArapResult result;
  Vertices current = rest.vertices;
  for (size_t c = 0; c < d.constrained.size(); ++c) current.row(d.constrained[c]) = positions.row(c);
  std::vector<Eigen::Matrix3d> rotations(n, Eigen::Matrix3d::Identity());
  auto energy = [&](const Vertices& p) {
    double e = 0;
    for (int i = 0; i < n; ++i)
      for (const auto& [j, w] : d.neighbours[i])
        e += w * ((p.row(i) - p.row(j)).transpose() - rotations[i] * (rest.vertex(i) - rest.vertex(j))).squaredNorm();
    return e;
  };
  double previous = std::numeric_limits<double>::infinity();
  for (int iteration = 0; iteration < options.max_iterations; ++iteration) {
    // Local step: the best rotation per vertex (ARAP eq. 6), a proper one.
    for (int i = 0; i < n; ++i) {
      Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();
      for (const auto& [j, w] : d.neighbours[i])
        covariance += w * (rest.vertex(i) - rest.vertex(j)) * (current.row(i) - current.row(j));
      const Eigen::JacobiSVD<Eigen::Matrix3d> svd(covariance, Eigen::ComputeFullU | Eigen::ComputeFullV);
      Eigen::Matrix3d u = svd.matrixU();
      Eigen::Matrix3d r = svd.matrixV() * u.transpose();
      if (r.determinant() < 0) {
        u.col(2) *= -1;
        r = svd.matrixV() * u.transpose();
      }
      rotations[i] = r;
    }
    // Global step: L p' = b (ARAP eq. 9) over the free vertices.
    if (!d.free_vertices.empty()) {
      Eigen::MatrixXd b = Eigen::MatrixXd::Zero(static_cast<Eigen::Index>(d.free_vertices.size()), 3);
      for (int i : d.free_vertices)
        for (const auto& [j, w] : d.neighbours[i])
          b.row(d.free_index[i]) += (0.5 * w * (rotations[i] + rotations[j]) * (rest.vertex(i) - rest.vertex(j))).transpose();
      Eigen::MatrixXd constrained_positions(static_cast<Eigen::Index>(d.constrained.size()), 3);
      for (size_t c = 0; c < d.constrained.size(); ++c) constrained_positions.row(c) = positions.row(c);
      b -= d.free_constrained * constrained_positions;
      const Eigen::MatrixXd solved = d.factor->solve(b);
      for (int i : d.free_vertices) current.row(i) = solved.row(d.free_index[i]);
    }
    const double e = energy(current);
    result.energy.push_back(e);
    if (previous - e <= options.relative_tolerance * std::max(previous, 1e-30) && iteration > 0) break;
    previous = e;
  }
  result.vertices = current;
  return result;
}

}  // namespace cleftplate
