#include "mesh/march.h"

#include <cstdint>
#include <unordered_map>

namespace cleftplate {

Mesh march(const Eigen::Vector3d& lo, double h, const Eigen::Vector3i& n, const std::vector<double>& values) {
  const auto node = [&](int i, int j, int k) { return (static_cast<std::int64_t>(k) * (n.y() + 1) + j) * (n.x() + 1) + i; };
  const auto position = [&](std::int64_t id) {
    const std::int64_t i = id % (n.x() + 1), j = (id / (n.x() + 1)) % (n.y() + 1), k = id / ((n.x() + 1) * (n.y() + 1));
    return Eigen::Vector3d(lo.x() + h * i, lo.y() + h * j, lo.z() + h * k);
  };
  const std::int64_t node_count = static_cast<std::int64_t>(n.x() + 1) * (n.y() + 1) * (n.z() + 1);
  std::unordered_map<std::uint64_t, int> edge_vertex;
  std::vector<Eigen::Vector3d> vertices;
  std::vector<Eigen::Vector3i> triangles;
  const auto crossing = [&](std::int64_t a, std::int64_t b) {
    if (a > b) std::swap(a, b);
    // b − a is one of the seven lattice steps of a tetrahedron's edge: at most a node count.
    const std::uint64_t key = static_cast<std::uint64_t>(a) * static_cast<std::uint64_t>(node_count) + static_cast<std::uint64_t>(b);
    auto [it, inserted] = edge_vertex.try_emplace(key, static_cast<int>(vertices.size()));
    if (inserted) {
      const double fa = values[a], fb = values[b];
      const double t = fa / (fa - fb);
      vertices.push_back(position(a) + t * (position(b) - position(a)));
    }
    return it->second;
  };
  // The cube's corners: bit 0 x, bit 1 y, bit 2 z. Six tetrahedra 0–7 along the diagonal.
  static const int kTets[6][4] = {{0, 1, 3, 7}, {0, 3, 2, 7}, {0, 2, 6, 7}, {0, 6, 4, 7}, {0, 4, 5, 7}, {0, 5, 1, 7}};
  for (int k = 0; k < n.z(); ++k)
    for (int j = 0; j < n.y(); ++j)
      for (int i = 0; i < n.x(); ++i) {
        std::int64_t corner[8];
        int inside = 0;
        for (int c = 0; c < 8; ++c) {
          corner[c] = node(i + (c & 1), j + ((c >> 1) & 1), k + ((c >> 2) & 1));
          inside += values[corner[c]] < 0;
        }
        if (inside == 0 || inside == 8) continue;
        for (const auto& tet : kTets) {
          std::int64_t in[4], out[4];
          int ni = 0, no = 0;
          for (int c : tet) (values[corner[c]] < 0 ? in[ni++] : out[no++]) = corner[c];
          if (ni == 0 || no == 0) continue;
          const auto emit = [&](int a, int b, int c, const Eigen::Vector3d& outward) {
            const Eigen::Vector3d normal = (vertices[b] - vertices[a]).cross(vertices[c] - vertices[a]);
            if (normal.dot(outward) < 0) std::swap(b, c);
            triangles.push_back({a, b, c});
          };
          Eigen::Vector3d outward = Eigen::Vector3d::Zero();
          for (int x = 0; x < no; ++x) outward += position(out[x]);
          for (int x = 0; x < ni; ++x) outward -= position(in[x]) * (static_cast<double>(no) / ni);
          if (ni == 1 || no == 1) {
            const bool single_in = ni == 1;
            const std::int64_t apex = single_in ? in[0] : out[0];
            const std::int64_t* others = single_in ? out : in;
            const int a = crossing(apex, others[0]), b = crossing(apex, others[1]), c = crossing(apex, others[2]);
            emit(a, b, c, outward);
          } else {
            const int a = crossing(in[0], out[0]), b = crossing(in[0], out[1]), c = crossing(in[1], out[1]),
                      d = crossing(in[1], out[0]);
            emit(a, b, c, outward);
            emit(a, c, d, outward);
          }
        }
      }
  Mesh mesh;
  mesh.vertices.resize(static_cast<Eigen::Index>(vertices.size()), 3);
  for (size_t v = 0; v < vertices.size(); ++v) mesh.vertices.row(static_cast<Eigen::Index>(v)) = vertices[v].transpose();
  mesh.triangles.resize(static_cast<Eigen::Index>(triangles.size()), 3);
  for (size_t t = 0; t < triangles.size(); ++t) mesh.triangles.row(static_cast<Eigen::Index>(t)) = triangles[t].transpose();
  return mesh;
}

}  // namespace cleftplate
