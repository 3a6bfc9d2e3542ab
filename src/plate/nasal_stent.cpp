// The only translation unit that instantiates CGAL's corefinement.
#include "plate/nasal_stent.h"

#include "mesh/error.h"
#include "mesh/geometry.h"
#include "mesh/spatial.h"

#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Polygon_mesh_processing/corefinement.h>
#include <CGAL/Polygon_mesh_processing/manifoldness.h>
#include <CGAL/Polygon_mesh_processing/orientation.h>
#include <CGAL/Polygon_mesh_processing/self_intersections.h>
#include <CGAL/Surface_mesh.h>
#include <CGAL/boost/graph/helpers.h>

#include <Eigen/Geometry>

#include <algorithm>
#include <array>
#include <cassert>
#include <cmath>
#include <iterator>
#include <numeric>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

namespace cleftplate {

namespace {

// The stent's cap keeps this far inside the flange's tissue side, so that the fused plate has no
// bump towards the tissue.
constexpr double kTissueMargin = 0.25;  // mm
// The bend radius is at least this many tube radii, far from the radius where a swept tube folds.
constexpr double kMinBendRadii = 3.0;
// Parallel lines searched for plate material around the landmarks' midpoint.
constexpr double kSiteSearchRadius = 8.0;  // mm
constexpr double kSiteSearchStep = 0.5;    // mm
constexpr int kSiteSearchDirections = 12;

std::string mm(double value) {
  std::ostringstream text;
  text << value;
  return text.str();
}

struct Frame {
  Eigen::Vector3d anterior, superior, lateral;  // orthonormal, lateral = anterior × superior
};

Frame patient_frame(const Eigen::Vector3d& anterior, const Eigen::Vector3d& superior, const char* what) {
  if (!anterior.allFinite() || !superior.allFinite() || anterior.norm() < 1e-9)
    throw InputError(std::string(what) + ": the anterior direction is missing or not a number");
  Frame frame;
  frame.anterior = anterior.normalized();
  const Eigen::Vector3d up = superior - superior.dot(frame.anterior) * frame.anterior;
  if (up.norm() < 0.1 * superior.norm() || up.norm() < 1e-9)
    throw InputError(std::string(what) + ": the superior direction is missing or parallel to the anterior one");
  frame.superior = up.normalized();
  frame.lateral = frame.anterior.cross(frame.superior);
  return frame;
}


/// One circle of the swept surface: centre, the tangent's angle above anterior, radius.
struct Station {
  Eigen::Vector3d centre;
  double angle;
  double radius;
};

// ---------------------------------------------------------------------------------------------
// CGAL adapter

using Kernel = CGAL::Exact_predicates_inexact_constructions_kernel;
using SurfaceMesh = CGAL::Surface_mesh<Kernel::Point_3>;
namespace PMP = CGAL::Polygon_mesh_processing;

SurfaceMesh to_surface_mesh(const Mesh& mesh, const char* name) {
  SurfaceMesh sm;
  if (mesh.num_triangles() == 0) throw InputError(std::string("union: the ") + name + " has no triangles");
  std::vector<SurfaceMesh::Vertex_index> handles(static_cast<size_t>(mesh.num_vertices()));
  for (int v = 0; v < mesh.num_vertices(); ++v) {
    if (!mesh.vertices.row(v).allFinite())
      throw InputError(std::string("union: the ") + name + " has a vertex that is not a number");
    handles[v] = sm.add_vertex(Kernel::Point_3(mesh.vertices(v, 0), mesh.vertices(v, 1), mesh.vertices(v, 2)));
  }
  for (int t = 0; t < mesh.num_triangles(); ++t) {
    const int i = mesh.triangles(t, 0), j = mesh.triangles(t, 1), k = mesh.triangles(t, 2);
    if (std::min({i, j, k}) < 0 || std::max({i, j, k}) >= mesh.num_vertices())
      throw InputError(std::string("union: the ") + name + " has a triangle with a vertex index out of range");
    if (sm.add_face(handles[i], handles[j], handles[k]) == SurfaceMesh::null_face())
      throw InputError(std::string("union: the ") + name +
                       " is not a consistently oriented manifold (an edge is shared by more than two triangles, "
                       "or neighbours face opposite ways)");
  }
  // Unused vertices carry no surface; the corefinement would keep them as loose points.
  for (auto v : handles)
    if (sm.is_isolated(v)) sm.remove_vertex(v);
  if (sm.has_garbage()) sm.collect_garbage();
  return sm;
}

void check_solid(const SurfaceMesh& sm, const Mesh& mesh, const char* name) {
  if (!CGAL::is_closed(sm)) throw InputError(std::string("union: the ") + name + " is not closed (it has holes)");
  std::vector<SurfaceMesh::Halfedge_index> pinched;
  PMP::non_manifold_vertices(sm, std::back_inserter(pinched));
  if (!pinched.empty())
    throw InputError(std::string("union: the ") + name + " has vertices where separate sheets meet (non-manifold)");
  if (PMP::does_self_intersect<CGAL::Parallel_if_available_tag>(sm))
    throw InputError(std::string("union: the ") + name + " intersects itself or has degenerate triangles");
  // An inside-out shell bounds the space around it, which CGAL accepts; its volume is negative.
  if (!PMP::does_bound_a_volume(sm) || !(signed_volume(mesh) > 0))
    throw InputError(std::string("union: the ") + name + " does not bound a volume (it faces inward)");
}

/// The mesh in a canonical order: vertices sorted by coordinates, each triangle starting at its
/// smallest index, triangles sorted. The corefinement's own output order varies from run to run
/// (the same triangles, differently listed); this makes the union's output repeatable.
Mesh to_mesh(SurfaceMesh& sm) {
  if (sm.has_garbage()) sm.collect_garbage();
  const int n = static_cast<int>(sm.number_of_vertices());
  std::vector<std::array<double, 3>> points(static_cast<size_t>(n));
  for (auto v : sm.vertices()) {
    const auto& p = sm.point(v);
    points[v.idx()] = {p.x(), p.y(), p.z()};
  }
  std::vector<int> order(static_cast<size_t>(n));
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](int i, int j) { return points[i] < points[j]; });
  std::vector<int> rank(static_cast<size_t>(n));
  Mesh out;
  out.vertices.resize(n, 3);
  for (int k = 0; k < n; ++k) {
    rank[order[k]] = k;
    out.vertices.row(k) << points[order[k]][0], points[order[k]][1], points[order[k]][2];
  }
  std::vector<std::array<int, 3>> triangles;
  triangles.reserve(sm.number_of_faces());
  for (auto f : sm.faces()) {
    std::array<int, 3> corners{};
    int k = 0;
    for (auto v : vertices_around_face(sm.halfedge(f), sm)) {
      assert(k < 3);
      corners[k++] = rank[v.idx()];
    }
    // A rotation keeps the winding, so the orientation is unchanged.
    std::rotate(corners.begin(), std::min_element(corners.begin(), corners.end()), corners.end());
    triangles.push_back(corners);
  }
  std::sort(triangles.begin(), triangles.end());
  out.triangles.resize(static_cast<Eigen::Index>(triangles.size()), 3);
  for (size_t t = 0; t < triangles.size(); ++t)
    out.triangles.row(static_cast<Eigen::Index>(t)) << triangles[t][0], triangles[t][1], triangles[t][2];
  return out;
}

}  // namespace

