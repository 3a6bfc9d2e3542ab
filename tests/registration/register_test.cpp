#include "registration/register.h"

#include "anatomy/jaw_model.h"
#include "anatomy/phantom.h"
#include "mesh/error.h"
#include "mesh/spatial.h"
#include "mesh/topology.h"
#include "support/cases.h"
#include "support/shapes.h"

#include <gtest/gtest.h>

#include <algorithm>

namespace cleftplate {
namespace {

struct Fit {
  double median = 0, p95 = 0, landmark_worst = 0;
};

/// Distances of the registered ridge, palate and buccal vertices to the scan; with
/// `covered_only`, only where the scan has surface: vertices whose closest scan point lies on the
/// scan's boundary (a hole, the scan's end) are left out.
Fit measure(const Template& t, const RegistrationResult& r, const Phantom& p, bool covered_only) {
  const SurfaceLocator scan(p.scan);
  const auto scan_boundary = boundary_vertices(p.scan);
  std::vector<double> d;
  for (int v = 0; v < t.mesh.num_vertices(); ++v) {
    const Region g = t.region(v);
    if (g != Region::Ridge && g != Region::Palate && g != Region::Buccal) continue;
    const SurfacePoint hit = scan.closest(r.registered.vertex(v));
    if (covered_only) {
      bool on_boundary = false;
      for (int k = 0; k < 3; ++k)  // on the edge opposite corner k, both of whose ends are boundary
        on_boundary |= hit.barycentric[k] < 1e-6 && scan_boundary[p.scan.triangles(hit.triangle, (k + 1) % 3)] &&
                       scan_boundary[p.scan.triangles(hit.triangle, (k + 2) % 3)];
      if (on_boundary) continue;
    }
    d.push_back(hit.distance);
  }
  std::sort(d.begin(), d.end());
  Fit fit;
  fit.median = d[d.size() / 2];
  fit.p95 = d[d.size() * 95 / 100];
  for (const auto& [name, v] : t.landmark_vertices)
    fit.landmark_worst = std::max(fit.landmark_worst, (r.registered.vertex(v) - p.landmarks.at(name)).norm());
  return fit;
}

class Registration : public ::testing::TestWithParam<CleftDiagnosis> {};

TEST_P(Registration, CastInRandomPoseWithNoise) {
  const PhantomOptions options = testing::noisy_cast(GetParam(), 31);
  const testing::RegisteredPhantom c = testing::register_phantom(options);
  const RegistrationResult& r = c.registration;
  const Fit fit = measure(c.t, r, c.phantom, false);
  EXPECT_LE(fit.median, 0.05);
  EXPECT_LE(fit.p95, 0.2);
  EXPECT_LE(fit.landmark_worst, 0.5);
  EXPECT_EQ(r.nicp.symbolic_analyses, 1);  // the ordering and symbolic analysis are reused
  // One factorization per stiffness step at least; within a step, mostly rank updates.
  EXPECT_GE(r.nicp.factorizations, static_cast<int>(NicpOptions{}.stiffness.size()));
  EXPECT_LT(r.nicp.factorizations, r.nicp.iterations);
  EXPECT_LE(r.nicp.factorizations + r.nicp.rank_updates, r.nicp.iterations);
  std::printf("[ fit ] %s: median %.3f p95 %.3f mm, landmarks within %.3f mm, %d solves\n", type_name(options.diagnosis.type),
              fit.median, fit.p95, fit.landmark_worst, r.nicp.iterations);
}

INSTANTIATE_TEST_SUITE_P(EveryType, Registration,
                         ::testing::Values(CleftDiagnosis{CleftType::Uclp, Side::Left}, CleftDiagnosis{CleftType::Uclp, Side::Right},
                                           CleftDiagnosis{CleftType::Bclp, Side::None}, CleftDiagnosis{CleftType::Cp, Side::None},
                                           CleftDiagnosis{CleftType::Prs, Side::None}),
                         [](const ::testing::TestParamInfo<CleftDiagnosis>& info) {
                           return std::string(type_name(info.param.type)) + "_" + side_name(info.param.side);
                         });

TEST(Registration, IntraoralScanWithHolesWhereTheScanHasSurface) {
  PhantomOptions options;
  options.diagnosis = {CleftType::Bclp, Side::None};
  options.seed = 8;
  options.holes = true;
  options.random_pose = true;
  options.noise = 0.05;
  options.triangles = 80000;
  const testing::RegisteredPhantom c = testing::register_phantom(options);
  const Fit fit = measure(c.t, c.registration, c.phantom, true);
  EXPECT_LE(fit.median, 0.05);
  EXPECT_LE(fit.p95, 0.2);
  EXPECT_LE(fit.landmark_worst, 0.5);
}

// Thesis §4.1: on scans with sparse buccal data the angular constraint stops the plate border
// from shrinking towards the ridge. Measured as in the thesis's pipeline, where boundary matches
// are not excluded otherwise.
TEST(Registration, AngularConstraintReducesBuccalShrinkage) {
  double gain = 0;
  const int seeds = 3;
  for (int seed = 1; seed <= seeds; ++seed) {
    PhantomOptions options;
    options.diagnosis = {CleftType::Uclp, Side::Left};
    options.seed = 100 + seed;
    options.sparse_buccal = true;
    options.noise = 0.03;
    options.triangles = 60000;
    const Phantom phantom = make_phantom(options);
    const Template t = load_template(default_template_directory(), options.diagnosis);
    RegistrationOptions with;
    with.nicp.exclude_boundary = false;
    RegistrationOptions without = with;
    without.nicp.angle_filter = false;
    gain += testing::buccal_reach(phantom, t, register_template(t, phantom.scan, phantom.landmarks, with).registered) -
            testing::buccal_reach(phantom, t, register_template(t, phantom.scan, phantom.landmarks, without).registered);
  }
  EXPECT_GT(gain / seeds, 0.1);
}

TEST(Registration, RankUpdatesGiveWhatFactorizingEveryStepGives) {
  const PhantomOptions options = testing::noisy_cast({CleftType::Bclp, Side::None}, 32);
  const testing::RegisteredPhantom updated = testing::register_phantom(options);
  RegistrationOptions every_time;
  every_time.nicp.max_rank_update = -1;
  const testing::RegisteredPhantom factorized = testing::register_phantom(options, every_time);
  EXPECT_EQ(factorized.registration.nicp.factorizations, factorized.registration.nicp.iterations);
  EXPECT_EQ(factorized.registration.nicp.rank_updates, 0);
  EXPECT_GT(updated.registration.nicp.rank_updates, 0);
  EXPECT_EQ(updated.registration.nicp.iterations, factorized.registration.nicp.iterations);
  const double moved =
      (updated.registration.registered.vertices - factorized.registration.registered.vertices).rowwise().norm().maxCoeff();
  EXPECT_LT(moved, 1e-6);  // mm: round-off apart
}

TEST(Registration, RefusesTooFewLandmarks) {
  PhantomOptions options;
  options.diagnosis = {CleftType::Cp, Side::None};
  options.triangles = 20000;
  const Phantom phantom = make_phantom(options);
  const Template t = load_template(default_template_directory(), options.diagnosis);
  Landmarks two = {{landmark::kIncisal, phantom.landmarks.at(landmark::kIncisal)},
                   {landmark::kCanineLeft, phantom.landmarks.at(landmark::kCanineLeft)}};
  EXPECT_THROW(register_template(t, phantom.scan, two), InputError);
}

}  // namespace
}  // namespace cleftplate

