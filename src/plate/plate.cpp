#include "plate/plate.h"

#include "mesh/clean.h"
#include "mesh/error.h"
#include "mesh/fairing.h"
#include "mesh/geometry.h"
#include "mesh/intersections.h"
#include "mesh/spatial.h"
#include "mesh/topology.h"

#include <algorithm>
#include <cmath>

namespace cleftplate {

namespace {

/// A unit direction field averaged with its neighbours `iterations` times (only at the vertices
/// `where` marks, if given): offset directions that do not cross each other over small bumps.
void smooth_directions(Vertices& n, const std::vector<std::vector<int>>& neighbours, int iterations,
                       const std::vector<char>* where = nullptr) {
  for (int k = 0; k < iterations; ++k) {
    Vertices next = n;
    for (int v = 0; v < n.rows(); ++v) {
      if (where && !(*where)[v]) continue;
      Eigen::RowVector3d sum = n.row(v);
      for (int w : neighbours[v]) sum += n.row(w);
      next.row(v) = sum.normalized();
    }
    n = next;
  }
}

/// Moves the listed polished-side vertices towards their neighbours' centroid, then restores
/// their offset from the intaglio along the offset direction: tangential smoothing that keeps
/// the thickness.
void smooth_polished(Vertices& polished, const Vertices& intaglio, const Vertices& directions, double thickness,
                     const std::vector<std::vector<int>>& neighbours, const std::vector<char>& movable, int iterations) {
  for (int k = 0; k < iterations; ++k) {
    Vertices next = polished;
    for (int v = 0; v < polished.rows(); ++v) {
      if (!movable[v] || neighbours[v].empty()) continue;
      Eigen::RowVector3d centroid = Eigen::RowVector3d::Zero();
      for (int w : neighbours[v]) centroid += polished.row(w);
      centroid /= static_cast<double>(neighbours[v].size());
      Eigen::RowVector3d p = 0.5 * (polished.row(v) + centroid);
      const Eigen::RowVector3d d = directions.row(v);
      p += (thickness - (p - intaglio.row(v)).dot(d)) * d;
      next.row(v) = p;
    }
    polished = next;
  }
}

/// The cut follows the template's triangles: a staircase. Ears (triangles with two boundary
/// edges) are cut off, then the outline is smoothed along itself and projected back onto the
/// registered surface, and the ring inside it relaxed the same way.
void smooth_outline(Mesh& surface, const Mesh& registered, int iterations) {
  for (int pass = 0; pass < 3; ++pass) {
    const EdgeTopology topology = edge_topology(surface);
    std::vector<int> kept;
    for (int f = 0; f < surface.num_triangles(); ++f) {
      int boundary = 0;
      for (int k = 0; k < 3; ++k) boundary += topology.is_boundary(topology.triangle_edges[f][k]);
      if (boundary < 2) kept.push_back(f);
    }
    if (static_cast<int>(kept.size()) == surface.num_triangles()) break;
    surface = submesh_by_triangles(surface, kept);
    remove_nonmanifold_fans(surface);
    keep_largest_component(surface);
  }
  const SurfaceLocator on_template(registered);
  const auto loops = boundary_loops(surface);
  const auto boundary = boundary_vertices(surface);
  const auto neighbours = vertex_neighbours(surface);
  for (int k = 0; k < iterations; ++k) {
    Vertices next = surface.vertices;
    for (const auto& loop : loops) {
      const int m = static_cast<int>(loop.size());
      if (m < 4) continue;
      for (int i = 0; i < m; ++i) {
        const Eigen::RowVector3d p = surface.vertices.row(loop[i]);
        const Eigen::RowVector3d q = 0.5 * p + 0.25 * (surface.vertices.row(loop[(i + 1) % m]) + surface.vertices.row(loop[(i + m - 1) % m]));
        next.row(loop[i]) = on_template.closest(q.transpose()).point.transpose();
      }
    }
    // The first ring inside follows, so that no triangle is left thin.
    for (int v = 0; v < surface.num_vertices(); ++v) {
      if (boundary[v]) continue;
      bool near_outline = false;
      for (int w : neighbours[v]) near_outline |= boundary[w] != 0;
      if (!near_outline) continue;
      Eigen::RowVector3d centroid = Eigen::RowVector3d::Zero();
      for (int w : neighbours[v]) centroid += next.row(w);
      centroid /= static_cast<double>(neighbours[v].size());
      next.row(v) = on_template.closest((0.5 * (surface.vertices.row(v) + centroid)).transpose()).point.transpose();
    }
    surface.vertices = next;
  }
}

/// The closed shell from its two sides: the intaglio reversed (facing the tissue), the polished
/// side, and along every outline loop a rounded rim (a half circle from one side to the other).
struct Shell {
  const Mesh* surface;  // topology of both sides
  std::vector<std::vector<int>> loops;
  int segments;

