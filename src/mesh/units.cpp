#include "mesh/units.h"

#include "mesh/error.h"

#include <cstdio>

namespace cleftplate {

Units parse_units(const std::string& text) {
  if (text == "auto") return Units::Auto;
  if (text == "mm") return Units::Millimetres;
  if (text == "m") return Units::Metres;
  if (text == "um") return Units::Micrometres;
  throw InputError("unknown units '" + text + "': use mm, m or um");
}

const char* units_name(Units units) {
  switch (units) {
    case Units::Auto: return "auto";
    case Units::Millimetres: return "mm";
    case Units::Metres: return "m";
    case Units::Micrometres: return "um";
  }
  return "mm";
}

double millimetres_per_unit(Units units) {
  return units == Units::Metres ? 1000.0 : units == Units::Micrometres ? 0.001 : 1.0;
}

void to_millimetres(Mesh& mesh, Units units, const std::string& source) {
  const double scale = millimetres_per_unit(units);
  if (units == Units::Auto) {
    const double extent = bounding_box(mesh).extent().maxCoeff();
    char size[64];
    std::snprintf(size, sizeof size, "%.4g", extent);
    // A newborn jaw spans 20–80 mm; these bounds leave room for any part of one, or a plate.
    if (extent < 1.0)
      throw InputError(source + ": the mesh is only " + size +
                       " units across; if it is in metres, pass --units m (or --units mm to keep it as it is)");
    if (extent > 5000.0)
      throw InputError(source + ": the mesh is " + size +
                       " units across; if it is in micrometres, pass --units um (or --units mm to keep it as it is)");
  }
  if (scale != 1) mesh.vertices *= scale;
}

}  // namespace cleftplate
