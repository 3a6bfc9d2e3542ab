#include "plate/plate.h"

#include "anatomy/phantom.h"
#include "registration/register.h"
#include "mesh/geometry.h"
#include "mesh/spatial.h"
#include "mesh/topology.h"
#include "plate/printability.h"
#include "plate/solidify.h"
#include "support/cases.h"
#include "support/shapes.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <functional>

namespace cleftplate {
namespace {

/// The intaglio's vertices of one region.
std::vector<int> intaglio_vertices(const Plate& plate, Region wanted) { return region_vertices(plate.intaglio, wanted); }

struct Case {
  CleftDiagnosis diagnosis;
  bool premaxilla;
  bool expect_printable;  // what the plate stage achieves today on this case
  bool intraoral = false;  // an intraoral scan with holes and sparse buccal data, instead of a cast
};

/// The intraoral counterpart of the noisy cast: open, ragged border, holes, the buccal slope cut
/// short in places, 0.05 mm noise, random pose.
PhantomOptions noisy_intraoral(const CleftDiagnosis& diagnosis, std::uint64_t seed) {
  PhantomOptions options = testing::noisy_cast(diagnosis, seed);
  options.cast_base = false;
  options.holes = true;
  options.sparse_buccal = true;
  return options;
}

class PlateOnCast : public ::testing::TestWithParam<Case> {};

TEST_P(PlateOnCast, ClosedOrientedShellOfTheRequestedThickness) {
  const Case c = GetParam();
  const testing::RegisteredPhantom registered_case =
      testing::register_phantom(c.intraoral ? noisy_intraoral(c.diagnosis, 31) : testing::noisy_cast(c.diagnosis, 31));
  const Phantom& phantom = registered_case.phantom;
  const Template& t = registered_case.t;
  const RegistrationResult& registered = registered_case.registration;
  PlateOptions plate_options;
  plate_options.include_premaxilla = c.premaxilla;
  const Plate plate = make_plate(t, registered.registered, phantom.scan, plate_options);
  const PrintabilityReport& r = plate.checks;
  EXPECT_TRUE(r.closed);
  EXPECT_TRUE(r.edge_manifold && r.vertex_manifold);
  EXPECT_TRUE(r.consistently_oriented);
  EXPECT_TRUE(r.outward_oriented);
  EXPECT_EQ(r.components, 1);
  ASSERT_TRUE(r.thickness_mm.measured);
  EXPECT_NEAR(r.thickness_mm.median, 2.0, 0.1);
  // Within ±10 % of 2 mm over at least 95 % of the area: the area-weighted 5th percentile, and
  // along the rays from the tissue side.
  EXPECT_GE(r.thickness_mm.p5, 1.8);
  const double within = thickness_within(plate, 2.0);
  EXPECT_GE(within, 0.95);
  if (c.expect_printable) {
    EXPECT_TRUE(r.printable) << (r.problems.empty() ? "" : r.problems.front());
    EXPECT_EQ(r.self_intersections, 0);
  }
  const PlateFit fit = measure_fit(plate.intaglio, intaglio_vertices(plate, Region::Ridge), phantom.scan);
  EXPECT_LE(fit.median, 0.1);
  // The cleft bridge stays on the oral side of the tissue: it never dips into the cleft.
  const std::vector<int> bridge = intaglio_vertices(plate, Region::Cleft);
  ASSERT_FALSE(bridge.empty());
  const PlateFit bridge_fit = measure_fit(plate.intaglio, bridge, phantom.scan);
  EXPECT_LE(bridge_fit.max_penetration, 0.05);
  // The outline covers the truth crest from tuberosity to tuberosity (the premaxilla's part when
  // the plate is set with it): 100.0 % on every case here (2026-12-22).
  const double crest = testing::crest_coverage(phantom, plate.intaglio, c.premaxilla);
  EXPECT_GE(crest, 0.98);
  const char* style = c.intraoral ? " intraoral" : "";
  std::printf("[ plate ] %s%s%s: crest coverage %.1f %%\n", type_name(c.diagnosis.type), c.premaxilla ? "+premaxilla" : "", style,
              100 * crest);
  std::printf("[ plate ] %s%s%s: printable %d, %d self-intersections, thickness p5 %.2f median %.2f mm (tissue side within "
              "±10%%: %.1f%%), ridge fit median %.3f p95 %.3f, deepest penetration %.3f mm (bridge %.3f mm)\n",
              type_name(c.diagnosis.type), c.premaxilla ? "+premaxilla" : "", style, r.printable, r.self_intersections,
              r.thickness_mm.p5, r.thickness_mm.median, 100 * within, fit.median, fit.p95, fit.max_penetration,
              bridge_fit.max_penetration);
}

INSTANTIATE_TEST_SUITE_P(EveryType, PlateOnCast,
                         ::testing::Values(Case{{CleftType::Uclp, Side::Left}, false, true},
                                           Case{{CleftType::Uclp, Side::Right}, false, true},
                                           Case{{CleftType::Bclp, Side::None}, false, true},
                                           Case{{CleftType::Bclp, Side::None}, true, true},
                                           Case{{CleftType::Cp, Side::None}, false, true},
                                           Case{{CleftType::Prs, Side::None}, false, true},
                                           Case{{CleftType::Uclp, Side::Left}, false, true, true},
                                           Case{{CleftType::Uclp, Side::Right}, false, true, true},
                                           Case{{CleftType::Bclp, Side::None}, false, true, true},
                                           Case{{CleftType::Bclp, Side::None}, true, true, true},
                                           Case{{CleftType::Cp, Side::None}, false, true, true},
                                           Case{{CleftType::Prs, Side::None}, false, true, true}),
                         [](const ::testing::TestParamInfo<Case>& info) {
                           return std::string(type_name(info.param.diagnosis.type)) + "_" + side_name(info.param.diagnosis.side) +
                                  (info.param.premaxilla ? "_premaxilla" : "") + (info.param.intraoral ? "_intraoral" : "");
                         });

TEST(Plate, CoversThePremaxillaOnlyWhenAsked) {
  const testing::RegisteredPhantom c = testing::register_phantom(testing::noisy_cast({CleftType::Bclp, Side::None}, 31));
  double with = 0, without = 0;
  for (bool include : {true, false}) {
    PlateOptions options;
    options.include_premaxilla = include;
    const Plate plate = make_plate(c.t, c.registration.registered, c.phantom.scan, options);
    EXPECT_TRUE(plate.checks.printable) << (plate.checks.problems.empty() ? "" : plate.checks.problems.front());
    (include ? with : without) = testing::region_coverage(c.phantom, plate.intaglio, Region::Premaxilla);
  }
  std::printf("[ plate ] premaxilla beneath the plate: %.1f %% with --include-premaxilla, %.1f %% without\n", 100 * with,
              100 * without);
  // Its oral face lies beneath the plate, not all of its labial face up to the lip (92.9 % here).
  EXPECT_GE(with, 0.85);
  EXPECT_LE(without, 0.1);
}

// The buccal extension Δd moves the plate's buccal border outwards, step by step: measured from
// each buccal border vertex of the Δd = 0 plate to the outline of the extended plate.
TEST(Plate, BuccalExtensionMovesTheBorderOut) {
  const Phantom phantom = make_phantom(testing::noisy_cast({CleftType::Uclp, Side::Left}, 31));
  const Template t = load_template(default_template_directory(), phantom.diagnosis);
  std::vector<Mesh> intaglios;
  std::vector<int> border;  // the Δd = 0 plate's buccal border
  for (double extension : {0.0, 1.0, 2.0}) {
    RegistrationOptions registration;
    registration.buccal_extension = extension;
    const RegistrationResult registered = register_template(t, phantom.scan, phantom.landmarks, registration);
    const Plate plate = make_plate(t, registered.registered, phantom.scan);
    EXPECT_TRUE(plate.checks.printable);
    intaglios.push_back(plate.intaglio);
    if (extension == 0) border = testing::buccal_border(phantom, t, registered.registered, plate.intaglio);
  }
  ASSERT_GT(border.size(), 100u);
  const double moved[2] = {testing::border_shift(intaglios[0], border, intaglios[1]),
                           testing::border_shift(intaglios[0], border, intaglios[2])};
  std::printf("[ plate ] buccal border moved %.2f mm for Δd = 1 mm, %.2f mm for Δd = 2 mm\n", moved[0], moved[1]);
  // About Δd for 1 mm (0.93 mm). This jaw's vestibular fold lies only 1.6 mm (horizontally)
  // beyond the Δd = 0 border: 2 mm reach the fold, and the border stops short of it (1.50 mm).
  // Over noisy casts of seeds 1–8 (bench/buccal_extension), Δd = 2 mm moves it 1.41–1.91 mm, and
  // 1.74–1.91 mm on the six jaws with at least 2.1 mm of room.
  EXPECT_GT(moved[0], 0.85);
  EXPECT_LT(moved[0], 1.1);
  EXPECT_GT(moved[1], moved[0] + 0.45);
}

/// A cp cast of 40k triangles with its template registered by the truth landmarks.
struct RegisteredCast {
  Phantom phantom;
  Template t;
  RegistrationResult registered;
};

RegisteredCast registered_cast(const PhantomOptions& options) {
  RegisteredCast c{make_phantom(options), load_template(default_template_directory(), options.diagnosis), {}};
  c.registered = register_template(c.t, c.phantom.scan, c.phantom.landmarks);
  return c;
}

RegisteredCast registered_cp_cast() {
  PhantomOptions options;
  options.diagnosis = {CleftType::Cp, Side::None};
  options.seed = 31;
  options.cast_base = true;
  options.triangles = 40000;
  return registered_cast(options);
}

/// A sculpted uclp cast whose shell, built from two sides and a rim with the truth landmarks,
/// intersects itself (seed 21, the registration guard's, did until version 3 of the family moved
/// its incisal point out of the cleft).
RegisteredCast registered_folding_cast() {
  PhantomOptions options = testing::noisy_cast({CleftType::Uclp, Side::Left}, 22);
  options.family = PhantomFamily::Sculpted;
  return registered_cast(options);
}

TEST(Plate, ThicknessFollowsTheOption) {
  const auto [phantom, t, registered] = registered_cp_cast();
  for (double thickness : {1.5, 3.0}) {
    PlateOptions plate_options;
    plate_options.thickness = thickness;
    const Plate plate = make_plate(t, registered.registered, phantom.scan, plate_options);
    EXPECT_NEAR(plate.checks.thickness_mm.median, thickness, 0.05 * thickness);
  }
}

/// A hollow sunk into a cast's palate, away from the plate's outline and its bridge: the scan's
/// vertices within `radius` of the palate point go `depth` (1 − (d/radius)²)² into the tissue.
struct HollowedCast {
  RegisteredCast cast;     // registered on the hollowed scan
  Mesh original;           // the scan without the hollow
  Eigen::Vector3d centre;  // on the original scan
  Eigen::Vector3d oral;    // the tissue's normal there, towards the oral side
};

HollowedCast hollowed_cp_cast(double radius, double depth) {
  RegisteredCast plain = registered_cp_cast();
  const Plate plate = make_plate(plain.t, plain.registered.registered, plain.phantom.scan);
  // The palate's intaglio vertex farthest from the outline and the bridge.
  const auto outline = boundary_vertices(plate.intaglio);
  const auto* bridge = plate.intaglio.property("bridge");
  std::vector<int> edge;
  for (int v = 0; v < plate.intaglio.num_vertices(); ++v)
    if (outline[v] || bridge->values[v] != 0) edge.push_back(v);
  int deepest = -1;
  double farthest = 0;
  for (int v : intaglio_vertices(plate, Region::Palate)) {
    double nearest = 1e9;
    for (int e : edge) nearest = std::min(nearest, (plate.intaglio.vertex(v) - plate.intaglio.vertex(e)).norm());
    if (nearest > farthest) farthest = nearest, deepest = v;
  }
  EXPECT_GT(farthest, radius + 3.0);
  HollowedCast c{plain, plain.phantom.scan, {}, {}};
  const SurfacePoint at = SurfaceLocator(c.original).closest(plate.intaglio.vertex(deepest));
  c.centre = at.point;
  c.oral = vertex_normals(plate.intaglio, NormalWeighting::Area).row(deepest).transpose();
  for (int v = 0; v < c.cast.phantom.scan.num_vertices(); ++v) {
    const double d = (c.original.vertex(v) - c.centre).norm();
    if (d < radius) c.cast.phantom.scan.vertices.row(v) -= depth * std::pow(1 - d * d / (radius * radius), 2) * c.oral.transpose();
  }
  c.cast.registered = register_template(c.cast.t, c.cast.phantom.scan, c.cast.phantom.landmarks);
  return c;
}

/// The share of the area of the tissue side's triangles whose centre `counts` whose ray into the
/// plate (as `check` casts them) meets the other side within `thickness` ± 10%.
double thickness_within_where(const Plate& plate, double thickness, const std::function<bool(const Eigen::Vector3d&)>& counts) {
  const Mesh& intaglio = plate.intaglio;
  const SurfaceLocator solid(plate.solid);
  const Vertices normals = triangle_normals(intaglio);
  const Eigen::VectorXd areas = triangle_areas(intaglio);
  double within = 0, total = 0;
  for (int f = 0; f < intaglio.num_triangles(); ++f) {
    Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
    for (int k = 0; k < 3; ++k) centroid += intaglio.vertex(intaglio.triangles(f, k)) / 3.0;
    if (!counts(centroid)) continue;
    const auto hit = solid.first_hit(centroid, normals.row(f).transpose(), -1, 1e-4);
    total += areas[f];
    if (hit && std::abs(hit->distance - thickness) <= 0.1 * thickness) within += areas[f];
  }
  return total > 0 ? within / total : 0;
}

/// How far the plate's tissue side goes below the original scan within `radius` of the hollow's
/// centre, and the share of the tissue side's area there within 2 mm ± 10% (thickness_within_where).
struct IntoTheHollow {
  double deepest = 0;
  double thickness_within = 0;
};

IntoTheHollow into_the_hollow(const HollowedCast& c, const Plate& plate, double radius) {
  IntoTheHollow r;
  const SurfaceLocator original(c.original);
  for (int v = 0; v < plate.intaglio.num_vertices(); ++v) {
    const Eigen::Vector3d p = plate.intaglio.vertex(v);
    if ((p - c.centre).norm() > radius) continue;
    const SurfacePoint hit = original.closest(p);
    r.deepest = std::max(r.deepest, (hit.point - p).dot(c.oral));
  }
  r.thickness_within = thickness_within_where(plate, 2.0, [&](const Eigen::Vector3d& p) { return (p - c.centre).norm() <= radius; });
  return r;
}

/// The same share over the bridge and the tissue side within `reach` of it.
double thickness_within_at_the_bridge(const Plate& plate, double thickness, double reach) {
  const auto* bridge = plate.intaglio.property("bridge");
  std::vector<Eigen::Vector3d> on_bridge;
  for (int v = 0; v < plate.intaglio.num_vertices(); ++v)
    if (bridge->values[v] != 0) on_bridge.push_back(plate.intaglio.vertex(v));
  return thickness_within_where(plate, thickness, [&](const Eigen::Vector3d& p) {
    return std::any_of(on_bridge.begin(), on_bridge.end(), [&](const Eigen::Vector3d& b) { return (b - p).norm() <= reach; });
  });
}

TEST(Plate, TheBridgeMeetsTheCleftsMarginsWithoutATightCorner) {
  // Where the bridge meets a cleft's margin, the tissue side turns from the palate's shelf up the
  // cleft's wall and across: a corner tighter than the thickness, in which the rays into the plate
  // cross it long. The bridge is blocked out too, so the corner is rounded at the thickness.
  // Before it was (the bridge left as faired), these three gave 91.4%, 84.8% and 87.2%.
  for (const CleftDiagnosis diagnosis : {CleftDiagnosis{CleftType::Uclp, Side::Left}, CleftDiagnosis{CleftType::Bclp, Side::None},
                                         CleftDiagnosis{CleftType::Prs, Side::None}}) {
    const auto [phantom, t, registered] = registered_cast(testing::noisy_cast(diagnosis, 17, 40000));
    const Plate plate = make_plate(t, registered.registered, phantom.scan);
    const double within = thickness_within_at_the_bridge(plate, 2.0, 2.0);
    std::printf("[ plate ] %s: on the bridge and within 2 mm of it, thickness within ±10%% over %.1f%%\n",
                testing::diagnosis_label(diagnosis).c_str(), 100 * within);
    EXPECT_GE(within, 0.90) << testing::diagnosis_label(diagnosis);
    EXPECT_TRUE(plate.checks.printable) << testing::diagnosis_label(diagnosis);
  }
}

TEST(Plate, APitTighterThanTheThicknessIsBlockedOutAndAWideHollowIsFollowed) {
  // A pit 1.2 mm across in radius and 1 mm deep (a plaster bubble): the registration pulls the
  // template into it; the tissue side bridges it at the palate's own level, and the plate keeps
  // its thickness over it.
  {
    const HollowedCast pit = hollowed_cp_cast(1.2, 1.0);
    const auto& [phantom, t, registered] = pit.cast;
    PlateOptions follow;
    follow.block_out = false;
    const Plate followed = make_plate(t, registered.registered, phantom.scan, follow);
    const Plate blocked = make_plate(t, registered.registered, phantom.scan);
    const IntoTheHollow in = into_the_hollow(pit, followed, 2.0), over = into_the_hollow(pit, blocked, 2.0);
    std::printf("[ plate ] a pit 1.2 mm in radius, 1 mm deep: followed %.2f mm in (thickness within ±10%%: %.0f%%), blocked out "
                "%.2f mm in (%.0f%%); %.1f mm² blocked out, by up to %.2f mm\n",
                in.deepest, 100 * in.thickness_within, over.deepest, 100 * over.thickness_within, blocked.blocked_out_mm2,
                blocked.block_out_max_mm);
    EXPECT_GT(in.deepest, 0.5);  // the plate followed the pit
    // A ball of 2 mm dips R − √(R² − ρ²) = 0.40 mm into a sharp-rimmed pit of radius 1.2 mm, less
    // into this smooth one.
    EXPECT_LT(over.deepest, 0.2);
    EXPECT_GT(over.thickness_within, 0.95);
    EXPECT_GT(blocked.block_out_max_mm, 0.3);
    EXPECT_TRUE(blocked.checks.printable);
    EXPECT_EQ(followed.blocked_out_mm2, 0);
  }
  // A hollow 6 mm in radius and 0.8 mm deep bends far less tightly than the thickness: followed.
  {
    const HollowedCast wide = hollowed_cp_cast(6.0, 0.8);
    const auto& [phantom, t, registered] = wide.cast;
    const Plate plate = make_plate(t, registered.registered, phantom.scan);
    const IntoTheHollow in = into_the_hollow(wide, plate, 1.5);
    std::printf("[ plate ] a hollow 6 mm in radius, 0.8 mm deep: followed %.2f mm in\n", in.deepest);
    EXPECT_GT(in.deepest, 0.6);
    EXPECT_TRUE(plate.checks.printable);
  }
}

TEST(Plate, AChangeOfThicknessStartsFromTheMemoAndMakesThePlateThatAFreshStartMakes) {
  // Its shell needs repairs, which make the tissue side again in places, and then a volume.
  const auto [phantom, t, registered] = registered_folding_cast();
  const ScanIndex index(phantom.scan);
  PlateMemo memo;
  PlateOptions first;
  const Plate made = make_plate(t, registered.registered, phantom.scan, first, &index, &memo);
  EXPECT_FALSE(made.tissue_side_reused);
  EXPECT_GT(made.repaired_vertices, 0);

  PlateOptions thicker = first;
  thicker.thickness = 2.6;
  thicker.polished_smoothing = 4;
  thicker.rim_segments = 8;
  const Plate changed = make_plate(t, registered.registered, phantom.scan, thicker, &index, &memo);
  EXPECT_TRUE(changed.tissue_side_reused);
  const Plate fresh = make_plate(t, registered.registered, phantom.scan, thicker, &index);
  EXPECT_FALSE(fresh.tissue_side_reused);
  ASSERT_EQ(changed.solid.num_triangles(), fresh.solid.num_triangles());
  EXPECT_EQ(changed.solid.triangles, fresh.solid.triangles);
  EXPECT_EQ(changed.solid.vertices, fresh.solid.vertices);  // to the bit
  EXPECT_EQ(changed.intaglio.vertices, fresh.intaglio.vertices);
  EXPECT_EQ(changed.cut_away_mm2, fresh.cut_away_mm2);
  EXPECT_NEAR(changed.checks.thickness_mm.median, 2.6, 0.05 * 2.6);
}

TEST(Plate, TheMemoIsMadeAgainWhenWhatTheTissueSideIsMadeFromChanges) {
  const auto [phantom, t, registered] = registered_cp_cast();
  const ScanIndex index(phantom.scan);
  PlateMemo memo;
  PlateOptions thicker;
  thicker.thickness = 2.6;
  EXPECT_FALSE(make_plate(t, registered.registered, phantom.scan, {}, &index, &memo).tissue_side_reused);
  EXPECT_TRUE(make_plate(t, registered.registered, phantom.scan, thicker, &index, &memo).tissue_side_reused);
  PlateOptions clearer = thicker;
  clearer.bridge_clearance = 0.3;
  EXPECT_FALSE(make_plate(t, registered.registered, phantom.scan, clearer, &index, &memo).tissue_side_reused);
  EXPECT_TRUE(make_plate(t, registered.registered, phantom.scan, clearer, &index, &memo).tissue_side_reused);
  clearer.outline_smoothing = 5;
  EXPECT_FALSE(make_plate(t, registered.registered, phantom.scan, clearer, &index, &memo).tissue_side_reused);
  Mesh moved = registered.registered;
  moved.vertices(0, 0) += 1e-3;
  EXPECT_FALSE(make_plate(t, moved, phantom.scan, clearer, &index, &memo).tissue_side_reused);
  const ScanIndex other(phantom.scan);
  EXPECT_FALSE(make_plate(t, moved, phantom.scan, clearer, &other, &memo).tissue_side_reused);
}

}  // namespace
}  // namespace cleftplate

