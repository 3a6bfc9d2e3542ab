#pragma once
// Units of an input mesh: everything inside cleftplate is in millimetres.
#include "mesh/mesh.h"

#include <string>

namespace cleftplate {

enum class Units {
  Auto,         // millimetres, but refuse sizes that only make sense in metres or micrometres
  Millimetres,  // as given
  Metres,       // scale by 1000
  Micrometres,  // scale by 1/1000
};

/// Parses "auto", "mm", "m" or "um"; throws InputError otherwise.
Units parse_units(const std::string& text);
const char* units_name(Units units);

/// Millimetres per unit: 1000 for metres, 0.001 for micrometres, 1 otherwise.
double millimetres_per_unit(Units units);

/// Converts the mesh to millimetres. With Units::Auto a largest extent below 1 (metres?) or above
/// 5000 (micrometres?) is refused with an InputError that names `--units`.
void to_millimetres(Mesh& mesh, Units units, const std::string& source);

}  // namespace cleftplate