namespace cleftplate {
namespace {

TEST(DeformationQuality, FindsAFoldAndAStretchedEdgeAndNothingOnTheIdentity) {
  const Mesh flat = testing::grid(10, 1.0);
  const DeformationQuality same = deformation_quality(flat, flat.vertices, 3.0);
  EXPECT_EQ(same.folds, 0);
  EXPECT_EQ(same.flipped, 0);
  EXPECT_DOUBLE_EQ(same.max_stretch, 1.0);
  // One interior vertex dragged 3 mm across its neighbours: the triangles around it turn over.
  Vertices folded = flat.vertices;
  int middle = -1;
  for (int v = 0; v < flat.num_vertices(); ++v)
    if (flat.vertex(v).isApprox(Eigen::Vector3d(5, 5, 0))) middle = v;
  ASSERT_GE(middle, 0);
  folded(middle, 0) += 3.0;
  std::vector<char> marked;
  const DeformationQuality q = deformation_quality(flat, folded, 3.0, &marked);
  EXPECT_GT(q.folds, 0);
  EXPECT_GT(q.flipped, 0);
  EXPECT_GT(q.max_stretch, 3.0);
  EXPECT_GT(q.overstretched, 0);
  EXPECT_TRUE(marked[middle]);
  EXPECT_FALSE(marked[0]);
}

/// A uclp cast of the first family and its template.
struct UclpCase {
  Phantom phantom = make_phantom(testing::noisy_cast({CleftType::Uclp, Side::Left}, 41));
  Template t = load_template(default_template_directory(), {CleftType::Uclp, Side::Left});
};

TEST(LandmarkAgreement, TruthLandmarksAgreeAndTwoOnOnePointDoNot) {
  const UclpCase c;
  const LandmarkAgreement truth = landmark_agreement(c.t, c.phantom.landmarks);
  EXPECT_TRUE(truth.set_aside.empty()) << truth.reasons.front();
  EXPECT_TRUE(truth.doubtful.empty());
  for (const auto& [name, r] : truth.residual) EXPECT_LT(r, kDoubtFloor) << name;
  // The incisal point put on the cleft's medial point (the sculpted family's clefts at the
  // midline do this): the incisal point gives way, the cleft's point stays.
  Landmarks merged = c.phantom.landmarks;
  merged[landmark::kIncisal] = merged.at("cleft_left_medial");
  const LandmarkAgreement a = landmark_agreement(c.t, merged);
  ASSERT_EQ(a.set_aside.size(), 1u);
  EXPECT_EQ(a.set_aside.front(), landmark::kIncisal);
  EXPECT_NE(a.reasons.front().find("lies on cleft_left_medial"), std::string::npos) << a.reasons.front();
}

TEST(LandmarkAgreement, ALandmarkTenMillimetresOffIsCalledDoubtful) {
  const UclpCase c;
  // The left canine moved 10 mm towards the back.
  const Landmarks wrong = testing::moved_landmark(c.phantom, landmark::kCanineLeft, landmark::kTuberosityLeft, 10.0);
  const RegistrationResult r = register_template(c.t, c.phantom.scan, wrong);
  EXPECT_TRUE(r.quality.landmarks.set_aside.empty());
  ASSERT_EQ(r.quality.landmarks.doubtful, std::vector<std::string>{landmark::kCanineLeft});
  bool warned = false;
  for (const auto& w : r.quality.warnings) warned |= w.find("landmark canine_left lies") != std::string::npos;
  EXPECT_TRUE(warned);
}

TEST(LandmarkAgreement, ALandmarkFarFromWhereTheOthersPutItIsSetAsideAndReported) {
  const UclpCase c;
  // The left tuberosity placed 20 mm off, across the arch's end.
  const Landmarks wrong = testing::moved_landmark(c.phantom, landmark::kTuberosityLeft, landmark::kTuberosityRight, 20.0);
  const RegistrationResult r = register_template(c.t, c.phantom.scan, wrong);
  const auto& set_aside = r.quality.landmarks.set_aside;
  ASSERT_EQ(set_aside.size(), 1u);
  EXPECT_EQ(set_aside.front(), landmark::kTuberosityLeft);
  EXPECT_GT(r.quality.landmarks.residual.at(landmark::kTuberosityLeft), kOutlierFloor);
  ASSERT_FALSE(r.quality.warnings.empty());
  EXPECT_NE(r.quality.warnings.front().find(landmark::kTuberosityLeft), std::string::npos);
  // Registered without it, the template lands as with the truth: the left tuberosity's vertex
  // within 2 mm of the true point.
  EXPECT_LT((r.registered.vertex(c.t.landmark_vertices.at(landmark::kTuberosityLeft)) -
             c.phantom.landmarks.at(landmark::kTuberosityLeft)).norm(), 2.0);
}

TEST(RegistrationGuard, TheSecondFamilysHardCastFoldsLessWithTheGuard) {
  // A sculpted uclp cast whose lesser segment stands 9 mm above the greater one's end: the
  // template folds there as it follows.
  PhantomOptions options = testing::noisy_cast({CleftType::Uclp, Side::Left}, 21);
  options.family = PhantomFamily::Sculpted;
  const Phantom phantom = make_phantom(options);
  const Template t = load_template(default_template_directory(), options.diagnosis);
  RegistrationOptions unguarded;
  unguarded.nicp.guard = false;
  const RegistrationResult free = register_template(t, phantom.scan, phantom.landmarks, unguarded);
  const RegistrationResult guarded = register_template(t, phantom.scan, phantom.landmarks);
  EXPECT_GT(guarded.quality.backoffs, 0);
  EXPECT_GT(guarded.quality.guarded_vertices, 0);
  EXPECT_LT(guarded.quality.deformation.folds, free.quality.deformation.folds);
  EXPECT_LT(guarded.quality.deformation.max_stretch, free.quality.deformation.max_stretch);
  // Its report says what is left.
  bool warned = false;
  for (const auto& w : guarded.quality.warnings) warned |= w.find("folds") != std::string::npos || w.find("stretched") != std::string::npos;
  EXPECT_EQ(guarded.quality.deformation.folds > 0 || guarded.quality.deformation.overstretched > 0, warned);
  for (const char* region : {"ridge", "palate"}) {
    ASSERT_TRUE(guarded.quality.region_coverage.count(region)) << region;
    EXPECT_GT(guarded.quality.region_coverage.at(region), 0.5) << region;
  }
}

}  // namespace
}  // namespace cleftplate
