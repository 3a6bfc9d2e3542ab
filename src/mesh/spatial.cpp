// The only translation unit that instantiates CGAL's AABB tree and nanoflann.
#include "mesh/spatial.h"

#include <CGAL/AABB_traits.h>
#include <CGAL/AABB_tree.h>
#include <CGAL/AABB_triangle_primitive.h>
#include <CGAL/Simple_cartesian.h>
#include <nanoflann.hpp>

#include <Eigen/Geometry>

#include <vector>

namespace cleftplate {

namespace {
// Distance queries need no exact predicates; a plain double kernel is the fastest choice.
using Kernel = CGAL::Simple_cartesian<double>;
using Point = Kernel::Point_3;
using Triangle = Kernel::Triangle_3;
using Iterator = std::vector<Triangle>::const_iterator;
using Primitive = CGAL::AABB_triangle_primitive<Kernel, Iterator>;
using Tree = CGAL::AABB_tree<CGAL::AABB_traits<Kernel, Primitive>>;

Eigen::Vector3d to_eigen(const Point& p) { return {p.x(), p.y(), p.z()}; }
Point to_point(const Eigen::Vector3d& p) { return {p.x(), p.y(), p.z()}; }

Eigen::Vector3d barycentric(const Triangle& t, const Eigen::Vector3d& p) {
  const Eigen::Vector3d a = to_eigen(t[0]), b = to_eigen(t[1]), c = to_eigen(t[2]);
  const Eigen::Vector3d v0 = b - a, v1 = c - a, v2 = p - a;
  const double d00 = v0.dot(v0), d01 = v0.dot(v1), d11 = v1.dot(v1);
  const double d20 = v2.dot(v0), d21 = v2.dot(v1);
  const double denominator = d00 * d11 - d01 * d01;
  if (!(std::abs(denominator) > 0)) return {1, 0, 0};
  const double v = (d11 * d20 - d01 * d21) / denominator;
  const double w = (d00 * d21 - d01 * d20) / denominator;
  return {1 - v - w, v, w};
}
}  // namespace

Eigen::Vector3d interpolated_normal(const Mesh& mesh, const Vertices& normals, const SurfacePoint& point) {
  Eigen::Vector3d n = Eigen::Vector3d::Zero();
  for (int k = 0; k < 3; ++k) n += point.barycentric[k] * normals.row(mesh.triangles(point.triangle, k)).transpose();
  return n.normalized();
}

FeatureCorners feature_corners(const Mesh& mesh, const SurfacePoint& point) {
  FeatureCorners feature;
  for (int k = 0; k < 3; ++k)
    if (point.barycentric[k] > kFeatureWeight) feature.corners[feature.count++] = mesh.triangles(point.triangle, k);
  return feature;
}

bool feature_touches(const Mesh& mesh, const std::vector<char>& marked, const SurfacePoint& point) {
  const FeatureCorners feature = feature_corners(mesh, point);
  for (int k = 0; k < feature.count; ++k)
    if (marked[feature.corners[k]]) return true;
  return false;
}

std::vector<int> triangles_at(const Mesh& mesh, const std::vector<std::vector<int>>& around, const SurfacePoint& point) {
  const FeatureCorners feature = feature_corners(mesh, point);
  if (feature.count == 3 || feature.count == 0) return {point.triangle};
  std::vector<int> at;
  const int other = feature.corners[1];
  for (int f : around[feature.corners[0]])
    if (feature.count == 1 || mesh.triangles(f, 0) == other || mesh.triangles(f, 1) == other || mesh.triangles(f, 2) == other)
      at.push_back(f);
  return at;
}

Eigen::Vector3d pseudo_normal(const Mesh& mesh, const Vertices& face_normals, const Vertices& corner_normals,
                              const std::vector<std::vector<int>>& around, const SurfacePoint& point) {
  const FeatureCorners feature = feature_corners(mesh, point);
  if (feature.count == 1) return corner_normals.row(feature.corners[0]).transpose();
  if (feature.count == 2) {
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    for (int f : triangles_at(mesh, around, point)) sum += face_normals.row(f).transpose();
    if (sum.norm() > 1e-12) return sum.normalized();
  }
  return face_normals.row(point.triangle).transpose();
}

bool on_outline(const Mesh& mesh, const EdgeTopology& topology, const std::vector<char>& outline, const SurfacePoint& point) {
  constexpr double kOn = 1e-6;
  for (int k = 0; k < 3; ++k) {
    // On the edge opposite corner k, or on corner k itself.
    const int a = mesh.triangles(point.triangle, (k + 1) % 3), b = mesh.triangles(point.triangle, (k + 2) % 3);
    if (point.barycentric[k] < kOn && topology.is_boundary(topology.triangle_edges[point.triangle][k]) && (outline[a] || outline[b]))
      return true;
    if (point.barycentric[k] > 1 - kOn && outline[mesh.triangles(point.triangle, k)]) return true;
  }
  return false;
}

namespace {
struct Cloud {
  std::vector<Eigen::Vector3d> points;
  size_t kdtree_get_point_count() const { return points.size(); }
  double kdtree_get_pt(size_t i, size_t dim) const { return points[i][static_cast<Eigen::Index>(dim)]; }
  template <class Box>
  bool kdtree_get_bbox(Box&) const { return false; }
};
using KdTree = nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<double, Cloud>, Cloud, 3, size_t>;
}  // namespace

struct SurfaceLocator::Impl {
  std::vector<Triangle> triangles;
  Tree tree;
  // Where a search without a hint starts: the nearest corner of a triangle (a point of the
  // surface), with one triangle it belongs to. Cheaper to build than the tree's own search
  // structure for its first guess, and as near.
  Cloud corners;
  std::vector<int> corner_triangle;
  std::unique_ptr<KdTree> corner_tree;
};

SurfaceLocator::SurfaceLocator(const Mesh& mesh) : impl_(std::make_unique<Impl>()) {
  impl_->triangles.reserve(static_cast<size_t>(mesh.num_triangles()));
  for (int t = 0; t < mesh.num_triangles(); ++t)
    impl_->triangles.emplace_back(to_point(mesh.vertex(mesh.triangles(t, 0))), to_point(mesh.vertex(mesh.triangles(t, 1))),
                                  to_point(mesh.vertex(mesh.triangles(t, 2))));
  impl_->tree.insert(impl_->triangles.cbegin(), impl_->triangles.cend());
  // Built now, so that later const queries never build anything and can run concurrently.
  impl_->tree.build();
  std::vector<int> triangle_of(static_cast<size_t>(mesh.num_vertices()), -1);
  for (int t = 0; t < mesh.num_triangles(); ++t)
    for (int c = 0; c < 3; ++c)
      if (int& first = triangle_of[static_cast<size_t>(mesh.triangles(t, c))]; first < 0) first = t;
  for (int v = 0; v < mesh.num_vertices(); ++v)
    if (triangle_of[static_cast<size_t>(v)] >= 0) {
      impl_->corners.points.push_back(mesh.vertex(v));
      impl_->corner_triangle.push_back(triangle_of[static_cast<size_t>(v)]);
    }
  if (!impl_->corners.points.empty())
    impl_->corner_tree = std::make_unique<KdTree>(3, impl_->corners, nanoflann::KDTreeSingleIndexAdaptorParams(16));
}

SurfaceLocator::~SurfaceLocator() = default;
SurfaceLocator::SurfaceLocator(SurfaceLocator&&) noexcept = default;
SurfaceLocator& SurfaceLocator::operator=(SurfaceLocator&&) noexcept = default;

namespace {
/// The point of triangle abc closest to p (Ericson, Real-Time Collision Detection, §5.1.5): by
/// the Voronoi region of the triangle's corners, edges and face that p lies in.
Eigen::Vector3d closest_on_triangle(const Eigen::Vector3d& p, const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                                    const Eigen::Vector3d& c) {
  const Eigen::Vector3d ab = b - a, ac = c - a, ap = p - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0 && d2 <= 0) return a;
  const Eigen::Vector3d bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0 && d4 <= d3) return b;
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) return a + (d1 / (d1 - d3)) * ab;
  const Eigen::Vector3d cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0 && d5 <= d6) return c;
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) return a + (d2 / (d2 - d6)) * ac;
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && d4 - d3 >= 0 && d5 - d6 >= 0) return b + ((d4 - d3) / ((d4 - d3) + (d5 - d6))) * (c - b);
  const double denominator = va + vb + vc;
  if (!(std::abs(denominator) > 0)) return a;  // a degenerate triangle: its corners were tried above
  return a + (vb / denominator) * ab + (vc / denominator) * ac;
}

