#pragma once
// Synthetic scans with known truth: the anatomy model meshed the way an intraoral scanner or a
// laboratory cast scanner would deliver it.
#include "anatomy/cleft.h"
#include "anatomy/jaw_model.h"
#include "mesh/mesh.h"

#include <nlohmann/json_fwd.hpp>

#include <cstdint>
#include <optional>
#include <string>

namespace cleftplate {

/// Changes whenever a phantom of given options changes shape: recorded with trained weights.
/// 3: the phantoms of version 2 in the right-handed frame (DESIGN.md §2 of 2026-12-15).
inline constexpr int kPhantomGeneratorVersion = 3;
/// The same for the sculpted family (sculpted.h). 2: the posterior cut always behind both
/// tuberosities (a slanted cut had left one of them on the base: 3 of 84 casts of seeds 100-111).
/// 3: a unilateral cleft at the midline puts the incisal point (and the cleft's medial edge) on the
/// greater segment's crest, not inside the cleft.
inline constexpr int kSculptedGeneratorVersion = 3;

/// The jaw families: the height-field model of jaw_model.h, and the implicit solid of sculpted.h
/// (built on another principle, to measure generalisation from one to the other).
enum class PhantomFamily { Heightfield, Sculpted };
const char* family_name(PhantomFamily family);
/// Parses "heightfield" or "sculpted"; throws InputError otherwise.
PhantomFamily parse_family(const std::string& text);

struct PhantomOptions {
  PhantomFamily family = PhantomFamily::Heightfield;
  CleftDiagnosis diagnosis;
  std::uint64_t seed = 1;
  bool cast_base = false;      // closed cast on a trimmed base block, instead of an open intraoral scan
  bool sparse_buccal = false;  // intraoral: the buccal slope cut short over parts of the arch
  double noise = 0.0;          // σ of the surface noise along the normal, mm (0–0.1 is realistic)
  bool holes = false;          // intraoral: missing patches, most deep in the cleft and buccally
  bool random_pose = false;    // any rigid pose instead of the canonical frame
  int triangles = 150000;      // approximate triangle count of the scan
};

struct Phantom {
  Mesh scan;                 // scan coordinates; vertex property "region" (Region values)
  Landmarks landmarks;       // scan coordinates, on the scan surface
  CleftDiagnosis diagnosis;
  Eigen::Matrix4d pose = Eigen::Matrix4d::Identity();  // canonical → scan
  PhantomFamily family = PhantomFamily::Heightfield;
  JawParameters jaw;         // heightfield family only (the sculpted family has its own)
  /// One per scan vertex: where the vertex lies against the jaw's crest in the canonical frame,
  /// after the segments' moves: `crest_arc` along it (0 at the right tuberosity, 1 at the left;
  /// the sculpted family's runs on beyond them, the height field's stops there), `crest_offset`
  /// the signed horizontal distance from it (mm, + buccal; NaN on a height field's cleft walls).
  /// Computed before the pose and any warp, which keep them.
  std::vector<double> crest_arc, crest_offset;
};

/// Makes a phantom; deterministic for its options. uclp right is the mirror of uclp left with
/// the same seed. Each is exactly the mirror image x → −x (before its pose) of what generator
/// version 2 made with the same options. Throws InputError for a triangle count outside 2,000–2,000,000.
Phantom make_phantom(const PhantomOptions& options);

/// Domain randomisation: moves the scan and its landmarks by one smooth random map (deterministic
/// for a seed): an anisotropic scale of up to ±`strength`·12% along random axes about the scan's
/// centre, and three smooth waves of displacement, 25–60 mm long, up to `strength`·2 mm, never
/// steep enough to fold the surface. The truth moves with the scan, so it stays on it.
void random_warp(Phantom& phantom, std::uint64_t seed, double strength = 1.0);

/// The signed distance (mm, positive buccally) from the crest, in the jaw's healthy frame, of a
/// point given in the phantom's scan coordinates: how far along the arch's cross-section it lies.
double crest_distance(const Phantom& phantom, const JawModel& model, const Eigen::Vector3d& scan_point);

/// Mirrors a canonical-frame mesh across the sagittal plane (x → −x), keeping it facing the same way.
void mirror_x(Mesh& mesh);

/// The truth file of DESIGN.md §2: landmarks, cleft, pose; and the per-vertex regions.
nlohmann::json truth_json(const Phantom& phantom, const PhantomOptions& options);

/// Landmarks as the landmark-file JSON object {"landmarks": {name: [x, y, z]}}.
nlohmann::json landmarks_json(const Landmarks& landmarks);

/// The diagnosis a landmark or truth file states in its "cleft" entry ({"type": …, "side": …}), if
/// it has one; throws InputError for an unknown type or side.
std::optional<CleftDiagnosis> stated_diagnosis(const nlohmann::json& file);

/// Reads a landmark or truth file; throws InputError when it is not one.
Landmarks read_landmarks(const std::string& path);

}  // namespace cleftplate
