#pragma once
// Plate generation from a registered template (thesis §2.2.3, §3.3; DESIGN.md §4): cut the plate
// face set, fair the cleft bridge, thicken towards the oral side, close with a rounded rim,
// verify.
#include "anatomy/template.h"
#include "mesh/mesh.h"
#include "plate/printability.h"

#include <memory>
#include <mutex>
#include <string>
#include <vector>

namespace cleftplate {

class SurfaceLocator;

/// The share of the tissue side within ±10% of the thickness (`thickness_within`) that a plate
/// should reach.
constexpr double kThicknessGoal = 0.95;

/// mm: the mean edge of the shipped templates' plate surfaces, the resolution at which
/// `PlateOptions`' iteration counts are given.
constexpr double kPlateReferenceEdge = 0.72;

/// The scan's search structures (its AABB tree, area-weighted vertex normals and vertex index),
/// built once per scan and shared by `make_plate` and `measure_fit`. The scan must outlive it.
class ScanIndex {
public:
  explicit ScanIndex(const Mesh& scan);
  ~ScanIndex();
  ScanIndex(const ScanIndex&) = delete;
  ScanIndex& operator=(const ScanIndex&) = delete;
  struct Parts;
  const Parts& parts() const { return *parts_; }
  const SurfaceLocator& locator() const;  // for the registration, too
  const Mesh& scan() const;               // the scan it indexes

private:
  std::unique_ptr<Parts> parts_;
};

struct PlateOptions {
  double thickness = 2.0;          // mm, shell thickness towards the oral side (1.5–3)
  double relief = 0.0;             // mm, intaglio moved off the tissue
  bool include_premaxilla = false;  // bclp: the plate set with the premaxilla
  int rim_segments = 6;            // segments of the rounded rim's half circle
  // Smoothing iterations, at the shipped templates' resolution (kPlateReferenceEdge). A finer
  // template gets more, in proportion to (kPlateReferenceEdge / its mean edge)², so that the
  // smoothing reaches as far in millimetres.
  int outline_smoothing = 15;      // iterations smoothing the cut outline along itself
  int normal_smoothing = 20;       // iterations smoothing the offset directions
  int polished_smoothing = 10;     // iterations of curvature-selective smoothing of the polished side
  double bridge_clearance = 0.1;   // mm: the cleft bridge keeps this far on the oral side of the tissue
  // Hollows of the tissue tighter than a ball of the plate's thickness (pits, plaster bubbles,
  // grooves, the tight corners of a vault, and the bridge's corners with the cleft's margins) are
  // blocked out: the tissue side bridges them, so that the plate keeps its thickness there and
  // presses nothing into a pit. Off: it follows them.
  bool block_out = true;
  // When the shell built from its two sides and the rim still intersects itself after the
  // repairs, it is made as a volume about its mid-surface instead (solidify.h); when it keeps the
  // thickness (±10%) over less than kThicknessGoal of its tissue side, a volume is made too and
  // kept where it is printable, has no hole through it and keeps the thickness over more.
  bool volume_fallback = true;
};

struct Plate {
  Mesh solid;               // closed shell, outward oriented, the scan's coordinates
  Mesh intaglio;            // the tissue side (faces the tissue); vertex property "bridge": 1 where it spans the cleft
  PrintabilityReport checks;
  int repaired_vertices = 0;  // polished-side vertices smoothed to remove self-intersections
  double cut_away_mm2 = 0;    // registered surface cut away as spikes (more than 3 mm off the scan)
  bool from_volume = false;   // made as a volume (solidify.h), for the reason below
  std::string volume_because;  // then: why ("the shell intersected itself", or kept the thickness over too little)
  int direct_self_intersections = 0;  // the shell's intersecting pairs, where it intersected itself
  double shell_thickness_within = 0;  // the shell's thickness_share, where that was the reason
  // A volume whose folds beside the bridge were spanned instead of left out, which left fewer
  // holes through it (span_folds in plate.cpp).
  bool spanned_beside_bridge = false;
  // Then, its folds beside the holes left through it spanned too (beside its tissue side's inner
  // outlines, holes_through's and its islands'), in one round or two, each of which left fewer.
  bool spanned_beside_holes = false;
  // The share of the tissue side (by area) within ±10% of the options' thickness, as
  // `thickness_within` measures it.
  double thickness_share = 0;
  bool tissue_side_reused = false;    // started from an earlier plate's tissue side (PlateMemo)
  double blocked_out_mm2 = 0;   // the tissue side's area that bridges blocked-out hollows
  double block_out_max_mm = 0;  // the most it was lifted off a hollow
};

/// What one plate leaves for the next from the same registration (the GUI's change of thickness):
/// its tissue side as first made, before the repairs. The thickness, the smoothing of the polished
/// side and the rim do not go into it, so a plate that changes only those starts from it and is
/// the same, to the bit, as one made afresh. A plate from another registration, face set, outline
/// smoothing or bridge clearance makes it again. The scan is told by its index's address: keep a
/// memo no longer than the index it was used with (the server keeps both with the prepared scan).
/// Safe to share between threads.
class PlateMemo {
public:
  PlateMemo();
  ~PlateMemo();
  PlateMemo(const PlateMemo&) = delete;
  PlateMemo& operator=(const PlateMemo&) = delete;
  struct Start;

private:
  friend Plate make_plate(const Template&, const Mesh&, const Mesh&, const PlateOptions&, const ScanIndex*, PlateMemo*);
  std::mutex mutex_;
  std::shared_ptr<const Start> start_;
};

/// Makes the plate from a template registered onto the scan (its faces facing the oral side, as
/// templates do). The scan keeps the cleft bridge on the oral side and the tissue side on the
/// tissue. Never returns an unchecked plate: `checks` says whether it is printable. `index`, when
/// given, is the scan's (else one is built); `memo`, when given, is read and kept (above).
Plate make_plate(const Template& t, const Mesh& registered, const Mesh& scan, const PlateOptions& options = {},
                 const ScanIndex* index = nullptr, PlateMemo* memo = nullptr);

/// The vertices of `mesh` whose "region" property is `wanted` (none without the property).
std::vector<int> region_vertices(const Mesh& mesh, Region wanted);

/// The share of the plate's tissue side (by area) whose ray straight into the plate, from each
/// triangle's centroid along its normal as `check` casts them, meets the other side within
/// `thickness` · (1 ± `tolerance`).
double thickness_within(const Plate& plate, double thickness, double tolerance = 0.1);

/// A hole through the plate, where its tissue side has an inner outline (a volume leaves one
/// where its mid-surface has a gap wider than the thickness): the outline's centroid, length, and
/// widest chord (mm, the plate's coordinates).
struct PlateHole {
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  double outline_mm = 0, width_mm = 0;
};
/// Where holes go through the plate: its tissue side's outlines within the plate's own that the
/// oral side's piece of the solid lies across (not a pit's cap, nor an island's own outline), the
/// widest first. A guide for the eye: a small outline may be no hole (the count of holes is the
/// genus, PrintabilityReport::holes_through), and a hole may have two.
std::vector<PlateHole> holes_through(const Plate& plate);

/// Distances from the intaglio to the scan: median and p95 over the given intaglio vertices,
/// and the deepest point where the intaglio lies inside the tissue or the tissue stands through
/// it (mm, ≥ 0). Vertices over holes in the scan or beyond its edge are counted apart.
struct PlateFit {
  double median = 0, p95 = 0, max_penetration = 0;
  int over_gaps = 0;  // listed vertices over a hole or beyond the scan's edge: not measured
};
PlateFit measure_fit(const Mesh& intaglio, const std::vector<int>& vertices, const Mesh& scan,
                     const ScanIndex* index = nullptr);

/// How far the tissue side stands off the tissue where it should rest on it: off the plate's
/// bridge (the intaglio's "bridge" property) and its outline, where the scan has surface (not
/// over a hole or beyond its edge).
struct PlateStandOff {
  double max_mm = 0;            // the farthest such intaglio vertex from the scan
  double area_over_1mm_mm2 = 0;  // the tissue side's area whose corners all stand more than 1 mm off
  double bridge_mm2 = 0;         // the bridge's area
  double bridge_widened_mm2 = 0;  // of it, what the plate's repairs added to the template's cleft region
};
PlateStandOff measure_stand_off(const Mesh& intaglio, const Mesh& scan, const ScanIndex* index = nullptr);

}  // namespace cleftplate