/// CGAL's tree walked with a cheaper closest-point test, to the same answer as the tree's own
/// search. That search builds a sphere for every box it meets and a plane and a projection for
/// every triangle. Here a box is tested by its squared distance, and a triangle first by the
/// distance to its closest point found by its Voronoi regions: only a triangle that may come as
/// close as the best so far is projected, with CGAL's own projection and acceptance rule (not
/// farther, and another point), so that the answer is the tree's to the last bit.
class ClosestPointSearch {
public:
  ClosestPointSearch(const Eigen::Vector3d& query, const Eigen::Vector3d& start, Iterator start_triangle)
      : query_(query), at_(to_point(query)), best_(to_point(start)), best_triangle_(start_triangle),
        best_squared_(squared_distance(at_, best_)), best_distance_(std::sqrt(best_squared_)) {}

  bool go_further() const { return true; }
  void intersection(const Point&, const Primitive& primitive) {
    const Triangle& t = *primitive.id();
    // Round-off apart (far under a nanometre), the projection below lies as far as this: a
    // triangle clearly farther than the best cannot replace it.
    const double rough = (closest_on_triangle(query_, to_eigen(t[0]), to_eigen(t[1]), to_eigen(t[2])) - query_).norm();
    if (rough > best_distance_ + kRoundOff) return;
    const Point candidate = Kernel().construct_projected_point_3_object()(t, at_);
    const double squared = squared_distance(at_, candidate);
    if (squared <= best_squared_ && candidate != best_) {
      best_squared_ = squared;
      best_distance_ = std::sqrt(squared);
      best_ = candidate;
      best_triangle_ = primitive.id();
    }
  }
  // As CGAL's sphere and box test: a box is searched when its squared distance is at most the
  // best one.
  template <class Node>
  bool do_intersect(const Point&, const Node& node) const {
    const CGAL::Bbox_3& box = node.bbox();
    double squared = 0;
    for (int k = 0; k < 3; ++k) {
      const double c = query_[k];
      if (c < box.min(k)) squared += (box.min(k) - c) * (box.min(k) - c);
      else if (c > box.max(k)) squared += (c - box.max(k)) * (c - box.max(k));
    }
    return squared <= best_squared_;
  }

