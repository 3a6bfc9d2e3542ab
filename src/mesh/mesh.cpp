#include "mesh/mesh.h"

#include <Eigen/Dense>

#include <algorithm>
#include <cassert>

namespace cleftplate {

const VertexProperty* Mesh::property(const std::string& name) const {
  for (const auto& p : properties)
    if (p.name == name) return &p;
  return nullptr;
}

VertexProperty* Mesh::property(const std::string& name) {
  for (auto& p : properties)
    if (p.name == name) return &p;
  return nullptr;
}

void Mesh::set_property(const std::string& name, PropertyType type, std::vector<double> values) {
  assert(static_cast<int>(values.size()) == num_vertices());
  if (auto* p = property(name)) {
    p->type = type;
    p->values = std::move(values);
  } else {
    properties.push_back({name, type, std::move(values)});
  }
}

BoundingBox bounding_box(const Mesh& mesh) {
  BoundingBox box;
  if (mesh.num_vertices() == 0) return box;
  box.min = mesh.vertices.colwise().minCoeff().transpose();
  box.max = mesh.vertices.colwise().maxCoeff().transpose();
  return box;
}

static Mesh remap(const Mesh& mesh, const std::vector<int>& old_of_new,
                  const std::vector<int>& candidate_triangles) {
  std::vector<int> new_of_old(mesh.num_vertices(), -1);
  for (size_t i = 0; i < old_of_new.size(); ++i) new_of_old[old_of_new[i]] = static_cast<int>(i);
  Mesh out;
  out.vertices.resize(static_cast<Eigen::Index>(old_of_new.size()), 3);
  for (size_t i = 0; i < old_of_new.size(); ++i) out.vertices.row(i) = mesh.vertices.row(old_of_new[i]);
  std::vector<Eigen::Vector3i> kept;
  kept.reserve(candidate_triangles.size());
  for (int t : candidate_triangles) {
    Eigen::Vector3i f(new_of_old[mesh.triangles(t, 0)], new_of_old[mesh.triangles(t, 1)],
                      new_of_old[mesh.triangles(t, 2)]);
    if (f.minCoeff() >= 0) kept.push_back(f);
  }
  out.triangles.resize(static_cast<Eigen::Index>(kept.size()), 3);
  for (size_t i = 0; i < kept.size(); ++i) out.triangles.row(i) = kept[i].transpose();
  for (const auto& p : mesh.properties) {
    std::vector<double> values(old_of_new.size());
    for (size_t i = 0; i < old_of_new.size(); ++i) values[i] = p.values[old_of_new[i]];
    out.properties.push_back({p.name, p.type, std::move(values)});
  }
  return out;
}

Mesh submesh_by_vertices(const Mesh& mesh, const std::vector<int>& kept_vertices) {
  std::vector<int> all(mesh.num_triangles());
  for (int t = 0; t < mesh.num_triangles(); ++t) all[t] = t;
  return remap(mesh, kept_vertices, all);
}

Mesh submesh_by_triangles(const Mesh& mesh, const std::vector<int>& kept_triangles,
                          std::vector<int>* vertex_map_out) {
  std::vector<char> used(mesh.num_vertices(), 0);
  for (int t : kept_triangles)
    for (int k = 0; k < 3; ++k) used[mesh.triangles(t, k)] = 1;
  std::vector<int> old_of_new;
  for (int v = 0; v < mesh.num_vertices(); ++v)
    if (used[v]) old_of_new.push_back(v);
  if (vertex_map_out) *vertex_map_out = old_of_new;
  return remap(mesh, old_of_new, kept_triangles);
}

void transform(Mesh& mesh, const Eigen::Matrix4d& pose) {
  const Eigen::Matrix3d a = pose.topLeftCorner<3, 3>();
  const Eigen::Vector3d t = pose.topRightCorner<3, 1>();
  for (int i = 0; i < mesh.num_vertices(); ++i)
    mesh.vertices.row(i) = (a * mesh.vertex(i) + t).transpose();
  if (a.determinant() < 0) mesh.triangles.col(1).swap(mesh.triangles.col(2));
}

}  // namespace cleftplate
