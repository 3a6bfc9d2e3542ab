#include "anatomy/template.h"

#include "anatomy/jaw_model.h"
#include "mesh/remesh.h"
#include "mesh/topology.h"

#include <gtest/gtest.h>

#include <cmath>
#include <set>

namespace cleftplate {
namespace {

const CleftType kTypes[] = {CleftType::Uclp, CleftType::Bclp, CleftType::Cp, CleftType::Prs};

TEST(Template, CommittedAssetsMatchTheirRegeneration) {
  for (CleftType type : kTypes) {
    SCOPED_TRACE(type_name(type));
    const Template built = build_template(type);
    const Template committed = load_template(default_template_directory(), built.diagnosis);
    ASSERT_EQ(built.mesh.num_vertices(), committed.mesh.num_vertices());
    EXPECT_LT((built.mesh.vertices - committed.mesh.vertices).cwiseAbs().maxCoeff(), 1e-9);
    EXPECT_EQ(built.mesh.triangles, committed.mesh.triangles);
    EXPECT_EQ(built.mesh.property("region")->values, committed.mesh.property("region")->values);
    EXPECT_EQ(built.plate_faces, committed.plate_faces);
    EXPECT_EQ(built.plate_faces_with_premaxilla, committed.plate_faces_with_premaxilla);
    EXPECT_EQ(built.buccal_handles, committed.buccal_handles);
    EXPECT_EQ(built.landmark_vertices, committed.landmark_vertices);
  }
}

TEST(Template, WellShapedWithEverythingARegistrationNeeds) {
  for (CleftType type : kTypes) {
    SCOPED_TRACE(type_name(type));
    const Template t = load_template(default_template_directory(), make_diagnosis(type, type == CleftType::Uclp ? Side::Left : Side::None));
    EXPECT_GE(t.mesh.num_triangles(), 5000);
    EXPECT_LE(t.mesh.num_triangles(), 15000);
    // Well shaped (isotropic remeshing): no angle below 10°, under 0.5% of triangles below 15°.
    const Eigen::VectorXd angles = minimum_angles(t.mesh);
    const long below15 = (angles.array() < 15 * M_PI / 180).count(), below10 = (angles.array() < 10 * M_PI / 180).count();
    EXPECT_LT(below15, 5 * t.mesh.num_triangles() / 1000);
    EXPECT_EQ(below10, 0);

    // The landmarks of the type, on the mean jaw's landmarks.
    const JawModel model(mean_jaw(t.diagnosis));
    ASSERT_EQ(t.landmark_vertices.size(), landmark_names(t.diagnosis).size());
    for (const auto& [name, v] : t.landmark_vertices)
      EXPECT_LT((t.mesh.vertex(v) - model.landmarks().at(name)).norm(), 0.5) << name;

    // Regions present; the cleft bridged at tissue level, never down into the groove.
    std::set<int> regions;
    double cleft_top = -1e9;
    for (int v = 0; v < t.mesh.num_vertices(); ++v) {
      regions.insert(static_cast<int>(t.region(v)));
      if (t.region(v) == Region::Cleft) cleft_top = std::max(cleft_top, t.mesh.vertices(v, 2));
    }
    for (Region r : {Region::Ridge, Region::Palate, Region::Cleft, Region::Buccal, Region::Outside})
      EXPECT_TRUE(regions.count(static_cast<int>(r))) << region_name(r);
    EXPECT_EQ(regions.count(static_cast<int>(Region::Premaxilla)), type == CleftType::Bclp ? 1u : 0u);
    const JawParameters& jaw = model.parameters();
    EXPECT_LT(cleft_top, jaw.vault_height + jaw.tuberosity_rise + 1.0);

    // Plate sets and handles.
    EXPECT_GT(t.plate_faces.size(), 4000u);
    if (type == CleftType::Bclp) EXPECT_GT(t.plate_faces_with_premaxilla.size(), t.plate_faces.size() + 300);
    else EXPECT_EQ(t.plate_faces_with_premaxilla, t.plate_faces);
    EXPECT_GT(t.buccal_handles.size(), 60u);
    for (int v : t.buccal_handles) EXPECT_EQ(t.region(v), Region::Buccal);
  }
}

TEST(Template, UclpRightIsTheMirror) {
  const Template left = load_template(default_template_directory(), {CleftType::Uclp, Side::Left});
  const Template right = load_template(default_template_directory(), {CleftType::Uclp, Side::Right});
  EXPECT_LT((left.mesh.vertices.col(0) + right.mesh.vertices.col(0)).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_EQ(right.landmark_vertices.at(landmark::kCleftRightMedial), left.landmark_vertices.at(landmark::kCleftLeftMedial));
  EXPECT_EQ(manifold_report(right.mesh, edge_topology(right.mesh)).inconsistent_edges, 0);
}

}  // namespace
}  // namespace cleftplate