void check_nasal_stent_options(const NasalStentOptions& o) {
  auto fail = [](const std::string& text) { throw InputError("nasal stent: " + text); };
  if (!(o.tube_diameter >= 2.5))
    fail("tube diameter " + mm(o.tube_diameter) + " mm is below 2.5 mm, too thin to print and to hold; use 2.5-6 mm");
  if (!(o.tube_diameter <= 6.0))
    fail("tube diameter " + mm(o.tube_diameter) + " mm is above 6 mm, wider than a newborn's nostril; use 2.5-6 mm");
  if (!(o.bulb_diameter > o.tube_diameter))
    fail("bulb diameter " + mm(o.bulb_diameter) + " mm must be larger than the tube diameter " + mm(o.tube_diameter) +
         " mm");
  if (!(o.bulb_diameter <= 12.0))
    fail("bulb diameter " + mm(o.bulb_diameter) + " mm is above 12 mm, larger than a newborn's nostril");
  if (!(o.elevation >= 0.0 && o.elevation <= 90.0))
    fail("elevation " + mm(o.elevation) + " degrees is outside 0-90 (0 runs straight forward, 90 straight up)");
  const double shortest = o.bulb_diameter / 2 + 2.0;
  if (!(o.length >= shortest && o.length <= 40.0))
    fail("length " + mm(o.length) + " mm is outside " + mm(shortest) +
         "-40 mm (at least the bulb's radius plus 2 mm of tube)");
  if (o.segments < 8 || o.segments > 256) fail("segments " + std::to_string(o.segments) + " is outside 8-256");
}

