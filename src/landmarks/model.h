#pragma once
// The two DiffusionNets of the landmark network, their inputs and outputs, and their file.
// Shared by inference (landmarker.cpp) and training (training.cpp).
#include "landmarks/landmarker.h"
#include "landmarks/network.h"

#include <string>

namespace cleftplate {

inline constexpr int kStage1Inputs = 16;  // log HKS
inline constexpr int kStage1Outputs = kCoarseGroups + 4;  // group maps, then 4 type logits
inline constexpr int kLandmarkCount = 10;  // all_landmark_names()
inline constexpr int kStage2Inputs = 3 + 16;  // xyz in the template frame, log HKS
inline constexpr int kStage2Outputs = kLandmarkCount + kLandmarkCount + kDiagnosisClasses;  // maps, presence, class
/// The local stage: one network on a fine copy of the scan around each landmark of stage 2.
inline constexpr int kLocalInputs = 3 + 3;  // position about the patch centre and normal, template frame
inline constexpr int kLocalOutputs = kLandmarkCount;  // a map per landmark; a patch uses its landmark's
inline constexpr double kLocalLength = 5.0;  // mm: the local network's unit of length
inline constexpr double kLocalSigma = 1.0;   // mm: width of the local stage's target maps
inline constexpr double kLocalPeakRadius = 1.5;  // mm: the local peak's weighted mean reaches this far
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

/// The rigid fit of crest landmarks (scan coordinates: stage 1's between the stages, the final ones
/// for the jaw check) onto the reference landmarks of `diagnosis` (tuberosities, canines,
/// incisal). Returns scan → template.
/// `residual`, if given, receives the RMS distance of the fit (mm). `left_out` ≥ 0 leaves that
/// one of kCrestLandmarks out of the fit and of the residual.
inline constexpr const char* kCrestLandmarks[] = {landmark::kTuberosityLeft, landmark::kTuberosityRight,
                                                  landmark::kCanineLeft, landmark::kCanineRight, landmark::kIncisal};
Eigen::Matrix4d fit_to_template(const Landmarks& coarse, const CleftDiagnosis& diagnosis, double* residual = nullptr,
                                int left_out = -1);

}  // namespace cleftplate
