#pragma once
// Buccal area extension before registration (thesis §3.2): the buccal handle loop moved outward
// by Δd, the template's stiff vertices fixed, the band between them deformed by ARAP.
#include "anatomy/template.h"
#include "registration/arap.h"

#include <vector>

namespace cleftplate {

struct BuccalExtensionOptions {
  double displacement = 0;  // Δd, mm
  int neighbourhood = 9;    // handles whose edge directions are averaged (thesis §3.2.2, step 1)
};

struct BuccalExtension {
  Mesh mesh;                              // the extended template
  std::vector<Eigen::Vector3d> directions;  // d_final per handle (unit)
  ArapResult arap;
};

/// The outward direction of each buccal handle (thesis §3.2.2): the mean direction of the
/// boundary edges within the neighbourhood, crossed with the vertex normal, flipped towards
/// superior-outward (the canonical frame's extension axis).
std::vector<Eigen::Vector3d> buccal_directions(const Template& t, int neighbourhood = 9);

BuccalExtension extend_buccal(const Template& t, const BuccalExtensionOptions& options = {});

/// The vertices ARAP keeps in place during the extension: everything but the buccal and outside regions.
std::vector<int> buccal_fixed_vertices(const Template& t);

}  // namespace cleftplate
