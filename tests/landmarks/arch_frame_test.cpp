// The arch's frame from the geometry alone (no network): near the true template frame on jaws of
// both families in any pose, and none on shapes that have no arch open at one end.
#include "landmarks/arch_frame.h"
#include "landmarks/inference.h"

#include "anatomy/phantom.h"
#include "mesh/topology.h"

#include "support/cases.h"
#include "support/shapes.h"

#include <Eigen/Geometry>

#include <algorithm>
#include <cstdio>
#include <vector>

#include <gtest/gtest.h>

namespace cleftplate {
namespace {

TEST(FrameDifference, ARotationAboutTheArchCentreAndAShift) {
  Eigen::Matrix4d a = Eigen::Matrix4d::Identity(), b = Eigen::Matrix4d::Identity();
  // b: turned 30° about the vertical through the arch's centre: the centre stays where it is.
  const Eigen::Matrix3d turn = Eigen::AngleAxisd(30 * M_PI / 180, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  b.topLeftCorner<3, 3>() = turn;
  b.topRightCorner<3, 1>() = kArchCentre - turn * kArchCentre;
  FrameDifference d = frame_difference(a, b);
  EXPECT_NEAR(d.degrees, 30.0, 1e-9);
  EXPECT_NEAR(d.millimetres, 0.0, 1e-9);
  // Shifted 4 mm along x as well: the centre lands 4 mm away.
  b(0, 3) += 4;
  d = frame_difference(a, b);
  EXPECT_NEAR(d.degrees, 30.0, 1e-9);
  EXPECT_NEAR(d.millimetres, 4.0, 1e-9);
}

// Every diagnosis, casts and intraoral scans, any pose: the frame against the one the truth
// landmarks fit. Measured on held-out phantoms of bench/landmark_accuracy's mix (60 of each family,
// 60k triangles): median 2.5° and 1.7 mm (heightfield), 4.4° and 2.0 mm (sculpted); about one
// scan in four of the sculpted family is more than 10° or 5 mm off, which is why the frame only
// checks stage 1's (run_landmark_stages).
TEST(ArchFrame, NearTheTrueFrameOnJawsOfBothFamiliesInAnyPose) {
  for (PhantomFamily family : {PhantomFamily::Heightfield, PhantomFamily::Sculpted}) {
    std::vector<double> degrees, millimetres;
    int near = 0, total = 0;
    for (const CleftDiagnosis& diagnosis : testing::kEveryDiagnosis)
      for (std::uint64_t seed = 1; seed <= 2; ++seed) {
        const PhantomOptions options = testing::posed_phantom(family, diagnosis, seed + 300, seed % 2 == 0);
        const Phantom phantom = make_phantom(options);
        const Eigen::Matrix4d truth = fit_to_template(phantom.landmarks, phantom.diagnosis);
        const auto frame = geometric_arch_frame(phantom.scan);
        ++total;
        SCOPED_TRACE(std::string(family_name(family)) + " " + type_name(diagnosis.type) + " seed " + std::to_string(options.seed));
        if (!frame) {
          std::printf("%s %s seed %llu: no frame\n", family_name(family), type_name(diagnosis.type),
                      static_cast<unsigned long long>(options.seed));
          continue;
        }
        const FrameDifference d = frame_difference(frame->scan_to_template, truth);
        std::printf("%s %s seed %llu: %.1f° %.1f mm off, opening %.0f°, fit %.2f mm\n", family_name(family),
                    type_name(diagnosis.type), static_cast<unsigned long long>(options.seed), d.degrees, d.millimetres,
                    frame->opening, frame->fit);
        degrees.push_back(d.degrees);
        millimetres.push_back(d.millimetres);
        near += d.degrees < 15 && d.millimetres < 6;
      }
    ASSERT_FALSE(degrees.empty());
    std::sort(degrees.begin(), degrees.end());
    std::sort(millimetres.begin(), millimetres.end());
    SCOPED_TRACE(family_name(family));
    EXPECT_GE(near, 8) << "of " << total;  // within 15° and 6 mm
    EXPECT_LT(degrees[degrees.size() / 2], 8.0);
    EXPECT_LT(millimetres[millimetres.size() / 2], 4.0);
  }
}

TEST(ArchFrame, NoneWhereNoArchIsOpenAtOneEnd) {
  EXPECT_FALSE(geometric_arch_frame(testing::icosphere(20.0, 5))) << "a sphere";
  EXPECT_FALSE(geometric_arch_frame(testing::box({0, 0, 0}, {30, 25, 20}))) << "a box";
  EXPECT_FALSE(geometric_arch_frame(testing::box({0, 0, 0}, {45, 40, 2}))) << "a flat plate";
  EXPECT_FALSE(geometric_arch_frame(testing::grid(40, 1.0))) << "a flat grid";
  // A phantom's arch without its palate, cleft and premaxilla: a horseshoe, as a lower jaw's ridge.
  for (PhantomFamily family : {PhantomFamily::Heightfield, PhantomFamily::Sculpted}) {
    const Phantom phantom = make_phantom(testing::posed_phantom(family, {CleftType::Cp, Side::None}, 9, false));
    ASSERT_TRUE(geometric_arch_frame(phantom.scan)) << family_name(family) << ": the whole jaw";
    EXPECT_FALSE(geometric_arch_frame(testing::arch_alone(phantom))) << family_name(family) << ": the arch alone";
  }
}

}  // namespace
}  // namespace cleftplate
