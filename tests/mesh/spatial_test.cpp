#include "mesh/spatial.h"

#include "mesh/geometry.h"
#include "mesh/topology.h"

#include "support/shapes.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

namespace cleftplate {
namespace {

TEST(SurfaceLocator, ClosestPointOnSphereIsRadial) {
  const double r = 10.0;
  const Mesh sphere = testing::icosphere(r, 4);
  const SurfaceLocator locator(sphere);
  std::mt19937 rng(3);
  std::normal_distribution<double> gauss;
  for (int i = 0; i < 200; ++i) {
    const Eigen::Vector3d direction = Eigen::Vector3d(gauss(rng), gauss(rng), gauss(rng)).normalized();
    const double distance = 1.0 + 5.0 * i / 200.0;
    const SurfacePoint hit = locator.closest((r + distance) * direction);
    EXPECT_NEAR(hit.distance, distance, 0.02);  // the polyhedron lies within 0.02 mm of the sphere
    EXPECT_GT(hit.point.normalized().dot(direction), 0.999);
    // The barycentric coordinates reproduce the point on its triangle.
    Eigen::Vector3d from_barycentric = Eigen::Vector3d::Zero();
    for (int k = 0; k < 3; ++k) from_barycentric += hit.barycentric[k] * sphere.vertex(sphere.triangles(hit.triangle, k));
    EXPECT_LT((from_barycentric - hit.point).norm(), 1e-9);
  }
}

TEST(SurfaceLocator, EverySearchFindsTheClosestOfAllTriangles) {
  // A bumpy sphere, queried inside, near and far; the answer is checked against every triangle
  // (the distance to a triangle as the minimum over a fine sampling of it, which only overestimates).
  Mesh bumpy = testing::icosphere(8.0, 3);
  for (int v = 0; v < bumpy.num_vertices(); ++v) {
    const Eigen::Vector3d p = bumpy.vertex(v);
    bumpy.vertices.row(v) *= 1 + 0.15 * std::sin(3 * p.x()) * std::cos(2 * p.y());
  }
  const SurfaceLocator locator(bumpy);
  auto brute_force = [&](const Eigen::Vector3d& q) {
    double best = 1e300;
    for (int f = 0; f < bumpy.num_triangles(); ++f) {
      const Eigen::Vector3d a = bumpy.vertex(bumpy.triangles(f, 0)), b = bumpy.vertex(bumpy.triangles(f, 1)),
                            c = bumpy.vertex(bumpy.triangles(f, 2));
      constexpr int k = 24;
      for (int i = 0; i <= k; ++i)
        for (int j = 0; i + j <= k; ++j) best = std::min(best, (a + (b - a) * i / k + (c - a) * j / k - q).norm());
    }
    return best;
  };
  std::mt19937 rng(11);
  std::normal_distribution<double> gauss;
  SurfacePoint previous = locator.closest(Eigen::Vector3d(20, 0, 0));
  for (int i = 0; i < 60; ++i) {
    const Eigen::Vector3d direction = Eigen::Vector3d(gauss(rng), gauss(rng), gauss(rng)).normalized();
    const Eigen::Vector3d q = (2.0 + 14.0 * i / 60.0) * direction;  // from deep inside to 8 mm out
    const SurfacePoint hit = locator.closest(q);
    const double truth = brute_force(q);
    // Within the sampling's overestimate (a 24th of an edge of about 1.5 mm), never below it.
    EXPECT_LE(hit.distance, truth + 1e-9) << i;
    EXPECT_GT(hit.distance, truth - 0.07) << i;
    EXPECT_NEAR((hit.point - q).norm(), hit.distance, 1e-12);
    // From a hint far away (the last query's answer), the same point.
    const SurfacePoint hinted = locator.closest(q, previous);
    EXPECT_EQ(hinted.point, hit.point) << i;
    // Bounded: the same point within the radius, none beyond it, with or without a hint.
    for (const SurfacePoint* hint : {static_cast<const SurfacePoint*>(nullptr), static_cast<const SurfacePoint*>(&previous)}) {
      const auto near = locator.closest_within(q, hit.distance * 1.01 + 1e-9, hint);
      ASSERT_TRUE(near) << i;
      EXPECT_EQ(near->point, hit.point) << i;
      EXPECT_FALSE(locator.closest_within(q, hit.distance * 0.99, hint)) << i;
    }
    previous = hit;
  }
}

TEST(PseudoNormal, GivesTheSideOfAClosedSurfaceWhereverTheClosestPointLies) {
  // A coarse closed surface with sharp bumps (creases and corners everywhere), queried from 0.1 to
  // 4 mm off it: the side by the pseudo-normal at the closest feature is the side by the parity of
  // a ray's crossings, at every query.
  Mesh bumpy = testing::icosphere(8.0, 2);
  for (int v = 0; v < bumpy.num_vertices(); ++v) {
    const Eigen::Vector3d p = bumpy.vertex(v);
    bumpy.vertices.row(v) *= 1 + 0.25 * std::sin(5 * p.x() + 1) * std::cos(4 * p.y()) * std::sin(3 * p.z() + 2);
  }
  const SurfaceLocator locator(bumpy);
  const Vertices faces = triangle_normals(bumpy), corners = vertex_normals(bumpy, NormalWeighting::Angle);
  const std::vector<std::vector<int>> around = vertex_triangles(bumpy);
  const Eigen::Vector3d ray = Eigen::Vector3d(0.5377, 0.8622, 0.3188).normalized();
  auto inside = [&](const Eigen::Vector3d& q) {
    int crossings = 0;
    Eigen::Vector3d from = q;
    int skip = -1;
    while (const auto hit = locator.first_hit(from, ray, skip)) {
      ++crossings;
      from = hit->point;
      skip = hit->triangle;
    }
    return crossings % 2 == 1;
  };
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> uniform(-13.0, 13.0);
  int queried = 0, at_features = 0;
  while (queried < 1500) {
    const Eigen::Vector3d q(uniform(rng), uniform(rng), uniform(rng));
    const SurfacePoint hit = locator.closest(q);
    if (hit.distance < 0.1 || hit.distance > 4.0) continue;
    ++queried;
    at_features += feature_corners(bumpy, hit).count < 3;
    const bool truth = inside(q);
    const bool by_pseudo = (q - hit.point).dot(pseudo_normal(bumpy, faces, corners, around, hit)) < 0;
    EXPECT_EQ(by_pseudo, truth) << q.transpose() << " at " << hit.distance << " mm";
  }
  EXPECT_GT(at_features, 300);  // the case is a hard one: many closest points on edges and corners
}

TEST(SurfaceLocator, RayThroughBoxHitsTheFarWall) {
  const Mesh box = testing::box({0, 0, 0}, {10, 10, 4});
  const SurfaceLocator locator(box);
  const auto hit = locator.first_hit({3, 3, 4}, {0, 0, -1}, /*skip=*/-1, /*min_t=*/1e-6);
  ASSERT_TRUE(hit);
  EXPECT_NEAR(hit->distance, 4.0, 1e-12);
  EXPECT_FALSE(locator.first_hit({3, 3, 5}, {0, 0, 1}));
}

TEST(PointIndex, NearestAndRadiusMatchBruteForce) {
  const Mesh sphere = testing::icosphere(5.0, 3);
  const PointIndex index(sphere.vertices);
  const Eigen::Vector3d query(1, 2, 3.5);
  const auto nearest = index.nearest(query, 5);
  ASSERT_EQ(nearest.size(), 5u);
  std::vector<double> brute(sphere.num_vertices());
  for (int i = 0; i < sphere.num_vertices(); ++i) brute[i] = (sphere.vertex(i) - query).norm();
  std::vector<double> sorted = brute;
  std::sort(sorted.begin(), sorted.end());
  for (int k = 0; k < 5; ++k) EXPECT_NEAR(nearest[k].distance, sorted[k], 1e-12);
  EXPECT_NEAR(brute[nearest[0].index], sorted[0], 1e-12);
  const auto within = index.within(query, 2.0);
  EXPECT_EQ(static_cast<long>(within.size()), std::count_if(brute.begin(), brute.end(), [](double d) { return d <= 2.0; }));
  for (size_t k = 1; k < within.size(); ++k) EXPECT_LE(within[k - 1].distance, within[k].distance);
  // In any order: the same points.
  auto unordered = index.within(query, 2.0, /*nearest_first=*/false);
  ASSERT_EQ(unordered.size(), within.size());
  std::vector<int> a, b;
  for (size_t k = 0; k < within.size(); ++k) a.push_back(within[k].index), b.push_back(unordered[k].index);
  std::sort(a.begin(), a.end());
  std::sort(b.begin(), b.end());
  EXPECT_EQ(a, b);
}

}  // namespace
}  // namespace cleftplate