  Mesh build(const Vertices& intaglio, const Vertices& polished) const {
    const int n = surface->num_vertices();
    std::vector<Eigen::Vector3d> vertices;
    std::vector<Eigen::Vector3i> triangles;
    for (int v = 0; v < n; ++v) vertices.push_back(intaglio.row(v).transpose());
    for (int v = 0; v < n; ++v) vertices.push_back(polished.row(v).transpose());
    for (int f = 0; f < surface->num_triangles(); ++f) {
      const Eigen::Vector3i tri = surface->triangles.row(f).transpose();
      triangles.push_back({tri[0], tri[2], tri[1]});
      triangles.push_back({tri[0] + n, tri[1] + n, tri[2] + n});
    }
    for (const auto& loop : loops) {
      const int k = static_cast<int>(loop.size());
      std::vector<std::vector<int>> ring(segments + 1, std::vector<int>(k));
      for (int i = 0; i < k; ++i) {
        const int v = loop[i];
        const Eigen::Vector3d a = intaglio.row(v).transpose(), b = polished.row(v).transpose();
        const Eigen::Vector3d d = (b - a).normalized();
        const Eigen::Vector3d tangent = (intaglio.row(loop[(i + 1) % k]) - intaglio.row(loop[(i + k - 1) % k])).transpose().normalized();
        // The surface lies to the left of its boundary, seen from the normal side: outward is right.
        Eigen::Vector3d outward = tangent.cross(d);
        outward = (outward - outward.dot(d) * d).normalized();
        ring[0][i] = v;
        ring[segments][i] = v + n;
        const Eigen::Vector3d middle = 0.5 * (a + b);
        const double radius = 0.5 * (b - a).norm();
        for (int s = 1; s < segments; ++s) {
          const double angle = M_PI * s / segments;
          ring[s][i] = static_cast<int>(vertices.size());
          vertices.push_back(middle + radius * (-std::cos(angle) * d + std::sin(angle) * outward));
        }
      }
      for (int s = 0; s < segments; ++s)
        for (int i = 0; i < k; ++i) {
          const int a = ring[s][i], b = ring[s][(i + 1) % k], c = ring[s + 1][i], d = ring[s + 1][(i + 1) % k];
          triangles.push_back({a, b, d});
          triangles.push_back({a, d, c});
        }
    }
    Mesh solid;
    solid.vertices.resize(static_cast<Eigen::Index>(vertices.size()), 3);
    for (size_t i = 0; i < vertices.size(); ++i) solid.vertices.row(i) = vertices[i].transpose();
    solid.triangles.resize(static_cast<Eigen::Index>(triangles.size()), 3);
    for (size_t i = 0; i < triangles.size(); ++i) solid.triangles.row(i) = triangles[i].transpose();
    return solid;
  }

};

/// Grows a vertex set by `rings` rings of neighbours.
void grow(std::vector<char>& set, const std::vector<std::vector<int>>& neighbours, int rings) {
  for (int r = 0; r < rings; ++r) {
    std::vector<char> next = set;
    for (size_t v = 0; v < set.size(); ++v)
      if (set[v])
        for (int w : neighbours[v]) next[w] = 1;
    set = next;
  }
}

/// The scan as the plate stage queries it: closest points and the normal facing the oral side.
struct Tissue {
  const Mesh& scan;
  SurfaceLocator locator;
  Vertices normals;
  double facing = 1;  // +1 when the scan's normals face the oral side

  explicit Tissue(const Mesh& s) : scan(s), locator(s), normals(vertex_normals(s, NormalWeighting::Area)) {}

