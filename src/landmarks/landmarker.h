#pragma once
// Landmarks, cleft type and side of a scan from the two-stage DiffusionNet landmark network.
// Stage 1 sees pose-invariant features (HKS) and gives coarse landmarks without sides and the
// cleft type; a rigid weighted Procrustes fit takes the scan into the template frame; stage 2 sees
// xyz in that frame and gives every landmark, its presence, and the type with side. A local stage
// then looks again at the full-resolution scan around each of the diagnosis's landmarks, on a
// copy about 4 times finer than the whole scan's, and moves the landmark to its own peak.
#include "anatomy/cleft.h"
#include "landmarks/cross_check.h"
#include "landmarks/operators.h"
#include "mesh/mesh.h"

#include <array>
#include <map>
#include <memory>
#include <string>
#include <vector>

namespace cleftplate {

class SurfaceLocator;

/// The five diagnoses the network tells apart, in the order of its type output.
inline constexpr int kDiagnosisClasses = 5;
CleftDiagnosis diagnosis_of_class(int index);  // 0 uclp-left, 1 uclp-right, 2 bclp, 3 cp, 4 prs
int class_of_diagnosis(const CleftDiagnosis& diagnosis);
std::string class_name(int index);  // "uclp-left", …

/// The side-free landmark groups of stage 1.
inline constexpr int kCoarseGroups = 6;  // tuberosity, canine, incisal, cleft medial, cleft lateral, apex
int coarse_group_of(const std::string& landmark_name);  // −1 for none
/// How many landmarks of a group a diagnosis has (0, 1 or 2).
int coarse_group_count(const CleftDiagnosis& diagnosis, int group);

/// Canonical-frame positions of the landmarks of a diagnosis on its mean jaw (the template's).
const Landmarks& reference_landmarks(const CleftDiagnosis& diagnosis);

struct StageTimings {
  double operators = 0, stage1 = 0, stage2 = 0, local = 0, total = 0;  // seconds
};

struct LandmarkPrediction {
  Landmarks landmarks;                       // scan coordinates, on the scan surface
  Landmarks all_landmarks;                   // every output channel's peak, for a diagnosis given by the user
  std::map<std::string, double> presence;    // probability that each landmark exists, all names
  CleftDiagnosis diagnosis;                  // stage 2's most probable type and side
  // How sure the answer is: stage 2's probability of it (network_confidence), tempered where the
  // scan is unlike the training data: scaled down when the crest landmarks are far from a jaw's
  // shape (landmark_fit_residual over 3.5 mm, to 0.3 times at 8 mm); at most 0.7 when the crest's
  // gaps chose the diagnosis, and 0.45 when they contradict it still; between cp and prs, weighed
  // by the palatal cleft's shape (LandmarkNetwork::cross_check).
  double confidence = 0;
  double network_confidence = 0;
  RidgeCheck ridge;                          // the geometric cross-check (cross_check.h)
  // Whether `diagnosis` is the cross-check's, not stage 2's: the crest had a gap where stage 2's
  // diagnosis has no cleft of the ridge (LandmarkNetwork::cross_check).
  bool ridge_diagnosis = false;
  // A cleft of the palate alone (cp, prs): its planform (cross_check.h), and whether its shape
  // turned stage 2's cp into prs or the other way round (LandmarkNetwork::cross_check).
  PalatalCleftShape palatal_cleft;
  bool palatal_shape_diagnosis = false;
  /// Where the diagnosis comes from: "network", "crest" (its gaps) or "cleft_shape".
  const char* diagnosis_source() const { return ridge_diagnosis ? "crest" : palatal_shape_diagnosis ? "cleft_shape" : "network"; }
  std::array<double, kDiagnosisClasses> class_probabilities{};
  // The earlier stages, for inspection and for the stage tables.
  Landmarks stage2_landmarks;                // `landmarks` before the local stage
  // Stage 2's points taken from another candidate: crest points that stood off the crest, cleft
  // points out of the arch's order (engine.cpp).
  std::vector<std::string> replaced_points;
  // Stage 1.
  Landmarks coarse_landmarks;                // sides from the scan's geometry, scan coordinates
  CleftType coarse_type = CleftType::Uclp;
  double coarse_confidence = 0;
  Eigen::Matrix4d scan_to_template = Eigen::Matrix4d::Identity();  // the rigid fit between the stages
  double fit_residual = 0;                   // RMS distance of that fit, mm (of four points if one was left out)
  // The final crest landmarks (tuberosities, canines, incisal) rigidly onto the diagnosis's
  // template, RMS, mm: a jaw's are a few mm from the template's, a shape that is no jaw's more.
  double landmark_fit_residual = 0;
  bool turned_frame = false;  // read again in stage 1's frame turned half round (run_landmark_stages)
  // Read again in the arch's frame found from the geometry alone, which disagreed with stage 1's
  // (arch_frame.h, run_landmark_stages).
  bool geometric_frame = false;
  // Stage 1 found no arch that fits a jaw's, and the geometric frame stood in for its fit.
  bool stage1_lost = false;
  StageTimings timings;
};

/// The trained network (its libtorch side: landmarks/engine.h). Loading checks the file;
/// prediction is deterministic and const
/// (safe to run from several threads only with separate instances).
class LandmarkNetwork {
public:
  /// Reads weights written by `cleftplate train`. Throws InputError when the file is missing or
  /// is not a landmark network.
  static LandmarkNetwork load(const std::string& path);
  /// The same, in the background: returns at once, and the first use waits for the weights (and
  /// throws what load would have thrown). For a caller with other work to do meanwhile.
  static LandmarkNetwork open(const std::string& path);
  LandmarkNetwork(LandmarkNetwork&&) noexcept;
  LandmarkNetwork& operator=(LandmarkNetwork&&) noexcept;
  ~LandmarkNetwork();

