#include "mesh/geometry.h"

#include <Eigen/Geometry>

#include <cmath>

namespace cleftplate {

namespace {
struct Corners {
  Eigen::Vector3d a, b, c;
};
Corners corners(const Mesh& mesh, int t) {
  return {mesh.vertex(mesh.triangles(t, 0)), mesh.vertex(mesh.triangles(t, 1)), mesh.vertex(mesh.triangles(t, 2))};
}
}  // namespace

Vertices triangle_normals(const Mesh& mesh) {
  Vertices normals(mesh.num_triangles(), 3);
  for (int t = 0; t < mesh.num_triangles(); ++t) {
    const auto [a, b, c] = corners(mesh, t);
    const Eigen::Vector3d n = (b - a).cross(c - a);
    const double length = n.norm();
    normals.row(t) = length > 0 ? Eigen::RowVector3d(n.transpose() / length) : Eigen::RowVector3d::Zero();
  }
  return normals;
}

Eigen::VectorXd triangle_areas(const Mesh& mesh) {
  Eigen::VectorXd areas(mesh.num_triangles());
  for (int t = 0; t < mesh.num_triangles(); ++t) {
    const auto [a, b, c] = corners(mesh, t);
    areas[t] = 0.5 * (b - a).cross(c - a).norm();
  }
  return areas;
}

Vertices vertex_normals(const Mesh& mesh, NormalWeighting weighting) {
  Vertices sum = Vertices::Zero(mesh.num_vertices(), 3);
  for (int t = 0; t < mesh.num_triangles(); ++t) {
    const auto [a, b, c] = corners(mesh, t);
    const Eigen::Vector3d cross = (b - a).cross(c - a);
    const double double_area = cross.norm();
    if (!(double_area > 0)) continue;
    const Eigen::Vector3d unit = cross / double_area;
    const Eigen::Vector3d p[3] = {a, b, c};
    for (int k = 0; k < 3; ++k) {
      double weight = double_area;
      if (weighting == NormalWeighting::Angle) {
        const Eigen::Vector3d u = p[(k + 1) % 3] - p[k], v = p[(k + 2) % 3] - p[k];
        weight = std::atan2(u.cross(v).norm(), u.dot(v));
      }
      sum.row(mesh.triangles(t, k)) += weight * unit.transpose();
    }
  }
  for (int i = 0; i < sum.rows(); ++i) {
    const double length = sum.row(i).norm();
    if (length > 0) sum.row(i) /= length;
  }
  return sum;
}

double surface_area(const Mesh& mesh) { return triangle_areas(mesh).sum(); }

double signed_volume(const Mesh& mesh) {
  double six_volume = 0;
  for (int t = 0; t < mesh.num_triangles(); ++t) {
    const auto [a, b, c] = corners(mesh, t);
    six_volume += a.dot(b.cross(c));
  }
  return six_volume / 6.0;
}

double mean_edge_length(const Mesh& mesh) {
  if (mesh.num_triangles() == 0) return 0;
  double sum = 0;
  for (int t = 0; t < mesh.num_triangles(); ++t) {
    const auto [a, b, c] = corners(mesh, t);
    sum += (b - a).norm() + (c - b).norm() + (a - c).norm();
  }
  return sum / (3.0 * mesh.num_triangles());
}

}  // namespace cleftplate
