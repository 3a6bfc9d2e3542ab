#include "plate/solidify.h"

#include "mesh/clean.h"
#include "mesh/geometry.h"
#include "mesh/march.h"
#include "mesh/spatial.h"
#include "mesh/topology.h"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <cstdint>

namespace cleftplate {

SolidShell solidify(const Mesh& intaglio, const Vertices& directions, double thickness, double spacing,
                    const std::function<double(const Eigen::Vector3d&)>& keep_out, const std::vector<char>* seam) {
  SolidShell shell;
  const double half = 0.5 * thickness;
  Mesh mid = intaglio;
  mid.vertices = intaglio.vertices + half * directions;
  const BoundingBox box = bounding_box(mid);
  // Two nodes beyond the reach of the shell on every side: the border is outside.
  double h = spacing;
  const double margin = half + 2 * spacing;
  Eigen::Vector3d lo = box.min - Eigen::Vector3d::Constant(margin);
  const Eigen::Vector3d extent = box.max - box.min + Eigen::Vector3d::Constant(2 * margin);
  constexpr double kMaxNodes = 40e6;
  h = std::max(h, std::cbrt(extent.prod() / kMaxNodes));
  const Eigen::Vector3i n = (extent / h).array().ceil().cast<int>();
  const std::int64_t nx = n.x() + 1, ny = n.y() + 1, nz = n.z() + 1;
  auto node = [&](std::int64_t i, std::int64_t j, std::int64_t k) { return (k * ny + j) * nx + i; };

  // Only the nodes within reach of a triangle are measured; the others are outside.
  const double reach = half + h;
  std::vector<double> values(static_cast<size_t>(nx * ny * nz), reach);
  std::vector<char> band(values.size(), 0);
  for (int f = 0; f < mid.num_triangles(); ++f) {
    Eigen::Vector3d a = mid.vertex(mid.triangles(f, 0)), b = a;
    for (int c = 1; c < 3; ++c) {
      a = a.cwiseMin(mid.vertex(mid.triangles(f, c)));
      b = b.cwiseMax(mid.vertex(mid.triangles(f, c)));
    }
    Eigen::Vector3i from, to;
    for (int d = 0; d < 3; ++d) {
      from[d] = std::max(0, static_cast<int>(std::floor((a[d] - lo[d] - reach) / h)));
      to[d] = std::min(n[d], static_cast<int>(std::ceil((b[d] - lo[d] + reach) / h)));
    }
    for (int k = from.z(); k <= to.z(); ++k)
      for (int j = from.y(); j <= to.y(); ++j)
        for (int i = from.x(); i <= to.x(); ++i) band[node(i, j, k)] = 1;
  }
  std::vector<std::int64_t> measured;
  for (std::int64_t id = 0; id < static_cast<std::int64_t>(band.size()); ++id)
    if (band[id]) measured.push_back(id);
  const SurfaceLocator on_mid(mid);
  tbb::parallel_for(size_t{0}, measured.size(), [&](size_t m) {
    const std::int64_t id = measured[m];
    const std::int64_t i = id % nx, j = (id / nx) % ny, k = id / (nx * ny);
    const Eigen::Vector3d p = lo + h * Eigen::Vector3d(static_cast<double>(i), static_cast<double>(j), static_cast<double>(k));
    double f = on_mid.closest(p).distance - half;
    if (keep_out && f < h) f = std::max(f, keep_out(p));
    // No node on the surface itself: no sliver triangles, no zero to march.
    if (std::abs(f) < 1e-4 * h) f = f < 0 ? -1e-4 * h : 1e-4 * h;
    values[id] = f;
  });
  shell.solid = march(lo, h, n, values);

  keep_largest_component(shell.solid);
  shell.spacing = h;

  // The tissue side: the points whose closest mid-surface point lies straight above them, off
  // its outline (what lies nearest to the outline is rim).
  const Vertices mid_normals = triangle_normals(mid);
  const EdgeTopology topology = edge_topology(mid);
  std::vector<char> outline_vertex = boundary_vertices(mid);
  auto on_seam = [&](int v) { return seam && (*seam)[v]; };
  for (int v = 0; v < mid.num_vertices(); ++v) outline_vertex[v] = outline_vertex[v] && !on_seam(v);
  const SurfaceLocator on_intaglio(intaglio);
  const int m = shell.solid.num_vertices();
  std::vector<char> tissue_side(m, 0);
  std::vector<int> source_vertex(m, 0);
  tbb::parallel_for(0, m, [&](int v) {
    const Eigen::Vector3d p = shell.solid.vertex(v);
    const SurfacePoint hit = on_mid.closest(p);
    const Eigen::Vector3d up = mid_normals.row(hit.triangle).transpose();
    // Seam vertices are not marked: a boundary edge between two of them is no outline.
    const bool outline = on_outline(mid, topology, outline_vertex, hit);
    const SurfacePoint below = on_intaglio.closest(p);
    // Where the surface folds, the far side of one sheet can lie below another: on the tissue
    // side, a point lies on the intaglio itself.
    tissue_side[v] = !outline && (p - hit.point).dot(up) < 0 && below.distance < 0.25 * thickness;
    int corner = 0;
    for (int c = 1; c < 3; ++c)
      if (below.barycentric[c] > below.barycentric[corner]) corner = c;
    source_vertex[v] = intaglio.triangles(below.triangle, corner);
  });
  std::vector<int> tissue_faces;
  for (int f = 0; f < shell.solid.num_triangles(); ++f)
    if (tissue_side[shell.solid.triangles(f, 0)] && tissue_side[shell.solid.triangles(f, 1)] && tissue_side[shell.solid.triangles(f, 2)])
      tissue_faces.push_back(f);
  Mesh with_properties = shell.solid;
  for (const VertexProperty& property : intaglio.properties) {
    std::vector<double> values_here(m);
    for (int v = 0; v < m; ++v) values_here[v] = property.values[source_vertex[v]];
    with_properties.set_property(property.name, property.type, values_here);
  }
  shell.intaglio = submesh_by_triangles(with_properties, tissue_faces, &shell.intaglio_vertices);
  // The tissue side faces the tissue in the solid; the intaglio faces the oral side, as the surface it came from.
  shell.intaglio.triangles.col(1).swap(shell.intaglio.triangles.col(2));
  return shell;
}

}  // namespace cleftplate