NasalStentSite nasal_stent_site(const Mesh& plate_solid, const Eigen::Vector3d& cleft_medial,
                                const Eigen::Vector3d& cleft_lateral, const Eigen::Vector3d& anterior,
                                const Eigen::Vector3d& superior) {
  const Frame frame = patient_frame(anterior, superior, "nasal stent site");
  if (plate_solid.num_triangles() == 0) throw InputError("nasal stent site: the plate has no triangles");
  if (!cleft_medial.allFinite() || !cleft_lateral.allFinite())
    throw InputError("nasal stent site: a cleft landmark is missing or not a number");
  const Eigen::Vector3d midpoint = (cleft_medial + cleft_lateral) / 2;
  const BoundingBox box = bounding_box(plate_solid);
  // Rays start this far in front of the midpoint, outside the plate.
  const double reach = box.diagonal() + (midpoint - (box.min + box.max) / 2).norm() + 1.0;
  const SurfaceLocator locator(plate_solid);

  std::optional<SurfacePoint> front;
  const int rings = static_cast<int>(std::lround(kSiteSearchRadius / kSiteSearchStep));
  for (int ring = 0; ring <= rings && !front; ++ring) {
    const int directions = ring == 0 ? 1 : kSiteSearchDirections;
    for (int d = 0; d < directions; ++d) {
      const double angle = 2 * M_PI * d / directions;
      const Eigen::Vector3d line =
          midpoint + ring * kSiteSearchStep * (std::cos(angle) * frame.superior + std::sin(angle) * frame.lateral);
      const auto hit = locator.first_hit(line + reach * frame.anterior, -frame.anterior);
      if (hit && (!front || hit->point.dot(frame.anterior) > front->point.dot(frame.anterior))) front = hit;
    }
  }
  if (!front)
    throw InputError("nasal stent site: the plate has no material in front of the cleft landmarks (within " +
                     mm(kSiteSearchRadius) + " mm); check the landmarks and the anterior direction");

  const int t = front->triangle;
  const Eigen::Vector3d a = plate_solid.vertex(plate_solid.triangles(t, 0)),
                        b = plate_solid.vertex(plate_solid.triangles(t, 1)),
                        c = plate_solid.vertex(plate_solid.triangles(t, 2));
  const Eigen::Vector3d normal = (b - a).cross(c - a).normalized();
  if (!(normal.dot(frame.anterior) > 0))
    throw InputError("nasal stent site: the plate's anterior surface faces inward; is the plate outward oriented?");
  const auto back = locator.first_hit(front->point, -normal, t, 1e-7);
  if (!back) throw InputError("nasal stent site: the plate is open behind its anterior surface at the stent site");

  NasalStentSite site;
  site.flange_thickness = back->distance;
  site.base = front->point - normal * (back->distance / 2);
  site.anterior = frame.anterior;
  site.superior = frame.superior;
  return site;
}

