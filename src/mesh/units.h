#pragma once
// Units of an input mesh: everything inside cleftplate is in millimetres.
#include "mesh/mesh.h"

#include <string>
#include <vector>

namespace cleftplate {

enum class Units {
  Auto,         // millimetres, but refuse sizes that only make sense in metres or micrometres
  Millimetres,  // as given
  Metres,       // scale by 1000
  Micrometres,  // scale by 1/1000
  Centimetres,  // scale by 10
  Inches,       // scale by 25.4
};

/// Parses one of unit_names(); throws InputError otherwise.
Units parse_units(const std::string& text);
/// "auto", "mm", "m", "um", "cm", "in": what `--units` (and the GUI's `units`) may say.
const std::vector<std::string>& unit_names();
/// unit_names() as a sentence's list: "auto, mm, m, um, cm or in".
std::string unit_list();
const char* units_name(Units units);

/// Millimetres per unit: 1000 for metres, 0.001 for micrometres, 10 for centimetres, 25.4 for
/// inches, 1 otherwise.
double millimetres_per_unit(Units units);

/// Converts the mesh to millimetres. With Units::Auto a largest extent below 1 (metres?) or above
/// 5000 (micrometres?) is refused with an InputError that names `--units`.
void to_millimetres(Mesh& mesh, Units units, const std::string& source);

/// A jaw in millimetres is at least this wide: a newborn's arch spans 20–80 mm. Centimetres give
/// 2–8 units, inches 0.8–3.2.
inline constexpr double kSmallestJawExtent = 10.0;

/// As to_millimetres, for a scan of a jaw: with Units::Auto a largest extent from 1 to
/// kSmallestJawExtent units (centimetres? inches?) is refused too, with an InputError that names
/// `--units cm` and `--units in`.
void scan_to_millimetres(Mesh& mesh, Units units, const std::string& source);

}  // namespace cleftplate