  Eigen::Vector3d point() const { return to_eigen(best_); }
  Iterator triangle() const { return best_triangle_; }

private:
  static double squared_distance(const Point& a, const Point& b) {
    return CGAL::square(a.x() - b.x()) + CGAL::square(a.y() - b.y()) + CGAL::square(a.z() - b.z());
  }
  Eigen::Vector3d query_;
  Point at_, best_;
  Iterator best_triangle_;
  double best_squared_, best_distance_;
  static constexpr double kRoundOff = 1e-9;  // mm
};

/// The surface point of a search's answer.
SurfacePoint surface_point(const Eigen::Vector3d& point, Iterator triangle, const std::vector<Triangle>& triangles,
                           const Eigen::Vector3d& query) {
  SurfacePoint result;
  result.point = point;
  result.triangle = static_cast<int>(triangle - triangles.cbegin());
  result.barycentric = barycentric(*triangle, result.point);
  result.distance = (result.point - query).norm();
  return result;
}
}  // namespace

SurfacePoint SurfaceLocator::closest(const Eigen::Vector3d& query) const {
  if (impl_->triangles.empty()) throw std::logic_error("SurfaceLocator::closest on an empty surface");
  // From the nearest triangle corner.
  size_t nearest = 0;
  double squared = 0;
  impl_->corner_tree->knnSearch(query.data(), 1, &nearest, &squared);
  ClosestPointSearch search(query, impl_->corners.points[nearest], impl_->triangles.cbegin() + impl_->corner_triangle[nearest]);
  impl_->tree.traversal(to_point(query), search);
  return surface_point(search.point(), search.triangle(), impl_->triangles, query);
}

SurfacePoint SurfaceLocator::closest(const Eigen::Vector3d& query, const SurfacePoint& hint) const {
  if (hint.triangle < 0 || hint.triangle >= static_cast<int>(impl_->triangles.size())) return closest(query);
  ClosestPointSearch search(query, hint.point, impl_->triangles.cbegin() + hint.triangle);
  impl_->tree.traversal(to_point(query), search);
  return surface_point(search.point(), search.triangle(), impl_->triangles, query);
}

