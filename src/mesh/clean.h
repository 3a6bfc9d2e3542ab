#pragma once
// Mesh cleaning: what a raw scan needs before any geometry runs on it.
#include "mesh/mesh.h"

#include <vector>

namespace cleftplate {

/// Merges vertices with identical coordinates (an STL triangle soup becomes an indexed mesh).
/// Properties of a merged vertex come from its first occurrence. Returns how many were merged.
int merge_duplicate_vertices(Mesh& mesh);

/// Removes triangles that repeat a corner or whose area is at most `min_area` (mm²), and
/// triangles that repeat another triangle's corners. Returns how many were removed.
int remove_degenerate_triangles(Mesh& mesh, double min_area = 0.0);

/// Removes vertices no triangle uses. Returns how many were removed.
int remove_unreferenced_vertices(Mesh& mesh);

struct OrientationResult {
  int flipped = 0;         // triangles whose corner order was reversed
  bool orientable = true;  // false when some edge cannot be made consistent (Möbius-like)
};

/// Makes neighbouring triangles agree in orientation, component by component, across manifold
/// edges. Each component keeps the orientation of the majority of its area, so a mostly
/// well-oriented scan is changed as little as possible.
OrientationResult orient_consistently(Mesh& mesh);

/// Component label per triangle; triangles sharing an edge or a vertex are connected.
/// Labels run 0..count-1 in order of first appearance.
std::vector<int> connected_components(const Mesh& mesh, int* count = nullptr);

/// At each vertex whose triangles form several fans (a bow tie), keeps the largest fan and
/// removes the others, until every vertex is manifold. Returns how many triangles were removed.
int remove_nonmanifold_fans(Mesh& mesh);

/// Keeps only the connected component with the most triangles. Returns how many triangles were
/// removed.
int keep_largest_component(Mesh& mesh);

/// Reorders vertices by first appearance in the triangle list, so that formats that store
/// corners per triangle (STL) read back in the same order.
void order_vertices_by_first_use(Mesh& mesh);

struct CleanReport {
  int merged_vertices = 0;
  int removed_triangles = 0;
  int removed_vertices = 0;
  int flipped_triangles = 0;
  bool orientable = true;
  int components = 0;
};

struct CleanOptions {
  double min_triangle_area = 1e-12;  // mm²: triangles at most this large are degenerate
  bool orient = true;                // make orientation consistent
};

/// Merge, drop degenerate and unreferenced, orient; in that order.
CleanReport clean(Mesh& mesh, const CleanOptions& options = {});

}  // namespace cleftplate
