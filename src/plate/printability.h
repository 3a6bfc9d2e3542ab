#pragma once
// Printability of a closed shell: the checks `cleftplate check` runs on any mesh and the plate
// stage runs on every plate it makes.
#include "mesh/mesh.h"

#include <nlohmann/json_fwd.hpp>

#include <string>
#include <vector>

namespace cleftplate {

struct ThicknessStats {
  bool measured = false;  // only for closed meshes
  int samples = 0;        // rays that found the opposite side
  double min = 0, p5 = 0, median = 0, max = 0;  // mm, weighted by the area each ray stands for
};

struct PrintabilityReport {
  int vertices = 0, triangles = 0;
  int degenerate_triangles = 0;  // collinear corners
  int boundary_edges = 0;
  int nonmanifold_edges = 0;
  int nonmanifold_vertices = 0;
  int inconsistent_edges = 0;  // neighbours with opposite orientations
  int self_intersections = 0;  // intersecting triangle pairs
  int components = 0;
  // How many holes go through it, the genus of its shells together (components − χ/2), where it
  // is closed and manifold; else −1. A hole does not stop a plate from printing.
  int holes_through = -1;
  bool closed = false;
  bool edge_manifold = false;
  bool vertex_manifold = false;
  bool consistently_oriented = false;
  bool bounds_volume = false;     // closed, manifold, oriented, free of self-intersections, volume > 0
  bool outward_oriented = false;  // signed volume positive
  double volume_mm3 = 0;          // signed; meaningful for closed meshes
  double area_mm2 = 0;
  BoundingBox bounds;
  ThicknessStats thickness_mm;
  bool printable = false;
  std::vector<std::string> problems;  // one sentence each, empty when printable
};

struct PrintabilityOptions {
  int max_thickness_rays = 200000;  // rays cast for the thickness distribution (area-stratified)
  double min_thickness_mm = 0;      // thinner than this anywhere (p5) is a problem; 0 = no limit
};

struct SelfIntersections;

/// Runs every check. Never throws on a bad mesh: what is wrong goes into `problems`.
/// `intersections`, when given, are the self-intersections of this very mesh, found by the caller
/// with `find_self_intersections` (they are not searched for again).
PrintabilityReport check_printability(const Mesh& mesh, const PrintabilityOptions& options = {},
                                      const SelfIntersections* intersections = nullptr);

/// Thickness by inward ray casting: from the centroid of (a sample of) the triangles along the
/// inward normal to the first surface hit. Needs a closed, outward-oriented mesh.
ThicknessStats measure_thickness(const Mesh& mesh, int max_rays = 200000);

nlohmann::json to_json(const PrintabilityReport& report);

}  // namespace cleftplate