std::optional<SurfacePoint> SurfaceLocator::closest_within(const Eigen::Vector3d& query, double radius,
                                                           const SurfacePoint* hint) const {
  if (impl_->triangles.empty()) return std::nullopt;
  // The search starts from the hint when it lies within the radius, else from a made-up point at
  // the radius: every box beyond it is pruned, and only a surface point at most as far replaces
  // it (so that the answer, when there is one, lies within the radius).
  const bool hinted = hint && hint->triangle >= 0 && hint->triangle < static_cast<int>(impl_->triangles.size()) &&
                      (hint->point - query).norm() < radius;
  const Eigen::Vector3d start = hinted ? hint->point : Eigen::Vector3d(query + Eigen::Vector3d(radius, 0, 0));
  ClosestPointSearch search(query, start, impl_->triangles.cbegin() + (hinted ? hint->triangle : 0));
  impl_->tree.traversal(to_point(query), search);
  if (!hinted && search.point() == start) return std::nullopt;
  SurfacePoint result = surface_point(search.point(), search.triangle(), impl_->triangles, query);
  if (result.distance > radius) return std::nullopt;
  return result;
}

std::optional<SurfacePoint> SurfaceLocator::first_hit(const Eigen::Vector3d& origin, const Eigen::Vector3d& direction,
                                                      int skip, double min_t) const {
  const Kernel::Ray_3 ray(to_point(origin), Kernel::Vector_3(direction.x(), direction.y(), direction.z()));
  const Iterator begin = impl_->triangles.cbegin();
  const Eigen::Vector3d unit = direction.normalized();
  // Skipped: the starting triangle, and any hit closer than min_t (the ray's own start).
  auto skip_primitive = [&](const Iterator& id) {
    if (static_cast<int>(id - begin) == skip) return true;
    const auto hit = CGAL::intersection(ray, *id);
    if (!hit) return true;
    if (const Point* p = boost::get<Point>(&*hit)) return (to_eigen(*p) - origin).dot(unit) <= min_t;
    return true;  // a ray running inside the triangle's plane: no crossing
  };
  const auto hit = impl_->tree.first_intersection(ray, skip_primitive);
  if (!hit) return std::nullopt;
  const Point* p = boost::get<Point>(&hit->first);
  if (!p) return std::nullopt;
  SurfacePoint result;
  result.point = to_eigen(*p);
  result.triangle = static_cast<int>(hit->second - begin);
  result.barycentric = barycentric(*hit->second, result.point);
  result.distance = (result.point - origin).norm();
  return result;
}

// ---------------------------------------------------------------------------------------------

struct PointIndex::Impl {
  Cloud cloud;
  std::unique_ptr<KdTree> tree;
};

PointIndex::PointIndex(const Vertices& points) : impl_(std::make_unique<Impl>()) {
  impl_->cloud.points.resize(static_cast<size_t>(points.rows()));
  for (Eigen::Index i = 0; i < points.rows(); ++i) impl_->cloud.points[static_cast<size_t>(i)] = points.row(i).transpose();
  impl_->tree = std::make_unique<KdTree>(3, impl_->cloud, nanoflann::KDTreeSingleIndexAdaptorParams(16));
}

PointIndex::~PointIndex() = default;
PointIndex::PointIndex(PointIndex&&) noexcept = default;
PointIndex& PointIndex::operator=(PointIndex&&) noexcept = default;

std::vector<PointIndex::Neighbour> PointIndex::nearest(const Eigen::Vector3d& query, int k) const {
  const size_t wanted = std::min<size_t>(static_cast<size_t>(std::max(k, 0)), impl_->cloud.points.size());
  std::vector<size_t> indices(wanted);
  std::vector<double> squared(wanted);
  const size_t found = wanted ? impl_->tree->knnSearch(query.data(), wanted, indices.data(), squared.data()) : 0;
  std::vector<Neighbour> result(found);
  for (size_t i = 0; i < found; ++i) result[i] = {static_cast<int>(indices[i]), std::sqrt(squared[i])};
  return result;
}

std::vector<PointIndex::Neighbour> PointIndex::within(const Eigen::Vector3d& query, double radius, bool nearest_first) const {
  std::vector<std::pair<size_t, double>> matches;
  impl_->tree->radiusSearch(query.data(), radius * radius, matches, nanoflann::SearchParams(32, 0, nearest_first));
  std::vector<Neighbour> result(matches.size());
  for (size_t i = 0; i < matches.size(); ++i)
    result[i] = {static_cast<int>(matches[i].first), std::sqrt(matches[i].second)};
  return result;
}

}  // namespace cleftplate
