#pragma once
// Analytic test shapes with known answers, in millimetres.
#include "mesh/mesh.h"

namespace cleftplate::testing {

/// Axis-aligned box from `min` to `max`, 12 triangles, outward oriented.
Mesh box(const Eigen::Vector3d& min, const Eigen::Vector3d& max);

/// Icosphere: an icosahedron subdivided `levels` times, projected to the sphere.
/// 20·4^levels triangles, outward oriented.
Mesh icosphere(double radius, int levels, const Eigen::Vector3d& centre = Eigen::Vector3d::Zero());

/// A hollow sphere: the outer surface outward, the cavity surface reversed, wall = outer − inner.
Mesh hollow_sphere(double outer_radius, double inner_radius, int levels);

/// Both meshes in one, as separate components.
Mesh concatenate(const Mesh& a, const Mesh& b);

/// A flat square grid in the z = 0 plane, `n`×`n` cells of size `cell`, facing +z.
Mesh grid(int n, double cell);

}  // namespace cleftplate::testing
