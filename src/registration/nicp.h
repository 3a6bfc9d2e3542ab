#pragma once
// Non-rigid ICP (Amberg, Romdhani, Vetter 2007) with the thesis's angular constraint (§3.1).
#include "mesh/mesh.h"

#include <utility>
#include <vector>

namespace cleftplate {

class SurfaceLocator;

struct NicpOptions {
  // Stiffness α and landmark weight β per step, lowered together (mm-scale template, edges ≈ 0.7 mm).
  std::vector<double> stiffness = {40, 12, 4, 1.2, 0.4};
  std::vector<double> landmark_weight = {10, 5, 3, 2, 1.5};
  double gamma = 1.0;             // G = diag(1, 1, 1, γ): weight of the translation column in E_s
  double max_distance = 4.0;      // mm: matches farther than this get weight 0
  double normal_threshold = 0.5;  // matches whose normals differ by more than 60° get weight 0
  bool exclude_boundary = true;   // matches on the target's boundary get weight 0
  bool angle_filter = true;       // the thesis's angular constraint
  double angle_threshold = 0.95;  // |ĉ·n| below this gets weight 0 (thesis §3.1.3)
  double on_surface = 0.02;       // mm: a vertex this close to its match (scan noise level) is on the surface: kept
  int max_iterations_per_step = 3;
  double convergence = 2e-3;      // mm: a step ends when no vertex moves more than this
  // Within a step, a factorization is modified by one rank-one term per changed match weight
  // rather than computed again, up to this many changes.
  int max_rank_update = 500;
  // Guards against a registration that runs away. After each stiffness step the template is
  // checked for folds (two neighbouring triangles that faced alike now face apart). Where it finds
  // them, the step is taken again from where it began, with the template stiffer there
  // (×`backoff_stiffening`, two rings around, and around the edges stretched or shrunk beyond
  // `max_stretch` at the time), up to `max_backoffs` times per step. Stretch alone does not call
  // for a second try: a displaced premaxilla or a landmark's pull stretches the template that far,
  // and stiffened there it no longer reaches the landmarks or lets the bridge clear the tissue.
  bool guard = true;
  double max_stretch = 5.0;
  double backoff_stiffening = 4.0;
  int max_backoffs = 2;
};

struct NicpProblem {
  const Mesh* source = nullptr;  // the template, already aligned to the target
  const Mesh* target = nullptr;  // the scan
  const SurfaceLocator* target_locator = nullptr;  // the scan's, when built already (else NICP builds one)
  std::vector<double> stiffness;  // per source vertex, multiplies α (empty: all 1)
  std::vector<char> no_data;      // per source vertex, 1: no data term (the template's cleft)
  std::vector<char> guarded_faces;  // per source triangle, 1: the guard watches it (empty: all)
  std::vector<std::pair<int, Eigen::Vector3d>> landmarks;  // source vertex ↔ target point
  std::vector<double> landmark_weights;  // per landmark pair, multiplies β² (empty: all 1)
};

/// How the deformed template looks against the template it started as.
struct DeformationQuality {
  int folds = 0;          // triangles beside an edge where the surface folded back (dihedral over ~100°, from under 60°)
  int flipped = 0;        // triangles turned more than 90° from their start
  double max_stretch = 1;  // largest edge length ratio, either way (≥ 1: 2 is twice or half as long)
  int overstretched = 0;  // edges beyond the bound
};

/// The quality of `deformed` (same topology as `start`); `folded_vertices`, when given, marks
/// the corners of folded triangles and the ends of edges beyond `max_stretch`.
/// `faces`, when given, marks the triangles that count (an edge counts when a triangle beside it does).
DeformationQuality deformation_quality(const Mesh& start, const Vertices& deformed, double max_stretch,
                                       std::vector<char>* folded_vertices = nullptr, const std::vector<char>* faces = nullptr);

struct NicpTimings {
  double setup = 0;  // seconds: the target's normals and boundary, the template's edges
  double correspondences = 0, assembly = 0, factorization = 0, solve = 0;  // seconds, summed over the solves
  double guard = 0;  // seconds: the fold checks after each step
};

struct NicpResult {
  Vertices vertices;         // the deformed source
  int iterations = 0;        // linear solves
  int factorizations = 0;     // numeric CHOLMOD factorizations (one per stiffness step at least)
  int rank_updates = 0;       // solves whose factorization was the previous one modified by low-rank terms
  int symbolic_analyses = 0;  // CHOLMOD symbolic factorizations (1: reused throughout)
  int valid_matches = 0;     // correspondences with weight 1 in the last iteration
  int angle_rejected = 0;    // rejected by the angular constraint alone, last iteration
  bool target_flipped = false;  // the scan's triangles faced the other way; its normals were flipped
  std::vector<char> matched;    // per source vertex: a valid match in the last iteration
  int backoffs = 0;             // steps taken again by the guard
  int guarded_vertices = 0;     // vertices the guard stiffened
  DeformationQuality quality;   // of the result
  NicpTimings timings;
};

/// Deforms the source onto the target. Correspondences are closest points on the target's
/// triangles; a match gets weight 0 on the target's boundary, for incompatible normals, beyond
/// max_distance, for no_data vertices and (angle_filter) when |ĉ·n| < angle_threshold, where
/// c = u − v and n the target normal at u — unless ‖c‖ < on_surface, where the direction is
/// undefined and the vertex already lies on the surface. Each α step is solved with CHOLMOD; the
/// sparsity pattern never changes, so the symbolic analysis is made once. With `guard`, folds
/// and overstretched edges make the step be taken again, stiffer there (NicpOptions).
NicpResult nicp(const NicpProblem& problem, const NicpOptions& options = {});

}  // namespace cleftplate
