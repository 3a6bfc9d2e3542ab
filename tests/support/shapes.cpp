#include "support/shapes.h"

#include <Eigen/Geometry>

#include <map>

namespace cleftplate::testing {

Mesh box(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi) {
  Mesh mesh;
  mesh.vertices.resize(8, 3);
  for (int i = 0; i < 8; ++i)
    mesh.vertices.row(i) << (i & 1 ? hi.x() : lo.x()), (i & 2 ? hi.y() : lo.y()), (i & 4 ? hi.z() : lo.z());
  mesh.triangles.resize(12, 3);
  mesh.triangles << 0, 2, 1, 1, 2, 3,  // z = lo
      4, 5, 6, 5, 7, 6,                // z = hi
      0, 1, 4, 1, 5, 4,                // y = lo
      2, 6, 3, 3, 6, 7,                // y = hi
      0, 4, 2, 2, 4, 6,                // x = lo
      1, 3, 5, 3, 7, 5;                // x = hi
  return mesh;
}

Mesh icosphere(double radius, int levels, const Eigen::Vector3d& centre) {
  const double p = (1.0 + std::sqrt(5.0)) / 2.0;
  std::vector<Eigen::Vector3d> v = {{-1, p, 0}, {1, p, 0}, {-1, -p, 0}, {1, -p, 0}, {0, -1, p}, {0, 1, p},
                                    {0, -1, -p}, {0, 1, -p}, {p, 0, -1}, {p, 0, 1}, {-p, 0, -1}, {-p, 0, 1}};
  for (auto& x : v) x.normalize();
  std::vector<Eigen::Vector3i> f = {{0, 11, 5}, {0, 5, 1}, {0, 1, 7}, {0, 7, 10}, {0, 10, 11}, {1, 5, 9}, {5, 11, 4},
                                    {11, 10, 2}, {10, 7, 6}, {7, 1, 8}, {3, 9, 4}, {3, 4, 2}, {3, 2, 6}, {3, 6, 8},
                                    {3, 8, 9}, {4, 9, 5}, {2, 4, 11}, {6, 2, 10}, {8, 6, 7}, {9, 8, 1}};
  for (int level = 0; level < levels; ++level) {
    std::map<std::pair<int, int>, int> midpoint;
    auto mid = [&](int a, int b) {
      auto key = std::minmax(a, b);
      auto it = midpoint.find(key);
      if (it != midpoint.end()) return it->second;
      v.push_back((v[a] + v[b]).normalized());
      return midpoint[key] = static_cast<int>(v.size()) - 1;
    };
    std::vector<Eigen::Vector3i> next;
    for (const auto& t : f) {
      const int ab = mid(t[0], t[1]), bc = mid(t[1], t[2]), ca = mid(t[2], t[0]);
      next.push_back({t[0], ab, ca});
      next.push_back({t[1], bc, ab});
      next.push_back({t[2], ca, bc});
      next.push_back({ab, bc, ca});
    }
    f = std::move(next);
  }
  Mesh mesh;
  mesh.vertices.resize(static_cast<Eigen::Index>(v.size()), 3);
  for (size_t i = 0; i < v.size(); ++i) mesh.vertices.row(i) = (centre + radius * v[i]).transpose();
  mesh.triangles.resize(static_cast<Eigen::Index>(f.size()), 3);
  for (size_t i = 0; i < f.size(); ++i) mesh.triangles.row(i) = f[i].transpose();
  return mesh;
}

Mesh concatenate(const Mesh& a, const Mesh& b) {
  Mesh mesh;
  mesh.vertices.resize(a.num_vertices() + b.num_vertices(), 3);
  mesh.vertices << a.vertices, b.vertices;
  mesh.triangles.resize(a.num_triangles() + b.num_triangles(), 3);
  mesh.triangles << a.triangles, (b.triangles.array() + a.num_vertices()).matrix();
  return mesh;
}

Mesh hollow_sphere(double outer_radius, double inner_radius, int levels) {
  Mesh inner = icosphere(inner_radius, levels);
  inner.triangles.col(1).swap(inner.triangles.col(2));
  return concatenate(icosphere(outer_radius, levels), inner);
}

Mesh grid(int n, double cell) {
  Mesh mesh;
  mesh.vertices.resize((n + 1) * (n + 1), 3);
  for (int j = 0; j <= n; ++j)
    for (int i = 0; i <= n; ++i) mesh.vertices.row(j * (n + 1) + i) << i * cell, j * cell, 0;
  mesh.triangles.resize(2 * n * n, 3);
  int t = 0;
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      const int a = j * (n + 1) + i, b = a + 1, c = a + n + 1, d = c + 1;
      mesh.triangles.row(t++) << a, b, d;
      mesh.triangles.row(t++) << a, d, c;
    }
  return mesh;
}

}  // namespace cleftplate::testing