  /// Signed distance of p from the tissue surface, positive on the oral side, and the closest point.
  double oral_distance(const Eigen::Vector3d& p, Eigen::Vector3d* closest = nullptr) const {
    const SurfacePoint hit = locator.closest(p);
    if (closest) *closest = hit.point;
    return (p - hit.point).dot(facing * interpolated_normal(scan, normals, hit));
  }
};

/// One-sided fairing (DESIGN §4: the bridge "must stay on the oral side and never dip into the
/// cleft"): where the faired bridge lies closer than `clearance` to the tissue, or inside it, it is
/// pushed out along its oral normal, and the push is spread smoothly over the rest of the bridge
/// (a biharmonic fill of the displacement, zero where the bridge meets the plate).
Vertices keep_bridge_oral(const Mesh& surface, Vertices positions, const std::vector<char>& bridge,
                          const std::vector<char>& on_outline, const Tissue& tissue, double clearance) {
  const int n = surface.num_vertices();
  for (int pass = 0; pass < 6; ++pass) {
    Mesh current = surface;
    current.vertices = positions;
    const Vertices oral = vertex_normals(current, NormalWeighting::Area);
    Eigen::MatrixXd push = Eigen::MatrixXd::Zero(n, 3);
    // Bridge vertices on the outline can be pushed but are no unknowns of the spreading fill.
    std::vector<char> spread(n, 0);
    for (int v = 0; v < n; ++v) spread[v] = bridge[v] && !on_outline[v];
    int pushed = 0;
    for (int v = 0; v < n; ++v) {
      if (!bridge[v]) continue;
      const double d = tissue.oral_distance(positions.row(v).transpose());
      if (d >= clearance) continue;
      push.row(v) = (clearance - d) * oral.row(v);
      spread[v] = 0;
      ++pushed;
    }
    if (!pushed) break;
    positions += biharmonic_fill(current, push, spread, FairingWeights::Uniform);
  }
  return positions;
}

/// Where the registered tissue side folds over itself (a landmark dragged a vertex along the
/// crest), smooth the fold tangentially on the scan: each vertex moves towards its neighbours and
/// back onto the tissue.
void untangle_on_tissue(Vertices& positions, const std::vector<char>& fold, const std::vector<std::vector<int>>& neighbours,
                        const Tissue& tissue, int iterations) {
  for (int k = 0; k < iterations; ++k) {
    Vertices next = positions;
    for (int v = 0; v < positions.rows(); ++v) {
      if (!fold[v]) continue;
      Eigen::RowVector3d centroid = Eigen::RowVector3d::Zero();
      for (int w : neighbours[v]) centroid += positions.row(w);
      centroid /= static_cast<double>(neighbours[v].size());
      Eigen::Vector3d on_scan;
      tissue.oral_distance((0.5 * (positions.row(v) + centroid)).transpose(), &on_scan);
      next.row(v) = on_scan.transpose();
    }
    positions = next;
  }
}

}  // namespace

Plate make_plate(const Template& t, const Mesh& registered, const Mesh& scan, const PlateOptions& options) {
  if (!(options.thickness >= 0.5 && options.thickness <= 5.0))
    throw InputError("the plate thickness must lie between 0.5 and 5 mm");
  Plate plate;
  const std::vector<int>& faces = options.include_premaxilla ? t.plate_faces_with_premaxilla : t.plate_faces;
  Mesh surface = submesh_by_triangles(registered, faces);
  remove_nonmanifold_fans(surface);
  keep_largest_component(surface);
  if (surface.num_triangles() == 0) throw InputError("the plate face set is empty");
  smooth_outline(surface, registered, options.outline_smoothing);
  const auto* region = surface.property("region");
  const int n = surface.num_vertices();
  const auto on_boundary = boundary_vertices(surface);
  const auto neighbours = vertex_neighbours(surface);

  // Cleft bridge: the registered cleft region, faired as a thin plate against the surrounding
  // surface (it spans the cleft at tissue level, on the oral side).
  std::vector<char> faired(n, 0);
  for (int v = 0; v < n; ++v)
    faired[v] = region && static_cast<Region>(static_cast<int>(region->values[v])) == Region::Cleft;
  auto interior = [&](std::vector<char> set) {
    for (int v = 0; v < n; ++v) set[v] = set[v] && !on_boundary[v];
    return set;
  };
  Vertices registered_positions = surface.vertices;
  std::vector<char> near_outline(on_boundary.begin(), on_boundary.end());
  grow(near_outline, neighbours, 3);
  // The scan's facing: the registered tissue side lies on it, so its normals decide.
  Tissue tissue(scan);
  {
    const Vertices oral = vertex_normals(surface, NormalWeighting::Area);
    double agreement = 0;
    for (int v = 0; v < n; ++v) {
      if (faired[v]) continue;
      const SurfacePoint hit = tissue.locator.closest(surface.vertex(v));
      agreement += interpolated_normal(scan, tissue.normals, hit).dot(oral.row(v).transpose());
    }
    tissue.facing = agreement >= 0 ? 1.0 : -1.0;
  }
  auto fair = [&] {
    return keep_bridge_oral(surface,
                            biharmonic_fill(surface, registered_positions, interior(faired), FairingWeights::Uniform),
                            faired, on_boundary, tissue, options.bridge_clearance);
  };
  surface.vertices = fair();

  Vertices directions = vertex_normals(surface, NormalWeighting::Angle);
  smooth_directions(directions, neighbours, options.normal_smoothing);
  Vertices intaglio = surface.vertices;
  if (options.relief != 0) intaglio += options.relief * directions;
  Vertices polished = intaglio + options.thickness * directions;
  std::vector<char> movable = interior(std::vector<char>(n, 1));
  smooth_polished(polished, intaglio, directions, options.thickness, neighbours, movable, options.polished_smoothing);

  Shell shell{&surface, boundary_loops(surface), std::max(2, options.rim_segments)};
  Mesh solid = shell.build(intaglio, polished);
  orient_consistently(solid);
  if (signed_volume(solid) < 0) solid.triangles.col(1).swap(solid.triangles.col(2));

  // The outline vertex each rim vertex stands on (the shell's topology never changes).
  std::vector<int> rim_base(solid.num_vertices(), -1);
  {
    int next = 2 * n;
    for (const auto& loop : shell.loops)
      for (int v : loop)
        for (int s = 1; s < shell.segments; ++s) rim_base[next++] = v;
  }

  // Repair, round by round: where the intaglio folds (the registration dragged it into the
  // cleft), widen the faired bridge there; where the polished side or the rim folds, smooth the
  // offset directions and the polished side there.
  for (int round = 0; round < 12; ++round) {
    const SelfIntersections found = find_self_intersections(solid);
    if (found.pairs.empty()) break;
    std::vector<char> intaglio_fold(n, 0), polished_fold(n, 0);
    for (const auto& [a, b] : found.pairs)
      for (int f : {a, b})
        for (int c = 0; c < 3; ++c) {
          const int v = solid.triangles(f, c);
          if (v < n) intaglio_fold[v] = 1;
          else if (v < 2 * n) polished_fold[v - n] = 1;
          else polished_fold[rim_base[v]] = 1;
        }
    bool changed = false;
    if (std::count(intaglio_fold.begin(), intaglio_fold.end(), 1)) {
      grow(intaglio_fold, neighbours, 2);
      // Folds on the tissue are smoothed out on the scan; folds at the bridge widen the bridge,
      // inside the plate only (near the outline a thin-plate fill has too little to hold on to).
      std::vector<char> on_tissue(n, 0), at_bridge(n, 0);
      bool touches_bridge = false;
      for (int v = 0; v < n; ++v) touches_bridge |= intaglio_fold[v] && faired[v];
      for (int v = 0; v < n; ++v) {
        if (!intaglio_fold[v] || on_boundary[v]) continue;
        (touches_bridge ? at_bridge : on_tissue)[v] = 1;
      }
      untangle_on_tissue(registered_positions, on_tissue, neighbours, tissue, 6);
      for (int v = 0; v < n; ++v) faired[v] = faired[v] || (at_bridge[v] && !near_outline[v]);
      surface.vertices = fair();
      intaglio = surface.vertices;
      if (options.relief != 0) intaglio += options.relief * directions;
      changed = true;
    }
    if (std::count(polished_fold.begin(), polished_fold.end(), 1) || changed) {
      grow(polished_fold, neighbours, 3);
      smooth_directions(directions, neighbours, 10, &polished_fold);
      polished = intaglio + options.thickness * directions;
      smooth_polished(polished, intaglio, directions, options.thickness, neighbours, movable, options.polished_smoothing);
      for (int v = 0; v < n; ++v) plate.repaired_vertices += polished_fold[v];
    }
    solid = shell.build(intaglio, polished);
    orient_consistently(solid);
    if (signed_volume(solid) < 0) solid.triangles.col(1).swap(solid.triangles.col(2));
  }
  plate.solid = solid;
  plate.intaglio = surface;
  plate.intaglio.vertices = intaglio;
  plate.checks = check_printability(solid);
  return plate;
}

PlateFit measure_fit(const Mesh& intaglio, const std::vector<int>& vertices, const Mesh& scan) {
  PlateFit fit;
  if (vertices.empty()) return fit;
  const SurfaceLocator locator(scan);
  const Vertices scan_normals = vertex_normals(scan, NormalWeighting::Area);
  const Vertices plate_normals = vertex_normals(intaglio, NormalWeighting::Area);
  std::vector<SurfacePoint> hits;
  std::vector<Eigen::Vector3d> normals;
  int agree = 0;
  for (int v : vertices) {
    hits.push_back(locator.closest(intaglio.vertex(v)));
    normals.push_back(interpolated_normal(scan, scan_normals, hits.back()));
    agree += normals.back().dot(plate_normals.row(v).transpose()) >= 0 ? 1 : -1;
  }
  // The scan may face either way round: its facing is decided once, by the majority.
  const double facing = agree >= 0 ? 1.0 : -1.0;
  std::vector<double> distances;
  for (size_t k = 0; k < vertices.size(); ++k) {
    const Eigen::Vector3d p = intaglio.vertex(vertices[k]);
    distances.push_back(hits[k].distance);
    // Inside the tissue: behind the scan surface as seen from the oral side.
    fit.max_penetration = std::max(fit.max_penetration, -(p - hits[k].point).dot(facing * normals[k]));
  }
  std::sort(distances.begin(), distances.end());
  fit.median = distances[distances.size() / 2];
  fit.p95 = distances[distances.size() * 95 / 100];
  return fit;
}

}  // namespace cleftplate
