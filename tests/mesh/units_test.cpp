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

}  // namespace
}  // namespace cleftplate
