#include "mesh/units.h"

#include "mesh/error.h"
#include "support/shapes.h"

#include <gtest/gtest.h>

namespace cleftplate {
namespace {

TEST(Units, RefusesMetresAndMicrometresUnlessTold) {
  Mesh metres = testing::box({0, 0, 0}, {0.04, 0.035, 0.015});
  try {
    to_millimetres(metres, Units::Auto, "cast.stl");
    FAIL() << "a 0.04-unit jaw was accepted as millimetres";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("--units m"), std::string::npos);
  }
  to_millimetres(metres, Units::Metres, "cast.stl");
  EXPECT_NEAR(bounding_box(metres).extent().x(), 40.0, 1e-12);

  Mesh micrometres = testing::box({0, 0, 0}, {40000, 35000, 15000});
  EXPECT_THROW(to_millimetres(micrometres, Units::Auto, "cast.stl"), InputError);
  to_millimetres(micrometres, Units::Micrometres, "cast.stl");
  EXPECT_NEAR(bounding_box(micrometres).extent().y(), 35.0, 1e-9);

  Mesh millimetres = testing::box({0, 0, 0}, {40, 35, 15});
  EXPECT_NO_THROW(to_millimetres(millimetres, Units::Auto, "cast.stl"));
  EXPECT_THROW(parse_units("inch"), InputError);
}

TEST(Units, AScanInCentimetresOrInchesIsRefusedUnlessTold) {
  // A 40 mm jaw written in inches (1.57 units) or centimetres (4 units): nothing a jaw in
  // millimetres can be, so a scan is refused with both ways named.
  for (const double units_across : {40 / 25.4, 4.0}) {
    Mesh scan = testing::box({0, 0, 0}, {units_across, 0.875 * units_across, 0.375 * units_across});
    try {
      scan_to_millimetres(scan, Units::Auto, "cast.stl");
      FAIL() << "a " << units_across << "-unit jaw was accepted as millimetres";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find("--units cm"), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find("--units in"), std::string::npos) << e.what();
    }
  }
  Mesh inches = testing::box({0, 0, 0}, {40 / 25.4, 35 / 25.4, 15 / 25.4});
  scan_to_millimetres(inches, parse_units("in"), "cast.stl");
  EXPECT_NEAR(bounding_box(inches).extent().x(), 40.0, 1e-9);
  Mesh centimetres = testing::box({0, 0, 0}, {4, 3.5, 1.5});
  scan_to_millimetres(centimetres, parse_units("cm"), "cast.stl");
  EXPECT_NEAR(bounding_box(centimetres).extent().y(), 35.0, 1e-9);

  // A jaw in millimetres, and the metres test of every mesh, are as before; a small part that
  // is not a scan (a plate's piece, checked with to_millimetres) is not refused.
  Mesh jaw = testing::box({0, 0, 0}, {40, 35, 15});
  EXPECT_NO_THROW(scan_to_millimetres(jaw, Units::Auto, "cast.stl"));
  Mesh metres = testing::box({0, 0, 0}, {0.04, 0.035, 0.015});
  EXPECT_THROW(scan_to_millimetres(metres, Units::Auto, "cast.stl"), InputError);
  Mesh piece = testing::box({0, 0, 0}, {4, 3.5, 1.5});
  EXPECT_NO_THROW(to_millimetres(piece, Units::Auto, "piece.stl"));
  EXPECT_NEAR(bounding_box(piece).extent().x(), 4.0, 1e-12);
}

}  // namespace
}  // namespace cleftplate
