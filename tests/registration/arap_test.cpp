#include "registration/arap.h"

#include "anatomy/jaw_model.h"
#include "anatomy/template.h"
#include "mesh/spatial.h"
#include "registration/buccal_extension.h"
#include "support/shapes.h"

#include <gtest/gtest.h>

#include <set>

namespace cleftplate {
namespace {

TEST(Arap, RigidMotionOfTheHandlesMovesTheMeshRigidly) {
  Mesh mesh = testing::icosphere(10, 2);
  // Handles: a cap of the sphere.
  std::vector<int> handles;
  for (int v = 0; v < mesh.num_vertices(); ++v)
    if (mesh.vertices(v, 2) > 6) handles.push_back(v);
  const ArapData data = arap_precompute(mesh, handles);
  const Eigen::Matrix3d r = Eigen::AngleAxisd(0.6, Eigen::Vector3d(1, -1, 2).normalized()).toRotationMatrix();
  const Eigen::Vector3d t(3, -2, 5);
  Vertices positions(static_cast<Eigen::Index>(handles.size()), 3);
  for (size_t k = 0; k < handles.size(); ++k) positions.row(k) = (r * mesh.vertex(handles[k]) + t).transpose();
  ArapOptions options;
  options.max_iterations = 400;
  options.relative_tolerance = 0;
  const ArapResult result = arap_solve(data, positions, options);
  double worst = 0;
  for (int v = 0; v < mesh.num_vertices(); ++v)
    worst = std::max(worst, (result.vertices.row(v).transpose() - (r * mesh.vertex(v) + t)).norm());
  EXPECT_LT(worst, 1e-6);
}

TEST(Arap, EnergyNeverIncreases) {
  Mesh grid = testing::grid(12, 1.0);
  std::vector<int> constrained;
  for (int i = 0; i <= 12; ++i) constrained.push_back(i);                // one edge fixed
  for (int i = 0; i <= 12; ++i) constrained.push_back(12 * 13 + i);      // the opposite edge lifted
  const ArapData data = arap_precompute(grid, constrained);
  Vertices positions(static_cast<Eigen::Index>(constrained.size()), 3);
  for (size_t k = 0; k < constrained.size(); ++k) {
    positions.row(k) = grid.vertices.row(constrained[k]);
    if (k > 12) positions(k, 2) += 4.0;
  }
  const ArapResult result = arap_solve(data, positions);
  ASSERT_GT(result.energy.size(), 2u);
  for (size_t k = 1; k < result.energy.size(); ++k) EXPECT_LE(result.energy[k], result.energy[k - 1] * (1 + 1e-12) + 1e-15);
}

TEST(BuccalExtension, HandlesMoveByDeltaAndFixedVerticesStay) {
  for (CleftType type : {CleftType::Uclp, CleftType::Bclp}) {
    const Template t = load_template(default_template_directory(), make_diagnosis(type, type == CleftType::Uclp ? Side::Left : Side::None));
    const std::vector<int> fixed = buccal_fixed_vertices(t);
    const std::set<int> handles(t.buccal_handles.begin(), t.buccal_handles.end());
    for (double delta : {1.0, 2.0}) {
      SCOPED_TRACE(std::string(type_name(type)) + " Δd " + std::to_string(delta));
      const BuccalExtension e = extend_buccal(t, {delta, 9});
      // Each handle walked on the template's surface to Δd from where it was.
      const SurfaceLocator surface(t.mesh);
      for (int v : t.buccal_handles) {
        const double chord = (e.mesh.vertex(v) - t.mesh.vertex(v)).norm();
        EXPECT_NEAR(chord, delta, 0.01);
        EXPECT_LT((surface.closest(e.mesh.vertex(v)).point - e.mesh.vertex(v)).norm(), 1e-6);
      }
      double fixed_motion = 0;
      for (int v : fixed) fixed_motion = std::max(fixed_motion, (e.mesh.vertex(v) - t.mesh.vertex(v)).norm());
      EXPECT_EQ(fixed_motion, 0.0);
      // Outward: the border moves away from the crest, across the buccal slope.
      const JawModel model(mean_jaw(t.diagnosis));
      int outward = 0;
      for (int v : t.buccal_handles)
        outward += model.sample(e.mesh.vertices.row(v).head<2>().transpose()).buccal_distance >
                   model.sample(t.mesh.vertices.row(v).head<2>().transpose()).buccal_distance + 0.2 * delta;
      EXPECT_GE(outward, static_cast<int>(0.95 * t.buccal_handles.size()));
      for (size_t k = 1; k < e.arap.energy.size(); ++k) EXPECT_LE(e.arap.energy[k], e.arap.energy[k - 1] * (1 + 1e-12) + 1e-12);
      // Edge-length distortion in the free band (buccal and outside vertices), reported.
      double worst = 0, sum = 0;
      int edges = 0;
      for (int f = 0; f < t.mesh.num_triangles(); ++f)
        for (int k = 0; k < 3; ++k) {
          const int a = t.mesh.triangles(f, k), b = t.mesh.triangles(f, (k + 1) % 3);
          const bool free_a = !handles.count(a) && (t.region(a) == Region::Buccal || t.region(a) == Region::Outside);
          const bool free_b = !handles.count(b) && (t.region(b) == Region::Buccal || t.region(b) == Region::Outside);
          if (!free_a && !free_b) continue;
          const double before = (t.mesh.vertex(a) - t.mesh.vertex(b)).norm();
          const double after = (e.mesh.vertex(a) - e.mesh.vertex(b)).norm();
          const double strain = std::abs(after / before - 1);
          worst = std::max(worst, strain);
          sum += strain;
          ++edges;
        }
      std::printf("[ extension ] %s Δd %.0f mm: free-band edge strain mean %.3f, max %.3f over %d edges, %zu ARAP iterations\n",
                  type_name(type), delta, sum / edges, worst, edges, e.arap.energy.size());
      EXPECT_LT(sum / edges, 0.5);
    }
  }
}

}  // namespace
}  // namespace cleftplate
