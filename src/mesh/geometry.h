#pragma once
// Differential and integral quantities on triangle meshes.
#include "mesh/mesh.h"

#include <Eigen/Core>

namespace cleftplate {

enum class NormalWeighting {
  Area,   // each triangle counts by its area (normals of flat regions stable under remeshing)
  Angle,  // each triangle counts by its corner angle (Thürmer & Wüthrich 1998)
};

/// Unit normal per triangle (zero for a degenerate triangle).
Vertices triangle_normals(const Mesh& mesh);

/// Area per triangle, mm².
Eigen::VectorXd triangle_areas(const Mesh& mesh);

/// Unit normal per vertex from its triangles (zero for an isolated vertex).
Vertices vertex_normals(const Mesh& mesh, NormalWeighting weighting = NormalWeighting::Angle);

/// Total area, mm².
double surface_area(const Mesh& mesh);

/// Signed enclosed volume by the divergence theorem, mm³; positive when a closed mesh is
/// oriented outward. Meaningless for open meshes.
double signed_volume(const Mesh& mesh);

/// Mean edge length, mm.
double mean_edge_length(const Mesh& mesh);

}  // namespace cleftplate
