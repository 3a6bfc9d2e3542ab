#include "plate/plate.h"

#include "plate/solidify.h"

#include "mesh/clean.h"
#include "mesh/error.h"
#include "mesh/fairing.h"
#include "mesh/geometry.h"
#include "mesh/intersections.h"
#include "mesh/spatial.h"
#include "mesh/topology.h"

#include <tbb/parallel_for.h>
#include <tbb/parallel_invoke.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cassert>
#include <cmath>
#include <iterator>
#include <map>
#include <optional>

namespace cleftplate {

struct ScanIndex::Parts {
  const Mesh& scan;
  SurfaceLocator locator;
  Vertices normals;
  PointIndex points;
  std::vector<char> edge;  // per vertex: on the scan's boundary (its border, a hole's edge)
  Parts(const Mesh& s, SurfaceLocator l, Vertices n, PointIndex p, std::vector<char> e)
      : scan(s), locator(std::move(l)), normals(std::move(n)), points(std::move(p)), edge(std::move(e)) {}
};

namespace {
/// The structures are independent: built side by side.
std::unique_ptr<ScanIndex::Parts> build_parts(const Mesh& scan) {
  std::optional<SurfaceLocator> locator;
  std::optional<PointIndex> points;
  Vertices normals;
  std::vector<char> edge;
  tbb::parallel_invoke([&] { locator.emplace(scan); },
                       [&] {
                         normals = vertex_normals(scan, NormalWeighting::Area);
                         points.emplace(scan.vertices);
                         edge = boundary_vertices(scan);
                       });
  return std::make_unique<ScanIndex::Parts>(scan, std::move(*locator), std::move(normals), std::move(*points), std::move(edge));
}
}  // namespace

ScanIndex::ScanIndex(const Mesh& scan) : parts_(build_parts(scan)) {}
ScanIndex::~ScanIndex() = default;
const SurfaceLocator& ScanIndex::locator() const { return parts_->locator; }
const Mesh& ScanIndex::scan() const { return parts_->scan; }

namespace {

constexpr double kReach = 0.5;        // mm: tissue this close to the intaglio is what it rests on
constexpr double kOutlinePushWidth = 3.0;  // mm: pushes on the bridge's outline are spread this far along it
constexpr double kStraightRun = 1.3;  // a cleft crossing of the outline this much longer than its chord is curved
constexpr double kOnSurface = 0.05;  // mm: an intaglio vertex this close to the scan lies on it
constexpr double kLeanLimit = 0.8;  // the offset is lengthened by at most 1/0.8 where directions lean
constexpr double kPenetrationTolerance = 0.04;  // mm: scan points may stand this far through the intaglio
constexpr double kBridgeSettled = 0.02;  // mm: the bridge is this close to its clearance, or farther
constexpr double kInsideReach = 3.0;  // mm: a seated vertex this deep inside the tissue comes out onto it
// mm: the lattice of a plate made as a volume. Its tissue side lies within about h²/(8r) of the
// intaglio where that bends at radius r (0.01 mm at a 2 mm crest).
constexpr double kVolumeSpacing = 0.4;
constexpr double kClearOfTissue = 1e-3;  // mm: the volume's tissue side is lifted this far clear of the tissue
// mm: thin tissue left standing through the bridge by less than this is cleared. A lift moves the
// point under a triangle by a share of the corner's rise only, so clearing to nothing takes a pass
// for each third of the depth left, on and on.
constexpr double kClearedWithin = 1e-3;
constexpr double kFoldedFromOffset = 0.3;  // a plate triangle turned this far (cos) from its offset direction has folded
constexpr double kSpike = 3.0;  // mm: a registered tissue-side vertex this far off the scan is a spike
// mm: a volume made in place of a printable shell, or again from the whole tissue side, may not
// have its ridge go deeper into the tissue than this (measure_fit), unless the other went as deep.
constexpr double kVolumeDeepest = 0.05;
// mm: the scan patch that stands in for a volume's left-out folds is smoothed over about this far.
constexpr double kPatchSmoothingReach = 1.4;
// A volume's left-out folds grow over the triangles beside them with a corner more than kHover mm
// off the tissue, by up to kHoverRings rings.
constexpr double kHover = 0.25;
constexpr int kHoverRings = 4;
// mm: a hollow that the tissue side bridges by less than this is the tissue's noise, and is
// followed. The rise of a hollow bridged is its depth under the ball less this: it grows from 0.
constexpr double kBlockOutNoise = 0.05;
/// Whether all three corners of triangle f are marked.
bool all_corners(const Mesh& mesh, int f, const std::vector<char>& marked) {
  return marked[mesh.triangles(f, 0)] && marked[mesh.triangles(f, 1)] && marked[mesh.triangles(f, 2)];
}

/// Whether any corner of triangle f is marked.
bool any_corner(const Mesh& mesh, int f, const std::vector<char>& marked) {
  return marked[mesh.triangles(f, 0)] || marked[mesh.triangles(f, 1)] || marked[mesh.triangles(f, 2)];
}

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
void smooth_polished(Vertices& polished, const Vertices& intaglio, const Vertices& directions, const Eigen::VectorXd& offset,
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
      p += (offset[v] - (p - intaglio.row(v)).dot(d)) * d;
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
      tbb::parallel_for(0, m, [&](int i) {
        const Eigen::RowVector3d p = surface.vertices.row(loop[i]);
        const Eigen::RowVector3d q = 0.5 * p + 0.25 * (surface.vertices.row(loop[(i + 1) % m]) + surface.vertices.row(loop[(i + m - 1) % m]));
        next.row(loop[i]) = on_template.closest(q.transpose()).point.transpose();
      });
    }
    // The first ring inside follows, so that no triangle is left thin.
    const Vertices outline_moved = next;
    tbb::parallel_for(0, surface.num_vertices(), [&](int v) {
      if (boundary[v]) return;
      bool near_outline = false;
      for (int w : neighbours[v]) near_outline |= boundary[w] != 0;
      if (!near_outline) return;
      Eigen::RowVector3d centroid = Eigen::RowVector3d::Zero();
      for (int w : neighbours[v]) centroid += outline_moved.row(w);
      centroid /= static_cast<double>(neighbours[v].size());
      next.row(v) = on_template.closest((0.5 * (surface.vertices.row(v) + centroid)).transpose()).point.transpose();
    });
    surface.vertices = next;
  }
}

/// The scan as the plate stage queries it: closest points and the normal facing the oral side.
struct Tissue {
  const Mesh& scan;
  const SurfaceLocator& locator;
  const Vertices& normals;
  const PointIndex& points;  // the scan's vertices
  double facing = 1;  // +1 when the scan's normals face the oral side

  explicit Tissue(const ScanIndex::Parts& index);

  /// The scan vertices within `reach` of the surface `m` (a superset: within reach of a corner
  /// plus the corner's longest edge), in increasing order.
  std::vector<int> points_near(const Mesh& m, double reach) const {
    std::vector<double> longest(m.num_vertices(), 0.0);
    for (int f = 0; f < m.num_triangles(); ++f)
      for (int c = 0; c < 3; ++c) {
        const int a = m.triangles(f, c), b = m.triangles(f, (c + 1) % 3);
        const double l = (m.vertex(a) - m.vertex(b)).norm();
        longest[a] = std::max(longest[a], l);
        longest[b] = std::max(longest[b], l);
      }
    std::vector<std::atomic<char>> flag(scan.num_vertices());
    tbb::parallel_for(0, m.num_vertices(), [&](int v) {
      for (const auto& hit : points.within(m.vertex(v), longest[v] + reach, /*nearest_first=*/false))
        flag[hit.index].store(1, std::memory_order_relaxed);
    });
    std::vector<int> near;
    for (int p = 0; p < scan.num_vertices(); ++p)
      if (flag[p].load(std::memory_order_relaxed)) near.push_back(p);
    return near;
  }

  /// p moved along the tissue normal onto the tangent plane at its closest tissue point (with
  /// `inside_only`, only when it lies inside the tissue); a point farther than `reach` stays, or,
  /// inside the tissue, farther than `inside_reach` (at least `reach`).
  Eigen::Vector3d onto_tissue(const Eigen::Vector3d& p, double reach, bool inside_only, double inside_reach = 0) const {
    const SurfacePoint hit = locator.closest(p);
    if (hit.distance > std::max(reach, inside_reach)) return p;
    const Eigen::Vector3d oral = facing * interpolated_normal(scan, normals, hit);
    const double d = (p - hit.point).dot(oral);
    if (hit.distance > reach && d >= 0) return p;
    return inside_only && d >= 0 ? p : Eigen::Vector3d(p - d * oral);
  }

  /// Signed distance of p from the tissue surface, positive on the oral side, and the closest point.
  double oral_distance(const Eigen::Vector3d& p, Eigen::Vector3d* closest = nullptr) const {
    const SurfacePoint hit = locator.closest(p);
    if (closest) *closest = hit.point;
    return (p - hit.point).dot(facing * interpolated_normal(scan, normals, hit));
  }
};

Tissue::Tissue(const ScanIndex::Parts& index)
    : scan(index.scan), locator(index.locator), normals(index.normals), points(index.points) {}

/// The scan's sides by its pseudo-normals (spatial.h): the volume's field that keeps it out of the
/// tissue, and the side of a point off it.
struct ScanSides {
  Vertices faces, corners;
  std::vector<std::vector<int>> around;
  explicit ScanSides(const Mesh& scan)
      : faces(triangle_normals(scan)), corners(vertex_normals(scan, NormalWeighting::Angle)), around(vertex_triangles(scan)) {}
  Eigen::Vector3d normal(const Mesh& scan, const SurfacePoint& hit) const { return pseudo_normal(scan, faces, corners, around, hit); }
};

constexpr int kMembraneIterations = 100;  // Jacobi sweeps of the membrane beside the bridge
// mm: a volume's left-out triangle with a corner this near the outline of a hole through it (its
// half-width about the centre, and this) is spanned in the next round (span_folds), of
// kPlugRounds at most.
constexpr double kPlugReach = 2.0;
constexpr int kPlugRounds = 2;
// A volume with fewer holes through it may keep the thickness (±10%) over this share less of its
// tissue side than the first volume made (or than the goal), and its ridge go this much deeper
// (mm).
constexpr double kHoleThicknessCost = 0.03;
constexpr double kHoleDepthTolerance = 0.05;
/// Which left-out triangles of a volume span their gap instead (span_folds): those beside the
/// bridge, and those near the holes through an earlier volume.
struct Spanning {
  bool beside_bridge = false;
  std::vector<PlateHole> near_holes;
};

