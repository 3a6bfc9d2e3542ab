#include "plate/printability.h"

#include "support/shapes.h"

#include <gtest/gtest.h>

#include <cmath>

namespace cleftplate {
namespace {

TEST(Printability, ClosedBoxIsPrintable) {
  const PrintabilityReport r = check_printability(testing::box({0, 0, 0}, {20, 10, 4}));
  EXPECT_TRUE(r.printable) << (r.problems.empty() ? "" : r.problems.front());
  EXPECT_TRUE(r.closed);
  EXPECT_TRUE(r.edge_manifold && r.vertex_manifold && r.consistently_oriented && r.outward_oriented && r.bounds_volume);
  EXPECT_EQ(r.self_intersections, 0);
  EXPECT_EQ(r.components, 1);
  EXPECT_NEAR(r.volume_mm3, 800, 1e-9);
  EXPECT_NEAR(r.area_mm2, 2 * (200 + 80 + 40), 1e-9);
  ASSERT_TRUE(r.thickness_mm.measured);
  EXPECT_NEAR(r.thickness_mm.min, 4.0, 1e-9);  // the thinnest dimension
  EXPECT_NEAR(r.thickness_mm.max, 20.0, 1e-9);
}

TEST(Printability, BoxWithoutOneFaceIsNotClosed) {
  Mesh box = testing::box({0, 0, 0}, {20, 10, 4});
  box.triangles.conservativeResize(11, 3);
  const PrintabilityReport r = check_printability(box);
  EXPECT_FALSE(r.closed);
  EXPECT_EQ(r.boundary_edges, 3);
  EXPECT_FALSE(r.printable);
  EXPECT_FALSE(r.thickness_mm.measured);
}

TEST(Printability, InterpenetratingBoxesReportSelfIntersections) {
  const PrintabilityReport r = check_printability(
      testing::concatenate(testing::box({0, 0, 0}, {10, 10, 10}), testing::box({5, 5, 5}, {15, 15, 15})));
  EXPECT_GT(r.self_intersections, 0);
  EXPECT_EQ(r.components, 2);
  EXPECT_FALSE(r.bounds_volume);
  EXPECT_FALSE(r.printable);
}

TEST(Printability, HollowShellMedianThicknessIsTwoMillimetres) {
  const PrintabilityReport r = check_printability(testing::hollow_sphere(12.0, 10.0, 4));
  EXPECT_TRUE(r.printable) << (r.problems.empty() ? "" : r.problems.front());
  EXPECT_EQ(r.components, 2);
  ASSERT_TRUE(r.thickness_mm.measured);
  EXPECT_NEAR(r.thickness_mm.median, 2.0, 0.05);
  EXPECT_NEAR(r.thickness_mm.p5, 2.0, 0.05);
  EXPECT_GT(r.thickness_mm.min, 1.9);
}

/// A torus about the z axis (radii R and r), n × m quads split in two, outward.
Mesh torus(double R, double r, int n, int m, const Eigen::Vector3d& centre = Eigen::Vector3d::Zero()) {
  Mesh mesh;
  mesh.vertices.resize(n * m, 3);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < m; ++j) {
      const double u = 2 * M_PI * i / n, v = 2 * M_PI * j / m;
      mesh.vertices.row(i * m + j) << centre.x() + (R + r * std::cos(v)) * std::cos(u), centre.y() + (R + r * std::cos(v)) * std::sin(u),
          centre.z() + r * std::sin(v);
    }
  mesh.triangles.resize(2 * n * m, 3);
  int t = 0;
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < m; ++j) {
      const int a = i * m + j, b = ((i + 1) % n) * m + j, c = ((i + 1) % n) * m + (j + 1) % m, d = i * m + (j + 1) % m;
      mesh.triangles.row(t++) << a, b, c;
      mesh.triangles.row(t++) << a, c, d;
    }
  return mesh;
}

TEST(Printability, CountsTheHolesThroughIt) {
  const PrintabilityReport ring = check_printability(torus(10, 3, 48, 16));
  EXPECT_TRUE(ring.printable) << (ring.problems.empty() ? "" : ring.problems.front());
  EXPECT_EQ(ring.holes_through, 1);
  EXPECT_EQ(check_printability(testing::concatenate(torus(10, 3, 48, 16), torus(10, 3, 48, 16, {40, 0, 0}))).holes_through, 2);
  EXPECT_EQ(check_printability(testing::box({0, 0, 0}, {20, 10, 4})).holes_through, 0);
  EXPECT_EQ(check_printability(testing::hollow_sphere(12.0, 10.0, 3)).holes_through, 0);  // two shells, no hole
  Mesh open = testing::box({0, 0, 0}, {20, 10, 4});
  open.triangles.conservativeResize(11, 3);
  EXPECT_EQ(check_printability(open).holes_through, -1);  // not counted
}

TEST(Printability, InwardFacingShellIsNotPrintable) {
  Mesh inside_out = testing::icosphere(10, 2);
  inside_out.triangles.col(1).swap(inside_out.triangles.col(2));
  const PrintabilityReport r = check_printability(inside_out);
  EXPECT_TRUE(r.closed);
  EXPECT_FALSE(r.outward_oriented);
  EXPECT_FALSE(r.printable);
}

TEST(Printability, MinimumThicknessOption) {
  PrintabilityOptions options;
  options.min_thickness_mm = 2.5;
  EXPECT_FALSE(check_printability(testing::hollow_sphere(12.0, 10.0, 3), options).printable);
  options.min_thickness_mm = 1.5;
  EXPECT_TRUE(check_printability(testing::hollow_sphere(12.0, 10.0, 3), options).printable);
}

}  // namespace
}  // namespace cleftplate
