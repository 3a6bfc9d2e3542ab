#include "plate/nasal_stent.h"

#include "mesh/error.h"
#include "mesh/geometry.h"
#include "plate/printability.h"
#include "support/shapes.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

namespace cleftplate {
namespace {

/// The analytic volume of the stent's tube and bulb: a tube of the given diameter from the curve's
/// start to the bulb's sphere, the sphere, and the tube's hemispherical start cap.
double analytic_volume(const NasalStentOptions& o) {
  const double r = o.tube_diameter / 2, bulb_r = o.bulb_diameter / 2;
  const double depth = std::sqrt(bulb_r * bulb_r - r * r);
  const double cap_height = bulb_r - depth;  // the sphere's cap that the tube's end would cut off
  const double sphere = 4.0 / 3.0 * M_PI * bulb_r * bulb_r * bulb_r;
  const double sphere_cap = M_PI * cap_height * cap_height * (3 * bulb_r - cap_height) / 3;
  return M_PI * r * r * (o.length - depth) + 2.0 / 3.0 * M_PI * r * r * r + sphere - sphere_cap;
}

/// Least-squares sphere through points: |x|² = 2 c·x + (R² − |c|²), linear in c and the constant.
struct Sphere {
  Eigen::Vector3d centre;
  double radius;
};
Sphere fit_sphere(const std::vector<Eigen::Vector3d>& points) {
  Eigen::MatrixXd A(points.size(), 4);
  Eigen::VectorXd rhs(points.size());
  for (size_t i = 0; i < points.size(); ++i) {
    A.row(i) << 2 * points[i].transpose(), 1.0;
    rhs[i] = points[i].squaredNorm();
  }
  const Eigen::Vector4d x = A.colPivHouseholderQr().solve(rhs);
  return {x.head<3>(), std::sqrt(x[3] + x.head<3>().squaredNorm())};
}

/// A flange-like wall: a cylindrical shell sector about the z axis through (0, −19, 0), outer radius
/// 20 mm and inner 18 mm (2 mm thick), 1.5 rad wide (30 mm along the outer surface), 10 mm tall,
/// facing +y at its middle. Outward oriented.
Mesh curved_slab() {
  const int nu = 60, nv = 10;
  const double inner_radius = 18, outer_radius = 20, half_angle = 0.75, half_height = 5;
  Mesh slab;
  const int layer = (nu + 1) * (nv + 1);
  slab.vertices.resize(2 * layer, 3);
  auto index = [&](int i, int j, int outer) { return outer * layer + j * (nu + 1) + i; };
  for (int outer = 0; outer < 2; ++outer)
    for (int j = 0; j <= nv; ++j)
      for (int i = 0; i <= nu; ++i) {
        const double phi = -half_angle + 2 * half_angle * i / nu, z = -half_height + 2 * half_height * j / nv;
        const double rho = outer ? outer_radius : inner_radius;
        slab.vertices.row(index(i, j, outer)) << rho * std::sin(phi), rho * std::cos(phi) - 19, z;
      }
  std::vector<Eigen::Vector3i> triangles;
  for (int j = 0; j < nv; ++j)
    for (int i = 0; i < nu; ++i) {
      triangles.push_back({index(i, j, 1), index(i, j + 1, 1), index(i + 1, j + 1, 1)});
      triangles.push_back({index(i, j, 1), index(i + 1, j + 1, 1), index(i + 1, j, 1)});
      triangles.push_back({index(i, j, 0), index(i + 1, j, 0), index(i + 1, j + 1, 0)});
      triangles.push_back({index(i, j, 0), index(i + 1, j + 1, 0), index(i, j + 1, 0)});
    }
  for (int i = 0; i < nu; ++i) {
    triangles.push_back({index(i, 0, 0), index(i, 0, 1), index(i + 1, 0, 1)});
    triangles.push_back({index(i, 0, 0), index(i + 1, 0, 1), index(i + 1, 0, 0)});
    triangles.push_back({index(i, nv, 0), index(i + 1, nv, 1), index(i, nv, 1)});
    triangles.push_back({index(i, nv, 0), index(i + 1, nv, 0), index(i + 1, nv, 1)});
  }
  for (int j = 0; j < nv; ++j) {
    triangles.push_back({index(0, j, 0), index(0, j + 1, 0), index(0, j + 1, 1)});
    triangles.push_back({index(0, j, 0), index(0, j + 1, 1), index(0, j, 1)});
    triangles.push_back({index(nu, j, 0), index(nu, j + 1, 1), index(nu, j + 1, 0)});
    triangles.push_back({index(nu, j, 0), index(nu, j, 1), index(nu, j + 1, 1)});
  }
  slab.triangles.resize(static_cast<Eigen::Index>(triangles.size()), 3);
  for (size_t t = 0; t < triangles.size(); ++t) slab.triangles.row(t) = triangles[t].transpose();
  return slab;
}

/// Cleft landmarks on the tissue behind the curved slab's right half.
const Eigen::Vector3d kMedial(17 * std::sin(0.12), 17 * std::cos(0.12) - 19, -1.3);
const Eigen::Vector3d kLateral(17 * std::sin(0.32), 17 * std::cos(0.32) - 19, -1.3);

TEST(NasalStent, AloneIsPrintableWithTheAnalyticVolume) {
  NasalStentSite site;
  site.base = {1, 2, 3};
  const NasalStentOptions options;
  const Mesh stent = make_nasal_stent(site, options);
  const PrintabilityReport r = check_printability(stent);
  EXPECT_TRUE(r.printable) << (r.problems.empty() ? "" : r.problems.front());
  EXPECT_EQ(r.components, 1);
  const double expected = analytic_volume(options);
  EXPECT_NEAR(r.volume_mm3, expected, 0.1 * expected);
  // Nowhere narrower than the tube: the thinnest wall-to-wall distance is the tube's diameter.
  ASSERT_TRUE(r.thickness_mm.measured);
  EXPECT_GE(r.thickness_mm.min, options.tube_diameter - 0.05);
  EXPECT_GE(r.thickness_mm.p5, options.tube_diameter - 0.05);

  // The bulb: every vertex farther from the base than `length` lies on it (the tube ends nearer).
  std::vector<Eigen::Vector3d> bulb;
  for (int v = 0; v < stent.num_vertices(); ++v)
    if ((stent.vertex(v) - site.base).norm() > options.length) bulb.push_back(stent.vertex(v));
  ASSERT_GE(bulb.size(), 20u);
  const Sphere sphere = fit_sphere(bulb);
  const Eigen::Vector3d reach = sphere.centre - site.base;
  EXPECT_NEAR(sphere.radius, options.bulb_diameter / 2, 0.05);
  EXPECT_NEAR(reach.norm(), options.length, 0.5);
  // It lies in the anterior–superior plane, above the initial rise: the tube bends up.
  const double rise = std::atan2(reach.dot(site.superior), reach.dot(site.anterior)) * 180 / M_PI;
  EXPECT_NEAR(reach.dot(site.anterior.cross(site.superior)), 0, 1e-9);
  EXPECT_GT(rise, options.elevation);
  EXPECT_LT(rise, 90);
  // The cap stays on the anterior side of the flange's tissue surface, 1 mm behind the base.
  const double deepest = ((stent.vertices.rowwise() - site.base.transpose()) * site.anterior).minCoeff();
  EXPECT_GT(deepest, -site.flange_thickness / 2);
  std::printf(
      "[ stent ] volume %.2f mm3 (analytic %.2f), thickness min %.3f p5 %.3f mm, bulb radius %.3f mm at %.3f mm "
      "from the base, %.1f degrees above anterior, deepest %.3f mm behind the base, %d triangles\n",
      r.volume_mm3, expected, r.thickness_mm.min, r.thickness_mm.p5, sphere.radius, reach.norm(), rise, -deepest,
      r.triangles);
}

TEST(NasalStent, ExtremeOptionsStayPrintable) {
  NasalStentSite site;
  site.anterior = Eigen::Vector3d(1, 1, 0).normalized();
  site.superior = Eigen::Vector3d(0, 0.2, 1);  // not orthogonal: made so
  for (const NasalStentOptions& options :
       {NasalStentOptions{8.5, 0.0, 2.5, 12.0, 8}, NasalStentOptions{40.0, 90.0, 6.0, 6.5, 64},
        NasalStentOptions{9.0, 20.0, 6.0, 12.0, 16}}) {
    const Mesh stent = make_nasal_stent(site, options);
    const PrintabilityReport r = check_printability(stent);
    EXPECT_TRUE(r.printable) << (r.problems.empty() ? "" : r.problems.front());
    EXPECT_NEAR(r.volume_mm3, analytic_volume(options), 0.1 * analytic_volume(options));
    ASSERT_TRUE(r.thickness_mm.measured);
    EXPECT_GE(r.thickness_mm.min, options.tube_diameter - 0.05);
  }
}

TEST(NasalStent, SiteIsMidwayThroughTheFlangeInFrontOfTheCleft) {
  const Mesh slab = curved_slab();
  const NasalStentSite site = nasal_stent_site(slab, kMedial, kLateral, {0, 1, 0}, {0, 0, 1});
  const Eigen::Vector3d midpoint = (kMedial + kLateral) / 2;
  // On the line through the landmarks' midpoint along anterior, moved along the wall's normal to
  // its middle radius of 19 mm.
  const Eigen::Vector3d from_axis = site.base - Eigen::Vector3d(0, -19, site.base.z());
  EXPECT_NEAR(from_axis.norm(), 19.0, 0.01);
  EXPECT_NEAR(site.flange_thickness, 2.0, 0.01);
  EXPECT_NEAR(site.base.z(), midpoint.z(), 1e-9);
  const double outer_angle = std::asin(midpoint.x() / 20);
  EXPECT_NEAR(std::atan2(from_axis.x(), from_axis.y()), outer_angle, 0.01);
  EXPECT_TRUE(site.anterior.isApprox(Eigen::Vector3d::UnitY()));
  EXPECT_TRUE(site.superior.isApprox(Eigen::Vector3d::UnitZ()));
}

TEST(NasalStent, FusedOntoAFlangeIsOnePrintableSolid) {
  const Mesh slab = curved_slab();
  const PrintabilityReport slab_checks = check_printability(slab);
  ASSERT_TRUE(slab_checks.printable) << (slab_checks.problems.empty() ? "" : slab_checks.problems.front());
  const NasalStentSite site = nasal_stent_site(slab, kMedial, kLateral, {0, 1, 0}, {0, 0, 1});
  const Mesh stent = make_nasal_stent(site);
  const double stent_volume = signed_volume(stent);
  const Mesh fused = fuse_union(slab, stent);
  const PrintabilityReport r = check_printability(fused);
  EXPECT_TRUE(r.printable) << (r.problems.empty() ? "" : r.problems.front());
  EXPECT_EQ(r.components, 1);
  const double added = r.volume_mm3 - slab_checks.volume_mm3;
  EXPECT_GE(added, 0.7 * stent_volume);
  EXPECT_LE(added, stent_volume);
  // Nothing reaches the tissue side: the inner surface's radius, 18 mm, bounds the solid.
  double innermost = 1e9;
  for (int v = 0; v < fused.num_vertices(); ++v)
    innermost = std::min(innermost, (fused.vertex(v) - Eigen::Vector3d(0, -19, fused.vertices(v, 2))).norm());
  EXPECT_GT(innermost, 18.0 * std::cos(0.75 / 60) - 1e-9);
  std::printf(
      "[ stent ] slab %.2f mm3 + stent %.2f mm3 -> union %.2f mm3 (adds %.1f%% of the stent), %d triangles, "
      "innermost radius %.3f mm\n",
      slab_checks.volume_mm3, stent_volume, r.volume_mm3, 100 * added / stent_volume, r.triangles, innermost);
}

TEST(NasalStent, Deterministic) {
  const Mesh slab = curved_slab();
  const NasalStentSite site = nasal_stent_site(slab, kMedial, kLateral, {0, 1, 0}, {0, 0, 1});
  const Mesh first = make_nasal_stent(site), second = make_nasal_stent(site);
  EXPECT_EQ(first.vertices, second.vertices);
  EXPECT_EQ(first.triangles, second.triangles);
  // The corefinement lists its output in an order that varies between calls; the union does not.
  const Mesh fused = fuse_union(slab, first);
  for (int repeat = 0; repeat < 4; ++repeat) {
    const Mesh again = fuse_union(slab, second);
    EXPECT_EQ(fused.vertices, again.vertices);
    EXPECT_EQ(fused.triangles, again.triangles);
  }
}

TEST(NasalStent, InvalidOptionsThrow) {
  const NasalStentSite site;
  auto with = [](auto change) {
    NasalStentOptions options;
    change(options);
    return options;
  };
  EXPECT_THROW(make_nasal_stent(site, with([](auto& o) { o.tube_diameter = 2.4; })), InputError);
  EXPECT_THROW(make_nasal_stent(site, with([](auto& o) { o.tube_diameter = 6.5; })), InputError);
  EXPECT_THROW(make_nasal_stent(site, with([](auto& o) { o.bulb_diameter = 3.0; })), InputError);
  EXPECT_THROW(make_nasal_stent(site, with([](auto& o) { o.bulb_diameter = 12.5; })), InputError);
  EXPECT_THROW(make_nasal_stent(site, with([](auto& o) { o.elevation = -5; })), InputError);
  EXPECT_THROW(make_nasal_stent(site, with([](auto& o) { o.elevation = 95; })), InputError);
  EXPECT_THROW(make_nasal_stent(site, with([](auto& o) { o.length = 4; })), InputError);
  EXPECT_THROW(make_nasal_stent(site, with([](auto& o) { o.length = NAN; })), InputError);
  EXPECT_THROW(make_nasal_stent(site, with([](auto& o) { o.segments = 4; })), InputError);
  NasalStentSite flat = site;
  flat.superior = flat.anterior;
  EXPECT_THROW(make_nasal_stent(flat), InputError);
  NasalStentSite unmeasured = site;
  unmeasured.flange_thickness = 0;
  EXPECT_THROW(make_nasal_stent(unmeasured), InputError);
}

TEST(NasalStent, SiteWithoutPlateMaterialThrows) {
  const Mesh slab = curved_slab();
  const Eigen::Vector3d beside(30, 0, 0);  // 16 mm beyond the wall's end
  EXPECT_THROW(nasal_stent_site(slab, beside, beside + Eigen::Vector3d(2, 0, 0), {0, 1, 0}, {0, 0, 1}), InputError);
  EXPECT_THROW(nasal_stent_site(slab, kMedial, kLateral, {0, 1, 0}, {0, 1, 0}), InputError);
  EXPECT_THROW(nasal_stent_site(Mesh{}, kMedial, kLateral, {0, 1, 0}, {0, 0, 1}), InputError);
}

TEST(NasalStent, UnionOfUnusableMeshesThrows) {
  const Mesh cube = testing::box({0, 0, 0}, {10, 10, 10});
  Mesh open = cube;
  open.triangles.conservativeResize(11, 3);
  EXPECT_THROW(fuse_union(open, testing::icosphere(3, 2)), InputError);
  EXPECT_THROW(fuse_union(testing::icosphere(3, 2), open), InputError);
  const Mesh overlapping = testing::concatenate(cube, testing::box({5, 5, 5}, {15, 15, 15}));
  EXPECT_THROW(fuse_union(overlapping, testing::icosphere(3, 2)), InputError);
  Mesh inside_out = testing::icosphere(3, 2);
  inside_out.triangles.col(1).swap(inside_out.triangles.col(2));
  EXPECT_THROW(fuse_union(cube, inside_out), InputError);
  EXPECT_THROW(fuse_union(cube, Mesh{}), InputError);
  // Two cubes sharing only the corner (10, 10, 10): one vertex joins two sheets.
  Mesh pinched = testing::concatenate(cube, testing::box({10, 10, 10}, {20, 20, 20}));
  for (int t = 0; t < pinched.num_triangles(); ++t)
    for (int k = 0; k < 3; ++k)
      if (pinched.triangles(t, k) == 8) pinched.triangles(t, k) = 7;
  EXPECT_THROW(fuse_union(pinched, testing::icosphere(3, 2)), InputError);
}

TEST(NasalStent, UnionOfOverlappingCubesHasTheKnownVolume) {
  const Mesh fused = fuse_union(testing::box({0, 0, 0}, {10, 10, 10}), testing::box({5, 5, 5}, {15, 15, 15}));
  const PrintabilityReport r = check_printability(fused);
  EXPECT_TRUE(r.printable) << (r.problems.empty() ? "" : r.problems.front());
  EXPECT_EQ(r.components, 1);
  EXPECT_NEAR(r.volume_mm3, 2000 - 125, 1e-9);
}

}  // namespace
}  // namespace cleftplate
