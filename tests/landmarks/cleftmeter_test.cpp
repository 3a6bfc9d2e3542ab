#include "landmarks/cleftmeter.h"

#include "anatomy/phantom.h"
#include "mesh/error.h"

#include <gtest/gtest.h>

#include <sstream>

namespace cleftplate {
namespace {

std::string point_line(const char* label, const Eigen::Vector3d& p) {
  std::ostringstream s;
  s.precision(10);
  s << label << '\t' << p.x() << '\t' << p.y() << '\t' << p.z() << '\n';
  return s.str();
}

class CleftMeter : public ::testing::TestWithParam<Side> {};

TEST_P(CleftMeter, PointsMapOntoTheLandmarkNamesWithTheSidesFromTheScan) {
  PhantomOptions options;
  options.diagnosis = make_diagnosis(CleftType::Uclp, GetParam());
  options.seed = 21;
  options.triangles = 20000;
  options.random_pose = true;
  const Phantom phantom = make_phantom(options);
  const Landmarks& truth = phantom.landmarks;
  const char* side = GetParam() == Side::Left ? "left" : "right";
  // The primes deliberately on the patient's right for T and on the left for C: the reader
  // must not rely on which label of a pair is which side.
  std::string text = "[HEADER]\nPatient\tanonymous\n[POINTS]\n";
  text += point_line("I", truth.at(landmark::kIncisal));
  text += point_line("T", truth.at(landmark::kTuberosityLeft));
  text += point_line("T'", truth.at(landmark::kTuberosityRight));
  text += point_line("C", truth.at(landmark::kCanineRight));
  text += point_line("C'", truth.at(landmark::kCanineLeft));
  text += point_line("P", truth.at(std::string("cleft_") + side + "_medial"));
  text += point_line("P'", truth.at(std::string("cleft_") + side + "_lateral"));
  text += "[END]\n";
  const CleftMeterPoints points = parse_cleftmeter(text, phantom.scan);
  EXPECT_TRUE(points.has_cleft_points);
  EXPECT_EQ(points.diagnosis.type, CleftType::Uclp);
  EXPECT_EQ(points.diagnosis.side, GetParam());
  ASSERT_EQ(points.landmarks.size(), truth.size());
  for (const auto& [name, p] : truth) {
    ASSERT_TRUE(points.landmarks.count(name)) << name;
    EXPECT_LT((points.landmarks.at(name) - p).norm(), 1e-6) << name;
  }
}

INSTANTIATE_TEST_SUITE_P(Sides, CleftMeter, ::testing::Values(Side::Left, Side::Right),
                         [](const auto& info) { return info.param == Side::Left ? "left" : "right"; });

TEST(CleftMeterFile, WithoutCleftPointsTheTypeIsOpenAndBadFilesAreRefused) {
  PhantomOptions options;
  options.diagnosis = make_diagnosis(CleftType::Prs, Side::None);
  options.seed = 3;
  options.triangles = 20000;
  const Phantom phantom = make_phantom(options);
  const Landmarks& t = phantom.landmarks;
  const std::string points = point_line("I", t.at(landmark::kIncisal)) + point_line("T", t.at(landmark::kTuberosityLeft)) +
                             point_line("T'", t.at(landmark::kTuberosityRight));
  const CleftMeterPoints read = parse_cleftmeter("[POINTS]\n" + points, phantom.scan);
  EXPECT_FALSE(read.has_cleft_points);
  EXPECT_EQ(read.landmarks.size(), 3u);
  EXPECT_LT((read.landmarks.at(landmark::kTuberosityLeft) - t.at(landmark::kTuberosityLeft)).norm(), 1e-6);
  EXPECT_THROW(parse_cleftmeter(points, phantom.scan), InputError);                                 // no [POINTS]
  EXPECT_THROW(parse_cleftmeter("[POINTS]\n" + points + "Q\t1\t2\t3\n", phantom.scan), InputError);  // unknown label
  EXPECT_THROW(parse_cleftmeter("[POINTS]\n" + points + "C\t1\t2\n", phantom.scan), InputError);     // two numbers
  EXPECT_THROW(parse_cleftmeter("[POINTS]\n" + points + "C\t1\t2\t3\n", phantom.scan), InputError);  // C without C'
  EXPECT_THROW(parse_cleftmeter("[POINTS]\nI\t0\t0\t0\n", phantom.scan), InputError);               // no T, T'
}

}  // namespace
}  // namespace cleftplate
