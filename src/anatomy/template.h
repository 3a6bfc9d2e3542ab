#pragma once
// Registration templates: the mean jaw of each cleft type as a well-shaped mesh with its regions,
// landmark vertices, plate face sets, stiff regions and buccal handle loop (DESIGN.md §2).
#include "anatomy/cleft.h"
#include "mesh/mesh.h"

#include <map>
#include <string>
#include <vector>

namespace cleftplate {

struct Template {
  CleftDiagnosis diagnosis;
  Mesh mesh;  // canonical frame; vertex properties "region" (Region) and "stiffness" (α multiplier)
  std::map<std::string, int> landmark_vertices;
  std::vector<int> plate_faces;                   // the plate index set
  std::vector<int> plate_faces_with_premaxilla;   // bclp: with the premaxilla; otherwise = plate_faces
  std::vector<int> buccal_handles;                // plate-border vertices on the buccal side, along the arch

  Region region(int vertex) const;
};

/// The committed templates' resolution: about 4,500 vertices (9,000 triangles) over a newborn jaw.
constexpr double kTemplateEdge = 0.78;  // mm, target edge length of the remeshing

/// Builds the template of a type from its mean jaw (uclp: the left one), remeshed to edges of
/// about `edge_length` mm (half the edge, four times the vertices). Deterministic.
Template build_template(CleftType type, double edge_length = kTemplateEdge);

/// The uclp-right template from the uclp-left one: x → −x, faces flipped, names swapped.
Template mirror_template(const Template& left);

/// Writes DIR/<type>.ply (mesh with its properties) and DIR/<type>.json (the rest).
void save_template(const Template& t, const std::string& directory);

/// Loads the template for a diagnosis from DIR (uclp right: mirrored from uclp left).
/// Throws InputError when the files are missing or inconsistent.
Template load_template(const std::string& directory, const CleftDiagnosis& diagnosis);

/// The folder of the committed templates: $CLEFTPLATE_ASSETS/templates if set, else the
/// project's assets/templates.
std::string default_template_directory();

}  // namespace cleftplate
