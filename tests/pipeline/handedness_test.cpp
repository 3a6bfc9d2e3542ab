// The network and the design call a cleft on the patient's left "left", where the patient's left
// is found from first principles in the scan's own coordinates (left = superior × anterior:
// support/cases.h, patient_axes), not from any sided name; and the mirror image of the same scan,
// which is a right cleft, is called right. A consistent mirror of the whole project fails here.
#include "pipeline/design.h"

#include "anatomy/phantom.h"
#include "landmarks/landmarker.h"
#include "mesh/spatial.h"
#include "support/cases.h"

#include <gtest/gtest.h>

namespace cleftplate {
namespace {

using testing::PatientAxes;

/// The scan's mirror image x → −x (faces flipped, so that they still face outward), with its
/// region labels.
Mesh mirrored(Mesh scan) {
  mirror_x(scan);
  return scan;
}

TEST(DesignHandedness, ALeftCleftIsCalledLeftAndItsMirrorImageRight) {
  set_single_threaded_kernels();
  const Phantom phantom = make_phantom(testing::noisy_cast({CleftType::Uclp, Side::Left}, 47, 50000));
  // The phantom: its cleft lies on the patient's left (the truth's sided names are not used).
  const PatientAxes axes = testing::patient_axes(phantom.scan, phantom.landmarks);
  ASSERT_GT(axes.leftward(testing::region_centroid(phantom.scan, Region::Cleft)), 1.0);

  const LandmarkNetwork network = LandmarkNetwork::load(default_network_path());
  const LandmarkPrediction p = network.predict(phantom.scan);
  EXPECT_EQ(p.diagnosis.type, CleftType::Uclp);
  EXPECT_EQ(p.diagnosis.side, Side::Left);
  for (const char* name : {landmark::kCleftLeftMedial, landmark::kCleftLeftLateral, landmark::kCanineLeft,
                           landmark::kTuberosityLeft}) {
    ASSERT_TRUE(p.landmarks.count(name)) << name;
    EXPECT_GT(axes.leftward(p.landmarks.at(name)), 1.0) << name;
  }

  // The design: the left diagnosis, the template's cleft region registered onto the patient's
  // left, and the nasal stent rising on that side.
  DesignOptions options;
  options.nasal_stent = NasalStentRequest{};
  const DesignResult r = design_plate(phantom.scan, options);
  EXPECT_EQ(r.diagnosis.side, Side::Left);
  EXPECT_GT(axes.leftward(testing::region_centroid(r.registered, Region::Cleft)), 1.0);
  ASSERT_EQ(r.nasal_stents, std::vector<Side>{Side::Left});
  // The stent is the part of the plate far from the tissue (the plate itself is 2 mm thick; the
  // stent rises 12 mm into the nostril).
  const SurfaceLocator tissue(phantom.scan);
  Eigen::Vector3d stent = Eigen::Vector3d::Zero();
  int far = 0;
  for (int v = 0; v < r.plate.solid.num_vertices(); ++v)
    if (tissue.closest(r.plate.solid.vertex(v)).distance > 4.0) stent += r.plate.solid.vertex(v), ++far;
  ASSERT_GE(far, 10);
  EXPECT_GT(axes.leftward(stent / far), 3.0);

  // The same scan's mirror image is a right cleft: its axes are those of a patient whose left is
  // the mirror of this one's right.
  const Mesh mirror = mirrored(phantom.scan);
  Landmarks mirrored_truth;
  for (const auto& [name, q] : phantom.landmarks) mirrored_truth[name] = {-q.x(), q.y(), q.z()};
  const PatientAxes mirror_axes = testing::patient_axes(mirror, mirrored_truth);
  ASSERT_LT(mirror_axes.leftward(testing::region_centroid(mirror, Region::Cleft)), -1.0);
  const LandmarkPrediction q = network.predict(mirror);
  EXPECT_EQ(q.diagnosis.type, CleftType::Uclp);
  EXPECT_EQ(q.diagnosis.side, Side::Right);
  for (const char* name : {landmark::kCleftRightMedial, landmark::kCleftRightLateral}) {
    ASSERT_TRUE(q.landmarks.count(name)) << name;
    EXPECT_LT(mirror_axes.leftward(q.landmarks.at(name)), -1.0) << name;
  }
}

}  // namespace
}  // namespace cleftplate
