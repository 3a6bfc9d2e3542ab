#include "app/render.h"

#include "support/shapes.h"

#include <gtest/gtest.h>

namespace cleftplate {
namespace {

Mesh moved(Mesh mesh, const Eigen::Vector3d& by) {
  mesh.vertices.rowwise() += by.transpose();
  return mesh;
}

/// The columns of the picture that are not background.
std::pair<int, int> drawn_columns(const Image& image) {
  int lo = image.width, hi = -1;
  for (int y = 0; y < image.height; ++y)
    for (int x = 0; x < image.width; ++x)
      if (image.pixels[static_cast<size_t>(y) * image.width + x] != std::array<unsigned char, 3>{255, 255, 255}) {
        lo = std::min(lo, x);
        hi = std::max(hi, x);
      }
  return {lo, hi};
}

TEST(Picture, ACopyDrawnOnIsThePictureOfAllItsMeshes) {
  const Mesh large = testing::icosphere(10.0, 3);
  const Mesh inside = moved(testing::icosphere(3.0, 2), {2, 1, -9});  // pokes out below, within the frame
  const Mesh outside = moved(testing::icosphere(3.0, 2), {12, 0, 0});
  RenderOptions options;
  options.width = options.height = 200;
  Picture scan({&large}, options);
  scan.draw(large, {200, 180, 160});
  EXPECT_TRUE(scan.frames(inside));
  EXPECT_FALSE(scan.frames(outside));
  Picture over = scan;
  over.draw(inside, {90, 140, 220});
  const Image at_once = render_overlay({&large, &inside}, {{200, 180, 160}, {90, 140, 220}}, options);
  EXPECT_EQ(over.image().pixels, at_once.pixels);
  // The copy was drawn on alone: the scan's picture is as it was.
  EXPECT_EQ(scan.image().pixels, render_overlay({&large}, {{200, 180, 160}}, options).pixels);
  EXPECT_NE(scan.image().pixels, at_once.pixels);
}

TEST(Picture, AMarginLeavesRoomAroundTheMeshes) {
  const Mesh sphere = testing::icosphere(10.0, 3);
  RenderOptions options;
  options.width = options.height = 200;
  const auto [lo, hi] = drawn_columns(render(sphere, options));
  options.margin = 10;  // the frame spans 40 mm, not 20
  const auto [lo_margin, hi_margin] = drawn_columns(render(sphere, options));
  EXPECT_NEAR(hi - lo, 184, 3);  // 92% of the width
  EXPECT_NEAR(hi_margin - lo_margin, 92, 3);
  Picture picture({&sphere}, options);
  EXPECT_TRUE(picture.frames(moved(testing::icosphere(3.0, 1), {16, 0, 0})));   // reaches 19 mm: within 20
  EXPECT_FALSE(picture.frames(moved(testing::icosphere(3.0, 1), {18, 0, 0})));  // reaches 21 mm
}

}  // namespace
}  // namespace cleftplate
