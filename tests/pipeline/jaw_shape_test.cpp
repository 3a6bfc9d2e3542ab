// The geometric jaw test: every upper jaw passes (either family, either style, any pose and size),
// what is no upper jaw does not.
#include "pipeline/jaw_shape.h"

#include "anatomy/phantom.h"
#include "mesh/io.h"
#include "support/shapes.h"

#include "support/cases.h"

#include <gtest/gtest.h>

#include <cstdio>

namespace cleftplate {
namespace {

std::string describe(const JawShape& s) {
  char text[160];
  std::snprintf(text, sizeof text, "concave %.3f, deepest %.2f mm, solidity %.3f, hollow %.0f mm2", s.concave_fraction,
                s.deepest_concavity, s.solidity, s.hollow_area);
  return text;
}

TEST(JawShape, EveryPhantomIsAnUpperJaw) {
  const std::vector<CleftDiagnosis>& diagnoses = testing::kEveryDiagnosis;
  int seed = 1;
  double least_concave = 1, least_solid = 1, most_hollow = 0;
  for (PhantomFamily family : {PhantomFamily::Heightfield, PhantomFamily::Sculpted})
    for (bool cast : {false, true})
      for (const CleftDiagnosis& diagnosis : diagnoses) {
        PhantomOptions options = testing::posed_phantom(family, diagnosis, static_cast<std::uint64_t>(seed++), cast);
        options.holes = !cast && seed % 2 == 0;
        options.sparse_buccal = !cast && seed % 3 == 0;
        const Phantom phantom = make_phantom(options);
        const JawShape shape = assess_jaw_shape(phantom.scan);
        least_concave = std::min(least_concave, shape.concave_fraction);
        least_solid = std::min(least_solid, shape.solidity);
        most_hollow = std::max(most_hollow, shape.hollow_area);
        EXPECT_TRUE(shape.upper_jaw) << family_name(family) << " " << type_name(diagnosis.type) << (cast ? " cast" : " intraoral")
                                     << " seed " << options.seed << ": " << describe(shape) << ": " << shape.why;
        // It is seen along the occlusal axis, one way or the other.
        const Eigen::Vector3d occlusal = phantom.pose.topLeftCorner<3, 3>() * Eigen::Vector3d::UnitZ();
        EXPECT_GT(std::abs(shape.view.dot(occlusal)), 0.8) << family_name(family) << " seed " << options.seed;
      }
  std::printf("20 phantoms: concave fraction at least %.3f, solidity at least %.3f, hollow at most %.0f mm2\n", least_concave,
              least_solid, most_hollow);
}

TEST(JawShape, LargeAndWarpedScansAreUpperJaws) {
  for (PhantomFamily family : {PhantomFamily::Heightfield, PhantomFamily::Sculpted}) {
    PhantomOptions options;
    options.family = family;
    options.diagnosis = {CleftType::Bclp, Side::None};
    options.seed = 40;
    options.random_pose = true;
    options.triangles = family == PhantomFamily::Heightfield ? 400000 : 150000;
    Phantom phantom = make_phantom(options);
    random_warp(phantom, 3);
    const JawShape shape = assess_jaw_shape(phantom.scan);
    std::printf("%s, %d triangles, warped: %s\n", family_name(family), phantom.scan.num_triangles(), describe(shape).c_str());
    EXPECT_TRUE(shape.upper_jaw) << family_name(family) << ": " << describe(shape);
  }
}

TEST(JawShape, WhatIsNoUpperJawIsNot) {
  const auto refused = [](const Mesh& mesh, const char* what) {
    const JawShape shape = assess_jaw_shape(mesh);
    std::printf("%s: %s\n", what, describe(shape).c_str());
    EXPECT_FALSE(shape.upper_jaw) << what << ": " << describe(shape);
    EXPECT_FALSE(shape.why.empty()) << what;
  };
  refused(testing::icosphere(20.0, 5), "a sphere");
  refused(testing::hollow_sphere(20.0, 18.0, 4), "a hollow sphere");
  refused(testing::box({0, 0, 0}, {30, 25, 20}), "a box");
  refused(testing::box({0, 0, 0}, {45, 40, 2}), "a flat plate");
  // A phantom's arch without its palate, cleft and premaxilla: a horseshoe, as a lower jaw's ridge.
  for (PhantomFamily family : {PhantomFamily::Heightfield, PhantomFamily::Sculpted}) {
    const Phantom phantom = make_phantom(testing::posed_phantom(family, {CleftType::Cp, Side::None}, 9, false));
    refused(testing::arch_alone(phantom), family == PhantomFamily::Heightfield ? "an arch (heightfield)" : "an arch (sculpted)");
  }
}

}  // namespace
}  // namespace cleftplate
