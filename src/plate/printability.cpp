#include "plate/printability.h"

#include "mesh/clean.h"
#include "mesh/geometry.h"
#include "mesh/intersections.h"
#include "mesh/spatial.h"
#include "mesh/topology.h"

#include <nlohmann/json.hpp>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <numeric>

namespace cleftplate {

namespace {
/// The value below which `fraction` of the total weight lies.
double weighted_quantile(const std::vector<std::pair<double, double>>& sorted_value_weight, double fraction) {
  double total = 0;
  for (const auto& [value, weight] : sorted_value_weight) total += weight;
  double cumulative = 0;
  for (const auto& [value, weight] : sorted_value_weight) {
    cumulative += weight;
    if (cumulative >= fraction * total) return value;
  }
  return sorted_value_weight.back().first;
}
}  // namespace

ThicknessStats measure_thickness(const Mesh& mesh, int max_rays) {
  ThicknessStats stats;
  const int m = mesh.num_triangles();
  if (m == 0) return stats;
  const SurfaceLocator locator(mesh);
  const Vertices normals = triangle_normals(mesh);
  const Eigen::VectorXd areas = triangle_areas(mesh);
  // Deterministic stride sample; each ray stands for the area of its triangle.
  const int stride = std::max(1, (m + max_rays - 1) / std::max(1, max_rays));
  const int rays = (m + stride - 1) / stride;
  std::vector<double> thickness(rays, -1);
  tbb::parallel_for(0, rays, [&](int r) {
    const int t = r * stride;
    const Eigen::Vector3d n = normals.row(t).transpose();
    if (n.squaredNorm() == 0) return;
    const Eigen::Vector3d centroid =
        (mesh.vertex(mesh.triangles(t, 0)) + mesh.vertex(mesh.triangles(t, 1)) + mesh.vertex(mesh.triangles(t, 2))) / 3.0;
    if (auto hit = locator.first_hit(centroid, -n, t, 1e-7)) thickness[r] = hit->distance;
  });
  std::vector<std::pair<double, double>> value_weight;
  value_weight.reserve(thickness.size());
  for (int r = 0; r < rays; ++r)
    if (thickness[r] >= 0) value_weight.emplace_back(thickness[r], areas[r * stride]);
  if (value_weight.empty()) return stats;
  std::sort(value_weight.begin(), value_weight.end());
  stats.measured = true;
  stats.samples = static_cast<int>(value_weight.size());
  stats.min = value_weight.front().first;
  stats.max = value_weight.back().first;
  stats.p5 = weighted_quantile(value_weight, 0.05);
  stats.median = weighted_quantile(value_weight, 0.5);
  return stats;
}

PrintabilityReport check_printability(const Mesh& mesh, const PrintabilityOptions& options,
                                      const SelfIntersections* known) {
  PrintabilityReport r;
  r.vertices = mesh.num_vertices();
  r.triangles = mesh.num_triangles();
  r.bounds = bounding_box(mesh);
  r.area_mm2 = surface_area(mesh);
  r.volume_mm3 = signed_volume(mesh);
  connected_components(mesh, &r.components);

  const EdgeTopology topology = edge_topology(mesh);
  const ManifoldReport manifold = manifold_report(mesh, topology);
  r.boundary_edges = manifold.boundary_edges;
  r.nonmanifold_edges = manifold.nonmanifold_edges;
  r.nonmanifold_vertices = manifold.nonmanifold_vertices;
  r.inconsistent_edges = manifold.inconsistent_edges;
  r.closed = r.triangles > 0 && r.boundary_edges == 0;
  r.edge_manifold = r.nonmanifold_edges == 0;
  r.vertex_manifold = r.nonmanifold_vertices == 0;
  r.consistently_oriented = r.inconsistent_edges == 0;
  if (r.closed && r.edge_manifold && r.vertex_manifold)
    r.holes_through = r.components - (r.vertices - topology.num_edges() + r.triangles) / 2;

  const SelfIntersections intersections = known ? *known : find_self_intersections(mesh);
  r.self_intersections = static_cast<int>(intersections.pairs.size());
  r.degenerate_triangles = intersections.degenerate_triangles;

  const bool solid = r.closed && r.edge_manifold && r.vertex_manifold && r.consistently_oriented &&
                     r.self_intersections == 0 && r.degenerate_triangles == 0;
  r.outward_oriented = r.closed && r.consistently_oriented && r.volume_mm3 > 0;
  // A closed, oriented, self-intersection-free manifold bounds a volume; nested shells count
  // with their signs, so a positive total means the outer shells face outward.
  r.bounds_volume = solid && r.volume_mm3 > 0;
  if (r.closed && r.consistently_oriented && r.edge_manifold)
    r.thickness_mm = measure_thickness(mesh, options.max_thickness_rays);

  auto problem = [&](bool bad, const std::string& text) {
    if (bad) r.problems.push_back(text);
  };
  problem(r.triangles == 0, "the mesh has no triangles");
  problem(r.boundary_edges > 0, "not closed: " + std::to_string(r.boundary_edges) + " boundary edges (holes)");
  problem(r.nonmanifold_edges > 0, std::to_string(r.nonmanifold_edges) + " edges are shared by more than two triangles");
  problem(r.nonmanifold_vertices > 0, std::to_string(r.nonmanifold_vertices) + " vertices join separate sheets (non-manifold)");
  problem(r.inconsistent_edges > 0, "inconsistent orientation across " + std::to_string(r.inconsistent_edges) + " edges");
  problem(r.degenerate_triangles > 0, std::to_string(r.degenerate_triangles) + " degenerate (zero-area) triangles");
  problem(r.self_intersections > 0, std::to_string(r.self_intersections) + " pairs of triangles intersect");
  problem(r.closed && r.consistently_oriented && r.volume_mm3 <= 0, "the surface faces inward (negative volume)");
  problem(options.min_thickness_mm > 0 && r.thickness_mm.measured && r.thickness_mm.p5 < options.min_thickness_mm,
          "thinner than " + std::to_string(options.min_thickness_mm) + " mm over more than 5% of the area");
  r.printable = r.problems.empty() && r.bounds_volume && r.outward_oriented;
  return r;
}

nlohmann::json to_json(const PrintabilityReport& r) {
  nlohmann::json j;
  j["printable"] = r.printable;
  j["vertices"] = r.vertices;
  j["triangles"] = r.triangles;
  j["closed"] = r.closed;
  j["edge_manifold"] = r.edge_manifold;
  j["vertex_manifold"] = r.vertex_manifold;
  j["manifold"] = r.edge_manifold && r.vertex_manifold;
  j["consistently_oriented"] = r.consistently_oriented;
  j["outward_oriented"] = r.outward_oriented;
  j["bounds_volume"] = r.bounds_volume;
  j["self_intersections"] = r.self_intersections;
  j["degenerate_triangles"] = r.degenerate_triangles;
  j["boundary_edges"] = r.boundary_edges;
  j["nonmanifold_edges"] = r.nonmanifold_edges;
  j["nonmanifold_vertices"] = r.nonmanifold_vertices;
  j["inconsistent_edges"] = r.inconsistent_edges;
  j["components"] = r.components;
  j["holes_through"] = r.holes_through >= 0 ? nlohmann::json(r.holes_through) : nlohmann::json(nullptr);
  j["volume_mm3"] = r.volume_mm3;
  j["area_mm2"] = r.area_mm2;
  j["bounding_box_mm"] = {{"min", {r.bounds.min.x(), r.bounds.min.y(), r.bounds.min.z()}},
                          {"max", {r.bounds.max.x(), r.bounds.max.y(), r.bounds.max.z()}}};
  if (r.thickness_mm.measured)
    j["thickness_mm"] = {{"min", r.thickness_mm.min}, {"p5", r.thickness_mm.p5}, {"median", r.thickness_mm.median},
                         {"max", r.thickness_mm.max}, {"samples", r.thickness_mm.samples}};
  else
    j["thickness_mm"] = nullptr;
  j["problems"] = r.problems;
  return j;
}

}  // namespace cleftplate
