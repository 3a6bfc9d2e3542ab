// The geometric cross-check of the diagnosis: in the true frame, the gaps in the crest are the
// phantom's alveolar clefts, on their sides, in both jaw families.
#include "landmarks/cross_check.h"
#include "landmarks/inference.h"

#include "anatomy/phantom.h"
#include "mesh/spatial.h"

#include "support/cases.h"
#include "support/shapes.h"

#include <algorithm>
#include <cstdio>
#include <cmath>
#include <functional>

#include <gtest/gtest.h>

namespace cleftplate {
namespace {

TEST(RidgeCheck, GapsAreTheAlveolarCleftsInBothFamilies) {
  const std::vector<CleftDiagnosis>& diagnoses = testing::kEveryDiagnosis;
  for (PhantomFamily family : {PhantomFamily::Heightfield, PhantomFamily::Sculpted}) {
    int contradictions = 0, ridge_clefts = 0, found = 0, total = 0;
    for (const CleftDiagnosis& diagnosis : diagnoses)
      for (std::uint64_t seed = 1; seed <= 4; ++seed) {
        const PhantomOptions options = testing::posed_phantom(family, diagnosis, seed + 100, seed % 2 == 0);
        const Phantom phantom = make_phantom(options);
        const RidgeCheck check = check_ridge(phantom.scan, phantom.pose.inverse(), diagnosis, phantom.landmarks);
        SCOPED_TRACE(std::string(family_name(family)) + " " + type_name(diagnosis.type) + " seed " + std::to_string(options.seed) +
                     ": " + check.summary);
        ASSERT_TRUE(check.measured);
        ++total;
        contradictions += check.contradicts;
        // Each gap found lies at one of the clefts: between its crest ends.
        for (const RidgeGap& gap : check.gaps) {
          const char* medial = gap.side == Side::Left ? landmark::kCleftLeftMedial : landmark::kCleftRightMedial;
          const char* lateral = gap.side == Side::Left ? landmark::kCleftLeftLateral : landmark::kCleftRightLateral;
          if (!phantom.landmarks.count(medial)) continue;
          const Eigen::Vector3d middle = 0.5 * (phantom.landmarks.at(medial) + phantom.landmarks.at(lateral));
          EXPECT_LT((gap.centre - middle).norm(), 0.5 * (phantom.landmarks.at(medial) - phantom.landmarks.at(lateral)).norm() + 4.0);
        }
        const int clefts = diagnosis.type == CleftType::Bclp ? 2 : diagnosis.type == CleftType::Uclp ? 1 : 0;
        ridge_clefts += clefts;
        found += std::min<int>(clefts, static_cast<int>(check.gaps.size()));
      }
    std::printf("%s: %d of %d phantoms contradict their own diagnosis; %d of %d ridge clefts found\n", family_name(family),
                contradictions, total, found, ridge_clefts);
    // A true diagnosis is rarely contradicted, and most clefts are seen (bridged or very shallow
    // ones need not be).
    EXPECT_LE(contradictions, total / 10);
    EXPECT_GE(found, 0.8 * ridge_clefts);
  }
}

TEST(RidgeCheck, ContradictionRules) {
  const RidgeGap left{Eigen::Vector3d::Zero(), Side::Left, 3.0, 6.0}, right{Eigen::Vector3d::Zero(), Side::Right, 3.0, 6.0};
  EXPECT_TRUE(gaps_contradict({left}, {CleftType::Cp, Side::None}));
  EXPECT_TRUE(gaps_contradict({right}, {CleftType::Uclp, Side::Left}));
  EXPECT_FALSE(gaps_contradict({left}, {CleftType::Uclp, Side::Left}));
  EXPECT_FALSE(gaps_contradict({}, {CleftType::Uclp, Side::Left}));  // bridged or shallow: no proof
  // A notch's width overrules; a bubble's does not.
  const RidgeGap narrow{Eigen::Vector3d::Zero(), Side::Left, 1.3, 0.5};
  EXPECT_TRUE(gaps_contradict({narrow}, {CleftType::Prs, Side::None}));
  EXPECT_FALSE(gaps_overrule({narrow}, {CleftType::Prs, Side::None}));
  EXPECT_TRUE(gaps_overrule({narrow, right}, {CleftType::Prs, Side::None}));
  EXPECT_FALSE(gaps_overrule({narrow, right}, {CleftType::Uclp, Side::Right}));
  EXPECT_FALSE(gaps_contradict({left, right}, {CleftType::Bclp, Side::None}));
  EXPECT_TRUE(gaps_contradict({left, right}, {CleftType::Uclp, Side::Right}));
  // The class of the gaps alone: a cleft of the ridge on each side with a notch 2 mm wide or more.
  const auto of_gaps = [](const std::vector<RidgeGap>& gaps) {
    const auto d = diagnosis_of_gaps(gaps);
    return d ? class_name(class_of_diagnosis(*d)) : std::string("none");
  };
  EXPECT_EQ(of_gaps({left}), "uclp-left");
  EXPECT_EQ(of_gaps({right, narrow}), "uclp-right");
  EXPECT_EQ(of_gaps({right, left}), "bclp");
  EXPECT_EQ(of_gaps({RidgeGap{Eigen::Vector3d::Zero(), Side::Right, 2.0, 0.8}}), "none");
  EXPECT_EQ(of_gaps({RidgeGap{Eigen::Vector3d::Zero(), Side::Right, 2.0, 1.9}}), "none");  // overrules, but not alone
  EXPECT_TRUE(gaps_overrule({RidgeGap{Eigen::Vector3d::Zero(), Side::Right, 2.0, 1.9}}, {CleftType::Prs, Side::None}));
  EXPECT_EQ(of_gaps({}), "none");
}


/// A flat palate 30 mm square from y = 0 (its back), the tuberosities at (±15, 0), with a cleft
/// carved 3 mm up out of it behind an apex at (0, 20): walls at 70°, its half-width `half(s)` at s
/// mm behind the apex.
Mesh carved_palate(const std::function<double(double)>& half) {
  Mesh mesh = testing::grid(120, 0.25);
  for (int v = 0; v < mesh.num_vertices(); ++v) {
    const double x = mesh.vertices(v, 0) -= 15, s = 20 - mesh.vertices(v, 1);
    mesh.vertices(v, 2) = s < 0 ? 0.0 : std::clamp((half(s) - std::abs(x)) * std::tan(70 * M_PI / 180), 0.0, 3.0);
  }
  return mesh;
}

TEST(PalatalCleftShape, ReadsAVAsAnIsolatedCleftPalateAndAUAsPierreRobin) {
  const Landmarks landmarks = {{landmark::kCleftApex, {0, 20, 0}}, {landmark::kTuberosityRight, {15, 0, 0}},
                               {landmark::kTuberosityLeft, {-15, 0, 0}}};
  // V: 12 mm wide at the back, widening all the way; U: round within 5 mm of its apex, then 10 mm.
  const PalatalCleftShape v = measure_palatal_cleft(carved_palate([](double s) { return 6.0 * s / 20; }), Eigen::Matrix4d::Identity(), landmarks);
  const PalatalCleftShape u = measure_palatal_cleft(
      carved_palate([](double s) { return s >= 5 ? 5.0 : 5.0 * std::sqrt(1 - (1 - s / 5) * (1 - s / 5)); }), Eigen::Matrix4d::Identity(),
      landmarks);
  SCOPED_TRACE(v.summary + " / " + u.summary);
  ASSERT_TRUE(v.measured);
  ASSERT_TRUE(u.measured);
  EXPECT_NEAR(v.length, 20.0, 1.0);
  // The walls are read at their steepest millimetre: half way up, 0.55 mm inside the carving's
  // edge. So the V reads about 2 (0.3 s − 0.55) mm wide: 3.5 mm 30–50% of the way back (s ≈ 7.8),
  // 8.5 mm 75–90% (s ≈ 16); the U 8.9 mm.
  EXPECT_NEAR(v.front_width, 3.5, 1.0);
  EXPECT_NEAR(v.back_width, 8.5, 1.0);
  EXPECT_NEAR(u.front_width, 8.9, 1.0);
  EXPECT_NEAR(u.back_width, 8.9, 1.0);
  EXPECT_EQ(palatal_cleft_reading(v), CleftType::Cp);
  EXPECT_EQ(palatal_cleft_reading(u), CleftType::Prs);
  // An intraoral scan that saw nothing in the cleft above half its walls: the hole on the axis is
  // the cleft's inside, seen through.
  Mesh holed = carved_palate([](double s) { return s >= 5 ? 5.0 : 5.0 * std::sqrt(1 - (1 - s / 5) * (1 - s / 5)); });
  std::vector<int> kept;
  for (int f = 0; f < holed.num_triangles(); ++f) {
    const Eigen::Vector3d c = (holed.vertex(holed.triangles(f, 0)) + holed.vertex(holed.triangles(f, 1)) + holed.vertex(holed.triangles(f, 2))) / 3;
    if (c.z() < 1.5) kept.push_back(f);
  }
  holed = submesh_by_triangles(holed, kept);
  const PalatalCleftShape seen_through = measure_palatal_cleft(holed, Eigen::Matrix4d::Identity(), landmarks);
  EXPECT_EQ(palatal_cleft_reading(seen_through), CleftType::Prs) << seen_through.summary;
  EXPECT_NEAR(seen_through.back_width, 8.9, 1.0);
  // No apex, no reading.
  Landmarks no_apex = landmarks;
  no_apex.erase(landmark::kCleftApex);
  EXPECT_FALSE(measure_palatal_cleft(carved_palate([](double) { return 5.0; }), Eigen::Matrix4d::Identity(), no_apex).measured);
}

// The order of the arch at a bilateral cleft, on made-up points: a lateral point beside the
// incisal point (twice as near it as its canine) takes its first candidate that is nearer the
// canine; one a little out of place stays; with no candidate in order, it stays.
TEST(ArchOrder, ALateralCleftPointOnThePremaxillaTakesItsFirstCandidateInOrder) {
  using namespace landmark;
  const Landmarks start = {{kIncisal, {0, 25, 0}},           {kCanineLeft, {-14, 17, 0}},
                           {kCanineRight, {14, 17, 0}},       {kCleftLeftLateral, {-12, 19, 0}},
                           {kCleftLeftMedial, {-4, 25, 0}},   {kCleftRightLateral, {2, 24, 0}},
                           {kCleftRightMedial, {4, 25, 0}}};
  std::map<std::string, std::vector<Eigen::Vector3d>> candidates;
  for (const auto& [name, p] : start) candidates[name] = {p};
  candidates[kCleftRightLateral] = {{1, 23, 0}, {12, 19, 0}, {13, 18, 0}};

  Landmarks landmarks = start;
  EXPECT_EQ(keep_cleft_points_in_order(landmarks, candidates), std::vector<std::string>{kCleftRightLateral});
  EXPECT_LT((landmarks.at(kCleftRightLateral) - Eigen::Vector3d(12, 19, 0)).norm(), 1e-12);
  for (const char* name : {kCleftLeftLateral, kCleftLeftMedial, kCleftRightMedial})
    EXPECT_EQ(landmarks.at(name), start.at(name)) << name;

  // Nearer the incisal point than its canine, but not twice as near (5.8 against 10.3 mm).
  landmarks = start;
  landmarks[kCleftRightLateral] = {5, 22, 0};
  EXPECT_TRUE(keep_cleft_points_in_order(landmarks, candidates).empty());

  // No candidate in order: the point stays where stage 2 put it.
  landmarks = start;
  candidates[kCleftRightLateral] = {{1, 23, 0}};
  EXPECT_TRUE(keep_cleft_points_in_order(landmarks, candidates).empty());
  EXPECT_EQ(landmarks.at(kCleftRightLateral), start.at(kCleftRightLateral));
}

// A tuberosity that stage 2 put at the back of the vault near the midline (as on casts of the
// sculpted family), 18-19 mm from the other one, is doubtful: it takes its first candidate that
// lies on the crest far enough from the other, or, where none does, the crest where the template
// fitted to the other crest points puts it.
TEST(CrestCheck, ATuberosityNearTheMidlineTakesACandidateOrTheCrestWhereTheOtherPointsPutIt) {
  using namespace landmark;
  const CleftDiagnosis diagnosis{CleftType::Uclp, Side::Left};
  for (PhantomFamily family : {PhantomFamily::Heightfield, PhantomFamily::Sculpted}) {
    const Phantom phantom = make_phantom(testing::posed_phantom(family, diagnosis, 3, true));
    SCOPED_TRACE(family_name(family));
    const SurfaceLocator locator(phantom.scan);
    Landmarks truth;
    for (const char* name : kCrestLandmarks) truth[name] = phantom.landmarks.at(name);
    const Eigen::Matrix4d to_template = fit_to_template(truth, diagnosis);
    const Eigen::Matrix4d to_scan = to_template.inverse();
    const auto scan_point = [&](const Eigen::Vector3d& in_template) {
      return locator.closest((to_scan * in_template.homogeneous()).head<3>()).point;
    };
    // On the scan 2 mm left of the midline, level with the tuberosities and 6 mm up into the vault.
    const Eigen::Vector3d right_in_template = (to_template * truth.at(kTuberosityRight).homogeneous()).head<3>();
    const Eigen::Vector3d midline = scan_point({-2, right_in_template.y(), right_in_template.z() + 6});
    const Eigen::Vector3d other_midline = scan_point({1, right_in_template.y() - 2, right_in_template.z() + 6});
    std::map<std::string, std::vector<Eigen::Vector3d>> candidates;
    for (const auto& [name, p] : truth) candidates[name] = {p};

    Landmarks landmarks = truth;
    EXPECT_TRUE(keep_crest_points_on_the_crest(landmarks, to_template, phantom.scan.vertices, diagnosis, candidates).empty());

    landmarks[kTuberosityLeft] = midline;
    candidates[kTuberosityLeft] = {other_midline, truth.at(kTuberosityLeft)};
    EXPECT_EQ(keep_crest_points_on_the_crest(landmarks, to_template, phantom.scan.vertices, diagnosis, candidates),
              std::vector<std::string>{kTuberosityLeft});
    EXPECT_EQ(landmarks.at(kTuberosityLeft), truth.at(kTuberosityLeft));

    landmarks[kTuberosityLeft] = midline;
    candidates[kTuberosityLeft] = {other_midline};
    EXPECT_GT((midline - truth.at(kTuberosityLeft)).norm(), 10.0);
    EXPECT_EQ(keep_crest_points_on_the_crest(landmarks, to_template, phantom.scan.vertices, diagnosis, candidates),
              std::vector<std::string>{kTuberosityLeft});
    EXPECT_LT((landmarks.at(kTuberosityLeft) - truth.at(kTuberosityLeft)).norm(), 4.0);
    for (const char* name : kCrestLandmarks)
      if (name != kTuberosityLeft) EXPECT_EQ(landmarks.at(name), truth.at(name)) << name;
  }
}

// The incisal point and a cleft's medial edges come down onto the crest from up a cleft's wall,
// and the true points of both families, every cleft of the ridge, casts and scans, stay where they
// are (on these 24 phantoms each stands at most 2.95 mm above the lowest tissue within 4 mm around
// it, against the 5 mm that calls a point off the crest).
TEST(CrestCheck, AnIncisalPointUpACleftsWallComesDownOntoTheCrest) {
  using namespace landmark;
  double highest = 0;
  for (PhantomFamily family : {PhantomFamily::Heightfield, PhantomFamily::Sculpted})
    for (const CleftDiagnosis diagnosis : {CleftDiagnosis{CleftType::Uclp, Side::Left}, CleftDiagnosis{CleftType::Bclp, Side::None}})
      for (std::uint64_t seed = 1; seed <= 6; ++seed) {
        const Phantom phantom = make_phantom(testing::posed_phantom(family, diagnosis, seed, seed % 2 == 0));
        SCOPED_TRACE(std::string(family_name(family)) + " " + type_name(diagnosis.type) + " seed " + std::to_string(seed));
        Landmarks crest;
        for (const char* name : kCrestLandmarks) crest[name] = phantom.landmarks.at(name);
        const Eigen::Matrix4d to_template = fit_to_template(crest, diagnosis);
        const Landmarks truth = phantom.landmarks;
        Landmarks landmarks = truth;
        EXPECT_TRUE(settle_onto_the_crest(landmarks, to_template, phantom.scan.vertices).empty());
        EXPECT_EQ(landmarks, truth);
        const Eigen::Vector3d superior = phantom.pose.topLeftCorner<3, 3>() * Eigen::Vector3d::UnitZ();
        for (const char* name : {kIncisal, kCleftLeftMedial}) {
          // How far the true point stands above the lowest tissue within 4 mm across the axis.
          const Eigen::Vector3d p = truth.at(name);
          double lowest = superior.dot(p);
          for (int v = 0; v < phantom.scan.num_vertices(); ++v) {
            const Eigen::Vector3d d = phantom.scan.vertex(v) - p;
            if ((d - superior.dot(d) * superior).norm() < 4.0) lowest = std::min(lowest, superior.dot(phantom.scan.vertex(v)));
          }
          highest = std::max(highest, superior.dot(p) - lowest);
          // 7 mm up from its place, it comes down to within 3 mm of it (the lowest tissue within 2 mm
          // across, beside a cleft's edge the intact crest); the other points stay.
          landmarks = truth;
          landmarks[name] = p + 7.0 * superior;
          EXPECT_EQ(settle_onto_the_crest(landmarks, to_template, phantom.scan.vertices), std::vector<std::string>{name}) << name;
          EXPECT_LT((landmarks.at(name) - p).norm(), 3.0) << name;
          for (const auto& [other, q] : truth)
            if (other != name) EXPECT_EQ(landmarks.at(other), q) << other;
        }
      }
  EXPECT_LT(highest, 4.0);
  std::printf("[ crest ] true incisal and medial cleft points: at most %.2f mm above the lowest tissue within 4 mm\n", highest);
}

}  // namespace
}  // namespace cleftplate
