#include "pipeline/design.h"

#include "anatomy/phantom.h"
#include "landmarks/landmarker.h"
#include "landmarks/training.h"
#include "mesh/error.h"
#include "support/cases.h"
#include "support/shapes.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>

namespace cleftplate {
namespace {

// The automatic design: the network's landmarks, type and side, then the plate, on casts of every
// diagnosis in a random pose (seeds the network never saw), against the plate stage's criteria.
class AutomaticDesign : public ::testing::TestWithParam<int> {};

TEST_P(AutomaticDesign, NetworkLandmarksGiveAValidPlateOfTheRightType) {
  set_single_threaded_kernels();
  const CleftDiagnosis diagnosis = diagnosis_of_class(GetParam());
  const Phantom phantom = make_phantom(testing::noisy_cast(diagnosis, 41, 50000));
  const DesignResult r = design_plate(phantom.scan, DesignOptions{});
  ASSERT_TRUE(r.prediction.has_value());
  EXPECT_EQ(r.diagnosis_source, "network");
  EXPECT_EQ(class_of_diagnosis(r.diagnosis), GetParam());
  double sum = 0;
  for (const auto& [name, truth] : phantom.landmarks) {
    ASSERT_TRUE(r.landmarks.count(name)) << name;
    sum += (r.landmarks.at(name) - truth).norm();
  }
  // mm: the held-out mean is 0.44 mm (bench/landmark_accuracy); one scan's mean varies around it.
  EXPECT_LT(sum / phantom.landmarks.size(), 2.0);
  const PrintabilityReport& c = r.plate.checks;
  EXPECT_TRUE(c.closed);
  EXPECT_TRUE(c.edge_manifold && c.vertex_manifold);
  EXPECT_TRUE(c.outward_oriented);
  EXPECT_EQ(c.components, 1);
  ASSERT_TRUE(c.thickness_mm.measured);
  EXPECT_NEAR(c.thickness_mm.median, 2.0, 0.1);
  EXPECT_TRUE(c.printable) << (c.problems.empty() ? "" : c.problems.front());
  EXPECT_EQ(c.self_intersections, 0);
  // Thickness within ±10 % over at least 95 % of the area: the area-weighted 5th percentile.
  EXPECT_GE(c.thickness_mm.p5, 1.8);
  EXPECT_LE(r.fit.median, 0.1);  // mm, ridge intaglio to scan
  EXPECT_LE(r.fit.max_penetration, 0.05);
  // The crest, tuberosity to tuberosity (bclp: without the premaxilla, the default).
  const double crest = testing::crest_coverage(phantom, r.plate.intaglio, false);
  EXPECT_GE(crest, 0.98);
  EXPECT_TRUE(r.warnings.empty());
  std::printf("[ design ] %s: printable %d, thickness p5 %.2f mm, fit median %.3f mm, deepest %.3f mm, crest %.1f %%\n",
              class_name(GetParam()).c_str(), c.printable, c.thickness_mm.p5, r.fit.median, r.fit.max_penetration, 100 * crest);
}

INSTANTIATE_TEST_SUITE_P(EveryDiagnosis, AutomaticDesign, ::testing::Range(0, kDiagnosisClasses), [](const auto& info) {
  std::string name = class_name(info.param);
  std::replace(name.begin(), name.end(), '-', '_');
  return name;
});

TEST(AutomaticDesignInput, AGivenTypeThatDisagreesIsUsedWithAWarning) {
  set_single_threaded_kernels();
  const Phantom phantom = make_phantom(testing::noisy_cast({CleftType::Uclp, Side::Left}, 43, 40000));
  DesignOptions options;
  options.type = CleftType::Uclp;
  options.side = Side::Right;
  const DesignResult r = design_plate(phantom.scan, options);
  EXPECT_EQ(r.diagnosis.side, Side::Right);
  EXPECT_EQ(r.diagnosis_source, "given");
  ASSERT_FALSE(r.warnings.empty());
  EXPECT_NE(r.warnings.front().find("disagrees"), std::string::npos);
}

// A landmark file with only the crest landmarks and no type: the given ones are kept to the
// micrometre, the type and the cleft's landmarks come from the network, and the plate is made.
TEST(AutomaticDesignInput, APartialLandmarkFileIsCompletedByTheNetwork) {
  set_single_threaded_kernels();
  const Phantom phantom = make_phantom(testing::noisy_cast({CleftType::Uclp, Side::Right}, 44, 50000));
  Landmarks crest;
  for (const char* name : {landmark::kTuberosityLeft, landmark::kTuberosityRight, landmark::kCanineLeft,
                           landmark::kCanineRight, landmark::kIncisal})
    crest[name] = phantom.landmarks.at(name);
  DesignOptions options;
  options.landmarks = crest;
  const DesignResult r = design_plate(phantom.scan, options);
  EXPECT_EQ(r.diagnosis_source, "network");
  EXPECT_EQ(class_of_diagnosis(r.diagnosis), class_of_diagnosis({CleftType::Uclp, Side::Right}));
  ASSERT_EQ(r.landmarks.size(), phantom.landmarks.size());
  for (const auto& [name, truth] : phantom.landmarks) {
    ASSERT_TRUE(r.landmarks.count(name)) << name;
    const bool given = crest.count(name) > 0;
    EXPECT_EQ(r.landmark_sources.at(name), given ? "given" : "network") << name;
    if (given) EXPECT_EQ(r.landmarks.at(name), truth) << name;
    else EXPECT_LT((r.landmarks.at(name) - truth).norm(), 2.0) << name;  // mm
  }
  EXPECT_TRUE(r.plate.checks.printable) << (r.plate.checks.problems.empty() ? "" : r.plate.checks.problems.front());
  ASSERT_EQ(r.warnings.size(), 2u);  // the type is the network's; two landmarks are the network's
  EXPECT_NE(r.warnings[1].find("cleft_right_medial"), std::string::npos);

  // The type given without its side: the side is the network's, and so are the cleft's landmarks.
  options.type = CleftType::Uclp;
  const DesignResult given = design_plate(phantom.scan, options);
  EXPECT_EQ(given.diagnosis_source, "given");
  EXPECT_EQ(given.diagnosis.side, Side::Right);
  EXPECT_EQ(given.landmark_sources.at(landmark::kCleftRightLateral), "network");
  ASSERT_FALSE(given.warnings.empty());
  EXPECT_NE(given.warnings.front().find("side (right) is the network's"), std::string::npos);
}

// An unsure type is a reason to refuse only when nobody gives the type; a shape that is no jaw's
// is one always.
TEST(AutomaticDesignInput, AGivenTypeMakesAnUnsureNetworkNoReasonToRefuse) {
  LandmarkPrediction unsure;
  unsure.fit_residual = unsure.landmark_fit_residual = 2.0;  // mm: a jaw's shape
  unsure.confidence = 0.35;
  std::string why;
  EXPECT_FALSE(looks_like_a_jaw(unsure, &why));
  EXPECT_NE(why.find("unclear"), std::string::npos);
  EXPECT_TRUE(looks_like_a_jaw(unsure, &why, true));
  LandmarkPrediction shapeless = unsure;
  shapeless.landmark_fit_residual = 11.0;
  EXPECT_FALSE(looks_like_a_jaw(shapeless, &why, true));
}

// A landmark that the arch checks took from another candidate than the network's first is named
// in the design's report with a warning to check it: held-out sculpted scan 142 (a bilateral
// intraoral scan), whose right lateral cleft point the arch checks replace (bench/landmark_accuracy
// --family sculpted --scans 200 --triangles 60000 --worst 8 lists it); the candidate lies 1.7 mm
// from the truth (--errors). (Scan 182, the case before, is now read in the arch's frame from the
// geometry, where stage 2's own left lateral point passes the checks.) Points the diagnosis does
// not use (a unilateral cleft's other side) are not named.
TEST(AutomaticDesignInput, ALandmarkTheArchChecksReplacedIsNamedForReview) {
  set_single_threaded_kernels();
  const Phantom phantom = make_phantom(training_phantom_options(held_out_seed(142), 142, 60000, 60000, PhantomFamily::Sculpted));
  const DesignResult r = design_plate(phantom.scan, DesignOptions{});
  ASSERT_TRUE(r.prediction.has_value());
  ASSERT_EQ(class_name(class_of_diagnosis(r.diagnosis)), "bclp");
  const auto& named = r.replaced_landmarks;
  EXPECT_NE(std::find(named.begin(), named.end(), landmark::kCleftRightLateral), named.end());
  for (const auto& name : named) EXPECT_TRUE(r.landmarks.count(name)) << name;
  for (const auto& name : r.prediction->replaced_points)
    EXPECT_EQ(std::find(named.begin(), named.end(), name) != named.end(), r.landmarks.count(name) == 1) << name;
  const bool warned = std::any_of(r.warnings.begin(), r.warnings.end(), [](const std::string& w) {
    return w.find(std::string("landmark ") + landmark::kCleftRightLateral + ": the network's first choice failed the arch checks") !=
           std::string::npos;
  });
  EXPECT_TRUE(warned);
  EXPECT_LT((r.landmarks.at(landmark::kCleftRightLateral) - phantom.landmarks.at(landmark::kCleftRightLateral)).norm(), 2.0);  // mm
}

// A jaw the network cannot read is no dead end: with the type given it is designed (and the
// report says to review the landmarks); without it, the reason says how to go on. What the
// geometry says is no jaw is refused whatever the network says.
TEST(AutomaticDesignInput, AJawTheNetworkCannotReadIsDesignedWithTheTypeGiven) {
  LandmarkPrediction lost;
  lost.fit_residual = 4.0;
  lost.landmark_fit_residual = 14.6;  // mm: what the first family's weights gave on a sculpted cast
  lost.confidence = 0.2;
  JawShape jaw;
  jaw.upper_jaw = true;
  const NetworkVerdict given = judge_network_reading(lost, jaw, true);
  EXPECT_FALSE(given.refuse);
  ASSERT_EQ(given.warnings.size(), 1u);
  EXPECT_NE(given.warnings[0].find("review them"), std::string::npos);
  const NetworkVerdict open = judge_network_reading(lost, jaw, false);
  EXPECT_TRUE(open.refuse);
  EXPECT_NE(open.reason.find("--type"), std::string::npos);
  EXPECT_EQ(open.reason.find("does not look like an upper jaw"), std::string::npos);
  LandmarkPrediction confident;
  confident.fit_residual = confident.landmark_fit_residual = 1.5;
  confident.confidence = 0.99;
  JawShape sphere;
  sphere.why = "from no side does it hold a vault inside a ridge";
  const NetworkVerdict no_jaw = judge_network_reading(confident, sphere, true);
  EXPECT_TRUE(no_jaw.refuse);
  EXPECT_NE(no_jaw.reason.find("does not look like an upper jaw"), std::string::npos);
  // The crest's geometry against the network's diagnosis: a warning, not a refusal.
  confident.ridge.contradicts = true;
  confident.ridge.summary = "1 gap in the alveolar crest (right, 3.0 mm deep, 6.0 mm wide)";
  const NetworkVerdict contradicted = judge_network_reading(confident, jaw, false);
  EXPECT_FALSE(contradicted.refuse);
  ASSERT_EQ(contradicted.warnings.size(), 1u);
  EXPECT_NE(contradicted.warnings[0].find("gap in the alveolar crest"), std::string::npos);
  // A diagnosis that the crest's gaps chose over the network's is designed (its confidence is
  // 0.7 at most, over the bar), with a warning that says where it came from.
  LandmarkPrediction from_crest = confident;
  from_crest.ridge.contradicts = false;
  from_crest.ridge_diagnosis = true;
  from_crest.confidence = 0.66;
  const NetworkVerdict overruled = judge_network_reading(from_crest, jaw, false);
  EXPECT_FALSE(overruled.refuse);
  ASSERT_EQ(overruled.warnings.size(), 1u);
  EXPECT_NE(overruled.warnings[0].find("comes from the crest's own geometry"), std::string::npos);
}

TEST(AutomaticDesignInput, ASphereIsNotAJaw) {
  set_single_threaded_kernels();
  EXPECT_THROW(design_plate(testing::icosphere(20.0, 5), DesignOptions{}), InputError);
}

}  // namespace
}  // namespace cleftplate
