#include "mesh/topology.h"

#include <algorithm>
#include <cstdint>
#include <numeric>

namespace cleftplate {

EdgeTopology edge_topology(const Mesh& mesh) {
  const int m = mesh.num_triangles();
  // Sort the 3m half-edge keys; equal keys are one undirected edge.
  struct HalfEdge {
    std::uint64_t key;
    int triangle;
    int corner;  // the corner opposite the edge
  };
  // In the order of (key, triangle): counted into buckets by the edge's smaller vertex, then each
  // bucket (a vertex's few edges) sorted. A whole sort of the 3m keys took several times longer.
  std::uint32_t top = 0;
  for (int t = 0; t < m; ++t)
    for (int k = 0; k < 3; ++k) top = std::max(top, static_cast<std::uint32_t>(mesh.triangles(t, k)));
  std::vector<int> bucket_start(m > 0 ? top + 2 : 1, 0);
  auto smaller = [&](int t, int k) {
    return std::min(static_cast<std::uint32_t>(mesh.triangles(t, (k + 1) % 3)), static_cast<std::uint32_t>(mesh.triangles(t, (k + 2) % 3)));
  };
  for (int t = 0; t < m; ++t)
    for (int k = 0; k < 3; ++k) ++bucket_start[smaller(t, k) + 1];
  for (size_t v = 1; v < bucket_start.size(); ++v) bucket_start[v] += bucket_start[v - 1];
  std::vector<HalfEdge> half(3 * static_cast<size_t>(m));
  {
    std::vector<int> next(bucket_start.begin(), bucket_start.end() - 1);
    for (int t = 0; t < m; ++t)
      for (int k = 0; k < 3; ++k) {
        const std::uint32_t a = mesh.triangles(t, (k + 1) % 3), b = mesh.triangles(t, (k + 2) % 3);
        const std::uint64_t key = (std::uint64_t(std::min(a, b)) << 32) | std::max(a, b);
        half[static_cast<size_t>(next[std::min(a, b)]++)] = {key, t, k};
      }
  }
  const auto before = [](const HalfEdge& x, const HalfEdge& y) { return x.key != y.key ? x.key < y.key : x.triangle < y.triangle; };
  for (size_t v = 0; v + 1 < bucket_start.size(); ++v)
    std::sort(half.begin() + bucket_start[v], half.begin() + bucket_start[v + 1], before);
  EdgeTopology topology;
  topology.triangle_edges.resize(m);
  topology.edges.reserve(half.size() / 2 + 1);
  topology.edge_triangles.start.reserve(half.size() / 2 + 2);
  topology.edge_triangles.items.reserve(half.size());
  for (size_t i = 0; i < half.size();) {
    size_t j = i;
    const int e = topology.num_edges();
    topology.edges.push_back({int(half[i].key >> 32), int(half[i].key & 0xffffffffu)});
    for (; j < half.size() && half[j].key == half[i].key; ++j) {
      topology.edge_triangles.items.push_back(half[j].triangle);
      topology.triangle_edges[half[j].triangle][half[j].corner] = e;
    }
    topology.edge_triangles.start.push_back(static_cast<int>(topology.edge_triangles.items.size()));
    i = j;
  }
  return topology;
}

std::vector<std::vector<int>> vertex_neighbours(const Mesh& mesh) {
  std::vector<std::vector<int>> neighbours(mesh.num_vertices());
  for (int t = 0; t < mesh.num_triangles(); ++t)
    for (int k = 0; k < 3; ++k) {
      const int a = mesh.triangles(t, k), b = mesh.triangles(t, (k + 1) % 3);
      neighbours[a].push_back(b);
      neighbours[b].push_back(a);
    }
  for (auto& list : neighbours) {
    std::sort(list.begin(), list.end());
    list.erase(std::unique(list.begin(), list.end()), list.end());
  }
  return neighbours;
}

std::vector<std::vector<int>> vertex_triangles(const Mesh& mesh) {
  std::vector<std::vector<int>> incident(mesh.num_vertices());
  for (int t = 0; t < mesh.num_triangles(); ++t)
    for (int k = 0; k < 3; ++k) incident[mesh.triangles(t, k)].push_back(t);
  return incident;
}

std::vector<std::vector<int>> boundary_loops(const Mesh& mesh) {
  const EdgeTopology topology = edge_topology(mesh);
  // Directed boundary half-edges a→b as their triangle traverses them.
  std::vector<std::vector<int>> next_of(mesh.num_vertices());
  for (int e = 0; e < topology.num_edges(); ++e) {
    if (!topology.is_boundary(e)) continue;
    const int t = topology.edge_triangles[e][0];
    const auto [u, v] = topology.edges[e];
    bool u_to_v = false;
    for (int k = 0; k < 3; ++k)
      if (mesh.triangles(t, k) == u && mesh.triangles(t, (k + 1) % 3) == v) u_to_v = true;
    if (u_to_v) next_of[u].push_back(v);
    else next_of[v].push_back(u);
  }
  std::vector<std::vector<int>> loops;
  for (int start = 0; start < mesh.num_vertices(); ++start) {
    while (!next_of[start].empty()) {
      std::vector<int> loop{start};
      int current = start;
      while (true) {
        if (next_of[current].empty()) break;  // open chain on an inconsistent mesh
        const int next = next_of[current].back();
        next_of[current].pop_back();
        if (next == start) break;
        loop.push_back(next);
        current = next;
        if (loop.size() > static_cast<size_t>(mesh.num_vertices()) + 1) break;
      }
      loops.push_back(std::move(loop));
    }
  }
  return loops;
}

std::vector<char> boundary_vertices(const Mesh& mesh) {
  const EdgeTopology topology = edge_topology(mesh);
  std::vector<char> on_boundary(mesh.num_vertices(), 0);
  for (int e = 0; e < topology.num_edges(); ++e)
    if (topology.is_boundary(e)) on_boundary[topology.edges[e][0]] = on_boundary[topology.edges[e][1]] = 1;
  return on_boundary;
}

ManifoldReport manifold_report(const Mesh& mesh, const EdgeTopology& topology) {
  ManifoldReport report;
  auto forward = [&](int t, int a, int b) {
    for (int k = 0; k < 3; ++k)
      if (mesh.triangles(t, k) == a && mesh.triangles(t, (k + 1) % 3) == b) return true;
    return false;
  };
  for (int e = 0; e < topology.num_edges(); ++e) {
    const auto& faces = topology.edge_triangles[e];
    if (faces.size() == 1) ++report.boundary_edges;
    else if (faces.size() > 2) ++report.nonmanifold_edges;
    else {
      const auto [a, b] = topology.edges[e];
      if (forward(faces[0], a, b) == forward(faces[1], a, b)) ++report.inconsistent_edges;
    }
  }
  // A manifold vertex's triangles form one fan: they are connected through edges at the vertex.
  const auto incident = vertex_triangles(mesh);
  std::vector<int> parent;
  for (int v = 0; v < mesh.num_vertices(); ++v) {
    const auto& faces = incident[v];
    if (faces.size() <= 1) continue;
    parent.resize(faces.size());
    std::iota(parent.begin(), parent.end(), 0);
    auto find = [&](int i) {
      while (parent[i] != i) i = parent[i] = parent[parent[i]];
      return i;
    };
    for (size_t i = 0; i < faces.size(); ++i) {
      const int t = faces[i];
      const int c = mesh.triangles(t, 0) == v ? 0 : mesh.triangles(t, 1) == v ? 1 : 2;
      // The two edges at v are those opposite the other two corners.
      for (int e : {topology.triangle_edges[t][(c + 1) % 3], topology.triangle_edges[t][(c + 2) % 3]})
        for (int other : topology.edge_triangles[e]) {
          const auto j = std::find(faces.begin(), faces.end(), other) - faces.begin();
          const int a = find(static_cast<int>(i)), b = find(static_cast<int>(j));
          if (a != b) parent[a] = b;
        }
    }
    int fans = 0;
    for (size_t i = 0; i < faces.size(); ++i) fans += find(static_cast<int>(i)) == static_cast<int>(i);
    if (fans > 1) ++report.nonmanifold_vertices;
  }
  return report;
}

int genus(const Mesh& mesh) {
  const int euler = mesh.num_vertices() - edge_topology(mesh).num_edges() + mesh.num_triangles();
  return 1 - euler / 2;
}

}  // namespace cleftplate
