#pragma once
// Local improvement of triangle shape.
#include "mesh/mesh.h"

namespace cleftplate {

struct FlipOptions {
  int max_passes = 20;
  double max_normal_change_degrees = 12;  // a flip may not turn a triangle's normal more than this
};

/// Flips interior edges towards the intrinsic Delaunay condition (opposite angles summing to at
/// most π), where the flip keeps the surface: both new triangles within the normal tolerance of
/// the old ones and no duplicate edge. Vertices do not move. Returns the number of flips.
int delaunay_flips(Mesh& mesh, const FlipOptions& options = {});

/// Isotropic remeshing (CGAL, Botsch & Kobbelt 2004): splits, collapses, flips and tangential
/// relaxation towards edges of `target_edge_length` mm, the vertices kept on the input surface and
/// the boundary on its polyline. Vertex properties are dropped (positions change).
Mesh isotropic_remesh(const Mesh& mesh, double target_edge_length, int iterations = 5);

/// The smallest corner angle of each triangle, radians.
Eigen::VectorXd minimum_angles(const Mesh& mesh);

}  // namespace cleftplate