Mesh make_nasal_stent(const NasalStentSite& site, const NasalStentOptions& options) {
  check_nasal_stent_options(options);
  const Frame frame = patient_frame(site.anterior, site.superior, "nasal stent");
  if (!site.base.allFinite()) throw InputError("nasal stent: the site's base point is not a number");
  if (!(site.flange_thickness > 0 && std::isfinite(site.flange_thickness)))
    throw InputError("nasal stent: the flange thickness at the site must be positive, not " +
                     mm(site.flange_thickness));

  const int n = options.segments;
  const double r = options.tube_diameter / 2, bulb_r = options.bulb_diameter / 2;
  // The tube meets the bulb's sphere this far before its centre.
  const double junction_depth = std::sqrt(bulb_r * bulb_r - r * r);
  const double tube_length = options.length - junction_depth;  // along the curve, start to junction
  const double elevation = options.elevation * M_PI / 180;
  const double turn = std::min(M_PI / 2 - elevation, tube_length / (kMinBendRadii * r));
  const double curvature = turn / tube_length;
  const double end_angle = elevation + turn;
  const double angular_step = 2 * M_PI / n;
  const int cap_rings = std::max(2, n / 4);
  const double cap_step = (M_PI / 2) / cap_rings;
  // Vertices on circles of radius / cos(π/n), so that the polygon's edges touch the nominal circle
  // and the printed tube is nowhere narrower than its diameter.
  const double circumscribe = 1.0 / std::cos(M_PI / n);
  // Moved anteriorly only as far as the cap (its polygon reaches out to cap_reach from its
  // centre) needs to stay inside the tissue side.
  const double cap_reach = r * circumscribe / std::cos(cap_step / 2);
  const Eigen::Vector3d start =
      site.base + std::max(0.0, cap_reach - site.flange_thickness / 2 + kTissueMargin) * frame.anterior;

  auto tangent = [&](double angle) { return std::cos(angle) * frame.anterior + std::sin(angle) * frame.superior; };
  auto arc_point = [&](double s) -> Eigen::Vector3d {
    if (curvature < 1e-12) return start + s * tangent(elevation);
    const double angle = elevation + curvature * s;
    return start + ((std::sin(angle) - std::sin(elevation)) * frame.anterior +
                    (std::cos(elevation) - std::cos(angle)) * frame.superior) /
                       curvature;
  };
  const Eigen::Vector3d junction = arc_point(tube_length);
  const Eigen::Vector3d end_tangent = tangent(end_angle);
  const Eigen::Vector3d bulb_centre = junction + junction_depth * end_tangent;

  std::vector<Station> stations;
  // Hemispherical start cap, the pole added separately. Its meridians circumscribe the nominal
  // quarter circle: latitudes midway between tangent points Δφ apart, at radius / cos(Δφ/2). The tip
  // is a small flat disc and the last latitude lies on the tube's cylinder.
  const double cap_r = r / std::cos(cap_step / 2);
  for (int k = 1; k <= cap_rings; ++k) {
    const double phi = -M_PI / 2 + cap_step * (k - 0.5);
    stations.push_back({start + cap_r * std::sin(phi) * tangent(elevation), elevation, cap_r * std::cos(phi)});
  }
  stations.push_back({start, elevation, r});
  // The tube, rings about as far apart as its vertices are around.
  const int tube_rings = std::max(1, static_cast<int>(std::ceil(tube_length / (r * angular_step))));
  for (int k = 1; k <= tube_rings; ++k) {
    const double s = tube_length * k / tube_rings;
    stations.push_back({arc_point(s), elevation + curvature * s, r});
  }
  // The bulb, by polar angle from its tip; the junction ring above is its first circle.
  const double junction_polar = M_PI - std::asin(r / bulb_r);
  const int bulb_rings = std::max(3, static_cast<int>(std::ceil(junction_polar / angular_step)));
  for (int k = 1; k < bulb_rings; ++k) {
    const double psi = junction_polar * (1.0 - static_cast<double>(k) / bulb_rings);
    stations.push_back({bulb_centre + bulb_r * std::cos(psi) * end_tangent, end_angle, bulb_r * std::sin(psi)});
  }

  const int m = static_cast<int>(stations.size());
  Mesh stent;
  stent.vertices.resize(2 + m * n, 3);
  stent.vertices.row(0) = (start - r * tangent(elevation)).transpose();
  for (int k = 0; k < m; ++k) {
    const Station& st = stations[k];
    const Eigen::Vector3d normal = -std::sin(st.angle) * frame.anterior + std::cos(st.angle) * frame.superior;
    for (int i = 0; i < n; ++i) {
      const double alpha = angular_step * i;
      stent.vertices.row(1 + k * n + i) =
          (st.centre + st.radius * circumscribe * (std::cos(alpha) * normal + std::sin(alpha) * frame.lateral))
              .transpose();
    }
  }
  const int tip = 1 + m * n;
  stent.vertices.row(tip) = (bulb_centre + bulb_r * end_tangent).transpose();

  // (tangent, normal, lateral) is right-handed, so rings run anticlockwise seen from ahead and
  // these windings face outward.
  stent.triangles.resize(2 * n * m, 3);
  int row = 0;
  auto ring = [&](int k, int i) { return 1 + k * n + (i % n); };
  for (int i = 0; i < n; ++i) stent.triangles.row(row++) << 0, ring(0, i + 1), ring(0, i);
  for (int k = 0; k + 1 < m; ++k)
    for (int i = 0; i < n; ++i) {
      stent.triangles.row(row++) << ring(k, i), ring(k, i + 1), ring(k + 1, i + 1);
      stent.triangles.row(row++) << ring(k, i), ring(k + 1, i + 1), ring(k + 1, i);
    }
  for (int i = 0; i < n; ++i) stent.triangles.row(row++) << ring(m - 1, i), ring(m - 1, i + 1), tip;
  assert(row == stent.num_triangles());
  return stent;
}

Mesh fuse_union(const Mesh& a, const Mesh& b) {
  SurfaceMesh first = to_surface_mesh(a, "first mesh");
  SurfaceMesh second = to_surface_mesh(b, "second mesh");
  check_solid(first, a, "first mesh");
  check_solid(second, b, "second mesh");
  SurfaceMesh fused;
  bool manifold = false;
  try {
    manifold =
        PMP::corefine_and_compute_union(first, second, fused, CGAL::parameters::throw_on_self_intersection(true));
  } catch (const PMP::Corefinement::Self_intersection_exception&) {
    throw InputError("union: a mesh intersects itself where the two meet");
  }
  if (!manifold)
    throw InputError(
        "union: the result would not be a manifold (the meshes touch along an edge or at a point); "
        "move one of them slightly");
  if (PMP::does_self_intersect<CGAL::Parallel_if_available_tag>(fused))
    throw InputError(
        "union: the result intersects itself once its new vertices are rounded; move one of the "
        "meshes slightly");
  return to_mesh(fused);
}

}  // namespace cleftplate
