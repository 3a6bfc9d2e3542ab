#include "mesh/geometry.h"

#include "support/shapes.h"

#include <gtest/gtest.h>

#include <cmath>

namespace cleftplate {
namespace {

TEST(Geometry, SphereAreaWithinHalfPercent) {
  const double r = 15.0;
  const Mesh sphere = testing::icosphere(r, 5);
  EXPECT_NEAR(surface_area(sphere) / (4 * M_PI * r * r), 1.0, 0.005);
  EXPECT_NEAR(signed_volume(sphere) / (4.0 / 3.0 * M_PI * r * r * r), 1.0, 0.01);
}

TEST(Geometry, BoxAreaVolumeAndNormals) {
  const Mesh box = testing::box({1, 2, 3}, {11, 7, 5});  // 10 × 5 × 2
  EXPECT_NEAR(surface_area(box), 2 * (50 + 20 + 10), 1e-9);
  EXPECT_NEAR(signed_volume(box), 100, 1e-9);
  const Vertices normals = triangle_normals(box);
  EXPECT_NEAR(normals.row(0).dot(Eigen::RowVector3d(0, 0, -1)), 1.0, 1e-12);
}

TEST(Geometry, SphereVertexNormalsAreRadial) {
  const Mesh sphere = testing::icosphere(3.0, 3, {4, 5, 6});
  for (auto weighting : {NormalWeighting::Area, NormalWeighting::Angle}) {
    const Vertices normals = vertex_normals(sphere, weighting);
    double worst = 1;
    for (int i = 0; i < sphere.num_vertices(); ++i) {
      const Eigen::Vector3d radial = (sphere.vertex(i) - Eigen::Vector3d(4, 5, 6)).normalized();
      worst = std::min(worst, radial.dot(normals.row(i).transpose()));
    }
    EXPECT_GT(worst, 0.999);
  }
}

}  // namespace
}  // namespace cleftplate
