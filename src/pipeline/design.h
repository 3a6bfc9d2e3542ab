#pragma once
// The whole design of one plate from a scan: landmarks (given, or from the network), cleft type
// and side, template, registration, plate, checks. Shared by `design`, `batch` and the server.
#include "anatomy/cleft.h"
#include "anatomy/template.h"
#include "landmarks/landmarker.h"
#include "pipeline/jaw_shape.h"
#include "plate/nasal_stent.h"
#include "plate/plate.h"
#include "registration/register.h"

#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace cleftplate {

/// A nasal stent on the plate's anterior flange, beside the cleft.
struct NasalStentRequest {
  NasalStentOptions shape;
  std::optional<Side> side;  // bclp: that side only (default: both); uclp: must be the cleft's side
};

/// What an earlier design of the same scan settled, for a design that changes only the plate's
/// parameters (thickness, premaxilla, nasal stent): its diagnosis, its landmarks and its
/// registered template are taken as they are, and the landmark stage and the registration are
/// skipped. The plate is the one a full design would give, since both stages are deterministic.
struct EarlierDesign {
  CleftDiagnosis diagnosis;
  std::string diagnosis_source;
  Landmarks landmarks;                                   // scan coordinates, mm
  std::map<std::string, std::string> landmark_sources;
  Vertices registered;                                   // the registered template's vertices, mm
};

struct DesignOptions {
  std::optional<CleftType> type;  // given by the user; nullopt: from the landmarks or the network
  std::optional<Side> side;       // uclp: given by the user
  std::optional<Landmarks> landmarks;  // given landmarks (scan coordinates, mm); nullopt: predicted
  std::optional<CleftDiagnosis> landmark_diagnosis;  // the diagnosis a landmark file states
  std::string network_path;       // "" = the shipped network
  RegistrationOptions registration;
  PlateOptions plate;
  std::optional<NasalStentRequest> nasal_stent;
  std::function<void(const std::string&)> progress;  // one line per stage
  // Called once the views' frame is known (after the landmarks, before the registration) with its
  // rotation (scan_to_canonical): a caller may start on what needs only the scan and that frame.
  std::function<void(const Eigen::Matrix3d&)> on_frame;
  std::shared_ptr<const ScanIndex> scan_index;  // the scan's, when built already (a server's cache)
  std::shared_ptr<PlateMemo> plate_memo;        // what an earlier plate of this scan left (a server's cache)
  std::optional<EarlierDesign> earlier;  // reuse the landmarks and the registration of that design
};

struct DesignTimings {
  double landmarks = 0, registration = 0, plate = 0, checks = 0, total = 0;  // seconds
  // Within them: the scan's search structures (in landmarks), and NICP's own split (in registration).
  double scan_index = 0;
  std::optional<NicpTimings> nicp;
  int nicp_solves = 0, nicp_factorizations = 0;
};

struct DesignResult {
  CleftDiagnosis diagnosis;
  std::string diagnosis_source;      // "given", "landmark file", "landmark names", "network"
  std::optional<LandmarkPrediction> prediction;  // when the network ran
  Landmarks landmarks;               // those used, scan coordinates, mm
  std::map<std::string, std::string> landmark_sources;  // each landmark's: "given" or "network"
  std::vector<std::string> replaced_landmarks;  // network landmarks the arch checks took from another candidate
  Template templ;                    // the template of the diagnosis
  Mesh registered;                   // the template registered to the scan
  std::optional<RegistrationQuality> registration_quality;  // when registered here (not reused)
  Plate plate;
  PlateFit fit;                      // ridge intaglio to scan
  PlateStandOff stand_off;           // the tissue side off the tissue, off the bridge
  double thickness_within = 0;       // the plate's tissue side within ±10% of the thickness (thickness_within), before any stent
  int holes_through = 0;             // how many holes go through the plate (its genus; −1: not counted), before any stent
  std::vector<PlateHole> hole_outlines;  // where: the tissue side's inner outlines about them (holes_through)
  std::vector<Side> nasal_stents;    // the sides that got a stent
  double stent_volume_mm3 = 0;       // volume the stents added to the plate
  SimilarityTransform scan_to_canonical;  // rigid, from the landmarks: orients views and pictures
  std::shared_ptr<const ScanIndex> scan_index;  // the scan's search structures, for the outputs' measures
  DesignTimings timings;
  std::vector<std::string> warnings;
};

/// Designs a plate for `scan` (mm, cleaned). Throws InputError when the input cannot give a plate:
/// not a jaw, landmarks missing, impossible options.
DesignResult design_plate(const Mesh& scan, const DesignOptions& options);

/// The landmark network's verdict on whether a scan is an upper jaw at all: stage 1's crest
/// landmarks and the final ones must both fit the template's within 6 mm (RMS), and the type
/// must be clear unless `type_given` (a type the user gives makes an unsure network no reason to
/// refuse).
bool looks_like_a_jaw(const LandmarkPrediction& prediction, std::string* why, bool type_given = false);

/// What a design makes of the network's reading of a scan (no landmarks given): refused only when
/// the geometry says it is no upper jaw (jaw_shape.h), or when the network cannot read it and no
/// type is given (the reason says how to go on); otherwise designed, with warnings where the
/// network's landmarks are far from a jaw's shape or the crest's geometry contradicts it.
struct NetworkVerdict {
  bool refuse = false;
  std::string reason;
  std::vector<std::string> warnings;
};
NetworkVerdict judge_network_reading(const LandmarkPrediction& prediction, const JawShape& shape, bool type_given);

}  // namespace cleftplate