/// Beside the bridge the scan beneath a volume's left-out fold may be the cleft's wall, so that no
/// scan takes the fold's place (append_tissue_beneath) and the plate would have a hole through it
/// there; elsewhere the scan beneath may not meet the kept part within the thickness. The
/// left-out triangles of `surface` that `span` marks are kept instead, as a membrane: their
/// corners that are neither on the bridge (`bridge`, per vertex) nor on a kept triangle move to
/// the mean of their neighbours on the membrane and the kept part (kMembraneIterations Jacobi
/// sweeps, their directions with them), which unfolds them between the bridge, the kept part and
/// the tissue side, and then out of the tissue where they lie in it or nearer than `relief` (not
/// over the scan's edge, nor farther than kSpike from it).
void span_folds(Mesh& surface, Vertices& directions, std::vector<char>& left_out, const std::vector<char>& span,
                const std::vector<char>& bridge, const Tissue& tissue, const std::vector<char>& scan_edge, const ScanSides& sides,
                double relief) {
  const int n = surface.num_vertices(), m = surface.num_triangles();
  std::vector<char> membrane(m, 0), fixed(n, 0), free(n, 0);
  for (int f = 0; f < m; ++f) {
    membrane[f] = left_out[f] && span[f];
    if (!left_out[f])
      for (int c = 0; c < 3; ++c) fixed[surface.triangles(f, c)] = 1;
  }
  for (int f = 0; f < m; ++f)
    if (membrane[f])
      for (int c = 0; c < 3; ++c) {
        const int v = surface.triangles(f, c);
        free[v] = !fixed[v] && !bridge[v];
      }
  std::vector<std::vector<int>> around(n);
  for (int f = 0; f < m; ++f)
    if (membrane[f] || !left_out[f])
      for (int c = 0; c < 3; ++c) {
        const int a = surface.triangles(f, c), b = surface.triangles(f, (c + 1) % 3);
        if (free[a]) around[a].push_back(b);
        if (free[b]) around[b].push_back(a);
      }
  for (int k = 0; k < kMembraneIterations; ++k) {
    const Vertices before = surface.vertices, before_directions = directions;
    for (int v = 0; v < n; ++v) {
      if (!free[v]) continue;
      Eigen::RowVector3d sum = Eigen::RowVector3d::Zero(), direction = Eigen::RowVector3d::Zero();
      for (int w : around[v]) {
        sum += before.row(w);
        direction += before_directions.row(w);
      }
      surface.vertices.row(v) = sum / static_cast<double>(around[v].size());
      if (direction.norm() > 1e-12) directions.row(v) = direction.normalized();
    }
  }
  tbb::parallel_for(0, n, [&](int v) {
    if (!free[v]) return;
    const SurfacePoint hit = tissue.locator.closest(surface.vertex(v));
    if (hit.distance > kSpike || feature_touches(tissue.scan, scan_edge, hit)) return;
    const Eigen::Vector3d out = tissue.facing * sides.normal(tissue.scan, hit);
    if ((surface.vertex(v) - hit.point).dot(out) < relief) surface.vertices.row(v) = hit.point.transpose() + relief * out.transpose();
  });
  for (int f = 0; f < m; ++f)
    if (membrane[f]) left_out[f] = 0;
}

/// The scan's triangles beneath the left-out triangles of `whole`, appended to `source` (the kept
/// ones) as a second piece. A scan vertex is beneath them when its closest point of `whole` lies
/// on a left-out triangle within kSpike that touches no `bridge` vertex (per vertex of `whole`),
/// it is no point of the scan's edge, and it does not lie beneath `source` already; a triangle,
/// when its three corners are. The piece is moved `relief` along the tissue's oral normal and
/// smoothed (below); its vertices take the properties of the closest corner of `whole`, and are
/// seam except where that corner lies on `whole`'s outline (`outline`, per vertex of `whole`).
void append_tissue_beneath(Mesh& source, Vertices& directions, std::vector<char>& seam, const Mesh& whole,
                           const std::vector<char>& left_out, const std::vector<char>& outline, const Tissue& tissue,
                           const std::vector<char>& scan_edge, double relief, int smoothing, const std::vector<char>& bridge) {
  std::vector<int> removed;
  for (int f = 0; f < whole.num_triangles(); ++f)
    if (left_out[f]) removed.push_back(f);
  const std::vector<int> near = tissue.points_near(submesh_by_triangles(whole, removed), kSpike);
  const Mesh& scan = tissue.scan;
  const SurfaceLocator on_whole(whole), on_kept(source);
  const std::vector<std::vector<int>> whole_around = vertex_triangles(whole);
  const EdgeTopology kept_edges = edge_topology(source);
  const std::vector<char> kept_outline = boundary_vertices(source);
  // Beneath the kept piece: its closest point lies inside it, not on its outline.
  auto beneath_kept = [&](const Eigen::Vector3d& p) {
    const SurfacePoint hit = on_kept.closest(p);
    return hit.distance <= kSpike && !on_outline(source, kept_edges, kept_outline, hit);
  };
  // Per scan vertex: the corner of `whole` it takes after (-1: not in the patch).
  std::vector<int> corner(scan.num_vertices(), -1);
  tbb::parallel_for(size_t{0}, near.size(), [&](size_t k) {
    const int p = near[k];
    if (scan_edge[p]) return;
    const SurfacePoint hit = on_whole.closest(scan.vertex(p));
    if (hit.distance > kSpike) return;
    // Beside the bridge the scan beneath may be the cleft's wall, which the plate keeps out of.
    bool beneath = false;
    for (int f : triangles_at(whole, whole_around, hit)) beneath = beneath || (left_out[f] && !any_corner(whole, f, bridge));
    if (!beneath || beneath_kept(scan.vertex(p))) return;
    // The corner of the largest weight; of two as large (the middle of an edge), the first by number.
    int best = whole.triangles(hit.triangle, 0);
    double weight = hit.barycentric[0];
    for (int c = 1; c < 3; ++c) {
      const int v = whole.triangles(hit.triangle, c);
      if (hit.barycentric[c] > weight + kFeatureWeight || (hit.barycentric[c] >= weight - kFeatureWeight && v < best)) {
        best = v;
        weight = std::max(weight, hit.barycentric[c]);
      }
    }
    corner[p] = best;
  });
  std::vector<int> patch_vertex(scan.num_vertices(), -1), patch_triangles;
  for (int f = 0; f < scan.num_triangles(); ++f) {
    bool beneath = true;
    for (int c = 0; c < 3 && beneath; ++c) beneath = corner[scan.triangles(f, c)] >= 0;
    if (beneath) patch_triangles.push_back(f);
  }
  if (patch_triangles.empty()) return;
  const int base = source.num_vertices();
  std::vector<int> added;
  for (int f : patch_triangles)
    for (int c = 0; c < 3; ++c) {
      const int p = scan.triangles(f, c);
      if (patch_vertex[p] >= 0) continue;
      patch_vertex[p] = base + static_cast<int>(added.size());
      added.push_back(p);
    }
  const int m = static_cast<int>(added.size());
  Vertices positions(base + m, 3), oral(base + m, 3);
  positions.topRows(base) = source.vertices;
  oral.topRows(base) = directions;
  for (int k = 0; k < m; ++k) {
    const int p = added[k];
    oral.row(base + k) = tissue.facing * tissue.normals.row(p).normalized();
    positions.row(base + k) = scan.vertices.row(p) + relief * oral.row(base + k);
  }
  Triangles triangles(source.num_triangles() + static_cast<int>(patch_triangles.size()), 3);
  triangles.topRows(source.num_triangles()) = source.triangles;
  for (size_t k = 0; k < patch_triangles.size(); ++k) {
    const int f = patch_triangles[k];
    // Facing the oral side, as the intaglio does.
    const int second = tissue.facing > 0 ? 1 : 2, third = tissue.facing > 0 ? 2 : 1;
    triangles.row(source.num_triangles() + static_cast<int>(k)) << patch_vertex[scan.triangles(f, 0)],
        patch_vertex[scan.triangles(f, second)], patch_vertex[scan.triangles(f, third)];
  }
  for (VertexProperty& property : source.properties)
    for (int k = 0; k < m; ++k) property.values.push_back(whole.property(property.name)->values[corner[added[k]]]);
  source.vertices = std::move(positions);
  source.triangles = std::move(triangles);
  // The scan follows its texture and noise, which the plate's sides would copy (and its rays cross
  // aslant): the patch is smoothed over about kPatchSmoothingReach, and its directions as the
  // plate's offset directions are (`smoothing` iterations at the template's resolution, more on a
  // finer scan). The volume keeps out of the tissue wherever the smoothed patch dips into it.
  {
    double length = 0;
    for (int f : patch_triangles)
      for (int c = 0; c < 3; ++c) length += (scan.vertex(scan.triangles(f, c)) - scan.vertex(scan.triangles(f, (c + 1) % 3))).norm();
    const double edge = length / (3.0 * static_cast<double>(patch_triangles.size()));
    std::vector<char> in_patch(base + m, 0);
    std::fill(in_patch.begin() + base, in_patch.end(), 1);
    const auto around = vertex_neighbours(source);
    for (int k = 0, passes = static_cast<int>(std::lround(std::pow(kPatchSmoothingReach / edge, 2))); k < passes; ++k) {
      const Vertices before = source.vertices;
      for (int v = base; v < base + m; ++v) {
        Eigen::RowVector3d centroid = Eigen::RowVector3d::Zero();
        for (int w : around[v]) centroid += before.row(w);
        source.vertices.row(v) = 0.5 * before.row(v) + 0.5 * centroid / static_cast<double>(around[v].size());
      }
    }
    // Where the smoothed patch dips into the tissue (over a bump, a convex crest), it comes out
    // onto it: the volume's tissue side is then the patch's smooth offset, not the scan's noise.
    tbb::parallel_for(base, base + m, [&](int v) {
      source.vertices.row(v) = tissue.onto_tissue(source.vertex(v), 0, true, kSpike).transpose();
    });
    const Vertices smoothed = vertex_normals(source, NormalWeighting::Area);
    for (int v = base; v < base + m; ++v) oral.row(v) = smoothed.row(v);  // the patch faces the oral side
    smooth_directions(oral, around,
                      static_cast<int>(std::lround(smoothing * std::pow(kPlateReferenceEdge / edge, 2))), &in_patch);
  }
  directions = std::move(oral);
  for (int k = 0; k < m; ++k) seam.push_back(!outline[corner[added[k]]]);
}

/// The closed shell from its two sides: the intaglio reversed (facing the tissue), the polished
/// side, and along every outline loop a rounded rim (a half circle from one side to the other);
/// outward oriented.
struct Shell {
  const Mesh* surface;  // topology of both sides
  std::vector<std::vector<int>> loops;
  int segments;
  const Tissue* tissue;  // the rim keeps off it

  /// How far the rim may bulge beyond the outline at each loop vertex, as a fraction of the half
  /// thickness: the largest of 1, ¾, ½, ¼, ⅛ at which no rim point enters the tissue, then the
  /// smallest within two neighbours along the loop, so that the rim narrows smoothly.
  std::vector<double> bulges(const std::vector<int>& loop, const Vertices& intaglio, const Vertices& polished) const {
    const int k = static_cast<int>(loop.size());
    std::vector<double> fraction(k, 1.0);
    tbb::parallel_for(0, k, [&](int i) {
      for (double f : {1.0, 0.75, 0.5, 0.25, 0.125}) {
        fraction[i] = f;
        bool clear = true;
        for (int s = 1; s < segments && clear; ++s) clear = tissue->oral_distance(rim_point(loop, i, s, intaglio, polished, f)) >= 0;
        if (clear) break;
      }
    });
    std::vector<double> smooth(k);
    for (int i = 0; i < k; ++i) {
      smooth[i] = fraction[i];
      for (int j = -2; j <= 2; ++j) smooth[i] = std::min(smooth[i], fraction[((i + j) % k + k) % k]);
    }
    return smooth;
  }

