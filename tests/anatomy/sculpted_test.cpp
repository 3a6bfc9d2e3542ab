// The second jaw family: the truth contract of the first, and what makes it another principle
// (a true 3D solid with undercuts, an isotropic mesh, clefts from a notch to a deep groove).
#include "anatomy/phantom.h"
#include "mesh/geometry.h"
#include "mesh/spatial.h"
#include "mesh/topology.h"
#include "plate/printability.h"

#include "support/cases.h"

#include <gtest/gtest.h>

#include <set>

namespace cleftplate {
namespace {

const std::vector<CleftDiagnosis>& kDiagnoses = testing::kEveryDiagnosis;
std::string label(const CleftDiagnosis& d) { return testing::diagnosis_label(d); }

PhantomOptions sculpted(const CleftDiagnosis& diagnosis, std::uint64_t seed, bool cast, int triangles = 30000) {
  PhantomOptions options;
  options.family = PhantomFamily::Sculpted;
  options.diagnosis = diagnosis;
  options.seed = seed;
  options.cast_base = cast;
  options.triangles = triangles;
  return options;
}

int region_at(const Mesh& mesh, int v) { return static_cast<int>(mesh.property("region")->values[v]); }

/// Tissue area whose normal faces away from a viewer looking at the palate (+z), as a fraction.
double facing_away(const Mesh& mesh) {
  const Eigen::VectorXd areas = triangle_areas(mesh);
  const Vertices normals = triangle_normals(mesh);
  double tissue = 0, away = 0;
  for (int t = 0; t < mesh.num_triangles(); ++t) {
    bool on_tissue = true;
    for (int k = 0; k < 3; ++k) on_tissue &= region_at(mesh, mesh.triangles(t, k)) != static_cast<int>(Region::Outside);
    if (!on_tissue) continue;
    tissue += areas(t);
    if (normals(t, 2) > 0.05) away += areas(t);
  }
  return away / tissue;
}

TEST(SculptedPhantom, TruthOfEveryTypeOverSeeds) {
  for (const CleftDiagnosis& diagnosis : kDiagnoses)
    for (std::uint64_t seed = 1; seed <= 5; ++seed) {
      SCOPED_TRACE(label(diagnosis) + " seed " + std::to_string(seed));
      PhantomOptions options = sculpted(diagnosis, seed, seed % 2 == 0, 20000);
      options.random_pose = seed % 3 == 0;
      const Phantom phantom = make_phantom(options);
      EXPECT_EQ(phantom.family, PhantomFamily::Sculpted);
      std::set<std::string> names;
      for (const auto& [name, p] : phantom.landmarks) names.insert(name);
      const auto expected = landmark_names(diagnosis);
      ASSERT_EQ(names, std::set<std::string>(expected.begin(), expected.end()));
      const SurfaceLocator scan(phantom.scan);
      for (const auto& [name, p] : phantom.landmarks) EXPECT_LT(scan.closest(p).distance, 1e-6) << name;
      // Newborn arches as REAL_CASTS.md measures them (tuberosities 21–33 mm apart there).
      const ArchMeasures m = arch_measures(phantom.landmarks);
      EXPECT_GE(m.intertuberosity, 22);
      EXPECT_LE(m.intertuberosity, 40);
      EXPECT_GE(m.intercanine, 18);
      EXPECT_LE(m.intercanine, 34);
      EXPECT_GE(m.depth, 17);
      EXPECT_LE(m.depth, 32);
      for (const auto& [medial, lateral] : {std::pair{landmark::kCleftLeftMedial, landmark::kCleftLeftLateral},
                                            std::pair{landmark::kCleftRightMedial, landmark::kCleftRightLateral}})
        if (phantom.landmarks.count(medial)) {
          const double gap = (phantom.landmarks.at(medial) - phantom.landmarks.at(lateral)).norm();
          EXPECT_GE(gap, 1.5) << medial;
          EXPECT_LE(gap, 18.0) << medial;
        }
      // Every cleft type has its cleft region; only a cast has a base.
      std::set<int> regions;
      for (int v = 0; v < phantom.scan.num_vertices(); ++v) regions.insert(region_at(phantom.scan, v));
      EXPECT_TRUE(regions.count(static_cast<int>(Region::Cleft)));
      EXPECT_TRUE(regions.count(static_cast<int>(Region::Ridge)));
      EXPECT_TRUE(regions.count(static_cast<int>(Region::Palate)));
      EXPECT_EQ(regions.count(static_cast<int>(Region::Outside)) > 0, options.cast_base);
      EXPECT_EQ(regions.count(static_cast<int>(Region::Premaxilla)) > 0, diagnosis.type == CleftType::Bclp);
    }
}

// The tuberosities are the back ends of the crest on every cast, whatever the slant of its
// posterior cut: on the tissue and level with each other, never on the base (3 of these 84 casts
// had one there, 19 mm above the crest, before version 2 of the family).
TEST(SculptedPhantom, TuberositiesLieOnTheCrestOfEveryCast) {
  for (const CleftDiagnosis& diagnosis : kDiagnoses)
    for (std::uint64_t seed = 100; seed < 112; ++seed) {
      SCOPED_TRACE(label(diagnosis) + " seed " + std::to_string(seed));
      const Phantom phantom = make_phantom(sculpted(diagnosis, seed, true, 8000));
      const Eigen::Vector3d left = phantom.landmarks.at(landmark::kTuberosityLeft);
      const Eigen::Vector3d right = phantom.landmarks.at(landmark::kTuberosityRight);
      EXPECT_LT(std::abs(left.z() - right.z()), 6.0);
      const SurfaceLocator scan(phantom.scan);
      for (const Eigen::Vector3d& p : {left, right}) {
        const SurfacePoint q = scan.closest(p);
        for (int k = 0; k < 3; ++k)
          EXPECT_NE(region_at(phantom.scan, phantom.scan.triangles(q.triangle, k)), static_cast<int>(Region::Outside));
      }
    }
}

// The incisal point lies on the crest, of every type: a unilateral cleft at the midline (the real
// casts' gaps lie 0.6-7.2 mm from it) leaves it on the greater segment's crest next to the cleft.
// Before version 3 of the family it lay inside such a cleft, 2-9 mm up its wall: on 16 of these 40
// left unilateral phantoms at 20k triangles, and without the fix this test fails on 17 phantoms
// (a right cleft is the mirror image of a left one, so fewer right seeds are tried).
TEST(SculptedPhantom, IncisalPointLiesOnTheCrest) {
  for (const CleftDiagnosis& diagnosis : kDiagnoses)
    for (std::uint64_t seed = 100; seed < (diagnosis.side == Side::Left ? 140 : 106); ++seed) {
      SCOPED_TRACE(label(diagnosis) + " seed " + std::to_string(seed));
      const Phantom phantom = make_phantom(sculpted(diagnosis, seed, seed % 2 == 0, 8000));
      // The crest is the lowest tissue (DESIGN.md §2: the tissue faces −z) within 2 mm across.
      const Eigen::Vector3d p = phantom.landmarks.at(landmark::kIncisal);
      double crest = p.z();
      for (int v = 0; v < phantom.scan.num_vertices(); ++v)
        if ((phantom.scan.vertex(v) - p).head<2>().norm() < 2.0 && region_at(phantom.scan, v) != static_cast<int>(Region::Outside))
          crest = std::min(crest, phantom.scan.vertex(v).z());
      EXPECT_LT(p.z() - crest, 1.0);  // mm
    }
}

// Each vertex knows where it lies against the crest (what the crest's coverage is measured on):
// the arc runs from the right tuberosity (0) over the incisal point to the left one (1), on a
// right cleft too (drawn as the mirror image of a left one), and the crest landmarks lie on it.
TEST(SculptedPhantom, KnowsWhereEachVertexLiesAgainstTheCrest) {
  for (const CleftDiagnosis& diagnosis : kDiagnoses)
    for (std::uint64_t seed = 100; seed < 104; ++seed) {
      SCOPED_TRACE(label(diagnosis) + " seed " + std::to_string(seed));
      PhantomOptions options = sculpted(diagnosis, seed, seed % 2 == 0, 8000);
      options.random_pose = true;
      const Phantom phantom = make_phantom(options);
      ASSERT_EQ(static_cast<int>(phantom.crest_arc.size()), phantom.scan.num_vertices());
      ASSERT_EQ(static_cast<int>(phantom.crest_offset.size()), phantom.scan.num_vertices());
      EXPECT_EQ(phantom.scan.property("crest_arc"), nullptr);  // the scan is what a scanner gives
      const auto nearest = [&](const char* name) {
        return testing::nearest_vertex(phantom.scan, phantom.landmarks.at(name));
      };
      const int right = nearest(landmark::kTuberosityRight), left = nearest(landmark::kTuberosityLeft);
      const int canine_right = nearest(landmark::kCanineRight), canine_left = nearest(landmark::kCanineLeft);
      const int incisal = nearest(landmark::kIncisal);
      EXPECT_NEAR(phantom.crest_arc[right], 0.0, 0.03);
      EXPECT_NEAR(phantom.crest_arc[left], 1.0, 0.03);
      EXPECT_LT(phantom.crest_arc[canine_right], phantom.crest_arc[incisal]);
      EXPECT_LT(phantom.crest_arc[incisal], phantom.crest_arc[canine_left]);
      for (int v : {right, left, canine_right, canine_left}) EXPECT_LT(std::abs(phantom.crest_offset[v]), 1.0);  // mm
    }
}

TEST(SculptedPhantom, CastIsAClosedSolidWithUndercutsOnAnIsotropicMesh) {
  double away = 0;
  for (std::uint64_t seed = 1; seed <= 5; ++seed) {
    const CleftDiagnosis diagnosis = kDiagnoses[seed % kDiagnoses.size()];
    SCOPED_TRACE(label(diagnosis) + " seed " + std::to_string(seed));
    const Phantom cast = make_phantom(sculpted(diagnosis, seed, true, 40000));
    const PrintabilityReport r = check_printability(cast.scan);
    EXPECT_TRUE(r.closed);
    EXPECT_TRUE(r.edge_manifold && r.vertex_manifold);
    EXPECT_TRUE(r.outward_oriented);
    EXPECT_EQ(r.components, 1);
    // Low bases: 14–24 mm high real casts, against 28–32 for the first family.
    EXPECT_GT(r.bounds.extent().z(), 10.0);
    EXPECT_LT(r.bounds.extent().z(), 30.0);
    away += facing_away(cast.scan) / 5;
    // Isotropic: most vertices have six neighbours and no sliver is left.
    const auto neighbours = vertex_neighbours(cast.scan);
    int six = 0;
    for (const auto& n : neighbours) six += n.size() == 6;
    EXPECT_GT(six, 0.6 * cast.scan.num_vertices());
    EXPECT_NEAR(cast.scan.num_triangles(), 40000, 0.2 * 40000);
  }
  // Not a height field: real casts have 2.4% (0–6.9%) of the tissue facing away; the first family 0.
  EXPECT_GT(away, 0.003);
  EXPECT_LT(away, 0.08);
}

TEST(SculptedPhantom, UclpRightIsTheMirrorOfUclpLeftAndSeedsAreDeterministic) {
  const Phantom left = make_phantom(sculpted({CleftType::Uclp, Side::Left}, 4, false));
  const Phantom again = make_phantom(sculpted({CleftType::Uclp, Side::Left}, 4, false));
  EXPECT_EQ(left.scan.vertices, again.scan.vertices);
  EXPECT_EQ(left.scan.triangles, again.scan.triangles);
  const Phantom right = make_phantom(sculpted({CleftType::Uclp, Side::Right}, 4, false));
  ASSERT_EQ(left.scan.num_vertices(), right.scan.num_vertices());
  Mesh mirrored = left.scan;
  mirror_x(mirrored);
  EXPECT_LT((mirrored.vertices - right.scan.vertices).cwiseAbs().maxCoeff(), 1e-9);
  for (const auto& [name, p] : left.landmarks)
    EXPECT_LT((Eigen::Vector3d(-p.x(), p.y(), p.z()) - right.landmarks.at(mirrored_landmark_name(name))).norm(), 1e-9);
  // The cleft of a uclp left is on the patient's left: −x in the canonical frame.
  EXPECT_LT(left.landmarks.at(landmark::kCleftLeftLateral).x(), 0);
  EXPECT_GT(right.landmarks.at(landmark::kCleftRightLateral).x(), 0);
  const Phantom other = make_phantom(sculpted({CleftType::Uclp, Side::Left}, 5, false));
  EXPECT_NE(left.landmarks.at(landmark::kIncisal), other.landmarks.at(landmark::kIncisal));
}

TEST(SculptedPhantom, IntraoralScanIsOpenTissueOnly) {
  PhantomOptions options = sculpted({CleftType::Bclp, Side::None}, 2, false);
  const Phantom scan = make_phantom(options);
  EXPECT_GE(boundary_loops(scan.scan).size(), 1u);
  for (int v = 0; v < scan.scan.num_vertices(); ++v) ASSERT_NE(region_at(scan.scan, v), static_cast<int>(Region::Outside));
  options.holes = true;
  const Phantom holes = make_phantom(options);
  EXPECT_GT(boundary_loops(holes.scan).size(), boundary_loops(scan.scan).size());
  const ManifoldReport m = manifold_report(holes.scan, edge_topology(holes.scan));
  EXPECT_EQ(m.nonmanifold_edges, 0);
  EXPECT_EQ(m.nonmanifold_vertices, 0);
}

}  // namespace
}  // namespace cleftplate