  /// Landmarks of a full-resolution scan (mm, any pose). Throws InputError when the scan cannot
  /// carry a jaw (too small, fragmented, landmarks not found).
  /// `scan_locator`, here and below: the scan's, when built already (else built inside).
  /// `operators`, here and in complete(): the scan's (compute_network_operators), when computed
  /// already (else computed inside).
  LandmarkPrediction predict(const Mesh& scan, const SurfaceLocator* scan_locator = nullptr,
                             const NetworkOperators* operators = nullptr) const;
  /// The same from operators already computed; landmarks are projected onto `scan` when given,
  /// otherwise onto the resampled copy.
  LandmarkPrediction predict(const NetworkOperators& operators, const Mesh* scan) const;
  /// The network's landmarks for a scan on which the user placed some (`known`, scan coordinates,
  /// mm): as predict(), but with three or more of the crest landmarks (tuberosities, canines,
  /// incisal point) known, the template frame of stage 2 and of the local stage is fitted to them
  /// rather than found by stage 1, so that the rest follow the user's placement where stage 1 is
  /// lost (a scan unlike the training data). The known landmarks themselves are not in the answer's
  /// stead: the caller keeps them.
  LandmarkPrediction complete(const Mesh& scan, const Landmarks& known, const SurfaceLocator* scan_locator = nullptr,
                              const NetworkOperators* operators = nullptr) const;
  /// Whether the weights hold the local stage (files of the first format do not).
  bool has_local_stage() const;
  /// The local stage on the landmarks of `diagnosis` that `prediction` (of `scan`) has from
  /// stage 2 only: those its own diagnosis lacks, for a diagnosis the user gives. They move in
  /// `prediction.all_landmarks`. Once per prediction; nothing happens without a local stage.
  void refine(const Mesh& scan, const CleftDiagnosis& diagnosis, LandmarkPrediction& prediction,
              const SurfaceLocator* scan_locator = nullptr) const;

