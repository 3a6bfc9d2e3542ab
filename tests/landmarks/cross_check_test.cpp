// The geometric cross-check of the diagnosis: in the true frame, the gaps in the crest are the
// phantom's alveolar clefts, on their sides, in both jaw families.
#include "landmarks/cross_check.h"

#include "anatomy/phantom.h"

#include "support/cases.h"

#include <gtest/gtest.h>

namespace cleftplate {
namespace {

TEST(RidgeCheck, GapsAreTheAlveolarCleftsInBothFamilies) {
  const std::vector<CleftDiagnosis>& diagnoses = testing::kEveryDiagnosis;
  for (PhantomFamily family : {PhantomFamily::Heightfield, PhantomFamily::Sculpted}) {
    int contradictions = 0, ridge_clefts = 0, found = 0, total = 0;
    for (const CleftDiagnosis& diagnosis : diagnoses)
      for (std::uint64_t seed = 1; seed <= 4; ++seed) {
        PhantomOptions options;
        options.family = family;
        options.diagnosis = diagnosis;
        options.seed = seed + 100;
        options.cast_base = seed % 2 == 0;
        options.random_pose = true;
        options.triangles = 30000;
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
}

}  // namespace
}  // namespace cleftplate
