#pragma once
// CleftMeter point files: the landmarks a clinic has annotated with CleftMeter, mapped onto the
// names of DESIGN.md §2 for training on its own scans.
#include "anatomy/cleft.h"
#include "mesh/mesh.h"

#include <string>

namespace cleftplate {

struct CleftMeterPoints {
  Landmarks landmarks;       // DESIGN.md names, the file's coordinates
  CleftDiagnosis diagnosis;  // uclp with its side when P and P' are there; cp otherwise (see below)
  bool has_cleft_points = false;
};

/// Reads the tab-separated [POINTS] section of a CleftMeter .txt file (lines "LABEL x y z";
/// labels I, P, P', C, C', T, T' after Seckel et al. 1995). The labels do not say the patient's
/// side, so the sides come from the scan: the pair T/T' and the pair C/C' are told apart with
/// patient_left(), and P (the medial, greater-segment end of the cleft) and P' (the lateral,
/// lesser-segment end) name the cleft of the side they lie on. Without P and P' the type cannot be
/// read from the file (cp or prs): `diagnosis` is then cp and has_cleft_points false, and the
/// caller needs the type from elsewhere. Throws InputError for a file without a [POINTS] section,
/// an unknown label, a malformed line, or missing I, T or T'.
CleftMeterPoints read_cleftmeter(const std::string& path, const Mesh& scan);

/// The same from the file's text (`source` names it in messages).
CleftMeterPoints parse_cleftmeter(const std::string& text, const Mesh& scan, const std::string& source = "input");

}  // namespace cleftplate
