#pragma once
// Combinatorics of a triangle mesh: edges, their faces, boundary loops, manifoldness, adjacency.
#include "mesh/mesh.h"

#include <array>
#include <vector>

namespace cleftplate {

/// Undirected edges with the triangles on each. Built once, queried many times.
struct EdgeTopology {
  std::vector<std::array<int, 2>> edges;        // vertex pairs, first < second
  std::vector<std::vector<int>> edge_triangles;  // triangles containing each edge
  std::vector<std::array<int, 3>> triangle_edges;  // edge ids of triangle t, opposite corner k

  int num_edges() const { return static_cast<int>(edges.size()); }
  bool is_boundary(int e) const { return edge_triangles[e].size() == 1; }
  bool is_manifold(int e) const { return edge_triangles[e].size() <= 2; }
};

EdgeTopology edge_topology(const Mesh& mesh);

/// Per-vertex neighbour lists (sorted, without duplicates).
std::vector<std::vector<int>> vertex_neighbours(const Mesh& mesh);

/// Per-vertex incident triangles.
std::vector<std::vector<int>> vertex_triangles(const Mesh& mesh);

/// Boundary loops as ordered vertex lists, each following the orientation of its triangles
/// (the surface lies to the left). Only edge-manifold boundaries are traced; a boundary vertex
/// where two loops touch is visited by both.
std::vector<std::vector<int>> boundary_loops(const Mesh& mesh);

/// Per-vertex flag: lies on a boundary edge.
std::vector<char> boundary_vertices(const Mesh& mesh);

struct ManifoldReport {
  int boundary_edges = 0;
  int nonmanifold_edges = 0;     // edges on more than two triangles
  int nonmanifold_vertices = 0;  // vertices whose triangles form more than one fan
  int inconsistent_edges = 0;    // manifold interior edges traversed twice in the same direction
};

ManifoldReport manifold_report(const Mesh& mesh, const EdgeTopology& topology);

}  // namespace cleftplate
