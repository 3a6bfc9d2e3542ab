#pragma once
// Spatial queries behind the project's own small interface: closest point and ray casting on a
// surface (CGAL AABB tree) and k nearest neighbours among points (nanoflann).
#include "mesh/mesh.h"
#include "mesh/topology.h"

#include <Eigen/Core>

#include <array>
#include <memory>
#include <optional>
#include <vector>

namespace cleftplate {

struct SurfacePoint {
  Eigen::Vector3d point;        // on the surface
  int triangle = -1;            // the triangle it lies on
  Eigen::Vector3d barycentric;  // weights of the triangle's corners
  double distance = 0;          // from the query, mm
};

/// The unit normal at a surface point, interpolated from the per-vertex `normals` of `mesh` with
/// the point's barycentric weights.
Eigen::Vector3d interpolated_normal(const Mesh& mesh, const Vertices& normals, const SurfacePoint& point);

/// Whether a surface point of `mesh` lies on its outline: at a corner that `outline` marks (per
/// vertex), or on a boundary edge of its triangle with at least one end marked. With `outline` the
/// mesh's boundary vertices, that is its whole boundary.
bool on_outline(const Mesh& mesh, const EdgeTopology& topology, const std::vector<char>& outline, const SurfacePoint& point);

/// A surface point whose barycentric weight of a corner is at most this lies on the opposite edge
/// (or at a corner, where two are).
constexpr double kFeatureWeight = 1e-6;

/// The corners of the feature where a surface point of `mesh` lies: the three of its triangle
/// where it lies inside, the two ends of its edge, or its corner (those of weight over
/// kFeatureWeight; none for a point of a degenerate triangle). On an edge or a corner the search
/// may return any triangle there, as round-off chooses; the feature is the same whichever.
struct FeatureCorners {
  std::array<int, 3> corners{-1, -1, -1};
  int count = 0;
};
FeatureCorners feature_corners(const Mesh& mesh, const SurfacePoint& point);

/// Whether a corner of the feature where a surface point of `mesh` lies is marked (per vertex):
/// a test of the triangle's three corners would turn on which triangle the search returned, this
/// one does not.
bool feature_touches(const Mesh& mesh, const std::vector<char>& marked, const SurfacePoint& point);

/// The triangles of `mesh` at the feature where a surface point lies: its triangle where it lies
/// inside (or the feature has no corner), the two of its edge, or the fan of its corner (`around`:
/// vertex_triangles(mesh)). Every one of them is as close; a decision taken on all of them does
/// not turn on which the search returned.
std::vector<int> triangles_at(const Mesh& mesh, const std::vector<std::vector<int>>& around, const SurfacePoint& point);

/// The angle-weighted pseudo-normal at the feature where a surface point of `mesh` lies
/// (Bærentzen & Aanæs 2005): its triangle's normal inside it, the normalised sum of the normals of
/// the triangles at its edge, its corner's angle-weighted normal (`face_normals`:
/// triangle_normals(mesh); `corner_normals`: vertex_normals(mesh, NormalWeighting::Angle);
/// `around`: vertex_triangles(mesh)). On a closed surface, (query − point) · pseudo-normal has the
/// sign of the query's side for any query whose closest point it is, however far and whatever
/// crease or corner it lies at; an interpolated normal's does not (it turns across the feature).
Eigen::Vector3d pseudo_normal(const Mesh& mesh, const Vertices& face_normals, const Vertices& corner_normals,
                              const std::vector<std::vector<int>>& around, const SurfacePoint& point);

/// Closest-point and ray queries on a triangle surface. Built once (O(m log m)); all queries
/// are const and safe to run from many threads at once.
class SurfaceLocator {
public:
  explicit SurfaceLocator(const Mesh& mesh);
  ~SurfaceLocator();
  SurfaceLocator(SurfaceLocator&&) noexcept;
  SurfaceLocator& operator=(SurfaceLocator&&) noexcept;

  /// The closest surface point to `query`.
  SurfacePoint closest(const Eigen::Vector3d& query) const;
  /// The same, searched from `hint` (a surface point of this locator near the answer, the answer
  /// to a nearby query, say): the search then prunes from the start, which makes it faster.
  SurfacePoint closest(const Eigen::Vector3d& query, const SurfacePoint& hint) const;

  /// The closest surface point to `query` if one lies within `radius`, else nullopt; `hint` as
  /// above, or null. The search never looks beyond `radius`, which makes a far query cheap.
  std::optional<SurfacePoint> closest_within(const Eigen::Vector3d& query, double radius, const SurfacePoint* hint = nullptr) const;

  /// The first surface point hit by the ray origin + t·direction, t > min_t, ignoring the
  /// triangle `skip` (the one the ray starts on), or nullopt.
  std::optional<SurfacePoint> first_hit(const Eigen::Vector3d& origin, const Eigen::Vector3d& direction,
                                        int skip = -1, double min_t = 1e-9) const;

private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// k-nearest-neighbour and radius queries among a fixed set of points.
class PointIndex {
public:
  explicit PointIndex(const Vertices& points);
  ~PointIndex();
  PointIndex(PointIndex&&) noexcept;
  PointIndex& operator=(PointIndex&&) noexcept;

  struct Neighbour {
    int index;
    double distance;  // mm
  };
  /// The k nearest points, nearest first (fewer when there are fewer points).
  std::vector<Neighbour> nearest(const Eigen::Vector3d& query, int k) const;
  /// All points within `radius`, nearest first, or in no particular order (but the same for the
  /// same query) without `nearest_first`, which saves sorting them.
  std::vector<Neighbour> within(const Eigen::Vector3d& query, double radius, bool nearest_first = true) const;

private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace cleftplate
