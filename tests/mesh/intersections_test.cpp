#include "mesh/intersections.h"

#include "support/shapes.h"

#include <gtest/gtest.h>

namespace cleftplate {
namespace {

TEST(SelfIntersections, ClosedShapesHaveNone) {
  EXPECT_TRUE(find_self_intersections(testing::box({0, 0, 0}, {10, 10, 10})).pairs.empty());
  EXPECT_TRUE(find_self_intersections(testing::icosphere(8, 3)).pairs.empty());
  EXPECT_TRUE(find_self_intersections(testing::hollow_sphere(10, 8, 2)).pairs.empty());
}

TEST(SelfIntersections, InterpenetratingBoxesIntersect) {
  const Mesh boxes = testing::concatenate(testing::box({0, 0, 0}, {10, 10, 10}), testing::box({5, 5, 5}, {15, 15, 15}));
  const SelfIntersections result = find_self_intersections(boxes);
  EXPECT_GT(result.pairs.size(), 0u);
  for (const auto& [a, b] : result.pairs) {
    EXPECT_LT(a, 12);  // each pair has one triangle of each box
    EXPECT_GE(b, 12);
  }
  // Boxes that only touch at a distance of 1 mm do not.
  EXPECT_TRUE(find_self_intersections(testing::concatenate(testing::box({0, 0, 0}, {10, 10, 10}),
                                                           testing::box({11, 0, 0}, {20, 10, 10})))
                  .pairs.empty());
}

TEST(SelfIntersections, FoldedSheetAndDegenerateTriangle) {
  // Two triangles sharing an edge, folded flat onto each other (coplanar overlap).
  Mesh fold;
  fold.vertices.resize(4, 3);
  fold.vertices << 0, 0, 0, 10, 0, 0, 5, 5, 0, 6, 4, 0;
  fold.triangles.resize(2, 3);
  fold.triangles << 0, 1, 2, 1, 0, 3;
  EXPECT_EQ(find_self_intersections(fold).pairs.size(), 1u);
  // The same pair unfolded does not intersect.
  fold.vertices.row(3) << 5, -5, 0;
  EXPECT_TRUE(find_self_intersections(fold).pairs.empty());
  fold.vertices.row(3) << 20, 0, 0;  // collinear with the shared edge
  EXPECT_EQ(find_self_intersections(fold).degenerate_triangles, 1);
}

TEST(SelfIntersections, NeedlesThroughALargeSheetMeetTheTrianglesTheyPierce) {
  // 20,000 triangles: past the size below which the search compares all pairs, so the tree's own
  // search runs. Three thin upright triangles, each through a sheet triangle's centroid, meet
  // that triangle and no other.
  const Mesh sheet = testing::grid(100, 0.5);
  const int m = sheet.num_triangles();
  ASSERT_EQ(m, 20000);
  Mesh needles;
  needles.vertices.resize(9, 3);
  needles.triangles.resize(3, 3);
  std::vector<std::pair<int, int>> expected;
  int k = 0;
  for (const int pierced : {137, 9871, 19990}) {
    const Eigen::Vector3d c =
        (sheet.vertex(sheet.triangles(pierced, 0)) + sheet.vertex(sheet.triangles(pierced, 1)) + sheet.vertex(sheet.triangles(pierced, 2))) / 3;
    needles.vertices.row(3 * k) << c.x(), c.y(), -1;
    needles.vertices.row(3 * k + 1) << c.x(), c.y(), 1;
    needles.vertices.row(3 * k + 2) << c.x() + 0.002, c.y() + 0.001, 1;
    needles.triangles.row(k) << 3 * k, 3 * k + 1, 3 * k + 2;
    expected.emplace_back(pierced, m + k);
    ++k;
  }
  EXPECT_TRUE(find_self_intersections(sheet).pairs.empty());
  EXPECT_EQ(find_self_intersections(testing::concatenate(sheet, needles)).pairs, expected);
}

}  // namespace
}  // namespace cleftplate
