#include "plate/solidify.h"

#include "mesh/geometry.h"
#include "mesh/intersections.h"
#include "mesh/topology.h"
#include "plate/printability.h"
#include "support/shapes.h"

#include <gtest/gtest.h>

#include <cmath>

namespace cleftplate {
namespace {

/// Upward unit directions for every vertex.
Vertices up(const Mesh& mesh) {
  Vertices d = Vertices::Zero(mesh.num_vertices(), 3);
  d.col(2).setOnes();
  return d;
}

TEST(Solidify, AFlatPatchBecomesASlabWithARoundedRim) {
  // 12 × 12 mm, 2 mm thick: the slab plus a half cylinder of radius 1 mm along the 48 mm outline
  // (and the four quarter spheres at its corners).
  const Mesh patch = testing::grid(24, 0.5);
  const SolidShell shell = solidify(patch, up(patch), 2.0, 0.25);
  const PrintabilityReport r = check_printability(shell.solid);
  EXPECT_TRUE(r.printable) << (r.problems.empty() ? "" : r.problems.front());
  EXPECT_EQ(r.components, 1);
  const double expected = 144 * 2.0 + 0.5 * M_PI * 1.0 * 48 + 4.0 / 3.0 * M_PI;
  EXPECT_NEAR(r.volume_mm3, expected, 0.02 * expected);
  EXPECT_NEAR(r.thickness_mm.median, 2.0, 0.02);
  // The tissue side lies on the patch, and the patch's outline is where the rim begins.
  ASSERT_GT(shell.intaglio.num_vertices(), 0);
  const BoundingBox box = bounding_box(shell.intaglio);
  EXPECT_NEAR(box.min.z(), 0.0, 0.01);
  EXPECT_LT(box.max.z(), 0.35);
  EXPECT_NEAR(box.min.x(), 0.0, 0.6);
  EXPECT_NEAR(box.max.x(), 12.0, 0.6);
  // It faces the oral side, as the surface it came from.
  EXPECT_GT(triangle_normals(shell.intaglio).col(2).mean(), 0.9);
}

TEST(Solidify, AFoldedSurfaceStillGivesAShellFreeOfSelfIntersections) {
  // A strip of the patch pushed through the rest: the kind of fold a runaway registration makes,
  // and on which a shell built from two offset sides and a rim intersects itself.
  Mesh patch = testing::grid(24, 0.5);
  for (int v = 0; v < patch.num_vertices(); ++v) {
    const double x = patch.vertices(v, 0);
    // The strip lands 3 mm back over the flat part, tilted through it.
    if (x > 5 && x < 7) patch.vertices(v, 0) = x - 3, patch.vertices(v, 2) = 0.3 * (x - 6);
  }
  ASSERT_FALSE(find_self_intersections(patch).pairs.empty());
  const SolidShell shell = solidify(patch, up(patch), 2.0, 0.3);
  const PrintabilityReport r = check_printability(shell.solid);
  EXPECT_TRUE(r.printable) << (r.problems.empty() ? "" : r.problems.front());
  EXPECT_EQ(r.self_intersections, 0);
}

TEST(Solidify, KeepsOutOfWhatItIsToldToKeepOutOf) {
  // The patch lies 0.5 mm deep in a tissue whose surface is the plane z = 0.5: the plate starts
  // at the tissue's surface instead, and is thinner by as much.
  Mesh patch = testing::grid(24, 0.5);
  const SolidShell shell = solidify(patch, up(patch), 2.0, 0.25, [](const Eigen::Vector3d& p) { return 0.5 - p.z(); });
  const PrintabilityReport r = check_printability(shell.solid);
  EXPECT_TRUE(r.printable) << (r.problems.empty() ? "" : r.problems.front());
  EXPECT_NEAR(bounding_box(shell.solid).min.z(), 0.5, 0.01);
  EXPECT_NEAR(r.thickness_mm.median, 1.5, 0.03);
}

TEST(Solidify, CarriesTheSurfacesVertexPropertiesToItsTissueSide) {
  Mesh patch = testing::grid(24, 0.5);
  std::vector<double> left(patch.num_vertices());
  for (int v = 0; v < patch.num_vertices(); ++v) left[v] = patch.vertices(v, 0) < 6 ? 1 : 2;
  patch.set_property("region", PropertyType::UInt8, left);
  const SolidShell shell = solidify(patch, up(patch), 2.0, 0.25);
  const auto* region = shell.intaglio.property("region");
  ASSERT_NE(region, nullptr);
  int wrong = 0;
  for (int v = 0; v < shell.intaglio.num_vertices(); ++v) {
    const double x = shell.intaglio.vertices(v, 0);
    if (std::abs(x - 6) > 0.5) wrong += region->values[v] != (x < 6 ? 1 : 2);
  }
  EXPECT_EQ(wrong, 0);
}

}  // namespace
}  // namespace cleftplate
