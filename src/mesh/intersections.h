#pragma once
// Self-intersection detection on a triangle mesh with exact predicates (CGAL).
#include "mesh/mesh.h"

#include <utility>
#include <vector>

namespace cleftplate {

struct SelfIntersections {
  std::vector<std::pair<int, int>> pairs;  // intersecting triangle pairs, first < second, sorted
  int degenerate_triangles = 0;            // collinear corners: not tested, reported instead
};

/// Finds pairs of triangles that intersect other than by sharing a vertex or an edge, as CGAL's
/// self_intersections does, but on any triangle mesh (non-manifold and open ones too): triangles
/// that share an edge intersect only when coplanar and overlapping; triangles that share a
/// vertex intersect when an opposite edge of one meets the other. Exact predicates throughout.
SelfIntersections find_self_intersections(const Mesh& mesh);

}  // namespace cleftplate
