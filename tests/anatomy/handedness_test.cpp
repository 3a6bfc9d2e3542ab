// The canonical frame is right-handed (DESIGN.md §2): +x the patient's right, +y anterior, +z
// superior. A consistent mirror (every left at +x, and the side rules that read it back) would
// pass any test that only compares the project with itself, so these tests find the patient's
// left from first principles instead: superior from the palatal vault's facing (it faces the
// tongue), anterior from the tuberosities to the incisal point, and left = superior × anterior in
// the scan's own right-handed coordinates (support/cases.h, patient_axes). No sided name enters
// the axes; the sided names and the cleft are then checked against them.
#include "anatomy/phantom.h"
#include "anatomy/template.h"
#include "app/render.h"
#include "support/cases.h"

#include <gtest/gtest.h>

#include <string>

namespace cleftplate {
namespace {

using testing::PatientAxes;

const std::vector<CleftDiagnosis> kDiagnoses = {{CleftType::Uclp, Side::Left}, {CleftType::Uclp, Side::Right},
                                                {CleftType::Bclp, Side::None}, {CleftType::Cp, Side::None},
                                                {CleftType::Prs, Side::None}};

std::string label(const CleftDiagnosis& d) {
  return std::string(type_name(d.type)) + (d.side == Side::None ? "" : std::string("_") + side_name(d.side));
}

/// Every sided landmark lies on its own side of the first-principles axes, by at least `margin` mm
/// beyond its twin on the other side; a unilateral cleft (its landmarks and its region) lies on
/// the side of its name.
void expect_sides_right(const Mesh& jaw, const Landmarks& landmarks, const CleftDiagnosis& diagnosis,
                        const PatientAxes& axes) {
  using namespace landmark;
  for (const auto& [left, right] : {std::pair{kTuberosityLeft, kTuberosityRight}, std::pair{kCanineLeft, kCanineRight},
                                    std::pair{kCleftLeftLateral, kCleftRightLateral},
                                    std::pair{kCleftLeftMedial, kCleftRightMedial}}) {
    if (!landmarks.count(left) || !landmarks.count(right)) continue;
    EXPECT_GT(axes.leftward(landmarks.at(left)) - axes.leftward(landmarks.at(right)), 5.0) << left << " / " << right;
  }
  if (diagnosis.type == CleftType::Uclp) {
    const double to_left = diagnosis.side == Side::Left ? 1.0 : -1.0;
    const std::string side = side_name(diagnosis.side);
    for (const std::string end : {"medial", "lateral"}) {
      const std::string name = "cleft_" + side + "_" + end;
      ASSERT_TRUE(landmarks.count(name)) << name;
      // The greater segment crosses the midline: even the medial end lies on the cleft's side.
      EXPECT_GT(to_left * axes.leftward(landmarks.at(name)), 1.0) << name;
    }
    EXPECT_GT(to_left * axes.leftward(testing::region_centroid(jaw, Region::Cleft)), 1.0) << "the cleft region";
  }
}

// Every phantom, intraoral and cast, in a random pose: its sided names and its cleft lie where
// the anatomy puts them, and its pose takes the canonical axes onto the patient's (+x right).
class PhantomHandedness : public ::testing::TestWithParam<CleftDiagnosis> {};

TEST_P(PhantomHandedness, NamesAndCleftLieOnThePatientsSide) {
  for (const bool cast : {false, true})
    for (std::uint64_t seed = 1; seed <= 3; ++seed) {
      SCOPED_TRACE(label(GetParam()) + (cast ? " cast" : " intraoral") + " seed " + std::to_string(seed));
      PhantomOptions options;
      options.diagnosis = GetParam();
      options.seed = seed;
      options.cast_base = cast;
      options.holes = !cast;
      options.sparse_buccal = !cast && seed == 2;
      options.random_pose = true;
      options.triangles = 30000;
      const Phantom phantom = make_phantom(options);
      const PatientAxes axes = testing::patient_axes(phantom.scan, phantom.landmarks);
      const Eigen::Matrix3d rotation = phantom.pose.topLeftCorner<3, 3>();
      EXPECT_NEAR(rotation.determinant(), 1.0, 1e-9);  // a proper rotation: no mirror between the frames
      EXPECT_LT(axes.left.dot(rotation.col(0)), -0.8);  // canonical +x: the patient's right
      EXPECT_GT(axes.anterior.dot(rotation.col(1)), 0.8);
      EXPECT_GT(axes.superior.dot(rotation.col(2)), 0.8);
      expect_sides_right(phantom.scan, phantom.landmarks, GetParam(), axes);
    }
}

// The registration templates, in the canonical frame itself.
TEST_P(PhantomHandedness, TemplatesAreRightHanded) {
  const Template t = load_template(default_template_directory(), GetParam());
  Landmarks landmarks;
  for (const auto& [name, v] : t.landmark_vertices) landmarks[name] = t.mesh.vertex(v);
  const PatientAxes axes = testing::patient_axes(t.mesh, landmarks);
  EXPECT_LT(axes.left.x(), -0.8);  // the patient's left is −x
  EXPECT_GT(axes.anterior.y(), 0.8);
  EXPECT_GT(axes.superior.z(), 0.8);
  expect_sides_right(t.mesh, landmarks, GetParam(), axes);
}

INSTANTIATE_TEST_SUITE_P(EveryDiagnosis, PhantomHandedness, ::testing::ValuesIn(kDiagnoses),
                         [](const auto& info) { return label(info.param); });

// Seen from below, looking up at the palate with anterior at the top, a left cleft is on the
// viewer's right, as for a clinician facing the patient: in the oral picture, the cleft's pixels
// lie right of the middle between the tuberosities.
TEST(PictureHandedness, ALeftCleftIsOnTheRightOfTheOralView) {
  PhantomOptions options;
  options.diagnosis = {CleftType::Uclp, Side::Left};
  options.seed = 5;
  options.triangles = 30000;
  const Phantom phantom = make_phantom(options);  // canonical pose
  RenderOptions view;
  view.width = view.height = 300;
  view.markers = {phantom.landmarks.at(landmark::kTuberosityLeft), phantom.landmarks.at(landmark::kTuberosityRight)};
  const Image picture = render(phantom.scan, view);
  // The tuberosity markers are red; the cleft is drawn in the cleft region's blue.
  double marker_x = 0, cleft_x = 0;
  int markers = 0, cleft = 0;
  for (int y = 0; y < picture.height; ++y)
    for (int x = 0; x < picture.width; ++x) {
      const auto& p = picture.pixels[static_cast<size_t>(y) * picture.width + x];
      if (p[0] > 200 && p[1] < 60 && p[2] < 60) marker_x += x, ++markers;
      if (p[2] > p[0] + 40 && p[2] > p[1] + 20) cleft_x += x, ++cleft;
    }
  ASSERT_GT(markers, 0);
  ASSERT_GT(cleft, 50);
  EXPECT_GT(cleft_x / cleft - marker_x / markers, 0.02 * picture.width);
}

}  // namespace
}  // namespace cleftplate
