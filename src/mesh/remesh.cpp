#include "mesh/remesh.h"

#include "mesh/topology.h"

#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Polygon_mesh_processing/remesh.h>
#include <CGAL/Surface_mesh.h>

#include <cmath>
#include <algorithm>
#include <array>
#include <cstdint>
#include <functional>
#include <unordered_set>

namespace cleftplate {

namespace {
double angle_at(const Eigen::Vector3d& p, const Eigen::Vector3d& q, const Eigen::Vector3d& r) {
  const Eigen::Vector3d u = q - p, v = r - p;
  return std::atan2(u.cross(v).norm(), u.dot(v));
}
Eigen::Vector3d normal(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& c) {
  return (b - a).cross(c - a);
}
}  // namespace

Eigen::VectorXd minimum_angles(const Mesh& mesh) {
  Eigen::VectorXd result(mesh.num_triangles());
  for (int t = 0; t < mesh.num_triangles(); ++t) {
    const Eigen::Vector3d a = mesh.vertex(mesh.triangles(t, 0)), b = mesh.vertex(mesh.triangles(t, 1)),
                          c = mesh.vertex(mesh.triangles(t, 2));
    result[t] = std::min({angle_at(a, b, c), angle_at(b, c, a), angle_at(c, a, b)});
  }
  return result;
}

Mesh isotropic_remesh(const Mesh& mesh, double target_edge_length, int iterations) {
  using Kernel = CGAL::Exact_predicates_inexact_constructions_kernel;
  using SurfaceMesh = CGAL::Surface_mesh<Kernel::Point_3>;
  SurfaceMesh sm;
  std::vector<SurfaceMesh::Vertex_index> handles(mesh.num_vertices());
  for (int v = 0; v < mesh.num_vertices(); ++v)
    handles[v] = sm.add_vertex(Kernel::Point_3(mesh.vertices(v, 0), mesh.vertices(v, 1), mesh.vertices(v, 2)));
  for (int t = 0; t < mesh.num_triangles(); ++t)
    sm.add_face(handles[mesh.triangles(t, 0)], handles[mesh.triangles(t, 1)], handles[mesh.triangles(t, 2)]);
  namespace PMP = CGAL::Polygon_mesh_processing;
  PMP::isotropic_remeshing(faces(sm), target_edge_length, sm,
                           CGAL::parameters::number_of_iterations(static_cast<unsigned>(iterations)).relax_constraints(true));
  sm.collect_garbage();
  Mesh out;
  out.vertices.resize(static_cast<Eigen::Index>(sm.number_of_vertices()), 3);
  for (auto v : sm.vertices()) {
    const auto& p = sm.point(v);
    out.vertices.row(static_cast<Eigen::Index>(v.idx())) << p.x(), p.y(), p.z();
  }
  out.triangles.resize(static_cast<Eigen::Index>(sm.number_of_faces()), 3);
  int row = 0;
  for (auto f : sm.faces()) {
    int k = 0;
    for (auto v : vertices_around_face(sm.halfedge(f), sm)) out.triangles(row, k++) = static_cast<int>(v.idx());
    ++row;
  }
  return out;
}

int delaunay_flips(Mesh& mesh, const FlipOptions& options) {
  const double cos_limit = std::cos(options.max_normal_change_degrees * M_PI / 180);
  // Whether the quad a b c d (edge a→b, opposite corners c and d) may flip depends on those four
  // points alone, which never move: a quad refused once is refused without a second look (later
  // passes meet mostly the quads of the earlier ones).
  struct Quad {
    std::uint64_t edge, opposite;
    bool operator==(const Quad& q) const { return edge == q.edge && opposite == q.opposite; }
  };
  struct QuadHash {
    size_t operator()(const Quad& q) const { return std::hash<std::uint64_t>()(q.edge * 0x9E3779B97F4A7C15ull ^ q.opposite); }
  };
  std::unordered_set<Quad, QuadHash> refused;
  auto pair_key = [](int u, int v) { return (std::uint64_t(std::uint32_t(u)) << 32) | std::uint32_t(v); };
  int total = 0;
  for (int pass = 0; pass < options.max_passes; ++pass) {
    const EdgeTopology topology = edge_topology(mesh);
    // An edge exists if the pass started with it or made it (one flipped away still counts).
    std::unordered_set<std::uint64_t> made;
    auto exists = [&](int u, int v) {
      const std::array<int, 2> key{std::min(u, v), std::max(u, v)};
      return std::binary_search(topology.edges.begin(), topology.edges.end(), key) ||
             made.count(pair_key(key[0], key[1]));
    };
    std::vector<char> touched(mesh.num_triangles(), 0);
    int flips = 0;
    for (int e = 0; e < topology.num_edges(); ++e) {
      if (topology.edge_triangles[e].size() != 2) continue;
      const int t1 = topology.edge_triangles[e][0], t2 = topology.edge_triangles[e][1];
      if (touched[t1] || touched[t2]) continue;
      // Orient: t1 = (a, b, c) with the edge a→b; t2 then runs b→a with its opposite vertex d.
      int k1 = 0;
      while (topology.triangle_edges[t1][k1] != e) ++k1;
      const int c = mesh.triangles(t1, k1), a = mesh.triangles(t1, (k1 + 1) % 3), b = mesh.triangles(t1, (k1 + 2) % 3);
      int k2 = 0;
      while (topology.triangle_edges[t2][k2] != e) ++k2;
      const int d = mesh.triangles(t2, k2);
      if (mesh.triangles(t2, (k2 + 1) % 3) != b) continue;  // inconsistent orientation: leave it
      if (c == d || exists(c, d)) continue;
      const Quad quad{pair_key(a, b), pair_key(c, d)};
      if (refused.count(quad)) continue;
      const Eigen::Vector3d pa = mesh.vertex(a), pb = mesh.vertex(b), pc = mesh.vertex(c), pd = mesh.vertex(d);
      auto may_flip = [&] {
        if (angle_at(pc, pa, pb) + angle_at(pd, pb, pa) <= M_PI + 1e-9) return false;
        // New triangles (a, d, c) and (b, c, d) must keep the surface's orientation.
        const Eigen::Vector3d n1 = normal(pa, pb, pc).normalized(), n2 = normal(pb, pa, pd).normalized();
        const Eigen::Vector3d m1 = normal(pa, pd, pc), m2 = normal(pb, pc, pd);
        if (m1.norm() < 1e-12 || m2.norm() < 1e-12) return false;
        const Eigen::Vector3d u1 = m1.normalized(), u2 = m2.normalized();
        return std::min({u1.dot(n1), u1.dot(n2), u2.dot(n1), u2.dot(n2)}) >= cos_limit;
      };
      if (!may_flip()) {
        refused.insert(quad);
        continue;
      }
      mesh.triangles.row(t1) << a, d, c;
      mesh.triangles.row(t2) << b, c, d;
      touched[t1] = touched[t2] = 1;
      made.insert(pair_key(std::min(c, d), std::max(c, d)));
      ++flips;
    }
    total += flips;
    if (!flips) break;
  }
  return total;
}

}  // namespace cleftplate