namespace cleftplate {
namespace {

/// The farthest intaglio vertex from the scan, off the cleft's bridge and the outline, where the
/// scan has surface (not over a hole or beyond its edge): a spike.
double farthest_off_the_scan(const Plate& plate, const Mesh& scan) {
  const SurfaceLocator locator(scan);
  const auto scan_edge = boundary_vertices(scan);
  const auto outline = boundary_vertices(plate.intaglio);
  const auto* region = plate.intaglio.property("region");
  double farthest = 0;
  for (int v = 0; v < plate.intaglio.num_vertices(); ++v) {
    if (outline[v] || (region && static_cast<Region>(static_cast<int>(region->values[v])) == Region::Cleft)) continue;
    const SurfacePoint hit = locator.closest(plate.intaglio.vertex(v));
    bool over_gap = false;
    for (int c = 0; c < 3; ++c) over_gap |= scan_edge[scan.triangles(hit.triangle, c)] != 0;
    if (!over_gap) farthest = std::max(farthest, hit.distance);
  }
  return farthest;
}

TEST(PlateStandOff, MeasuresTheTissueSideOffTheScanOffTheBridgeTheOutlineAndTheScansEdge) {
  // A flat 20 mm square of tissue, and a flat tissue side 16 mm square on it that reaches 4 mm
  // beyond the scan's edge (x > 20), with a bridge strip along its far side (rows 14–15): the
  // template's cleft region is the strip's first seven cells, the rest of the strip a widening.
  const Mesh scan = testing::grid(20, 1.0);
  Mesh intaglio = testing::grid(16, 1.0);
  intaglio.vertices.col(0).array() += 8.0;
  intaglio.vertices.col(1).array() += 2.0;
  auto at = [](int i, int j) { return j * 17 + i; };
  std::vector<double> bridge(intaglio.num_vertices(), 0), region(intaglio.num_vertices(), static_cast<double>(Region::Palate));
  for (int j = 14; j <= 15; ++j)
    for (int i = 0; i <= 16; ++i) {
      bridge[at(i, j)] = 1;
      if (i <= 7) region[at(i, j)] = static_cast<double>(Region::Cleft);
    }
  intaglio.set_property("bridge", PropertyType::UInt8, bridge);
  intaglio.set_property("region", PropertyType::UInt8, region);
  intaglio.vertices(at(4, 4), 2) = 2.5;   // off the tissue: measured
  for (int i : {8, 9})
    for (int j : {8, 9}) intaglio.vertices(at(i, j), 2) = 1.5;  // one cell more than 1 mm off
  intaglio.vertices(at(15, 8), 2) = 6.0;  // beyond the scan's edge
  intaglio.vertices(at(0, 8), 2) = 7.0;   // on the outline
  const PlateStandOff off = measure_stand_off(intaglio, scan);
  EXPECT_NEAR(off.max_mm, 2.5, 1e-9);
  EXPECT_NEAR(off.area_over_1mm_mm2, 1.0, 1e-9);
  EXPECT_NEAR(off.bridge_mm2, 16.0, 1e-9);
  EXPECT_NEAR(off.bridge_widened_mm2, 9.0, 1e-9);
  // A bridge standing off the tissue is no stand-off; the same point off the bridge is.
  intaglio.vertices(at(4, 14), 2) = 5.0;
  EXPECT_NEAR(measure_stand_off(intaglio, scan).max_mm, 2.5, 1e-9);
  bridge[at(4, 14)] = 0;
  intaglio.set_property("bridge", PropertyType::UInt8, bridge);
  EXPECT_NEAR(measure_stand_off(intaglio, scan).max_mm, 5.0, 1e-9);
}

TEST(PlateFromABadStart, AWrongLandmarkIsFlaggedAndThePlateIsStillPrintableWithoutSpikes) {
  // The left canine clicked 10 mm towards the back.
  const Phantom phantom = make_phantom(testing::noisy_cast({CleftType::Uclp, Side::Left}, 43));
  const Template t = load_template(default_template_directory(), phantom.diagnosis);
  const Landmarks wrong = testing::moved_landmark(phantom, landmark::kCanineLeft, landmark::kTuberosityLeft, 10.0);
  const RegistrationResult r = register_template(t, phantom.scan, wrong);
  bool flagged = false;
  for (const auto& w : r.quality.warnings) flagged |= w.find("canine_left") != std::string::npos;
  EXPECT_TRUE(flagged);
  const Plate plate = make_plate(t, r.registered, phantom.scan);
  EXPECT_TRUE(plate.checks.printable) << (plate.checks.problems.empty() ? "" : plate.checks.problems.front());
  EXPECT_LE(farthest_off_the_scan(plate, phantom.scan), 3.0);
}

TEST(PlateFromABadStart, ASecondFamilyCastWhoseShellFoldsIsMadeAsAVolume) {
  // Its shell intersects itself; the plate is made as a volume, printable, out of the tissue and
  // without spikes.
  const auto [phantom, t, r] = registered_folding_cast();
  PlateOptions no_volume;
  no_volume.volume_fallback = false;
  const Plate shell = make_plate(t, r.registered, phantom.scan, no_volume);
  EXPECT_FALSE(shell.checks.printable);
  const Plate plate = make_plate(t, r.registered, phantom.scan);
  EXPECT_TRUE(plate.from_volume);
  EXPECT_EQ(plate.direct_self_intersections, shell.checks.self_intersections);
  EXPECT_TRUE(plate.checks.printable) << (plate.checks.problems.empty() ? "" : plate.checks.problems.front());
  EXPECT_NEAR(plate.checks.thickness_mm.median, 2.0, 0.05);
  EXPECT_LE(farthest_off_the_scan(plate, phantom.scan), 3.0);
  const PlateFit fit = measure_fit(plate.intaglio, intaglio_vertices(plate, Region::Ridge), phantom.scan);
  EXPECT_LE(fit.median, 0.1);
  EXPECT_LE(fit.max_penetration, 0.3);
}

TEST(PlateFromABadStart, AVolumeTakesTheScanBeneathTheFoldsItLeavesOut) {
  // The folding cast's volume leaves out its folded parts, some wider than the thickness, most of
  // them on the crest: the scan beneath them stands in (not beside the bridge, where it may be the
  // cleft's wall), so that the plate covers the crest there. Without the scan's patch 86.3% of the
  // ridge's scan points lie beneath the plate (with it, 89.5%); the share within ±10% of the
  // thickness goes from 97.1% to 96.7%.
  const auto [phantom, t, r] = registered_folding_cast();
  const Plate plate = make_plate(t, r.registered, phantom.scan);
  ASSERT_TRUE(plate.from_volume);
  EXPECT_TRUE(plate.checks.printable) << (plate.checks.problems.empty() ? "" : plate.checks.problems.front());
  EXPECT_GE(testing::region_coverage(phantom, plate.intaglio, Region::Ridge), 0.88);
  EXPECT_GE(thickness_within(plate, 2.0, 0.1), 0.95);
  EXPECT_LE(farthest_off_the_scan(plate, phantom.scan), 3.0);
  const PlateFit fit = measure_fit(plate.intaglio, intaglio_vertices(plate, Region::Ridge), phantom.scan);
  EXPECT_LE(fit.max_penetration, 0.3);
}

TEST(PlateFromABadStart, AShellThatKeepsTheThicknessOverTooLittleIsMadeAsAVolume) {
  // A sculpted cp cast (the robustness sweep's seed 155): its shell is printable, but its tissue
  // side stands off the tissue over the cast's lobes with tilted facets, and the polished side is
  // smoothed over them, so that only 89.5% of it lies within ±10% of the thickness. The volume
  // about the same mid-surface has its two sides the thickness apart: 99.1%, without a hole.
  PhantomOptions options = testing::noisy_cast({CleftType::Cp, Side::None}, 155);
  options.family = PhantomFamily::Sculpted;
  options.cast_base = true;
  const auto [phantom, t, r] = registered_cast(options);
  PlateOptions no_volume;
  no_volume.volume_fallback = false;
  const Plate shell = make_plate(t, r.registered, phantom.scan, no_volume);
  ASSERT_TRUE(shell.checks.printable);
  const double shell_within = thickness_within(shell, 2.0);
  EXPECT_LT(shell_within, kThicknessGoal);
  const Plate plate = make_plate(t, r.registered, phantom.scan);
  ASSERT_TRUE(plate.from_volume);
  EXPECT_EQ(plate.direct_self_intersections, 0);
  EXPECT_NE(plate.volume_because.find("thickness"), std::string::npos) << plate.volume_because;
  EXPECT_DOUBLE_EQ(plate.shell_thickness_within, shell_within);
  EXPECT_TRUE(plate.checks.printable) << (plate.checks.problems.empty() ? "" : plate.checks.problems.front());
  EXPECT_EQ(genus(plate.solid), 0);
  EXPECT_GE(thickness_within(plate, 2.0), kThicknessGoal);
  EXPECT_DOUBLE_EQ(plate.thickness_share, thickness_within(plate, 2.0));
  EXPECT_LE(farthest_off_the_scan(plate, phantom.scan), 3.0);
  const PlateFit fit = measure_fit(plate.intaglio, intaglio_vertices(plate, Region::Ridge), phantom.scan);
  EXPECT_LE(fit.median, 0.1);
  EXPECT_LE(fit.max_penetration, 0.3);
  EXPECT_GE(testing::region_coverage(phantom, plate.intaglio, Region::Ridge), 0.95);
  // A shell that keeps the thickness is kept.
  const auto [cp, cp_template, cp_registered] = registered_cp_cast();
  const Plate kept = make_plate(cp_template, cp_registered.registered, cp.scan);
  EXPECT_FALSE(kept.from_volume);
  EXPECT_GE(kept.thickness_share, kThicknessGoal);
  EXPECT_DOUBLE_EQ(kept.thickness_share, thickness_within(kept, 2.0));
}

TEST(Plate, SaysWhereHolesGoThroughIt) {
  // A 24 × 24 mm patch made a volume 2 mm thick, with a 6 mm and a 3 mm square cut out of it and a
  // 1.5 mm slit, which the volume closes over (narrower than its thickness): two holes.
  const Mesh patch = testing::grid(48, 0.5);
  const auto cut = [](const Eigen::Vector3d& c) {
    const auto in = [&](double x0, double x1, double y0, double y1) { return c.x() > x0 && c.x() < x1 && c.y() > y0 && c.y() < y1; };
    return in(4, 10, 4, 10) || in(15, 18, 15, 18) || in(19, 20.5, 3, 12);
  };
  std::vector<int> kept;
  for (int f = 0; f < patch.num_triangles(); ++f) {
    const Eigen::Vector3d c = (patch.vertex(patch.triangles(f, 0)) + patch.vertex(patch.triangles(f, 1)) + patch.vertex(patch.triangles(f, 2))) / 3;
    if (!cut(c)) kept.push_back(f);
  }
  // The patch as a plate made as a volume: 2 mm thick on its upper side.
  const auto volume = [](const Mesh& surface) {
    Vertices up = Vertices::Zero(surface.num_vertices(), 3);
    up.col(2).setOnes();
    SolidShell shell = solidify(surface, up, 2.0, 0.4);
    Plate plate;
    plate.solid = std::move(shell.solid);
    plate.intaglio = std::move(shell.intaglio);
    plate.checks = check_printability(plate.solid);
    return plate;
  };
  const Plate plate = volume(submesh_by_triangles(patch, kept));
  ASSERT_TRUE(plate.checks.printable) << (plate.checks.problems.empty() ? "" : plate.checks.problems.front());
  EXPECT_EQ(plate.checks.holes_through, 2);
  const std::vector<PlateHole> holes = holes_through(plate);
  ASSERT_EQ(holes.size(), 2u);
  // The widest first: each about its square's centre, as wide as its diagonal.
  EXPECT_LT((holes[0].centre - Eigen::Vector3d(7, 7, 0)).norm(), 0.3);
  EXPECT_NEAR(holes[0].width_mm, 6 * std::sqrt(2.0), 1.2);  // three of the lattice's spacings
  EXPECT_LT((holes[1].centre - Eigen::Vector3d(16.5, 16.5, 0)).norm(), 0.3);
  EXPECT_NEAR(holes[1].width_mm, 3 * std::sqrt(2.0), 1.2);
  // The patch whole: none.
  const Plate slab = volume(patch);
  EXPECT_EQ(slab.checks.holes_through, 0);
  EXPECT_TRUE(holes_through(slab).empty());
}

/// A sculpted cast of the robustness sweep (its seed), registered with its truth landmarks, and
/// its plate.
struct SculptedCastPlate {
  Phantom phantom;
  Plate plate;
};
SculptedCastPlate sculpted_cast_plate(const CleftDiagnosis& diagnosis, std::uint64_t seed) {
  PhantomOptions options = testing::noisy_cast(diagnosis, seed);
  options.family = PhantomFamily::Sculpted;
  options.cast_base = true;
  const auto [phantom, t, r] = registered_cast(options);
  return {phantom, make_plate(t, r.registered, phantom.scan)};
}

/// A printable volume with no hole through it that rests on the scan: nothing more than 3 mm off
/// it off the bridge, the ridge fit's median within 0.1 mm and no ridge point 0.3 mm into it.
void expect_whole_volume_on_the_scan(const SculptedCastPlate& c) {
  EXPECT_TRUE(c.plate.from_volume);
  EXPECT_TRUE(c.plate.checks.printable) << (c.plate.checks.problems.empty() ? "" : c.plate.checks.problems.front());
  EXPECT_EQ(genus(c.plate.solid), 0);
  EXPECT_EQ(c.plate.checks.holes_through, 0);
  EXPECT_LE(farthest_off_the_scan(c.plate, c.phantom.scan), 3.0);
  const PlateFit fit = measure_fit(c.plate.intaglio, intaglio_vertices(c.plate, Region::Ridge), c.phantom.scan);
  EXPECT_LE(fit.median, 0.1);
  EXPECT_LE(fit.max_penetration, 0.3);
}

TEST(PlateFromABadStart, AVolumeHasNoHoleThroughItBesideTheBridge) {
  // A sculpted uclp cast (the robustness sweep's seed 176), made as a volume, had 12 holes through
  // it. 10 were tunnels that the field keeping it out of the tissue cut: the offset along the
  // normal interpolated at the closest scan point, about 0 at points 1-4 mm off the tissue whose
  // closest point is a corner or an edge where that normal turns or cancels (now the distance
  // signed by the pseudo-normal). 2 were folds beside the bridge that no scan took the place of
  // (the cleft's wall may lie beneath them): they are spanned from the bridge to the tissue side.
  const SculptedCastPlate c = sculpted_cast_plate({CleftType::Uclp, Side::Left}, 176);
  EXPECT_TRUE(c.plate.spanned_beside_bridge);
  expect_whole_volume_on_the_scan(c);
  EXPECT_GE(c.plate.thickness_share, 0.93);  // 92.9% with the holes
}

TEST(PlateFromABadStart, AVolumeHasNoHoleThroughItWhereItsFoldsWereLeftOut) {
  // A sculpted bclp cast (the robustness sweep's seed 152), made as a volume, had 2 holes through
  // it where the scan beneath its left-out folds did not meet the kept part within the thickness.
  // The folds beside the holes found (holes_through) are spanned in a second volume.
  const SculptedCastPlate c = sculpted_cast_plate({CleftType::Bclp, Side::None}, 152);
  EXPECT_TRUE(c.plate.spanned_beside_holes);
  expect_whole_volume_on_the_scan(c);
  EXPECT_GE(c.plate.thickness_share, 0.92);  // 93.9% with the holes
}

/// The largest distance from a vertex of either surface to the other (mm).
double largest_gap(const Mesh& a, const Mesh& b) {
  double gap = 0;
  for (const auto& [from, to] : {std::pair{&a, &b}, std::pair{&b, &a}}) {
    const SurfaceLocator on(*to);
    for (int v = 0; v < from->num_vertices(); ++v) gap = std::max(gap, on.closest(from->vertex(v)).distance);
  }
  return gap;
}

TEST(PlateFromABadStart, ARoundOffChangeOfTheRegistrationMovesAVolumeByAsLittle) {
  // The plate stage must be a continuous function of the registered template. A volume's scan
  // patch took the scan points whose closest point of the template lay on a left-out triangle,
  // and the relaxed vertices went onto the tissue unless the closest point's triangle touched
  // the scan's edge: on an edge or a corner, which triangle the search returns is round-off's
  // choice, and a change of 1e-9 mm moved this cast's plate by 0.40 mm. Now the decisions are
  // taken on the feature (triangles_at, feature_touches). What is left is the lattice's: a node
  // on the level set may change sides.
  const auto [phantom, t, r] = registered_folding_cast();
  const Plate plate = make_plate(t, r.registered, phantom.scan);
  ASSERT_TRUE(plate.from_volume);
  Mesh nudged = r.registered;
  for (int v = 0; v < nudged.num_vertices(); ++v) nudged.vertices(v, v % 3) += v % 2 ? 1e-9 : -1e-9;
  const Plate again = make_plate(t, nudged, phantom.scan);
  ASSERT_TRUE(again.from_volume);
  EXPECT_LT(largest_gap(plate.solid, again.solid), 0.05);
}

}  // namespace
}  // namespace cleftplate
