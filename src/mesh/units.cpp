#include "mesh/units.h"

#include "mesh/error.h"

#include <cstdio>

namespace cleftplate {

namespace {
constexpr Units kAll[] = {Units::Auto, Units::Millimetres, Units::Metres, Units::Micrometres, Units::Centimetres, Units::Inches};
}  // namespace

Units parse_units(const std::string& text) {
  for (const Units units : kAll)
    if (text == units_name(units)) return units;
  throw InputError("unknown units '" + text + "': use " + unit_list());
}

const std::vector<std::string>& unit_names() {
  static const std::vector<std::string> names = [] {
    std::vector<std::string> all;
    for (const Units units : kAll) all.push_back(units_name(units));
    return all;
  }();
  return names;
}

std::string unit_list() {
  const auto& names = unit_names();
  std::string list;
  for (size_t k = 0; k < names.size(); ++k) {
    if (k > 0) list += k + 1 == names.size() ? " or " : ", ";
    list += names[k];
  }
  return list;
}

const char* units_name(Units units) {
  switch (units) {
    case Units::Auto: return "auto";
    case Units::Millimetres: return "mm";
    case Units::Metres: return "m";
    case Units::Micrometres: return "um";
    case Units::Centimetres: return "cm";
    case Units::Inches: return "in";
  }
  return "mm";
}

double millimetres_per_unit(Units units) {
  switch (units) {
    case Units::Metres: return 1000.0;
    case Units::Micrometres: return 0.001;
    case Units::Centimetres: return 10.0;
    case Units::Inches: return 25.4;
    case Units::Auto:
    case Units::Millimetres: return 1.0;
  }
  return 1.0;
}

namespace {

std::string extent_text(double extent) {
  char size[64];
  std::snprintf(size, sizeof size, "%.4g", extent);
  return size;
}

}  // namespace

void to_millimetres(Mesh& mesh, Units units, const std::string& source) {
  const double scale = millimetres_per_unit(units);
  if (units == Units::Auto) {
    const double extent = bounding_box(mesh).extent().maxCoeff();
    const std::string size = extent_text(extent);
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

void scan_to_millimetres(Mesh& mesh, Units units, const std::string& source) {
  if (units == Units::Auto) {
    const double extent = bounding_box(mesh).extent().maxCoeff();
    if (extent >= 1.0 && extent < kSmallestJawExtent)
      throw InputError(source + ": the mesh is only " + extent_text(extent) +
                       " units across, too small for a jaw in millimetres (a newborn's arch spans 20-80 mm); "
                       "if it is in centimetres, pass --units cm, in inches --units in "
                       "(or --units mm to keep it as it is)");
  }
  to_millimetres(mesh, units, source);
}

}  // namespace cleftplate
