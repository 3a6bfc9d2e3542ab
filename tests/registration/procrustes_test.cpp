#include "registration/procrustes.h"

#include "mesh/error.h"

#include <gtest/gtest.h>

#include <random>

namespace cleftplate {
namespace {

std::vector<Eigen::Vector3d> random_points(int n, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-20, 20);
  std::vector<Eigen::Vector3d> p(n);
  for (auto& x : p) x = {u(rng), u(rng), u(rng)};
  return p;
}

TEST(Procrustes, RecoversAKnownSimilarity) {
  const auto source = random_points(9, 1);
  SimilarityTransform truth;
  truth.scale = 1.3;
  truth.rotation = Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  truth.translation = {4, -7, 12};
  std::vector<Eigen::Vector3d> target;
  for (const auto& p : source) target.push_back(truth.apply(p));
  const SimilarityTransform t = weighted_procrustes(source, target, std::vector<double>(9, 1.0), true);
  EXPECT_NEAR(t.scale, 1.3, 1e-12);
  EXPECT_LT((t.rotation - truth.rotation).norm(), 1e-12);
  EXPECT_LT((t.translation - truth.translation).norm(), 1e-10);
  const SimilarityTransform rigid = weighted_procrustes(source, target, std::vector<double>(9, 1.0), false);
  EXPECT_DOUBLE_EQ(rigid.scale, 1.0);
  EXPECT_LT((rigid.rotation - truth.rotation).norm(), 1e-12);
  // The inverse undoes it.
  EXPECT_LT((t.inverse().apply(target[3]) - source[3]).norm(), 1e-10);
}

TEST(Procrustes, WeightsSelectPoints) {
  auto source = random_points(6, 2);
  std::vector<Eigen::Vector3d> target = source;
  target[5] += Eigen::Vector3d(50, 0, 0);  // an outlier, weighted out
  const SimilarityTransform t = weighted_procrustes(source, target, {1, 1, 1, 1, 1, 0}, true);
  EXPECT_NEAR(t.scale, 1.0, 1e-12);
  EXPECT_LT(t.translation.norm(), 1e-10);
}

TEST(Procrustes, NeverReflects) {
  const auto source = random_points(8, 3);
  std::vector<Eigen::Vector3d> mirrored;
  for (const auto& p : source) mirrored.push_back({-p.x(), p.y(), p.z()});
  const SimilarityTransform t = weighted_procrustes(source, mirrored, std::vector<double>(8, 1.0), true);
  EXPECT_NEAR(t.rotation.determinant(), 1.0, 1e-12);
  EXPECT_LT((t.rotation * t.rotation.transpose() - Eigen::Matrix3d::Identity()).norm(), 1e-12);
}

TEST(Procrustes, RefusesTooFewOrCollinearPoints) {
  const std::vector<Eigen::Vector3d> two = {{0, 0, 0}, {1, 0, 0}};
  EXPECT_THROW(weighted_procrustes(two, two, {1, 1}, true), InputError);
  const std::vector<Eigen::Vector3d> line = {{0, 0, 0}, {1, 0, 0}, {2, 0, 0}, {3, 0, 0}};
  EXPECT_THROW(weighted_procrustes(line, line, {1, 1, 1, 1}, true), InputError);
}

}  // namespace
}  // namespace cleftplate
