#pragma once
// The two DiffusionNets of the landmark network, their inputs and outputs, and their file.
// Shared by inference (landmarker.cpp) and training (training.cpp).
#include "landmarks/inference.h"
#include "landmarks/landmarker.h"
#include "landmarks/network.h"

#include <string>

namespace cleftplate {

/// 1: stages 1 and 2; 2: with the local stage. Both load.
inline constexpr int kModelFormat = 2;

struct ModelShape {
  int width = 64;
  int blocks = 4;
  double dropout = 0.1;
  int local_width = 32;  // 0: no local stage
  int local_blocks = 4;
};

struct LandmarkModel {
  DiffusionNet stage1{nullptr};
  DiffusionNet stage2{nullptr};
  DiffusionNet local{nullptr};  // null in a format-1 file
  ModelShape shape;

  static LandmarkModel create(const ModelShape& shape);
  /// Writes both networks and the shape to one file (torch archive), atomically. Throws InputError
  /// when the file cannot be written.
  void save(const std::string& path) const;
  /// Throws InputError when the file is missing or not a landmark network.
  static LandmarkModel load(const std::string& path);
  void set_training(bool on);
  std::vector<torch::Tensor> parameters() const;
  /// Converts weights trained in the mirror image of the canonical frame (DESIGN.md §2 before
  /// 2026-12-15: +x the patient's left) into the canonical frame: on the mirror image of a scan,
  /// in the mirrored template frame, the converted model gives what the old one gave, with every
  /// landmark and side keeping its anatomical name.
  void mirror_frame();
};

torch::Tensor stage1_input(const NetworkOperators& operators);
/// xyz of the resampled vertices in the template frame (network units), then HKS.
torch::Tensor stage2_input(const NetworkOperators& operators, const Eigen::Matrix4d& scan_to_template);

/// The local stage's input on a patch (compute_patch_operators): vertex positions about `centre`
/// and unit normals, both turned into the template frame by `to_template` (the rotation of
/// scan → template); the normals are flipped, all together, to face −z (the tissue's facing).
torch::Tensor local_input(const NetworkOperators& patch, const Eigen::Vector3d& centre, const Eigen::Matrix3d& to_template);

/// The full prediction on computed operators (no gradient). `known`: landmarks placed by the user
/// (scan coordinates); with three crest landmarks or more among them, stage 2 and the local stage
/// work in the template frame fitted to those instead of stage 1's.
LandmarkPrediction run_landmark_model(const LandmarkModel& model, const NetworkOperators& operators,
                                      const OperatorTensors& tensors, const Mesh* scan,
                                      const Landmarks* known = nullptr, const SurfaceLocator* scan_locator = nullptr);

}  // namespace cleftplate
