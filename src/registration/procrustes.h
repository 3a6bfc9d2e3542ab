#pragma once
// Weighted Procrustes alignment of point pairs (Umeyama 1991), rigid or with scale.
#include <Eigen/Dense>

#include <vector>

namespace cleftplate {

struct SimilarityTransform {
  double scale = 1;
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();

  Eigen::Vector3d apply(const Eigen::Vector3d& p) const { return scale * rotation * p + translation; }
  Eigen::Matrix4d matrix() const;
  SimilarityTransform inverse() const;
};

/// The transform T minimising Σ w_k ‖T(source_k) − target_k‖² (Umeyama 1991, eq. 40–42), a
/// proper rotation always (a reflection is replaced by the best rotation). `with_scale` false
/// gives the rigid fit. Throws InputError with fewer than three pairs of positive weight, or
/// when the source points are collinear.
SimilarityTransform weighted_procrustes(const std::vector<Eigen::Vector3d>& source,
                                        const std::vector<Eigen::Vector3d>& target, const std::vector<double>& weights,
                                        bool with_scale);

}  // namespace cleftplate