  /// The geometric cross-check of `prediction` (of `scan`), which predict() and complete() run:
  /// `ridge` read from the crest. Where the crest has a gap at which the diagnosis has no cleft of
  /// the ridge, and it is a notch's width (gaps_overrule), the diagnosis becomes the most probable
  /// class (of stage 2's) with a cleft at every gap, its landmarks those of that class (through the
  /// local stage), and the confidence at most 0.7. Where no such class has a probability of
  /// kMinClassProbability, the gaps give the class themselves (diagnosis_of_gaps), at a confidence
  /// of 0.7; where the gaps are narrower, the diagnosis stays and the confidence is at most 0.45.
  ///
  /// Then, for a diagnosis of a cleft of the palate alone, its planform (measure_palatal_cleft).
  /// Where it reads U or V (palatal_cleft_reading), the class read is the diagnosis. Its
  /// confidence: stage 2's probabilities weighed by the reading (the class read counts
  /// kShapeLikelihoodRatio times), the class's share, at most 0.7; where the network's own class
  /// still weighs more, 0.45, as where the crest contradicts (PalatalCleftShape::contradicts).
  void cross_check(const Mesh& scan, LandmarkPrediction& prediction, const SurfaceLocator* scan_locator = nullptr) const;
  static constexpr double kMinClassProbability = 1e-3;
  // On phantoms of both families in their own frames and with their truth landmarks (120 scans,
  // bench/palatal_cleft_shape, seeds 5000–5009 and 6000–6019), the reading was right on 83% and
  // wrong on 3%: a likelihood ratio of about 25, taken at less than half.
  static constexpr double kShapeLikelihoodRatio = 10.0;

  struct Impl;

private:
  explicit LandmarkNetwork(std::unique_ptr<Impl> impl);
  // The two parts of cross_check.
  void check_crest(const Mesh& scan, LandmarkPrediction& prediction, const SurfaceLocator* scan_locator) const;
  void check_palatal_cleft(const Mesh& scan, LandmarkPrediction& prediction) const;
  std::unique_ptr<Impl> impl_;
};

/// Which side of the plane of the incisal point and two tuberosities the surface lies on, along
/// `up` (unit, normal to that plane): the mass-weighted sum of the heights of the vertices over
/// the inside of the arch (the triangle, shrunk to 70% about its centre so that the crest's own
/// slopes stay out), or of every vertex where none lies over it. Positive when `up` points to
/// the vault, which on any upper jaw is superior.
double vault_side(const Eigen::Vector3d& incisal, const Eigen::Vector3d& tuberosity_a, const Eigen::Vector3d& tuberosity_b,
                  const Eigen::Vector3d& up, const Eigen::MatrixXd& vertices, const Eigen::VectorXd& mass);

/// The patient's left (unit) from three crest landmarks in any pose: the vault lies superior to
/// the plane of the incisal point and the tuberosities, which fixes superior; anterior points to
/// the incisal point; left = superior × anterior (DESIGN.md §2's right-handed frame, in any pose).
/// Superior is the side where the surface over the inside of the arch lies (vault_side). The
/// whole surface's centroid alone is not enough: on a low cast or an intraoral scan it can lie
/// within a millimetre of the plane.
/// Throws InputError when the three points are collinear.
Eigen::Vector3d patient_left(const Eigen::Vector3d& incisal, const Eigen::Vector3d& tuberosity_a,
                             const Eigen::Vector3d& tuberosity_b, const Eigen::MatrixXd& vertices,
                             const Eigen::VectorXd& mass);

/// One thread inside every tensor operation (torch's pool and OpenBLAS's, when it is the BLAS):
/// for callers that run several networks in parallel threads, or where thread pools cost more
/// than they give.
void set_single_threaded_kernels();

/// Keeps freed memory in the process instead of giving it back to the kernel at once. A network
/// pass allocates and frees large tensors many times; by default glibc unmaps them, and every
/// next allocation takes page faults (a fifth of a training epoch, a fifth of a cold inference).
/// For the whole process: call it at its start.
void keep_freed_memory();

/// assets/landmarks/network.pt (CLEFTPLATE_ASSETS overrides the asset folder).
std::string default_network_path();

/// Reads weights trained in the mirror image of the canonical frame (DESIGN.md §2 before
/// 2026-12-15, +x the patient's left) and writes them converted into the canonical frame
/// (LandmarkModel::mirror_frame), atomically. Throws InputError when `from` is no landmark network.
void convert_mirrored_network(const std::string& from, const std::string& to);
/// Writes the plain copy of the weights at `network_path` (plain_network.h) beside them: what the
/// command line runs without libtorch. `train` and `convert_mirrored_network` write it for theirs.
void export_plain_network(const std::string& network_path);
/// Whether the network at `path` runs without the libtorch module: its plain copy matches it
/// (and CLEFTPLATE_NETWORK_ENGINE is not "torch").
bool runs_without_module(const std::string& path);

}  // namespace cleftplate
