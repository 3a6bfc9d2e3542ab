#include "landmarks/cleftmeter.h"
#include "landmarks/landmarker.h"

#include "anatomy/phantom.h"
#include "mesh/error.h"
#include "mesh/laplacian.h"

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

// An intraoral scan of the second family, with its incisal point lifted along superior until the
// plane of it and the true tuberosities passes through the surface centroid (as an incisal point
// placed up a cleft's wall does; the truth of seed 900000016 lay there itself until version 3 of
// the family): with tuberosities a few millimetres off, as stage 1 finds them, the centroid alone
// would put the patient's left on the right. The vault inside the arch tells superior at every tilt.
TEST(PatientLeft, TheVaultTellsSuperiorWhereTheCentroidLiesOnTheCrestPlane) {
  PhantomOptions options;
  options.family = PhantomFamily::Sculpted;
  options.diagnosis = make_diagnosis(CleftType::Uclp, Side::Left);
  options.seed = 900000016;
  options.triangles = 20000;
  options.random_pose = true;
  const Phantom phantom = make_phantom(options);
  const Landmarks& truth = phantom.landmarks;
  const Eigen::Vector3d left_t = truth.at(landmark::kTuberosityLeft), right_t = truth.at(landmark::kTuberosityRight);
  const Eigen::Vector3d superior = phantom.pose.topLeftCorner<3, 3>() * Eigen::Vector3d::UnitZ();
  const Eigen::VectorXd mass = lumped_mass(phantom.scan);
  const Eigen::Vector3d centroid = (phantom.scan.vertices.transpose() * mass) / mass.sum();
  // The plane's normal (A − I − s u) × (B − I − s u) = n₀ − s (A − B) × u, and its offset from the
  // centroid is linear in s: zero at the lift below.
  const Eigen::Vector3d truth_incisal = truth.at(landmark::kIncisal);
  const Eigen::Vector3d n0 = (left_t - truth_incisal).cross(right_t - truth_incisal), m = (left_t - right_t).cross(superior);
  const double lift = n0.dot(centroid - truth_incisal) / (n0.dot(superior) + m.dot(centroid - truth_incisal));
  ASSERT_LT(std::abs(lift), 12.0);  // mm: within a cleft's wall
  const Eigen::Vector3d incisal = truth_incisal + lift * superior;
  const Eigen::Vector3d plane_normal = (left_t - incisal).cross(right_t - incisal).normalized();
  ASSERT_LT(std::abs(plane_normal.dot(centroid - incisal)), 1e-6) << "not the hard case this test is about";
  for (const double lift_left : {-3.0, 0.0, 3.0})
    for (const double lift_right : {-3.0, 0.0, 3.0}) {
      const Eigen::Vector3d a = left_t + lift_left * superior, b = right_t + lift_right * superior;
      const Eigen::Vector3d left = patient_left(incisal, a, b, phantom.scan.vertices, mass);
      EXPECT_GT(left.dot(left_t - right_t), 0) << "tuberosities lifted " << lift_left << " and " << lift_right << " mm";
      // Which point is passed first does not matter.
      EXPECT_GT(patient_left(incisal, b, a, phantom.scan.vertices, mass).dot(left_t - right_t), 0);
    }
}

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