  /// Point s of the half circle (flattened outward to `bulge`) from loop vertex i's intaglio
  /// point to its polished point.
  Eigen::Vector3d rim_point(const std::vector<int>& loop, int i, int s, const Vertices& intaglio, const Vertices& polished,
                            double bulge) const {
    const int k = static_cast<int>(loop.size());
    const int v = loop[i];
    const Eigen::Vector3d a = intaglio.row(v).transpose(), b = polished.row(v).transpose();
    const Eigen::Vector3d d = (b - a).normalized();
    const Eigen::Vector3d tangent = (intaglio.row(loop[(i + 1) % k]) - intaglio.row(loop[(i + k - 1) % k])).transpose().normalized();
    // The surface lies to the left of its boundary, seen from the normal side: outward is right.
    Eigen::Vector3d outward = tangent.cross(d);
    outward = (outward - outward.dot(d) * d).normalized();
    const double radius = 0.5 * (b - a).norm();
    const double angle = M_PI * s / segments;
    return 0.5 * (a + b) + radius * (-std::cos(angle) * d + bulge * std::sin(angle) * outward);
  }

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
      const std::vector<double> bulge = tissue ? bulges(loop, intaglio, polished) : std::vector<double>(k, 1.0);
      for (int i = 0; i < k; ++i) {
        ring[0][i] = loop[i];
        ring[segments][i] = loop[i] + n;
        for (int s = 1; s < segments; ++s) {
          ring[s][i] = static_cast<int>(vertices.size());
          vertices.push_back(rim_point(loop, i, s, intaglio, polished, bulge[i]));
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
    orient_consistently(solid);
    if (signed_volume(solid) < 0) solid.triangles.col(1).swap(solid.triangles.col(2));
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

/// How far scan points stand through the surface towards the oral side (mm), as the largest depth
/// over each vertex; only where a triangle that `counts` accepts holds the closest point, only scan
/// points among `near` within `reach` of the surface and beneath it (their closest point lies
/// nearly straight below them: tissue beyond the outline or across the vestibule is not what the
/// plate rests on).
///
/// A point's closest point lies inside a triangle, on an edge or on a corner, and the depth goes to
/// the corners of that feature only, measured along its normal (a corner's: angle-weighted; an
/// edge's: the mean of its two triangles'). On an edge or a corner every triangle there is as close,
/// and which one the search returns is round-off's choice: a rule by triangle would make the plate
/// jump by hundredths of a millimetre for a change of the registration in the last bit.
template <typename Counts>
std::vector<double> tissue_through(const Mesh& current, const std::vector<int>& near, const Tissue& tissue, double reach,
                                   const Counts& counts) {
  const SurfaceLocator on_plate(current);
  const Vertices face_oral = triangle_normals(current);
  const Vertices corner_oral = vertex_normals(current, NormalWeighting::Angle);
  const std::vector<std::vector<int>> around = vertex_triangles(current);
  // The closest points in parallel (the locator's queries are thread-safe), then the maxima in
  // order: the same result on any number of threads.
  struct Through {
    std::array<int, 3> corners{-1, -1, -1};
    double depth = 0;
  };
  const int m = static_cast<int>(near.size());
  std::vector<Through> through(m);
  tbb::parallel_for(0, m, [&](int k) {
    const Eigen::Vector3d p = tissue.scan.vertex(near[k]);
    const SurfacePoint hit = on_plate.closest(p);
    if (hit.distance > reach) return;
    const FeatureCorners corners = feature_corners(current, hit);
    const int feature = corners.count;
    if (feature == 0) return;  // a degenerate triangle
    Through t;
    t.corners = corners.corners;
    const std::vector<int> at = triangles_at(current, around, hit);
    if (std::none_of(at.begin(), at.end(), counts)) return;
    Eigen::Vector3d normal = Eigen::Vector3d::Zero();
    if (feature == 3) {
      normal = face_oral.row(hit.triangle).transpose();
    } else if (feature == 1) {
      normal = corner_oral.row(t.corners[0]).transpose();
    } else {
      for (int f : at) normal += face_oral.row(f).transpose();
      if (!(normal.norm() > 1e-12)) return;  // two triangles folded flat onto each other
      normal.normalize();
    }
    const double d = (p - hit.point).dot(normal);
    if (d <= 0 || d < 0.8 * hit.distance) return;
    t.depth = d;
    through[k] = t;
  });
  std::vector<double> depth(current.num_vertices(), 0.0);
  for (const Through& t : through)
    for (int v : t.corners)
      if (v >= 0) depth[v] = std::max(depth[v], t.depth);
  return depth;
}

/// Lifts the `movable` corners of the triangles `counts` accepts along their oral normals until no
/// scan point among `near` stands through them by more than `tolerance` (at most `passes` passes).
///
/// After the first pass only the points near what was lifted are looked at again: elsewhere the
/// surface has not moved, so what stood through it there has been lifted already.
template <typename Counts>
void lift_clear(Vertices& positions, const Mesh& surface, const std::vector<int>& near, const Tissue& tissue, double reach,
                double tolerance, const std::vector<char>& movable, const Counts& counts, int passes = 4) {
  if (near.empty()) return;
  Mesh current = surface;
  std::vector<int> active = near;
  std::vector<char> lifted(surface.num_vertices());
  for (int pass = 0; pass < passes; ++pass) {
    current.vertices = positions;
    const Vertices oral = vertex_normals(current, NormalWeighting::Angle);
    const std::vector<double> through = tissue_through(current, active, tissue, reach, counts);
    for (int v = 0; v < current.num_vertices(); ++v) lifted[v] = movable[v] && through[v] > tolerance;
    if (std::find(lifted.begin(), lifted.end(), 1) == lifted.end()) break;
    tbb::parallel_for(0, current.num_vertices(), [&](int v) {
      if (!lifted[v]) return;
      // Along the tissue's normal where the surface's own leans far from it (a crease), which
      // would push the vertex into the tissue beside it.
      Eigen::RowVector3d direction = oral.row(v);
      const SurfacePoint hit = tissue.locator.closest(positions.row(v).transpose());
      const Eigen::RowVector3d away = tissue.facing * interpolated_normal(tissue.scan, tissue.normals, hit).transpose();
      if (direction.dot(away) < 0.5) direction = away;
      positions.row(v) += through[v] * direction;
    });
    if (pass + 1 == passes) break;
    // The points within reach of the triangles next to a lifted vertex, where they are now.
    std::vector<char> ring = lifted;
    for (int f = 0; f < surface.num_triangles(); ++f)
      if (any_corner(surface, f, lifted))
        for (int c = 0; c < 3; ++c) ring[surface.triangles(f, c)] = 1;
    std::vector<int> moved;
    for (int f = 0; f < surface.num_triangles(); ++f)
      if (any_corner(surface, f, ring)) moved.push_back(f);
    current.vertices = positions;
    const std::vector<int> around = tissue.points_near(submesh_by_triangles(current, moved), reach);
    std::vector<int> next;
    std::set_intersection(around.begin(), around.end(), near.begin(), near.end(), std::back_inserter(next));
    active.swap(next);
  }
}

/// The stretches of the outline that cross the cleft: runs of consecutive bridge vertices along an
/// outline loop, with the tissue-side vertex before and after each run, and arc length along it.
struct OutlineRun {
  int before = -1, after = -1;  // tissue-side loop vertices at either end
  std::vector<int> vertices;    // the bridge's outline vertices, in loop order
  bool straight = false;        // it crosses the cleft nearly straight (not bclp's way round the premaxilla)
};

/// Arc length along a run, from its tissue-side start.
std::vector<double> run_arc(const OutlineRun& run, const Vertices& positions) {
  std::vector<double> s;
  int previous = run.before;
  double total = 0;
  for (int v : run.vertices) {
    total += (positions.row(v) - positions.row(previous)).norm();
    s.push_back(total);
    previous = v;
  }
  return s;
}

std::vector<OutlineRun> outline_runs(const std::vector<std::vector<int>>& loops, const std::vector<char>& bridge,
                                     const Vertices& positions) {
  std::vector<OutlineRun> runs;
  for (const auto& loop : loops) {
    const int m = static_cast<int>(loop.size());
    int start = -1;
    for (int i = 0; i < m; ++i)
      if (!bridge[loop[i]]) start = i;
    if (start < 0) continue;  // the whole loop crosses the cleft: no tissue to hold on to
    OutlineRun run;
    for (int k = 1; k <= m; ++k) {
      const int v = loop[(start + k) % m];
      if (bridge[v]) {
        if (run.vertices.empty()) run.before = loop[(start + k - 1) % m];
        run.vertices.push_back(v);
      } else if (!run.vertices.empty()) {
        run.after = v;
        const double length = run_arc(run, positions).back() + (positions.row(v) - positions.row(run.vertices.back())).norm();
        run.straight = length <= kStraightRun * (positions.row(v) - positions.row(run.before)).norm();
        runs.push_back(run);
        run = {};
      }
    }
  }
  return runs;
}


/// Where the outline crosses the cleft, the registered positions (no data there: they only follow
/// the template's stiffness) make a ragged edge; it becomes the cubic (Hermite) curve that leaves
/// the tissue on either side along the outline's own direction (where the crossing is nearly straight).
void fair_outline_runs(Vertices& positions, const std::vector<OutlineRun>& runs,
                       const std::vector<std::vector<int>>& neighbours_on_loop, const Vertices& oral) {
  for (const OutlineRun& run : runs) {
    const std::vector<double> s = run_arc(run, positions);
    const double length = s.back() + (positions.row(run.after) - positions.row(run.vertices.back())).norm();
    const Eigen::RowVector3d p0 = positions.row(run.before), p1 = positions.row(run.after);
    // Only a run that crosses the cleft nearly straight: one that bends round (bclp's outline
    // around the premaxilla) keeps its course.
    if (!run.straight) continue;
    // Tangents from the tissue-side neighbours of the ends.
    auto outer = [&](int end, int inner) {
      for (int w : neighbours_on_loop[end])
        if (w != inner) return w;
      return end;
    };
    const int a = outer(run.before, run.vertices.front()), b = outer(run.after, run.vertices.back());
    Eigen::RowVector3d t0 = p0 - positions.row(a), t1 = positions.row(b) - p1;
    if (t0.norm() < 1e-9 || t1.norm() < 1e-9) continue;
    t0 = t0.normalized() * length;
    t1 = t1.normalized() * length;
    // Where the tissue at an end falls away into the cleft, its tangent points into the cleft and
    // the curve would dive: it never goes deeper than the straight line between the ends.
    Eigen::RowVector3d up = oral.row(run.before) + oral.row(run.after);
    up = up.norm() > 1e-9 ? Eigen::RowVector3d(up.normalized()) : Eigen::RowVector3d::Zero();
    for (size_t k = 0; k < run.vertices.size(); ++k) {
      const double t = s[k] / length, t2 = t * t, t3 = t2 * t;
      Eigen::RowVector3d p = (2 * t3 - 3 * t2 + 1) * p0 + (t3 - 2 * t2 + t) * t0 + (-2 * t3 + 3 * t2) * p1 + (t3 - t2) * t1;
      const double below = (p - ((1 - t) * p0 + t * p1)).dot(up);
      if (below < 0) p -= below * up;
      positions.row(run.vertices[k]) = p;
    }
  }
}

/// One-sided fairing (DESIGN §4: the bridge "must stay on the oral side and never dip into the
/// cleft"): where the faired bridge lies closer than `clearance` to the tissue, or inside it, or
/// where tissue stands through its triangles, it is pushed out along its oral normal, and the push
/// is spread smoothly over the rest of the bridge (a biharmonic fill of the displacement, zero
/// where the bridge meets the plate).
Vertices keep_bridge_oral(const Mesh& surface, Vertices positions, const std::vector<char>& bridge,
                          const std::vector<char>& on_outline, const std::vector<OutlineRun>& runs, const Tissue& tissue,
                          double clearance) {
  const int n = surface.num_vertices();
  // Triangles between the bridge and the seated tissue are lifted with the tissue side.
  auto on_bridge = [&](int f) {
    return all_corners(surface, f, bridge);
  };
  std::vector<int> near;
  {
    std::vector<int> kept;
    for (int f = 0; f < surface.num_triangles(); ++f)
      if (on_bridge(f)) kept.push_back(f);
    Mesh placed = surface;
    placed.vertices = positions;
    near = tissue.points_near(submesh_by_triangles(placed, kept), 2 * kReach);
  }
  // Each bridge vertex's signed distance from the tissue where it was last measured. The distance
  // changes by at most as much as the vertex moves, so a vertex still farther from the tissue
  // than the clearance, by more than it has moved, needs no new query.
  std::vector<double> measured(n, 0.0);
  Vertices measured_at = positions;
  std::vector<char> unmeasured(bridge);
  // The pushes go along the oral normals of the bridge as it came in (a smooth fill): normals of
  // the pushed bridge tilt at each bump and would push its neighbours sideways into the tissue
  // (a vomer's flank) rather than out of it.
  Vertices oral;
  {
    Mesh filled = surface;
    filled.vertices = positions;
    oral = vertex_normals(filled, NormalWeighting::Area);
  }
  for (int pass = 0; pass < 8; ++pass) {
    Mesh current = surface;
    current.vertices = positions;
    const std::vector<double> through = tissue_through(current, near, tissue, kReach, on_bridge);
    Eigen::MatrixXd push = Eigen::MatrixXd::Zero(n, 3);
    // Bridge vertices on the outline can be pushed but are no unknowns of the spreading fill.
    std::vector<char> spread(n, 0);
    for (int v = 0; v < n; ++v) spread[v] = bridge[v] && !on_outline[v];
    tbb::parallel_for(0, n, [&](int v) {
      if (!bridge[v]) return;
      const double moved = (positions.row(v) - measured_at.row(v)).norm();
      if (!unmeasured[v] && measured[v] - moved > clearance) return;
      measured[v] = tissue.oral_distance(positions.row(v).transpose());
      measured_at.row(v) = positions.row(v);
      unmeasured[v] = 0;
    });
    int pushed = 0;
    for (int v = 0; v < n; ++v) {
      if (!bridge[v]) continue;
      // At least the clearance where no new query was needed: no push from the distance.
      const double d = measured_at.row(v) == positions.row(v) ? measured[v] : clearance;
      const double need = std::max(clearance - d, through[v] > 0 ? through[v] + clearance : 0.0);
      // Pushes of a few hundredths are left: a vertex pushed along a normal that nearly follows
      // the tissue gains only that much per pass.
      if (need <= kBridgeSettled) continue;
      push.row(v) = need * oral.row(v);
      spread[v] = 0;
      ++pushed;
    }
    if (!pushed) break;
    // Along the outline the pushes are spread to a smooth envelope (a bump 3 mm wide around each),
    // so that the edge of the bridge rises smoothly and the rim does not fold.
    for (const OutlineRun& run : runs) {
      if (!run.straight) continue;
      const std::vector<double> arc = run_arc(run, positions);
      std::vector<double> need(run.vertices.size()), envelope(run.vertices.size(), 0.0);
      for (size_t k = 0; k < run.vertices.size(); ++k) need[k] = push.row(run.vertices[k]).norm();
      for (size_t k = 0; k < run.vertices.size(); ++k)
        for (size_t j = 0; j < run.vertices.size(); ++j) {
          const double u = (arc[k] - arc[j]) / kOutlinePushWidth;
          if (std::abs(u) < 1) envelope[k] = std::max(envelope[k], need[j] * (1 - u * u) * (1 - u * u));
        }
      for (size_t k = 0; k < run.vertices.size(); ++k) {
        const int v = run.vertices[k];
        if (envelope[k] <= need[k] || envelope[k] < 1e-4) continue;
        push.row(v) = envelope[k] * oral.row(v);
        spread[v] = 0;
      }
    }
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

/// The plate's own bridge (the faired vertices: the registered cleft and where repairs widened
/// it) as the vertex property "bridge" (1 on it, 0 off it).
void mark_bridge(Mesh& surface, const std::vector<char>& faired) {
  surface.set_property("bridge", PropertyType::UInt8, std::vector<double>(faired.begin(), faired.end()));
}

/// The scan points within `reach` of the triangles with a corner among `marked`.
std::vector<int> points_near_marked(const Mesh& surface, const Vertices& positions, const std::vector<char>& marked,
                                    const Tissue& tissue, double reach) {
  std::vector<int> around;
  for (int f = 0; f < surface.num_triangles(); ++f)
    if (any_corner(surface, f, marked)) around.push_back(f);
  if (around.empty()) return {};
  Mesh current = surface;
  current.vertices = positions;
  return tissue.points_near(submesh_by_triangles(current, around), reach);
}

/// Seats the tissue side on the scan: each listed vertex within `reach` of the tissue moves onto it,
/// then the intaglio is lifted off wherever scan points (noise, a convex crest between plate
/// vertices) stand through its triangles, so that the plate nowhere enters the tissue by more than
/// `tolerance`. Only triangles whose corners are all seated are lifted.
///
/// With `redo`, the other vertices are seated already (`positions` holds them where they rest):
/// only the `redo` vertices move onto the tissue, and only the tissue near their triangles is
/// looked at.
void seat_on_tissue(Vertices& positions, const Mesh& surface, const std::vector<char>& seated, const Tissue& tissue,
                    double reach, double tolerance, const std::vector<char>* redo = nullptr) {
  const int n = surface.num_vertices();
  // Along the tissue normal only, onto the tissue's tangent plane: no vertex slides along the
  // surface, so seating folds nothing.
  // A vertex that the registration left inside the tissue comes out from deeper than `reach`.
  tbb::parallel_for(0, n, [&](int v) {
    if (!seated[v] || (redo && !(*redo)[v])) return;
    positions.row(v) = tissue.onto_tissue(positions.row(v).transpose(), reach, false, kInsideReach).transpose();
  });
  lift_clear(positions, surface, points_near_marked(surface, positions, redo ? *redo : seated, tissue, reach), tissue,
             reach, tolerance, seated, [&](int f) { return any_corner(surface, f, seated); });
}

/// Blocks out the hollows of the tissue side that are tighter than a ball of `radius`: each
/// movable vertex rises along its normal smoothed `smoothing` times (so that neighbours in a
/// corner rise side by side rather than across each other) until a ball of that radius, which it
/// touches from the oral side, meets the surface as it came in nowhere else. That is the closing
/// of the tissue by the ball, sampled at the vertices: pits, grooves and the tight corners of a
/// vault are bridged at the ball's curvature; flat, convex and wider hollow parts stay where they
/// are. The ball's centre is tried along the vertex's own normal (so that a bent convex part,
/// where the smoothed normal leans off it, does not rise) and along the smoothed one (the one
/// that fits in a corner). Vertices rise by at most `radius`, less kBlockOutNoise. Returns each
/// rise.
std::vector<double> block_out(const Mesh& surface, Vertices& positions, const std::vector<char>& movable, double radius,
                              const std::vector<std::vector<int>>& neighbours, int smoothing) {
  const int n = surface.num_vertices();
  Mesh current = surface;
  current.vertices = positions;
  const Vertices normals = vertex_normals(current, NormalWeighting::Angle);
  Vertices up = normals;
  smooth_directions(up, neighbours, smoothing);
  const SurfaceLocator locator(current);
  std::vector<double> rise(n, 0.0);
  const double tolerance = 1e-3 * radius;
  tbb::parallel_for(0, n, [&](int v) {
    if (!movable[v]) return;
    const Eigen::Vector3d p = current.vertex(v), along = up.row(v).transpose(), normal = normals.row(v).transpose();
    // The ball's distance from the surface grows by at most as much as the ball moves: each step
    // of the shortfall stays below the rise needed.
    double r = 0;
    for (int step = 0; step < 64 && r < radius; ++step) {
      const Eigen::Vector3d x = p + r * along;
      const double gap = std::max(locator.closest(x + radius * along).distance, locator.closest(x + radius * normal).distance);
      if (gap >= radius - tolerance) break;
      r += radius - gap;
    }
    rise[v] = std::max(0.0, std::min(r, radius) - kBlockOutNoise);
  });
  for (int v = 0; v < n; ++v) positions.row(v) += rise[v] * up.row(v);
  return rise;
}

/// The outlines of the tissue side inside the plate's own: where the rest of the solid across
/// them is the oral side's piece (the oral side, the outer rim and the holes' rims are one piece;
/// a pit in the tissue side is capped by a piece of its own). Each piece of the tissue side has an
/// outline of its own, its longest (the plate's, or an island's on a rim), which is left out
/// unless `islands`, where only the plate's is. Centre, length and widest chord; the widest first.
std::vector<PlateHole> inner_outlines(const Plate& plate, bool islands) {
  const Mesh& side = plate.intaglio;
  const std::vector<std::vector<int>> loops = boundary_loops(side);
  if (loops.size() < 2) return {};
  // The tissue side's triangles in the solid (its vertices are the solid's, copied).
  std::map<std::array<double, 3>, int> solid_vertex;
  for (int v = 0; v < plate.solid.num_vertices(); ++v)
    solid_vertex.emplace(std::array<double, 3>{plate.solid.vertices(v, 0), plate.solid.vertices(v, 1), plate.solid.vertices(v, 2)}, v);
  std::vector<int> in_solid(side.num_vertices(), -1);
  for (int v = 0; v < side.num_vertices(); ++v) {
    const auto it = solid_vertex.find({side.vertices(v, 0), side.vertices(v, 1), side.vertices(v, 2)});
    if (it != solid_vertex.end()) in_solid[v] = it->second;
  }
  const EdgeTopology topology = edge_topology(plate.solid);
  std::map<std::array<int, 3>, int> solid_triangle;
  for (int f = 0; f < plate.solid.num_triangles(); ++f) {
    std::array<int, 3> corners{plate.solid.triangles(f, 0), plate.solid.triangles(f, 1), plate.solid.triangles(f, 2)};
    std::sort(corners.begin(), corners.end());
    solid_triangle.emplace(corners, f);
  }
  std::vector<char> tissue(plate.solid.num_triangles(), 0);
  for (int f = 0; f < side.num_triangles(); ++f) {
    std::array<int, 3> corners{in_solid[side.triangles(f, 0)], in_solid[side.triangles(f, 1)], in_solid[side.triangles(f, 2)]};
    std::sort(corners.begin(), corners.end());
    if (const auto it = solid_triangle.find(corners); it != solid_triangle.end()) tissue[it->second] = 1;
  }
  // The rest of the solid in connected pieces: the oral side with the rims about the outline and
  // the holes is the largest; a piece apart from it caps a pit in the tissue side.
  std::vector<int> piece(plate.solid.num_triangles(), -1);
  std::vector<double> piece_area;
  const Eigen::VectorXd areas = triangle_areas(plate.solid);
  for (int start = 0; start < plate.solid.num_triangles(); ++start) {
    if (tissue[start] || piece[start] >= 0) continue;
    const int id = static_cast<int>(piece_area.size());
    piece_area.push_back(0);
    std::vector<int> stack{start};
    piece[start] = id;
    while (!stack.empty()) {
      const int f = stack.back();
      stack.pop_back();
      piece_area[id] += areas[f];
      for (int e : topology.triangle_edges[f])
        for (int g : topology.edge_triangles[e])
          if (!tissue[g] && piece[g] < 0) piece[g] = id, stack.push_back(g);
    }
  }
  const int oral = static_cast<int>(std::max_element(piece_area.begin(), piece_area.end()) - piece_area.begin());
  std::map<std::array<int, 2>, int> edge_of;
  for (int e = 0; e < topology.num_edges(); ++e) edge_of.emplace(topology.edges[e], e);
  int pieces = 0;
  const std::vector<int> side_piece = connected_components(side, &pieces);
  std::vector<int> piece_of_vertex(side.num_vertices(), -1);
  for (int f = 0; f < side.num_triangles(); ++f)
    for (int c = 0; c < 3; ++c) piece_of_vertex[side.triangles(f, c)] = side_piece[f];
  std::vector<PlateHole> holes;
  std::vector<int> hole_piece;
  std::vector<double> outline(pieces, 0.0);
  for (const std::vector<int>& loop : loops) {
    PlateHole hole;
    bool through = false;
    for (size_t k = 0; k < loop.size(); ++k) {
      const int a = loop[k], b = loop[(k + 1) % loop.size()];
      const Eigen::Vector3d p = side.vertex(a);
      hole.centre += p / static_cast<double>(loop.size());
      hole.outline_mm += (side.vertex(b) - p).norm();
      for (size_t j = k + 1; j < loop.size(); ++j) hole.width_mm = std::max(hole.width_mm, (side.vertex(loop[j]) - p).norm());
      if (in_solid[a] < 0 || in_solid[b] < 0) continue;
      const auto e = edge_of.find({std::min(in_solid[a], in_solid[b]), std::max(in_solid[a], in_solid[b])});
      if (e == edge_of.end()) continue;
      for (int g : topology.edge_triangles[e->second]) through = through || (!tissue[g] && piece[g] == oral);
    }
    const int piece_here = piece_of_vertex[loop.front()];
    outline[piece_here] = std::max(outline[piece_here], hole.outline_mm);
    if (through) holes.push_back(hole), hole_piece.push_back(piece_here);
  }
  const double plate_outline = *std::max_element(outline.begin(), outline.end());
  std::vector<PlateHole> inner;
  for (size_t k = 0; k < holes.size(); ++k)
    if (holes[k].outline_mm < (islands ? plate_outline : outline[hole_piece[k]])) inner.push_back(holes[k]);
  holes = std::move(inner);
  std::sort(holes.begin(), holes.end(), [](const PlateHole& a, const PlateHole& b) { return a.width_mm > b.width_mm; });
  return holes;
}

/// The intaglio as `make_plate`'s fairing made it, with what it was made from (a repair round
/// makes it again from these where they changed).
struct Made {
  Vertices registered, fill, bridge, intaglio;
  std::vector<char> faired, relaxed;
};

}  // namespace

/// The tissue side as the first fairing made it (before the repairs), with what it was made from.
struct PlateMemo::Start {
  // From: the scan, the registered template's face set, and the options that the tissue side reads.
  const ScanIndex* index = nullptr;
  std::vector<int> faces;
  Vertices registered;
  int outline_smoothing = 0;
  double bridge_clearance = 0;
  // Made: the surface cut and its outline smoothed (its vertices as faired), the iteration scale
  // of its resolution, the scan's facing, the outline's cleft crossings and the fairing.
  Mesh surface;
  double cut_away_mm2 = 0, resolution = 1, facing = 1;
  std::vector<OutlineRun> runs;
  Made made;

  bool made_from(const ScanIndex* i, const std::vector<int>& f, const Mesh& r, const PlateOptions& o) const {
    return index == i && faces == f && outline_smoothing == o.outline_smoothing && bridge_clearance == o.bridge_clearance &&
           registered.rows() == r.vertices.rows() && registered == r.vertices;
  }
};

PlateMemo::PlateMemo() = default;
PlateMemo::~PlateMemo() = default;

Plate make_plate(const Template& t, const Mesh& registered, const Mesh& scan, const PlateOptions& options,
                 const ScanIndex* index, PlateMemo* memo) {
  if (!(options.thickness >= 0.5 && options.thickness <= 5.0))
    throw InputError("the plate thickness must lie between 0.5 and 5 mm");
  Plate plate;
  const std::vector<int>& faces = options.include_premaxilla ? t.plate_faces_with_premaxilla : t.plate_faces;
  std::optional<ScanIndex> own_index;
  if (!index) index = &own_index.emplace(scan);
  assert(&index->parts().scan == &scan);
  std::shared_ptr<const PlateMemo::Start> reused;
  if (memo) {
    const std::lock_guard<std::mutex> lock(memo->mutex_);
    if (memo->start_ && memo->start_->made_from(index, faces, registered, options)) reused = memo->start_;
  }
  Mesh surface;
  double resolution = 1;
  plate.tissue_side_reused = reused != nullptr;
  if (reused) {
    surface = reused->surface;
    plate.cut_away_mm2 = reused->cut_away_mm2;
    resolution = reused->resolution;
  } else {
    surface = submesh_by_triangles(registered, faces);
    // Spikes: tissue-side parts that the registration left standing more than kSpike off the scan
    // where the scan has surface (not over a hole or beyond its edge, where the template only
    // follows its stiffness) are cut away rather than made.
    {
      const auto* region = surface.property("region");
      const std::vector<char>& scan_edge = index->parts().edge;
      std::vector<char> spike(surface.num_vertices(), 0);
      tbb::parallel_for(0, surface.num_vertices(), [&](int v) {
        if (region && static_cast<Region>(static_cast<int>(region->values[v])) == Region::Cleft) return;
        const SurfacePoint hit = index->locator().closest(surface.vertex(v));
        if (hit.distance <= kSpike) return;
        if (feature_touches(scan, scan_edge, hit)) return;
        spike[v] = 1;
      });
      std::vector<int> kept;
      for (int f = 0; f < surface.num_triangles(); ++f)
        if (!any_corner(surface, f, spike)) kept.push_back(f);
      if (static_cast<int>(kept.size()) < surface.num_triangles()) {
        const double before = surface_area(surface);
        surface = submesh_by_triangles(surface, kept);
        plate.cut_away_mm2 = before - surface_area(surface);
      }
    }
    remove_nonmanifold_fans(surface);
    keep_largest_component(surface);
    if (surface.num_triangles() == 0) throw InputError("the plate face set is empty");
    // Iteration counts for this template's resolution: diffusion over k steps of edge h reaches
    // about h·√k, so k grows with 1/h².
    resolution = std::pow(kPlateReferenceEdge / mean_edge_length(surface), 2);
    smooth_outline(surface, registered, static_cast<int>(std::lround(options.outline_smoothing * resolution)));
  }
  auto iterations = [&](int k) { return static_cast<int>(std::lround(k * resolution)); };
  auto rings = [&](int k) { return static_cast<int>(std::lround(k * std::sqrt(resolution))); };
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
  grow(near_outline, neighbours, rings(3));
  // The scan's facing: the registered tissue side lies on it, so its normals decide.
  Tissue tissue(index->parts());
  if (reused) {
    tissue.facing = reused->facing;
  } else {
    const Vertices oral = vertex_normals(surface, NormalWeighting::Area);
    std::vector<double> agree(n, 0.0);
    tbb::parallel_for(0, n, [&](int v) {
      if (faired[v]) return;
      const SurfacePoint hit = tissue.locator.closest(surface.vertex(v));
      agree[v] = interpolated_normal(scan, tissue.normals, hit).dot(oral.row(v).transpose());
    });
    double agreement = 0;  // summed in order: the same on any number of threads
    for (double a : agree) agreement += a;
    tissue.facing = agreement >= 0 ? 1.0 : -1.0;
  }
  // Where the outline crosses the cleft it is made a smooth curve from tissue to tissue.
  const auto loops = boundary_loops(surface);
  std::vector<std::vector<int>> neighbours_on_loop(n);
  for (const auto& loop : loops)
    for (size_t i = 0; i < loop.size(); ++i) {
      neighbours_on_loop[loop[i]].push_back(loop[(i + 1) % loop.size()]);
      neighbours_on_loop[loop[i]].push_back(loop[(i + loop.size() - 1) % loop.size()]);
    }
  std::vector<OutlineRun> runs;
  if (reused) {
    runs = reused->runs;
    registered_positions = reused->made.registered;
  } else {
    runs = outline_runs(loops, faired, registered_positions);
    fair_outline_runs(registered_positions, runs, neighbours_on_loop, vertex_normals(surface, NormalWeighting::Area));
  }
  std::vector<char> relaxed(n, 0);  // vertices that kept folding through a repair round
  // The intaglio: the bridge faired over the cleft, the rest seated on the tissue.
  //
  // A repair round changes what the intaglio is made from in a few places. The bridge is made
  // again only when its own inputs changed (its fill reaches two rings beyond it), and then,
  // over the same bridge, from the last pushes out of the tissue on the new fill; on the tissue,
  // only the changed vertices and the ring around them are seated again.
  std::optional<Made> made;
  if (reused) made = reused->made;
  auto fair = [&] {
    std::vector<char> changed(n, 1);
    if (made)
      for (int v = 0; v < n; ++v)
        changed[v] = made->faired[v] != faired[v] || made->relaxed[v] != relaxed[v] ||
                     registered_positions.row(v) != made->registered.row(v);
    std::vector<char> bridge_inputs = faired;
    grow(bridge_inputs, neighbours, 2);
    bool bridge_changed = !made;
    for (int v = 0; v < n && !bridge_changed; ++v) bridge_changed = changed[v] && bridge_inputs[v];
    Vertices fill, positions;
    if (bridge_changed) {
      fill = biharmonic_fill(surface, registered_positions, interior(faired), FairingWeights::Uniform);
      Vertices start = fill;
      if (made && made->faired == faired) start += made->bridge - made->fill;
      positions = keep_bridge_oral(surface, start, faired, on_boundary, runs, tissue, options.bridge_clearance);
    } else {
      fill = made->fill;
      positions = made->bridge;
    }
    for (int v = 0; v < n; ++v)
      if (!faired[v]) positions.row(v) = registered_positions.row(v);
    const Vertices bridge = positions;
    std::vector<char> seated(n);
    for (int v = 0; v < n; ++v) seated[v] = !faired[v] && !relaxed[v];
    if (made) {
      if (bridge_changed)
        for (int v = 0; v < n; ++v) changed[v] = changed[v] || (faired[v] && bridge.row(v) != made->bridge.row(v));
      std::vector<char> redo = changed;
      grow(redo, neighbours, 1);
      for (int v = 0; v < n; ++v)
        if (seated[v] && !redo[v]) positions.row(v) = made->intaglio.row(v);
      seat_on_tissue(positions, surface, seated, tissue, kReach, kPenetrationTolerance, &redo);
    } else {
      seat_on_tissue(positions, surface, seated, tissue, kReach, kPenetrationTolerance);
    }
    // Where the intaglio kept folding, it is relaxed: each vertex towards the mean of its
    // neighbours (along the outline, of its outline neighbours).
    for (int k = 0, relaxing = iterations(20); k < relaxing; ++k) {
      const Vertices before = positions;
      for (int v = 0; v < n; ++v) {
        if (!relaxed[v]) continue;
        const auto& around = on_boundary[v] ? neighbours_on_loop[v] : neighbours[v];
        Eigen::RowVector3d centroid = Eigen::RowVector3d::Zero();
        for (int w : around) centroid += before.row(w);
        positions.row(v) = 0.5 * before.row(v) + 0.5 * centroid / static_cast<double>(around.size());
      }
    }
    // Relaxed vertices left inside the tissue come out onto it along its normal, and are lifted
    // where tissue stands through their triangles, like seated ones.
    tbb::parallel_for(0, n, [&](int v) {
      if (relaxed[v]) positions.row(v) = tissue.onto_tissue(positions.row(v).transpose(), 0, true, kInsideReach).transpose();
    });
    lift_clear(positions, surface, points_near_marked(surface, positions, relaxed, tissue, kReach), tissue, kReach,
               kPenetrationTolerance, relaxed, [&](int f) { return any_corner(surface, f, relaxed); });
    made = Made{registered_positions, fill, bridge, positions, faired, relaxed};
    return positions;
  };
  // Hollows of the tissue tighter than the plate's thickness are blocked out: where the tissue
  // side rests on the tissue (not over a hole or beyond the scan's edge, where the template's
  // shape stands) and on the bridge (whose corners with the cleft's margins are as tight), away
  // from the outline (where the rim stands) and where folds were relaxed.
  std::vector<char> near_rim(on_boundary.begin(), on_boundary.end());
  grow(near_rim, neighbours, rings(2));
  std::vector<double> block_out_rise(n, 0.0);
  auto blocked_out = [&](Vertices positions) {
    if (!options.block_out) return positions;
    const std::vector<char>& scan_edge = index->parts().edge;
    std::vector<char> movable(n, 0);
    tbb::parallel_for(0, n, [&](int v) {
      if (relaxed[v] || near_rim[v]) return;
      if (faired[v]) {
        movable[v] = 1;
        return;
      }
      const SurfacePoint hit = tissue.locator.closest(positions.row(v).transpose());
      if (hit.distance > kReach) return;
      if (feature_touches(scan, scan_edge, hit)) return;
      movable[v] = 1;
    });
    block_out_rise = block_out(surface, positions, movable, options.thickness, neighbours, iterations(options.normal_smoothing));
    return positions;
  };
  if (reused) {
    surface.vertices = blocked_out(made->intaglio);
  } else {
    surface.vertices = fair();
    if (memo) {
      auto start = std::make_shared<PlateMemo::Start>();
      start->index = index;
      start->faces = faces;
      start->registered = registered.vertices;
      start->outline_smoothing = options.outline_smoothing;
      start->bridge_clearance = options.bridge_clearance;
      start->surface = surface;
      start->cut_away_mm2 = plate.cut_away_mm2;
      start->resolution = resolution;
      start->facing = tissue.facing;
      start->runs = runs;
      start->made = *made;
      const std::lock_guard<std::mutex> lock(memo->mutex_);
      memo->start_ = std::move(start);
    }
    surface.vertices = blocked_out(surface.vertices);
  }

  Vertices directions = vertex_normals(surface, NormalWeighting::Angle);
  smooth_directions(directions, neighbours, iterations(options.normal_smoothing));
  Vertices intaglio = surface.vertices;
  if (options.relief != 0) intaglio += options.relief * directions;
  // The offset along the smoothed directions, lengthened where they lean off the intaglio's own
  // normal, so that the plate is the thickness measured square to its tissue side.
  auto offsets = [&] {
    Mesh current = surface;
    current.vertices = intaglio;
    const Vertices normals = vertex_normals(current, NormalWeighting::Angle);
    Eigen::VectorXd offset(n);
    for (int v = 0; v < n; ++v)
      offset[v] = options.thickness / std::max(kLeanLimit, directions.row(v).dot(normals.row(v)));
    return offset;
  };
  Eigen::VectorXd offset = offsets();
  Vertices polished = intaglio + offset.asDiagonal() * directions;
  std::vector<char> movable = interior(std::vector<char>(n, 1));
  smooth_polished(polished, intaglio, directions, offset, neighbours, movable, iterations(options.polished_smoothing));

  Shell shell{&surface, boundary_loops(surface), std::max(2, options.rim_segments), &tissue};
  Mesh solid = shell.build(intaglio, polished);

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
  // The self-intersections of `solid` as it is now, once found.
  std::optional<SelfIntersections> solid_intersections;
  for (int round = 0; round < 12; ++round) {
    SelfIntersections found = find_self_intersections(solid);
    if (found.pairs.empty()) {
      solid_intersections = std::move(found);
      break;
    }
    std::vector<char> intaglio_fold(n, 0), polished_fold(n, 0), rim_fold(n, 0);
    for (const auto& [a, b] : found.pairs)
      for (int f : {a, b})
        for (int c = 0; c < 3; ++c) {
          const int v = solid.triangles(f, c);
          if (v < n) intaglio_fold[v] = 1;
          else if (v < 2 * n) polished_fold[v - n] = 1;
          else polished_fold[rim_base[v]] = rim_fold[rim_base[v]] = 1;
        }
    bool changed = false;
    const bool rim_folds = std::count(rim_fold.begin(), rim_fold.end(), 1) > 0;
    if (std::count(intaglio_fold.begin(), intaglio_fold.end(), 1) || rim_folds) {
      grow(intaglio_fold, neighbours, rings(2));
      // A rim folding on itself stands on a tight bend of the outline: the outline is smoothed
      // there, like the outline of a folding intaglio.
      for (int v = 0; v < n; ++v) intaglio_fold[v] = intaglio_fold[v] || rim_fold[v];
      grow(rim_fold, neighbours, rings(3));
      std::vector<char> outline_fold(n, 0);
      for (int v = 0; v < n; ++v) outline_fold[v] = on_boundary[v] && (intaglio_fold[v] || rim_fold[v]);
      // Folds on the tissue are smoothed out on the scan; folds at the bridge widen the bridge,
      // inside the plate only (near the outline a thin-plate fill has too little to hold on to).
      std::vector<char> on_tissue(n, 0), at_bridge(n, 0);
      bool touches_bridge = false;
      for (int v = 0; v < n; ++v) touches_bridge |= intaglio_fold[v] && faired[v];
      for (int v = 0; v < n; ++v) {
        if (!intaglio_fold[v] || on_boundary[v]) continue;
        (touches_bridge ? at_bridge : on_tissue)[v] = 1;
      }
      untangle_on_tissue(registered_positions, on_tissue, neighbours, tissue, iterations(6));
      // Folds at the outline are smoothed along it.
      for (int k = 0, smoothing = iterations(3); k < smoothing; ++k)
        for (const auto& loop : shell.loops) {
          const int m = static_cast<int>(loop.size());
          const Vertices before = registered_positions;
          for (int i = 0; i < m; ++i)
            if (outline_fold[loop[i]])
              registered_positions.row(loop[i]) =
                  0.5 * before.row(loop[i]) + 0.25 * (before.row(loop[(i + 1) % m]) + before.row(loop[(i + m - 1) % m]));
        }
      for (int v = 0; v < n; ++v) faired[v] = faired[v] || (at_bridge[v] && !near_outline[v]);
      // From the second round on, folds that widening and untangling did not remove are relaxed
      // (and no longer seated).
      if (round >= 1) {
        std::vector<char> wider = intaglio_fold;
        grow(wider, neighbours, rings(2));
        for (int v = 0; v < n; ++v) relaxed[v] = relaxed[v] || wider[v];
      }
      surface.vertices = blocked_out(fair());
      intaglio = surface.vertices;
      if (options.relief != 0) intaglio += options.relief * directions;
      changed = true;
    }
    if (std::count(polished_fold.begin(), polished_fold.end(), 1) || changed) {
      grow(polished_fold, neighbours, rings(3));
      smooth_directions(directions, neighbours, iterations(10), &polished_fold);
      offset = offsets();
      polished = intaglio + offset.asDiagonal() * directions;
      smooth_polished(polished, intaglio, directions, offset, neighbours, movable, iterations(options.polished_smoothing));
      for (int v = 0; v < n; ++v) plate.repaired_vertices += polished_fold[v];
    }
    solid = shell.build(intaglio, polished);
  }
  // Thin tissue (the vomer's edge) that the bridge's smooth pushes left standing through it
  // between its vertices, or bridge vertices that the repairs left in the tissue, are cleared
  // directly, both sides moved alike; kept only when the shell stays free of self-intersections.
  if (!solid_intersections) solid_intersections = find_self_intersections(solid);
  if (solid_intersections->pairs.empty()) {
    auto all_bridge = [&](int f) {
      return all_corners(surface, f, faired);
    };
    std::vector<int> bridge_triangles;
    for (int f = 0; f < surface.num_triangles(); ++f)
      if (all_bridge(f)) bridge_triangles.push_back(f);
    Vertices cleared = surface.vertices;
    const std::vector<int> near =
        tissue.points_near(submesh_by_triangles(surface, bridge_triangles), kReach);
    for (int round = 0; round < 3; ++round) {
      lift_clear(cleared, surface, near, tissue, kReach, kClearedWithin, faired, all_bridge, 12);
      // Bridge vertices that the repairs left inside the tissue come out onto it.
      tbb::parallel_for(0, n, [&](int v) {
        if (faired[v]) cleared.row(v) = tissue.onto_tissue(cleared.row(v).transpose(), kReach, true).transpose();
      });
    }
    const Vertices moved = cleared - surface.vertices;
    const Mesh candidate = shell.build(intaglio + moved, polished + moved);
    SelfIntersections found;
    if (moved.cwiseAbs().maxCoeff() > 0 && (found = find_self_intersections(candidate)).pairs.empty()) {
      surface.vertices = cleared;
      intaglio += moved;
      polished += moved;
      solid = candidate;
      solid_intersections = std::move(found);
    }
  }
  mark_bridge(surface, faired);  // the tissue side carries it, whichever way the plate is made
  {
    std::vector<char> lifted(n);
    for (int v = 0; v < n; ++v) lifted[v] = block_out_rise[v] > 0;
    const Eigen::VectorXd areas = triangle_areas(surface);
    for (int f = 0; f < surface.num_triangles(); ++f)
      if (all_corners(surface, f, lifted)) plate.blocked_out_mm2 += areas[f];
    plate.block_out_max_mm = *std::max_element(block_out_rise.begin(), block_out_rise.end());
  }
  // The plate as a volume about the shell's mid-surface (solidify.h), which cannot intersect
  // itself, and whose two sides lie the thickness apart along the tissue side's normals.
  // `leave_out`: the triangles turned far from the offset directions (where the shell folded), and
  // a ring around them, are left out and the scan beneath them takes their place, and the
  // vertices relaxed off the tissue come back onto it; else the whole tissue side stands.
  // `spanning`: the left-out triangles that it names are spanned instead (span_folds).
  // `clear_between`: the tissue side is lifted where scan points stand through its triangles.
  const Vertices& offset_directions = directions;
  std::optional<ScanSides> sides;
  auto as_volume = [&](bool leave_out, bool clear_between, const Spanning& spanning) {
    if (!sides) sides.emplace(scan);
    Plate volume = plate;
    Vertices directions = offset_directions;
    Mesh source = surface;
    source.vertices = intaglio;
    // The vertices relaxed off the tissue to untangle the shell's folds need not stay off it: the
    // volume cannot fold. Those off the bridge come back onto the tissue's closest point, where
    // the scan has surface there (over a hole or beyond its edge the template's shape stands).
    if (leave_out) {
      const std::vector<char>& scan_edge = index->parts().edge;
      tbb::parallel_for(0, n, [&](int v) {
        if (!relaxed[v] || faired[v]) return;
        const SurfacePoint hit = tissue.locator.closest(source.vertex(v));
        if (hit.distance > kSpike) return;
        if (feature_touches(scan, scan_edge, hit)) return;
        source.vertices.row(v) = hit.point.transpose() + options.relief * directions.row(v);
      });
    }
    // Folded parts of the surface would give the volume a second sheet, and the plate a double
    // thickness: the triangles turned far from the offset directions, and a ring around them, are
    // left out, and the scan beneath them takes their place (the seam between the two is no
    // outline). The volume closes over gaps narrower than its thickness.
    std::vector<char> seam;
    if (leave_out) {
      const Vertices normals = triangle_normals(source);
      std::vector<char> folded_corner(n, 0);
      for (int f = 0; f < source.num_triangles(); ++f) {
        Eigen::RowVector3d d = Eigen::RowVector3d::Zero();
        for (int c = 0; c < 3; ++c) d += directions.row(source.triangles(f, c));
        if (normals.row(f).dot(d.normalized()) < kFoldedFromOffset)
          for (int c = 0; c < 3; ++c) folded_corner[source.triangles(f, c)] = 1;
      }
      std::vector<int> kept;
      std::vector<char> left_out(source.num_triangles(), 0);
      for (int f = 0; f < source.num_triangles(); ++f) left_out[f] = any_corner(source, f, folded_corner);
      // Beside a fold the tissue side is often lifted off the tissue too: the scan's patch would
      // lie under its edge, and the plate be twice as thick there. The left-out part grows over
      // the triangles beside it with a corner off the tissue, off the bridge (kHoverRings rings).
      {
        std::vector<char> off(n, 0);
        tbb::parallel_for(0, n, [&](int v) {
          off[v] = !faired[v] && tissue.locator.closest(source.vertex(v)).distance > kHover + std::abs(options.relief);
        });
        for (int ring = 0; ring < kHoverRings; ++ring) {
          std::vector<char> touching(n, 0);
          for (int f = 0; f < source.num_triangles(); ++f)
            if (left_out[f])
              for (int c = 0; c < 3; ++c) touching[source.triangles(f, c)] = 1;
          bool grew = false;
          for (int f = 0; f < source.num_triangles(); ++f)
            if (!left_out[f] && any_corner(source, f, touching) && any_corner(source, f, off)) left_out[f] = grew = true;
          if (!grew) break;
        }
      }
      if (spanning.beside_bridge || !spanning.near_holes.empty()) {
        std::vector<char> span(source.num_triangles(), 0);
        for (int f = 0; f < source.num_triangles(); ++f) {
          if (!left_out[f]) continue;
          span[f] = spanning.beside_bridge && any_corner(source, f, faired);
          for (const PlateHole& hole : spanning.near_holes)
            for (int c = 0; c < 3 && !span[f]; ++c)
              span[f] = (source.vertex(source.triangles(f, c)) - hole.centre).norm() <= 0.5 * hole.width_mm + kPlugReach;
        }
        span_folds(source, directions, left_out, span, faired, tissue, index->parts().edge, *sides, options.relief);
      }
      for (int f = 0; f < source.num_triangles(); ++f)
        if (!left_out[f]) kept.push_back(f);
      if (static_cast<int>(kept.size()) < source.num_triangles()) {
        std::vector<int> vertex_of;
        const Mesh whole = source;
        source = submesh_by_triangles(whole, kept, &vertex_of);
        Vertices kept_directions(source.num_vertices(), 3);
        for (int v = 0; v < source.num_vertices(); ++v) kept_directions.row(v) = directions.row(vertex_of[v]);
        directions = kept_directions;
        seam.assign(source.num_vertices(), 0);
        for (int v = 0; v < source.num_vertices(); ++v) seam[v] = !on_boundary[vertex_of[v]];
        append_tissue_beneath(source, directions, seam, whole, left_out, on_boundary, tissue, index->parts().edge,
                              options.relief, options.normal_smoothing, faired);
      }
    }
    // Out of the tissue: the distance to the scan, positive behind it (by the pseudo-normal at the
    // closest point), where its closest point is no point of its edge (beyond a ragged border or
    // over a hole the side is not known). The offset along the normal interpolated at the closest
    // point, which this was, is about 0 at points far off the tissue whose closest point is a
    // corner or an edge where that normal turns or cancels: the volume's surface was cut there
    // too, with tunnels through the plate (10 of 12 on the sculpted cast of the test
    // AVolumeHasNoHoleThroughItBesideTheBridge).
    const std::vector<char>& scan_edge = index->parts().edge;
    auto inside_tissue = [&](const Eigen::Vector3d& p) {
      const SurfacePoint hit = tissue.locator.closest(p);
      for (int c = 0; c < 3; ++c)
        if (scan_edge[scan.triangles(hit.triangle, c)] && hit.barycentric[c] > 0.5) return -1.0;
      const double side = (p - hit.point).dot(tissue.facing * sides->normal(scan, hit));
      return side < 0 ? hit.distance : -hit.distance;
    };
    SolidShell shell = solidify(source, directions, options.thickness, kVolumeSpacing, inside_tissue, seam.empty() ? nullptr : &seam);
    // The lattice leaves the tissue side up to a few tenths of its spacing in the tissue where the
    // two fields meet: those vertices come out onto it along its normal, if the shell stays free
    // of self-intersections so.
    Mesh lifted = shell.solid;
    bool moved = false;
    for (size_t k = 0; k < shell.intaglio_vertices.size(); ++k) {
      const int v = shell.intaglio_vertices[k];
      // To kClearOfTissue above it; a lift that grows from 0 at that height, so that a vertex on
      // the tissue's surface (where the lattice puts many) moves by as little as it differs.
      const double depth = inside_tissue(lifted.vertex(v));
      if (depth <= -kClearOfTissue || depth > kVolumeSpacing) continue;
      const SurfacePoint hit = tissue.locator.closest(lifted.vertex(v));
      const Eigen::Vector3d out = tissue.facing * interpolated_normal(scan, tissue.normals, hit);
      lifted.vertices.row(v) += (depth + kClearOfTissue) * out.transpose();
      moved = true;
    }
    // Where a lifted vertex makes the shell cross itself, it goes back; a few rounds.
    SelfIntersections found;
    for (int round = 0; moved && round < 4; ++round) {
      found = find_self_intersections(lifted);
      if (found.pairs.empty()) break;
      for (const auto& [f, g] : found.pairs)
        for (int tri : {f, g})
          for (int c = 0; c < 3; ++c) {
            const int v = lifted.triangles(tri, c);
            lifted.vertices.row(v) = shell.solid.vertices.row(v);
          }
      if (round == 3) found = find_self_intersections(lifted);
    }
    // Between its vertices the lattice's chords cut through the tissue's small bumps (by up to
    // about spacing² / 8R on a bump of radius R): where asked, the tissue side's corners are
    // lifted where scan points stand through its triangles, as the shell's are, if it stays free
    // of self-intersections so. That tilts its facets: on the volumes of folded shells it kept the
    // thickness over a point less of the tissue side (median of 50 sculpted casts), for a p99
    // depth that was 0.004 mm already.
    if (clear_between && moved && found.pairs.empty()) {
      Mesh side = shell.intaglio;
      for (size_t k = 0; k < shell.intaglio_vertices.size(); ++k)
        side.vertices.row(static_cast<Eigen::Index>(k)) = lifted.vertices.row(shell.intaglio_vertices[k]);
      Vertices positions = side.vertices;
      const std::vector<char> outline = boundary_vertices(side);
      std::vector<char> inner(outline.size());
      for (size_t v = 0; v < outline.size(); ++v) inner[v] = !outline[v];
      lift_clear(positions, side, tissue.points_near(side, kReach), tissue, kReach, kPenetrationTolerance, inner,
                 [](int) { return true; });
      if (positions != side.vertices) {
        Mesh cleared = lifted;
        for (size_t k = 0; k < shell.intaglio_vertices.size(); ++k)
          cleared.vertices.row(shell.intaglio_vertices[k]) = positions.row(static_cast<Eigen::Index>(k));
        SelfIntersections again = find_self_intersections(cleared);
        if (again.pairs.empty()) {
          lifted = std::move(cleared);
          found = std::move(again);
        }
      }
    }
    if (moved && found.pairs.empty()) {
      for (size_t k = 0; k < shell.intaglio_vertices.size(); ++k)
        shell.intaglio.vertices.row(static_cast<Eigen::Index>(k)) = lifted.vertices.row(shell.intaglio_vertices[k]);
      volume.solid = std::move(lifted);
      volume.intaglio = std::move(shell.intaglio);
      volume.checks = check_printability(volume.solid, {}, &found);
    } else {
      for (size_t k = 0; k < shell.intaglio_vertices.size(); ++k)
        shell.intaglio.vertices.row(static_cast<Eigen::Index>(k)) = shell.solid.vertices.row(shell.intaglio_vertices[k]);
      volume.solid = std::move(shell.solid);
      volume.intaglio = std::move(shell.intaglio);
      volume.checks = check_printability(volume.solid);
    }
    volume.from_volume = true;
    return volume;
  };
  // A volume is first made with the parts where the shell folded left out. Where that leaves a
  // hole through it (a left-out part wider than the thickness that the scan beneath did not
  // fill), or keeps the thickness over less than kThicknessGoal, it is made again with the whole
  // tissue side, which has no hole but may be twice as thick over a fold. Of the two, one without
  // a hole is kept, the one that keeps the thickness over more; the holed first one stays where
  // the second is less printable or keeps it over less of its tissue side (and under the goal).
  // The second is not kept where it stands off the tissue off the bridge (measure_stand_off), or
  // its ridge goes into it (measure_fit), by more than `bounds` and than the first does.
  // `better_than`: where given, the share within ±10% that the volume must exceed, without a hole
  // and within `bounds`, else there is none.
  struct Bounds {
    double stand_off = kSpike, deepest = kVolumeDeepest;
  };
  struct Candidate {
    Plate plate;
    double within = 0;
    Bounds reach;  // how far it stands off, how deep its ridge goes
    bool whole = false;  // printable, and no hole through it
    int holes = 0;       // through it (its genus)
  };
  auto reach_of = [&](const Mesh& tissue_side) {
    return Bounds{measure_stand_off(tissue_side, scan, index).max_mm,
                  measure_fit(tissue_side, region_vertices(tissue_side, Region::Ridge), scan, index).max_penetration};
  };
  auto within_bounds = [](const Bounds& reach, const Bounds& bounds) {
    return reach.stand_off <= bounds.stand_off && reach.deepest <= bounds.deepest;
  };
  auto candidate = [&](bool leave_out, bool clear_between, const Spanning& spanning = {}) {
    Candidate c{as_volume(leave_out, clear_between, spanning), 0, {}, false};
    c.within = c.plate.thickness_share = thickness_within(c.plate, options.thickness);
    c.reach = reach_of(c.plate.intaglio);
    c.holes = genus(c.plate.solid);
    c.whole = c.plate.checks.printable && c.holes == 0;
    return c;
  };
  auto volume = [&](std::optional<double> better_than, const Bounds& bounds) -> std::optional<Plate> {
    // In place of a printable shell, a volume must go no deeper into the tissue than the bounds.
    const bool clear_between = better_than.has_value();
    Candidate first = candidate(true, clear_between);
    const Bounds looser{std::max(bounds.stand_off, first.reach.stand_off), std::max(bounds.deepest, first.reach.deepest)};
    // A hole through it: the folds beside the bridge spanned instead of left out (span_folds),
    // kept where it has fewer holes, is as printable, within the bounds (its ridge up to
    // kHoleDepthTolerance deeper), and keeps the thickness over as much of its tissue side as the
    // first volume (or the goal) less kHoleThicknessCost. Then, for the holes left, the folds
    // beside the tissue side's outlines within the plate's too (inner_outlines, the islands'
    // with them), in up to kPlugRounds rounds, each kept so.
    const double least_within = std::min(kThicknessGoal, first.within) - kHoleThicknessCost;
    // In place of a printable shell, a span must be a volume that could replace it (below).
    const auto better = [&](const Candidate& c) {
      const Bounds reach{c.reach.stand_off, c.reach.deepest - kHoleDepthTolerance};
      if (better_than && (c.within <= *better_than || !within_bounds(c.reach, bounds))) return false;
      return c.plate.checks.printable && c.holes < first.holes && within_bounds(reach, looser) && c.within >= least_within;
    };
    if (first.plate.checks.printable && first.holes > 0) {
      Spanning spanning{true, {}};
      Candidate spanned = candidate(true, clear_between, spanning);
      if (better(spanned)) {
        first = std::move(spanned);
        first.plate.spanned_beside_bridge = true;
      } else {
        spanning.beside_bridge = false;
      }
      for (int round = 0; round < kPlugRounds && first.holes > 0; ++round) {
        const std::vector<PlateHole> holes = inner_outlines(first.plate, true);
        if (holes.empty()) break;
        spanning.near_holes.insert(spanning.near_holes.end(), holes.begin(), holes.end());
        Candidate plugged = candidate(true, clear_between, spanning);
        if (!better(plugged)) break;
        plugged.plate.spanned_beside_bridge = first.plate.spanned_beside_bridge;
        plugged.plate.spanned_beside_holes = true;
        first = std::move(plugged);
      }
    }
    if (!first.whole || first.within < kThicknessGoal) {
      Candidate second = candidate(false, clear_between);
      bool take = false;
      if (second.whole && within_bounds(second.reach, looser))
        take = first.whole ? second.within > first.within
                           : better_than || !first.plate.checks.printable || second.within >= std::min(kThicknessGoal, first.within);
      if (take) first = std::move(second);
    }
    if (better_than && (!first.whole || first.within <= *better_than || !within_bounds(first.reach, bounds))) return std::nullopt;
    return std::move(first.plate);
  };
  if (!solid_intersections->pairs.empty() && options.volume_fallback) {
    plate.direct_self_intersections = static_cast<int>(solid_intersections->pairs.size());
    plate.volume_because = "the shell intersected itself";
    return *volume(std::nullopt, Bounds{});
  }
  plate.solid = solid;
  plate.intaglio = surface;
  plate.intaglio.vertices = intaglio;
  plate.checks = check_printability(solid, {}, &*solid_intersections);
  plate.thickness_share = thickness_within(plate, options.thickness);
  // A shell whose sides are the thickness apart over too little of its tissue side (where its
  // tissue side stands off the tissue over lobes and bubbles, its facets tilted, and its polished
  // side was smoothed over them) is made as a volume too, which is kept where it is printable,
  // has no hole through it and keeps the thickness over more.
  if (options.volume_fallback && plate.checks.printable) {
    const double shell_within = plate.thickness_share;
    if (shell_within < kThicknessGoal) {
      const Bounds shell = reach_of(plate.intaglio);
      if (std::optional<Plate> made = volume(shell_within, Bounds{std::max(kSpike, shell.stand_off), std::max(kVolumeDeepest, shell.deepest)})) {
        made->shell_thickness_within = shell_within;
        made->volume_because = "the shell kept the thickness over too little of its tissue side";
        return std::move(*made);
      }
    }
  }
  return plate;
}

std::vector<PlateHole> holes_through(const Plate& plate) { return inner_outlines(plate, false); }

std::vector<int> region_vertices(const Mesh& mesh, Region wanted) {
  std::vector<int> found;
  if (const auto* region = mesh.property("region"))
    for (int v = 0; v < mesh.num_vertices(); ++v)
      if (static_cast<Region>(static_cast<int>(region->values[v])) == wanted) found.push_back(v);
  return found;
}

double thickness_within(const Plate& plate, double thickness, double tolerance) {
  const Mesh& intaglio = plate.intaglio;
  const SurfaceLocator solid(plate.solid);
  const Vertices normals = triangle_normals(intaglio);  // the intaglio faces the oral side: into the plate
  const Eigen::VectorXd areas = triangle_areas(intaglio);
  std::vector<double> within(intaglio.num_triangles(), 0.0);
  tbb::parallel_for(0, intaglio.num_triangles(), [&](int f) {
    const Eigen::Vector3d centroid =
        (intaglio.vertex(intaglio.triangles(f, 0)) + intaglio.vertex(intaglio.triangles(f, 1)) + intaglio.vertex(intaglio.triangles(f, 2))) / 3.0;
    const auto hit = solid.first_hit(centroid, normals.row(f).transpose(), -1, 1e-4);
    if (hit && std::abs(hit->distance - thickness) <= tolerance * thickness) within[f] = areas[f];
  });
  const double total = areas.sum();
  double sum = 0;  // in order: the same on any number of threads
  for (double w : within) sum += w;
  return total > 0 ? sum / total : 0.0;
}

PlateStandOff measure_stand_off(const Mesh& intaglio, const Mesh& scan, const ScanIndex* index) {
  PlateStandOff result;
  std::optional<ScanIndex> own_index;
  if (!index) index = &own_index.emplace(scan);
  assert(&index->parts().scan == &scan);
  const int n = intaglio.num_vertices();
  const auto* bridge = intaglio.property("bridge");
  const auto* region = intaglio.property("region");
  auto on_bridge = [&](int v) { return bridge && bridge->values[v] != 0; };
  const std::vector<char>& scan_edge = index->parts().edge;
  const auto outline = boundary_vertices(intaglio);
  std::vector<double> off(n, 0.0);  // 0 where not measured
  tbb::parallel_for(0, n, [&](int v) {
    if (on_bridge(v) || outline[v]) return;
    const SurfacePoint hit = index->locator().closest(intaglio.vertex(v));
    if (hit.distance > kOnSurface && feature_touches(scan, scan_edge, hit)) return;
    off[v] = hit.distance;
  });
  result.max_mm = n > 0 ? *std::max_element(off.begin(), off.end()) : 0.0;
  const Eigen::VectorXd areas = triangle_areas(intaglio);
  for (int f = 0; f < intaglio.num_triangles(); ++f) {
    bool stands_off = true, bridged = true, cleft = true;
    for (int c = 0; c < 3; ++c) {
      const int v = intaglio.triangles(f, c);
      stands_off = stands_off && off[v] > 1.0;
      bridged = bridged && on_bridge(v);
      cleft = cleft && region && static_cast<Region>(static_cast<int>(region->values[v])) == Region::Cleft;
    }
    if (stands_off) result.area_over_1mm_mm2 += areas[f];
    if (bridged) result.bridge_mm2 += areas[f];
    if (bridged && !cleft) result.bridge_widened_mm2 += areas[f];
  }
  return result;
}

PlateFit measure_fit(const Mesh& intaglio, const std::vector<int>& vertices, const Mesh& scan, const ScanIndex* index) {
  PlateFit fit;
  if (vertices.empty()) return fit;
  std::optional<ScanIndex> own_index;
  if (!index) index = &own_index.emplace(scan);
  assert(&index->parts().scan == &scan);
  Tissue tissue(index->parts());
  const Vertices plate_normals = vertex_normals(intaglio, NormalWeighting::Area);
  const int count = static_cast<int>(vertices.size());
  std::vector<SurfacePoint> hits(count);
  tbb::parallel_for(0, count, [&](int k) { hits[k] = tissue.locator.closest(intaglio.vertex(vertices[k])); });
  int agree = 0;
  for (int k = 0; k < count; ++k)
    agree += interpolated_normal(scan, tissue.normals, hits[k]).dot(plate_normals.row(vertices[k]).transpose()) >= 0 ? 1 : -1;
  // The scan may face either way round: its facing is decided once, by the majority.
  tissue.facing = agree >= 0 ? 1.0 : -1.0;
  // Over a hole or beyond the scan's edge there is no tissue to fit: the closest point lies on
  // the edge of the scan, off the vertex.
  const std::vector<char>& scan_edge = index->parts().edge;
  // Inside the tissue: behind the scan surface as seen from the oral side.
  std::vector<double> depth(count);
  tbb::parallel_for(0, count, [&](int k) { depth[k] = -tissue.oral_distance(intaglio.vertex(vertices[k])); });
  std::vector<double> distances;
  for (int k = 0; k < count; ++k) {
    if (hits[k].distance > kOnSurface && feature_touches(scan, scan_edge, hits[k])) {
      ++fit.over_gaps;
      continue;
    }
    distances.push_back(hits[k].distance);
    fit.max_penetration = std::max(fit.max_penetration, depth[k]);
  }
  if (distances.empty()) return fit;
  std::sort(distances.begin(), distances.end());
  fit.median = distances[distances.size() / 2];
  fit.p95 = distances[distances.size() * 95 / 100];

  // The other way round: scan points that stand through the intaglio between its vertices, over
  // the triangles of the listed vertices away from the outline.
  std::vector<char> counted(intaglio.num_vertices(), 0);
  const auto outline = boundary_vertices(intaglio);
  for (int v : vertices) counted[v] = !outline[v];
  constexpr double kMeasuredReach = 1.0;
  const std::vector<double> through =
      tissue_through(intaglio, tissue.points_near(intaglio, kMeasuredReach), tissue, kMeasuredReach, [&](int f) {
        return all_corners(intaglio, f, counted);
      });
  fit.max_penetration = std::max(fit.max_penetration, *std::max_element(through.begin(), through.end()));
  return fit;
}

}  // namespace cleftplate
