#include "mesh/spatial.h"

#include "support/shapes.h"

#include <gtest/gtest.h>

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
}

}  // namespace
}  // namespace cleftplate
