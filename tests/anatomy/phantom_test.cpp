#include "anatomy/phantom.h"

#include "anatomy/jaw_model.h"
#include "mesh/spatial.h"
#include "mesh/topology.h"
#include "plate/printability.h"

#include "support/cases.h"

#include <gtest/gtest.h>

#include <cmath>
#include <set>

namespace cleftplate {
namespace {

const std::vector<CleftDiagnosis>& kDiagnoses = testing::kEveryDiagnosis;
std::string label(const CleftDiagnosis& d) { return testing::diagnosis_label(d); }

Eigen::Vector3d apply_pose(const Eigen::Matrix4d& pose, const Eigen::Vector3d& p) {
  return pose.topLeftCorner<3, 3>() * p + pose.topRightCorner<3, 1>();
}

// Over 100 seeds per type: the truth is on the scan, on the crest, complete, and the arch and
// cleft measures are those of newborns.
class PhantomTruth : public ::testing::TestWithParam<CleftDiagnosis> {};

TEST_P(PhantomTruth, OverHundredSeeds) {
  const CleftDiagnosis diagnosis = GetParam();
  {
    for (std::uint64_t seed = 1; seed <= 100; ++seed) {
      SCOPED_TRACE(label(diagnosis) + " seed " + std::to_string(seed));
      PhantomOptions options;
      options.diagnosis = diagnosis;
      options.seed = seed;
      options.triangles = 20000;
      options.random_pose = seed % 2 == 0;
      options.noise = seed % 3 == 0 ? 0.05 : 0.0;
      const Phantom phantom = make_phantom(options);

      // Exactly the landmarks of the type.
      std::set<std::string> names;
      for (const auto& [name, p] : phantom.landmarks) names.insert(name);
      const auto expected = landmark_names(diagnosis);
      ASSERT_EQ(names, std::set<std::string>(expected.begin(), expected.end()));

      // Each lies on the scan surface.
      const SurfaceLocator scan(phantom.scan);
      for (const auto& [name, p] : phantom.landmarks) EXPECT_LT(scan.closest(p).distance, 0.05) << name;

      // The scan follows the model: its analytic landmarks, posed, lie within half a grid step
      // (0.5 mm at this resolution) of the truth, and they lie on the crest of the model.
      const JawModel model(phantom.jaw);
      for (const auto& [name, analytic] : model.landmarks()) {
        EXPECT_LT((apply_pose(phantom.pose, analytic) - phantom.landmarks.at(name)).norm(), 0.5 + 3 * options.noise)
            << name;
        if (name != landmark::kCleftApex)
          EXPECT_LT(std::abs(model.sample(analytic.head<2>()).buccal_distance), 0.05) << name << " is off the crest";
      }

      const ArchMeasures m = arch_measures(phantom.landmarks);
      EXPECT_GE(m.intertuberosity, 30);
      EXPECT_LE(m.intertuberosity, 40);
      EXPECT_GE(m.intercanine, 25);
      EXPECT_LE(m.intercanine, 37);
      EXPECT_GE(m.depth, 20);
      EXPECT_LE(m.depth, 30);

      // A ridge cleft is a real gap: the straight segment between its crest ends runs clear of the
      // surface, and its length is 3–15 mm.
      for (const auto& [medial, lateral] : {std::pair{landmark::kCleftLeftMedial, landmark::kCleftLeftLateral},
                                            std::pair{landmark::kCleftRightMedial, landmark::kCleftRightLateral}}) {
        if (!phantom.landmarks.count(medial)) continue;
        const Eigen::Vector3d a = phantom.landmarks.at(medial), b = phantom.landmarks.at(lateral);
        EXPECT_GE((a - b).norm(), 3.0);
        EXPECT_LE((a - b).norm(), 15.0);
        double clearance = 1e9;
        for (double t = 0.2; t <= 0.8; t += 0.05) clearance = std::min(clearance, scan.closest(a + t * (b - a)).distance);
        EXPECT_GT(clearance, 0.3) << medial << " to " << lateral;
      }
    }
  }
}

INSTANTIATE_TEST_SUITE_P(EveryType, PhantomTruth, ::testing::ValuesIn(kDiagnoses),
                         [](const ::testing::TestParamInfo<CleftDiagnosis>& info) {
                           std::string name = label(info.param);
                           return name.replace(name.find('-'), 1, "_");
                         });

TEST(Phantom, UclpRightIsTheMirrorOfUclpLeft) {
  PhantomOptions options;
  options.seed = 7;
  options.triangles = 20000;
  options.noise = 0.05;
  options.diagnosis = {CleftType::Uclp, Side::Left};
  const Phantom left = make_phantom(options);
  options.diagnosis = {CleftType::Uclp, Side::Right};
  const Phantom right = make_phantom(options);
  ASSERT_EQ(left.scan.num_vertices(), right.scan.num_vertices());
  Mesh mirrored = left.scan;
  mirror_x(mirrored);
  EXPECT_EQ(mirrored.triangles, right.scan.triangles);
  EXPECT_LT((mirrored.vertices - right.scan.vertices).cwiseAbs().maxCoeff(), 1e-12);
  for (const auto& [name, p] : left.landmarks) {
    const Eigen::Vector3d q = right.landmarks.at(mirrored_landmark_name(name));
    EXPECT_LT((Eigen::Vector3d(-p.x(), p.y(), p.z()) - q).norm(), 1e-9) << name;
  }
  EXPECT_TRUE(right.landmarks.count(landmark::kCleftRightMedial));
  EXPECT_FALSE(right.landmarks.count(landmark::kCleftLeftMedial));
}

TEST(Phantom, TruthTransformsWithThePose) {
  PhantomOptions options;
  options.diagnosis = {CleftType::Bclp, Side::None};
  options.seed = 11;
  options.triangles = 20000;
  const Phantom canonical = make_phantom(options);
  options.random_pose = true;
  const Phantom posed = make_phantom(options);
  EXPECT_GT((posed.pose - Eigen::Matrix4d::Identity()).norm(), 0.1);
  const double determinant = posed.pose.topLeftCorner<3, 3>().determinant();
  EXPECT_NEAR(determinant, 1.0, 1e-12);
  ASSERT_EQ(canonical.scan.num_vertices(), posed.scan.num_vertices());
  double worst = 0;
  for (int i = 0; i < canonical.scan.num_vertices(); ++i)
    worst = std::max(worst, (apply_pose(posed.pose, canonical.scan.vertex(i)) - posed.scan.vertex(i)).norm());
  EXPECT_LT(worst, 1e-9);
  for (const auto& [name, p] : canonical.landmarks)
    EXPECT_LT((apply_pose(posed.pose, p) - posed.landmarks.at(name)).norm(), 1e-9) << name;
}

// Each vertex knows where it lies against the crest: the model's arch parameter and distance from
// the crest at its place in the canonical frame, none on the cleft's walls; a right cleft (drawn
// as a left one) too. The crest landmarks lie on the crest.
TEST(Phantom, KnowsWhereEachVertexLiesAgainstTheCrest) {
  for (const CleftDiagnosis diagnosis : {CleftDiagnosis{CleftType::Uclp, Side::Right}, CleftDiagnosis{CleftType::Bclp, Side::None}}) {
    SCOPED_TRACE(testing::diagnosis_label(diagnosis));
    PhantomOptions options;
    options.diagnosis = diagnosis;
    options.seed = 12;
    options.triangles = 20000;
    options.random_pose = true;
    const Phantom phantom = make_phantom(options);
    ASSERT_EQ(static_cast<int>(phantom.crest_arc.size()), phantom.scan.num_vertices());
    ASSERT_EQ(static_cast<int>(phantom.crest_offset.size()), phantom.scan.num_vertices());
    const JawModel model(phantom.jaw);
    const Eigen::Matrix4d back = phantom.pose.inverse();
    int walls = 0;
    for (int v = 0; v < phantom.scan.num_vertices(); v += 7) {
      const JawSample s = model.sample(apply_pose(back, phantom.scan.vertex(v)).head<2>());
      EXPECT_NEAR(phantom.crest_arc[v], s.arch_parameter, 1e-6);
      if (s.cleft_weight >= 0.01) {
        EXPECT_TRUE(std::isnan(phantom.crest_offset[v]));
        ++walls;
      } else {
        EXPECT_NEAR(phantom.crest_offset[v], s.buccal_distance, 1e-6);
      }
    }
    EXPECT_GT(walls, 0);
    const auto nearest = [&](const char* name) {
      return testing::nearest_vertex(phantom.scan, phantom.landmarks.at(name));
    };
    EXPECT_LT(phantom.crest_arc[nearest(landmark::kTuberosityRight)], 0.05);
    EXPECT_GT(phantom.crest_arc[nearest(landmark::kTuberosityLeft)], 0.95);
    EXPECT_LT(std::abs(phantom.crest_offset[nearest(landmark::kCanineRight)]), 1.0);  // mm
  }
}

TEST(Phantom, DeterministicForASeedAndDifferentAcrossSeeds) {
  PhantomOptions options;
  options.diagnosis = {CleftType::Cp, Side::None};
  options.seed = 5;
  options.triangles = 20000;
  options.noise = 0.08;
  options.holes = true;
  const Phantom a = make_phantom(options), b = make_phantom(options);
  EXPECT_EQ(a.scan.vertices, b.scan.vertices);
  EXPECT_EQ(a.scan.triangles, b.scan.triangles);
  options.seed = 6;
  const Phantom c = make_phantom(options);
  EXPECT_NE(a.landmarks.at(landmark::kIncisal), c.landmarks.at(landmark::kIncisal));
}

TEST(Phantom, CastIsClosedManifoldAndOnABase) {
  for (const CleftDiagnosis& diagnosis : kDiagnoses) {
    SCOPED_TRACE(label(diagnosis));
    PhantomOptions options;
    options.diagnosis = diagnosis;
    options.seed = 3;
    options.cast_base = true;
    options.triangles = 30000;
    options.noise = 0.03;
    const Phantom cast = make_phantom(options);
    const PrintabilityReport r = check_printability(cast.scan);
    EXPECT_TRUE(r.closed);
    EXPECT_TRUE(r.edge_manifold && r.vertex_manifold);
    EXPECT_TRUE(r.consistently_oriented);
    EXPECT_TRUE(r.outward_oriented);
    EXPECT_EQ(r.self_intersections, 0);
    EXPECT_EQ(r.components, 1);
    // The base rises 10–20 mm above the anatomy's rim: a relief of 11–30 mm overall.
    const double height = r.bounds.extent().z();
    EXPECT_GT(height, 11.0);
    EXPECT_LT(height, 40.0);
  }
}

TEST(Phantom, IntraoralScanIsOpenAndSparseBuccalIsShorter) {
  PhantomOptions options;
  options.diagnosis = {CleftType::Uclp, Side::Left};
  options.seed = 21;
  options.triangles = 40000;
  const Phantom full = make_phantom(options);
  EXPECT_GE(boundary_loops(full.scan).size(), 1u);
  options.sparse_buccal = true;
  const Phantom sparse = make_phantom(options);
  auto buccal_area = [](const Phantom& p) {
    const auto* region = p.scan.property("region");
    double area = 0;
    for (int t = 0; t < p.scan.num_triangles(); ++t) {
      bool buccal = true;
      for (int k = 0; k < 3; ++k) buccal &= region->values[p.scan.triangles(t, k)] == static_cast<int>(Region::Buccal);
      if (!buccal) continue;
      const Eigen::Vector3d a = p.scan.vertex(p.scan.triangles(t, 0));
      area += 0.5 * (p.scan.vertex(p.scan.triangles(t, 1)) - a).cross(p.scan.vertex(p.scan.triangles(t, 2)) - a).norm();
    }
    return area;
  };
  EXPECT_LT(buccal_area(sparse), 0.9 * buccal_area(full));
  options.sparse_buccal = false;
  options.holes = true;
  const Phantom holes = make_phantom(options);
  EXPECT_GT(boundary_loops(holes.scan).size(), boundary_loops(full.scan).size());
  const ManifoldReport m = manifold_report(holes.scan, edge_topology(holes.scan));
  EXPECT_EQ(m.nonmanifold_edges, 0);
  EXPECT_EQ(m.nonmanifold_vertices, 0);
}

TEST(Phantom, TriangleCountFollowsTheRequest) {
  for (int target : {50000, 150000}) {
    PhantomOptions options;
    options.diagnosis = {CleftType::Prs, Side::None};
    options.triangles = target;
    const int got = make_phantom(options).scan.num_triangles();
    EXPECT_NEAR(got, target, 0.05 * target);
  }
}

}  // namespace
}  // namespace cleftplate
