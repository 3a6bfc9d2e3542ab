#include "plate/plate.h"

#include "anatomy/phantom.h"
#include "registration/register.h"
#include "support/cases.h"

#include <gtest/gtest.h>

namespace cleftplate {
namespace {

struct Case {
  CleftDiagnosis diagnosis;
  bool premaxilla;
  bool expect_printable;  // what the plate stage achieves today on this case
};

class PlateOnCast : public ::testing::TestWithParam<Case> {};

TEST_P(PlateOnCast, ClosedOrientedShellOfTheRequestedThickness) {
  const Case c = GetParam();
  const testing::RegisteredPhantom registered_case = testing::register_phantom(testing::noisy_cast(c.diagnosis, 31));
  const Phantom& phantom = registered_case.phantom;
  const Template& t = registered_case.t;
  const RegistrationResult& registered = registered_case.registration;
  PlateOptions plate_options;
  plate_options.include_premaxilla = c.premaxilla;
  const Plate plate = make_plate(t, registered.registered, phantom.scan, plate_options);
  const PrintabilityReport& r = plate.checks;
  EXPECT_TRUE(r.closed);
  EXPECT_TRUE(r.edge_manifold && r.vertex_manifold);
  EXPECT_TRUE(r.consistently_oriented);
  EXPECT_TRUE(r.outward_oriented);
  EXPECT_EQ(r.components, 1);
  ASSERT_TRUE(r.thickness_mm.measured);
  EXPECT_NEAR(r.thickness_mm.median, 2.0, 0.1);
  if (c.expect_printable) {
    EXPECT_TRUE(r.printable) << (r.problems.empty() ? "" : r.problems.front());
    EXPECT_EQ(r.self_intersections, 0);
  }
  std::vector<int> ridge;
  const auto* region = plate.intaglio.property("region");
  for (int v = 0; v < plate.intaglio.num_vertices(); ++v)
    if (static_cast<Region>(static_cast<int>(region->values[v])) == Region::Ridge) ridge.push_back(v);
  const PlateFit fit = measure_fit(plate.intaglio, ridge, phantom.scan);
  EXPECT_LE(fit.median, 0.1);
  // The cleft bridge stays on the oral side of the tissue: it never dips into the cleft.
  std::vector<int> bridge;
  for (int v = 0; v < plate.intaglio.num_vertices(); ++v)
    if (static_cast<Region>(static_cast<int>(region->values[v])) == Region::Cleft) bridge.push_back(v);
  ASSERT_FALSE(bridge.empty());
  const PlateFit bridge_fit = measure_fit(plate.intaglio, bridge, phantom.scan);
  EXPECT_LE(bridge_fit.max_penetration, 0.05);
  std::printf("[ plate ] %s%s: printable %d, %d self-intersections, thickness p5 %.2f median %.2f mm, ridge fit median %.3f "
              "p95 %.3f, deepest penetration %.3f mm (bridge %.3f mm)\n",
              type_name(c.diagnosis.type), c.premaxilla ? "+premaxilla" : "", r.printable, r.self_intersections,
              r.thickness_mm.p5, r.thickness_mm.median, fit.median, fit.p95, fit.max_penetration,
              bridge_fit.max_penetration);
}

INSTANTIATE_TEST_SUITE_P(EveryType, PlateOnCast,
                         ::testing::Values(Case{{CleftType::Uclp, Side::Left}, false, true},
                                           Case{{CleftType::Uclp, Side::Right}, false, true},
                                           Case{{CleftType::Bclp, Side::None}, false, true},
                                           Case{{CleftType::Bclp, Side::None}, true, true},
                                           Case{{CleftType::Cp, Side::None}, false, true},
                                           Case{{CleftType::Prs, Side::None}, false, true}),
                         [](const ::testing::TestParamInfo<Case>& info) {
                           return std::string(type_name(info.param.diagnosis.type)) + "_" + side_name(info.param.diagnosis.side) +
                                  (info.param.premaxilla ? "_premaxilla" : "");
                         });

TEST(Plate, ThicknessFollowsTheOption) {
  PhantomOptions options;
  options.diagnosis = {CleftType::Cp, Side::None};
  options.seed = 31;
  options.cast_base = true;
  options.triangles = 40000;
  const Phantom phantom = make_phantom(options);
  const Template t = load_template(default_template_directory(), options.diagnosis);
  const RegistrationResult registered = register_template(t, phantom.scan, phantom.landmarks);
  for (double thickness : {1.5, 3.0}) {
    PlateOptions plate_options;
    plate_options.thickness = thickness;
    const Plate plate = make_plate(t, registered.registered, phantom.scan, plate_options);
    EXPECT_NEAR(plate.checks.thickness_mm.median, thickness, 0.05 * thickness);
  }
}

}  // namespace
}  // namespace cleftplate
