#include "registration/procrustes.h"

#include "mesh/error.h"

namespace cleftplate {

Eigen::Matrix4d SimilarityTransform::matrix() const {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m.topLeftCorner<3, 3>() = scale * rotation;
  m.topRightCorner<3, 1>() = translation;
  return m;
}

SimilarityTransform SimilarityTransform::inverse() const {
  SimilarityTransform inv;
  inv.scale = 1 / scale;
  inv.rotation = rotation.transpose();
  inv.translation = -inv.scale * (inv.rotation * translation);
  return inv;
}

SimilarityTransform weighted_procrustes(const std::vector<Eigen::Vector3d>& source,
                                        const std::vector<Eigen::Vector3d>& target, const std::vector<double>& weights,
                                        bool with_scale) {
  const size_t n = source.size();
  if (target.size() != n || weights.size() != n) throw InputError("Procrustes needs as many targets and weights as points");
  double total = 0;
  int used = 0;
  Eigen::Vector3d mean_s = Eigen::Vector3d::Zero(), mean_t = Eigen::Vector3d::Zero();
  for (size_t k = 0; k < n; ++k) {
    if (!(weights[k] > 0)) continue;
    total += weights[k];
    ++used;
    mean_s += weights[k] * source[k];
    mean_t += weights[k] * target[k];
  }
  if (used < 3) throw InputError("an alignment needs at least three landmarks");
  mean_s /= total;
  mean_t /= total;
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();
  double variance = 0;
  for (size_t k = 0; k < n; ++k) {
    if (!(weights[k] > 0)) continue;
    covariance += weights[k] * (target[k] - mean_t) * (source[k] - mean_s).transpose();
    variance += weights[k] * (source[k] - mean_s).squaredNorm();
  }
  covariance /= total;
  variance /= total;
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(covariance, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Eigen::Vector3d singular = svd.singularValues();
  if (!(variance > 0) || singular[1] < 1e-9 * std::max(1.0, singular[0]))
    throw InputError("the landmarks are collinear or coincide: no alignment is defined");
  Eigen::Vector3d signs(1, 1, 1);
  if (svd.matrixU().determinant() * svd.matrixV().determinant() < 0) signs[2] = -1;  // no reflection
  SimilarityTransform t;
  t.rotation = svd.matrixU() * signs.asDiagonal() * svd.matrixV().transpose();
  t.scale = with_scale ? singular.dot(signs) / variance : 1.0;
  t.translation = mean_t - t.scale * t.rotation * mean_s;
  return t;
}

}  // namespace cleftplate
