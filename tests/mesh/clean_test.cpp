#include "mesh/clean.h"

#include "mesh/geometry.h"
#include "mesh/topology.h"
#include "support/shapes.h"

#include <gtest/gtest.h>

namespace cleftplate {
namespace {

TEST(Clean, MergesSoupIntoIndexedMesh) {
  const Mesh box = testing::box({0, 0, 0}, {10, 10, 10});
  Mesh soup;
  soup.vertices.resize(36, 3);
  soup.triangles.resize(12, 3);
  for (int t = 0; t < 12; ++t)
    for (int k = 0; k < 3; ++k) {
      soup.vertices.row(3 * t + k) = box.vertices.row(box.triangles(t, k));
      soup.triangles(t, k) = 3 * t + k;
    }
  EXPECT_EQ(merge_duplicate_vertices(soup), 28);
  EXPECT_EQ(soup.num_vertices(), 8);
  EXPECT_EQ(manifold_report(soup, edge_topology(soup)).boundary_edges, 0);
}

TEST(Clean, DropsDegenerateDuplicateAndUnreferenced) {
  Mesh mesh = testing::grid(4, 1.0);
  const int original = mesh.num_triangles();
  mesh.triangles.conservativeResize(original + 3, 3);
  mesh.triangles.row(original) << 0, 0, 1;      // repeated corner
  mesh.triangles.row(original + 1) << 0, 1, 2;  // collinear: zero area
  mesh.triangles.row(original + 2) = mesh.triangles.row(0).reverse();  // the same triangle again
  mesh.vertices.conservativeResize(mesh.num_vertices() + 2, 3);
  mesh.vertices.bottomRows(2) << 99, 99, 99, 98, 98, 98;  // unreferenced
  const CleanReport report = clean(mesh);
  EXPECT_EQ(report.removed_triangles, 3);
  EXPECT_EQ(report.removed_vertices, 2);
  EXPECT_EQ(mesh.num_triangles(), original);
  EXPECT_EQ(report.components, 1);
}

TEST(Clean, OrientsFlippedTrianglesToTheMajority) {
  Mesh sphere = testing::icosphere(10, 2);
  const double volume = signed_volume(sphere);
  for (int t = 0; t < sphere.num_triangles(); t += 7) std::swap(sphere.triangles(t, 1), sphere.triangles(t, 2));
  const OrientationResult result = orient_consistently(sphere);
  EXPECT_TRUE(result.orientable);
  EXPECT_EQ(result.flipped, (sphere.num_triangles() + 6) / 7);
  EXPECT_NEAR(signed_volume(sphere), volume, 1e-9);
  EXPECT_EQ(manifold_report(sphere, edge_topology(sphere)).inconsistent_edges, 0);
}

TEST(Clean, CountsComponents) {
  const Mesh two = testing::concatenate(testing::box({0, 0, 0}, {1, 1, 1}), testing::icosphere(1, 1, {5, 0, 0}));
  int count = 0;
  const auto labels = connected_components(two, &count);
  EXPECT_EQ(count, 2);
  EXPECT_EQ(labels.front(), 0);
  EXPECT_EQ(labels.back(), 1);
}

}  // namespace
}  // namespace cleftplate
