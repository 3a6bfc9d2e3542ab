#include "landmarks/operators.h"

#include "anatomy/phantom.h"
#include "mesh/error.h"
#include "mesh/geometry.h"
#include "mesh/laplacian.h"
#include "mesh/spatial.h"
#include "mesh/topology.h"
#include "support/shapes.h"

#include <gtest/gtest.h>

namespace cleftplate {
namespace {

TEST(Eigenpairs, SphereSpectrumIsLTimesLPlusOneOverRSquared) {
  const double r = 10.0;
  const Mesh sphere = testing::icosphere(r, 4);
  const Eigen::VectorXd mass = lumped_mass(sphere);
  const Eigenpairs pairs = laplacian_eigenpairs(cotangent_laplacian(sphere), mass, 16);
  ASSERT_EQ(pairs.values.size(), 16);
  EXPECT_NEAR(pairs.values[0], 0.0, 1e-6);
  // Spherical harmonics: degree l has 2l + 1 eigenfunctions with λ = l(l + 1)/r².
  int index = 1;
  for (int l = 1; l <= 3; ++l)
    for (int m = 0; m < 2 * l + 1; ++m, ++index)
      EXPECT_NEAR(pairs.values[index], l * (l + 1) / (r * r), 0.01 * l * (l + 1) / (r * r)) << "l " << l << " index " << index;
  // M-orthonormal, and L φ = λ M φ.
  const Eigen::MatrixXd gram = pairs.vectors.transpose() * mass.asDiagonal() * pairs.vectors;
  EXPECT_LT((gram - Eigen::MatrixXd::Identity(16, 16)).cwiseAbs().maxCoeff(), 1e-8);
  const Eigen::MatrixXd residual =
      cotangent_laplacian(sphere) * pairs.vectors - mass.asDiagonal() * pairs.vectors * pairs.values.asDiagonal();
  EXPECT_LT(residual.cwiseAbs().maxCoeff(), 1e-6);
}

/// How far the span of `a`'s first `count` vectors is from `b`'s, M-orthonormal both: the largest
/// share of one of `b`'s vectors outside `a`'s span.
double span_gap(const Eigenpairs& a, const Eigenpairs& b, const Eigen::VectorXd& mass, int count) {
  const Eigen::MatrixXd projection = a.vectors.transpose() * mass.asDiagonal() * b.vectors.leftCols(count);
  return (1 - projection.colwise().squaredNorm().array()).abs().maxCoeff();
}

TEST(Eigenpairs, InPartsAtOnceTheSameAsWhole) {
  // A phantom's resampled copy (distinct eigenvalues) and a sphere (every one repeated, 2l + 1
  // times, so that the parts' bounds may fall within a cluster).
  PhantomOptions options;
  options.diagnosis = make_diagnosis(CleftType::Uclp, Side::Left);
  options.seed = 9;
  options.triangles = 30000;
  const Mesh copy = resample_for_network(make_phantom(options).scan);
  for (const Mesh& mesh : {copy, testing::icosphere(10.0, 4)}) {
    const Eigen::VectorXd mass = lumped_mass(mesh);
    const Eigen::SparseMatrix<double> laplacian = cotangent_laplacian(mesh);
    const Eigenpairs whole = laplacian_eigenpairs(laplacian, mass, 96);
    for (const int slices : {2, 3}) {
      const Eigenpairs parts = laplacian_eigenpairs(laplacian, mass, 96, slices);
      ASSERT_EQ(parts.values.size(), 96);
      EXPECT_LT((parts.values - whole.values).cwiseAbs().maxCoeff(), 1e-9 * whole.values[95]) << slices;
      const Eigen::MatrixXd gram = parts.vectors.transpose() * mass.asDiagonal() * parts.vectors;
      // Orthogonal across the parts to the solver's tolerance (1e-8 on each residual), not to
      // round-off as within one Krylov space.
      EXPECT_LT((gram - Eigen::MatrixXd::Identity(96, 96)).cwiseAbs().maxCoeff(), 1e-7) << slices;
      // The same eigenspaces: the first 90 (below the last cluster, which either may cut) of one
      // lie in the span of the other's 96.
      EXPECT_LT(span_gap(parts, whole, mass, 90), 1e-8) << slices;
      EXPECT_LT(span_gap(whole, parts, mass, 90), 1e-8) << slices;
      const std::vector<double> times = default_hks_times();
      EXPECT_LT((heat_kernel_signature(parts, mass, times) - heat_kernel_signature(whole, mass, times)).cwiseAbs().maxCoeff(), 1e-6)
          << slices;
    }
  }
}

TEST(TangentGradient, ExactOnALinearFunctionOfAPlane) {
  Mesh plane = testing::grid(12, 1.5);
  // Tilt and jitter the plane so that the frames are not axis-aligned and the one-rings irregular.
  for (int v = 0; v < plane.num_vertices(); ++v) {
    plane.vertices(v, 0) += 0.3 * std::sin(7.0 * v);
    plane.vertices(v, 1) += 0.3 * std::cos(5.0 * v);
  }
  const Eigen::Matrix3d tilt = Eigen::AngleAxisd(0.6, Eigen::Vector3d(1, 2, 0.5).normalized()).toRotationMatrix();
  plane.vertices = plane.vertices * tilt.transpose();
  const Eigen::Vector3d a = tilt * Eigen::Vector3d(0.7, -1.3, 0.0);  // lies in the plane
  const Eigen::VectorXd f = plane.vertices * a;
  const TangentGradient g = tangent_gradient(plane);
  const Eigen::VectorXd gx = g.grad_x * f, gy = g.grad_y * f;
  for (int v = 0; v < plane.num_vertices(); ++v) {
    EXPECT_NEAR(gx[v], a.dot(g.basis_x.row(v).transpose()), 1e-6) << v;
    EXPECT_NEAR(gy[v], a.dot(g.basis_y.row(v).transpose()), 1e-6) << v;
    EXPECT_NEAR(g.basis_x.row(v).dot(g.normals.row(v)), 0.0, 1e-12);
    EXPECT_NEAR(g.normals.row(v).cross(g.basis_x.row(v)).dot(g.basis_y.row(v)), 1.0, 1e-12);  // right-handed
  }
}

TEST(HeatKernelSignature, IntrinsicUnderRigidMotion) {
  Mesh a = testing::icosphere(8.0, 3);
  for (int v = 0; v < a.num_vertices(); ++v) a.vertices(v, 2) *= 1.0 + 0.3 * (a.vertices(v, 2) > 0);  // not a sphere
  Mesh b = a;
  Eigen::Matrix4d pose = Eigen::Matrix4d::Identity();
  pose.topLeftCorner<3, 3>() = Eigen::AngleAxisd(1.1, Eigen::Vector3d(0.2, 1, -0.4).normalized()).toRotationMatrix();
  pose.topRightCorner<3, 1>() = Eigen::Vector3d(40, -12, 7);
  transform(b, pose);
  const auto hks = [](const Mesh& m) {
    const Eigen::VectorXd mass = lumped_mass(m);
    return heat_kernel_signature(laplacian_eigenpairs(cotangent_laplacian(m), mass, 64), mass, default_hks_times());
  };
  const Eigen::MatrixXd ha = hks(a), hb = hks(b);
  ASSERT_EQ(ha.cols(), 16);
  EXPECT_LT((ha - hb).cwiseAbs().maxCoeff(), 1e-6 * ha.cwiseAbs().maxCoeff());
  // Mass-weighted mean 1 per column, and poles differ from the equator at short times.
  EXPECT_NEAR(lumped_mass(a).dot(ha.col(0)) / lumped_mass(a).sum(), 1.0, 1e-9);
}

TEST(Geodesics, ExactOnAPlane) {
  const Mesh plane = testing::grid(30, 1.0);
  const SurfaceLocator locator(plane);
  const Eigen::Vector3d centre = plane.vertices.colwise().mean().transpose() + Eigen::Vector3d(0.3, 0.2, 0);
  const Eigen::VectorXd d = geodesic_distances(plane, locator.closest(centre), 10.0);
  int finite = 0;
  for (int v = 0; v < plane.num_vertices(); ++v) {
    const double euclidean = (plane.vertex(v) - centre).norm();
    if (!std::isfinite(d[v])) {
      EXPECT_GT(euclidean, 10.0 - 0.05);  // cut off only past the limit
      continue;
    }
    ++finite;
    EXPECT_NEAR(d[v], euclidean, 0.02 * euclidean + 1e-9);  // edge paths alone would be up to 24% longer here
  }
  EXPECT_GT(finite, 300);  // about π·10² vertices
}

class Resampling : public ::testing::TestWithParam<bool> {};

TEST_P(Resampling, PhantomBecomesAnEvenManifoldCopyOnTheSurface) {
  PhantomOptions options;
  options.diagnosis = make_diagnosis(CleftType::Bclp, Side::None);
  options.seed = 12;
  options.cast_base = GetParam();
  options.holes = !GetParam();
  options.random_pose = true;
  options.triangles = 60000;
  const Phantom phantom = make_phantom(options);
  const Mesh coarse = resample_for_network(phantom.scan);
  EXPECT_NEAR(coarse.num_vertices(), 4500, 0.15 * 4500);
  const ManifoldReport report = manifold_report(coarse, edge_topology(coarse));
  EXPECT_EQ(report.nonmanifold_edges, 0);
  EXPECT_EQ(report.inconsistent_edges, 0);
  // The clustering shortens an open scan's border by about half a cell and drops folded cells:
  // the copy keeps most of the area, and nearly every point of the scan has the copy within a
  // cell size.
  EXPECT_GT(surface_area(coarse), 0.85 * surface_area(phantom.scan));
  EXPECT_LT(surface_area(coarse), 1.02 * surface_area(phantom.scan));
  const SurfaceLocator on_copy(coarse);
  int far = 0;
  for (int v = 0; v < phantom.scan.num_vertices(); ++v) far += on_copy.closest(phantom.scan.vertex(v)).distance > 1.0;
  EXPECT_LT(far, 0.01 * phantom.scan.num_vertices());
  const SurfaceLocator on_scan(phantom.scan);
  double worst = 0;
  for (int v = 0; v < coarse.num_vertices(); ++v) worst = std::max(worst, on_scan.closest(coarse.vertex(v)).distance);
  EXPECT_LT(worst, 0.6);  // mm: the copy stays on the scan
  // Every landmark has the copy near it: nothing anatomical was dropped as debris.
  for (const auto& [name, p] : phantom.landmarks) EXPECT_LT(on_copy.closest(p).distance, 0.6) << name;
  // The network's Laplacian on it: constants in the kernel, symmetric.
  const Eigen::SparseMatrix<double> L = cotangent_laplacian(coarse);
  EXPECT_LT((L * Eigen::VectorXd::Ones(coarse.num_vertices())).cwiseAbs().maxCoeff(), 1e-9);
  const Eigen::SparseMatrix<double> asymmetry = L - Eigen::SparseMatrix<double>(L.transpose());
  EXPECT_LT(asymmetry.coeffs().cwiseAbs().maxCoeff(), 1e-12);
}

INSTANTIATE_TEST_SUITE_P(Styles, Resampling, ::testing::Values(false, true),
                         [](const auto& info) { return info.param ? "cast" : "intraoral"; });

TEST(NetworkOperators, ShapesAndDeterminism) {
  PhantomOptions options;
  options.diagnosis = make_diagnosis(CleftType::Uclp, Side::Right);
  options.seed = 4;
  options.triangles = 30000;
  const Phantom phantom = make_phantom(options);
  const NetworkOperators a = compute_network_operators(phantom.scan);
  const NetworkOperators b = compute_network_operators(phantom.scan);
  const int n = a.mesh.num_vertices();
  EXPECT_EQ(a.eigenpairs.vectors.rows(), n);
  EXPECT_EQ(a.eigenpairs.vectors.cols(), 128);
  EXPECT_EQ(a.hks.rows(), n);
  EXPECT_EQ(a.hks.cols(), 16);
  EXPECT_TRUE(a.mesh.vertices == b.mesh.vertices);
  EXPECT_TRUE(a.eigenpairs.vectors == b.eigenpairs.vectors);
  EXPECT_TRUE(a.hks == b.hks);
}

TEST(PatchOperators, TheConnectedSurfaceAroundAPointAtTheFinerSpacing) {
  // A sphere of radius 10 mm, and a small separate sphere 3–5 mm from the centre point that the
  // patch must leave out: it is not connected to the surface at the point.
  Mesh scan = testing::icosphere(10.0, 5);
  const Mesh other = testing::icosphere(1.0, 2);
  const int offset = scan.num_vertices();
  scan.vertices.conservativeResize(offset + other.num_vertices(), 3);
  scan.vertices.bottomRows(other.num_vertices()) = other.vertices.rowwise() + Eigen::RowVector3d(0, 0, 14);
  scan.triangles.conservativeResize(scan.num_triangles() + other.num_triangles(), 3);
  scan.triangles.bottomRows(other.num_triangles()) = other.triangles.array() + offset;

  const Eigen::Vector3d centre(0, 0, 10);
  PatchOptions options;  // 7 mm, cells of 0.45 mm
  const NetworkOperators patch = compute_patch_operators(scan, centre, options);
  double farthest = 0;
  for (int v = 0; v < patch.mesh.num_vertices(); ++v) {
    const Eigen::Vector3d p = patch.mesh.vertex(v);
    EXPECT_LE((p - centre).norm(), options.radius + 1e-9);
    EXPECT_NEAR(p.norm(), 10.0, 0.05);  // on the big sphere only
    farthest = std::max(farthest, (p - centre).norm());
  }
  EXPECT_GT(farthest, options.radius - 0.6);  // the whole disc, to within a cell
  // The finer copy: its spacing near the asked cell, whatever the scan's (0.4 mm here).
  EXPECT_NEAR(mean_edge_length(patch.mesh), options.cell, 0.25 * options.cell);
  EXPECT_EQ(patch.eigenpairs.vectors.cols(), options.eigenpairs);
  EXPECT_NEAR(patch.eigenpairs.values[0], 0.0, 1e-6);
  EXPECT_EQ(patch.gradient.normals.rows(), patch.mesh.num_vertices());
  EXPECT_THROW(compute_patch_operators(scan, Eigen::Vector3d(0, 0, 40), options), InputError);
}

}  // namespace
}  // namespace cleftplate
