#pragma once
// Combinatorics of a triangle mesh: edges, their faces, boundary loops, manifoldness, adjacency.
#include "mesh/mesh.h"

#include <array>
#include <vector>

namespace cleftplate {

/// Undirected edges with the triangles on each. Built once, queried many times.
/// Lists of ints, one per index, stored back to back (compressed rows).
class IntLists {
public:
  struct List {
    const int* first;
    const int* last;
    size_t size() const { return static_cast<size_t>(last - first); }
    bool empty() const { return first == last; }
    int operator[](size_t i) const { return first[i]; }
    const int* begin() const { return first; }
    const int* end() const { return last; }
  };
  List operator[](size_t i) const { return {items.data() + start[i], items.data() + start[i + 1]}; }
  size_t size() const { return start.size() - 1; }

  std::vector<int> start{0};  // list i is items[start[i], start[i + 1])
  std::vector<int> items;
};

struct EdgeTopology {
  std::vector<std::array<int, 2>> edges;  // vertex pairs, first < second, in increasing order
  IntLists edge_triangles;                // triangles containing each edge, increasing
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

/// How many holes go through a closed, connected surface: its genus, 1 − χ/2 (χ = V − E + F).
int genus(const Mesh& mesh);

}  // namespace cleftplate
