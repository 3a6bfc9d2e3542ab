#include "registration/buccal_extension.h"

#include "mesh/geometry.h"
#include "mesh/spatial.h"

#include <algorithm>
#include <cmath>
#include <set>

namespace cleftplate {

std::vector<Eigen::Vector3d> buccal_directions(const Template& t, int neighbourhood) {
  const auto& handles = t.buccal_handles;
  const int h = static_cast<int>(handles.size());
  const Vertices normals = vertex_normals(t.mesh, NormalWeighting::Angle);
  // Consecutive handles closer than this are neighbours along the border; farther ones lie
  // across a cleft or on the other side of the arch.
  std::vector<double> gaps;
  for (int k = 0; k + 1 < h; ++k) gaps.push_back((t.mesh.vertex(handles[k + 1]) - t.mesh.vertex(handles[k])).norm());
  std::vector<double> sorted = gaps;
  std::sort(sorted.begin(), sorted.end());
  const double limit = sorted.empty() ? 0 : 3.0 * sorted[sorted.size() / 2];
  std::vector<Eigen::Vector3d> directions(h);
  const int half = std::max(1, neighbourhood / 2);
  for (int k = 0; k < h; ++k) {
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    for (int a = std::max(0, k - half); a < std::min(h - 1, k + half); ++a) {
      if (gaps[a] > limit) continue;
      // Only edges connected to k without crossing a gap.
      bool connected = true;
      for (int b = std::min(a, k); b < std::max(a, k); ++b) connected &= gaps[b] <= limit;
      if (connected) sum += (t.mesh.vertex(handles[a + 1]) - t.mesh.vertex(handles[a])).normalized();
    }
    const Eigen::Vector3d v = t.mesh.vertex(handles[k]);
    Eigen::Vector3d outward = normals.row(handles[k]).transpose().cross(sum);
    // The extension axis: superior and away from the arch's middle.
    Eigen::Vector3d axis(v.x(), v.y() - 10.0, 0);
    axis = axis.normalized() + Eigen::Vector3d(0, 0, 1);
    if (outward.dot(axis) < 0) outward = -outward;
    directions[k] = outward.norm() > 0 ? Eigen::Vector3d(outward.normalized()) : axis.normalized();
  }
  return directions;
}

std::vector<int> buccal_fixed_vertices(const Template& t) {
  std::vector<int> fixed;
  const std::set<int> handles(t.buccal_handles.begin(), t.buccal_handles.end());
  for (int v = 0; v < t.mesh.num_vertices(); ++v) {
    const Region r = t.region(v);
    if (r != Region::Buccal && r != Region::Outside && !handles.count(v)) fixed.push_back(v);
  }
  return fixed;
}

Eigen::Vector3d walk_on_surface(const Vertices& normals, const SurfaceLocator& surface, const Eigen::Vector3d& start,
                                const Eigen::Vector3d& direction, double distance) {
  constexpr double kStep = 0.1;  // mm
  // A walk along a curved surface is longer than its chord: at most three times as long here.
  const int max_steps = static_cast<int>(std::ceil(3 * std::abs(distance) / kStep));
  SurfacePoint at = surface.closest(start);
  for (int i = 0; i < max_steps; ++i) {
    // Each step moves the end by at most its length, so the chord never overshoots.
    const double left = std::abs(distance) - (at.point - start).norm();
    if (left < 1e-3) break;
    const Eigen::Vector3d n = normals.row(at.triangle).transpose();
    const Eigen::Vector3d tangent = direction - direction.dot(n) * n;
    if (tangent.norm() < 1e-9) break;
    const double step = std::min(kStep, left);
    const SurfacePoint next = surface.closest(at.point + step * tangent.normalized());
    if ((next.point - at.point).norm() < 1e-3 * step) break;  // the surface ends here
    at = next;
  }
  return at.point;
}

BuccalExtension extend_buccal(const Template& t, const BuccalExtensionOptions& options) {
  BuccalExtension result;
  result.mesh = t.mesh;
  result.directions = buccal_directions(t, options.neighbourhood);
  if (options.displacement == 0) return result;
  std::vector<int> constrained = t.buccal_handles;
  const std::vector<int> fixed = buccal_fixed_vertices(t);
  constrained.insert(constrained.end(), fixed.begin(), fixed.end());
  const ArapData data = arap_precompute(t.mesh, constrained);
  const SurfaceLocator surface(t.mesh);
  const Vertices normals = triangle_normals(t.mesh);
  Vertices positions(static_cast<Eigen::Index>(constrained.size()), 3);
  for (size_t k = 0; k < constrained.size(); ++k) {
    Eigen::Vector3d p = t.mesh.vertex(constrained[k]);
    if (k < t.buccal_handles.size()) p = walk_on_surface(normals, surface, p, result.directions[k], options.displacement);
    positions.row(static_cast<Eigen::Index>(k)) = p.transpose();
  }
  result.arap = arap_solve(data, positions);
  result.mesh.vertices = result.arap.vertices;
  return result;
}

}  // namespace cleftplate
