#pragma once
// The anatomy model: an analytic newborn upper jaw of any cleft type, in the canonical frame of
// DESIGN.md §2 (right-handed: +x the patient's right, +y anterior, +z superior, tissue facing −z,
// origin between the tuberosities). Inside, the jaw is built in the mirror image of that frame
// (the patient's left at +x); SegmentMotion and the cleft paths are in that model frame.
//
// The tissue surface seen from the tongue is close to a height field z = h(x, y), and the model
// is one. A healthy jaw is built first: a horseshoe crest curve (a superellipse, per-side
// widths), a transverse profile around it (rounded crest, palatal slope into the vault, buccal
// slope up to the vestibular fold, the cheek and lip wall beyond), rugae, the incisive papilla
// the lateral sulci at the canines and small undulation. The cleft then acts in two ways:
//   - the jaw is split along each cleft path into segments that move rigidly (the greater
//     segment rotated outward, the lesser collapsed medially and raised, the premaxilla
//     protruded, twisted and shifted); each point takes the healthy height of its segment;
//   - along each path a groove is carved: sloping walls down to the nasal floor, with the vomer
//     hanging into it. The carving covers the seams between segments, so the surface stays
//     continuous.
#include "anatomy/cleft.h"

#include <Eigen/Core>

#include <cstdint>
#include <functional>
#include <memory>
#include <vector>

namespace cleftplate {

/// A rigid motion of one segment of the jaw in the oral (xy) plane, with a lift and a tilt.
struct SegmentMotion {
  Eigen::Vector2d pivot = Eigen::Vector2d::Zero();  // mm, healthy frame
  double rotation = 0;                              // rad, about +z through the pivot
  Eigen::Vector2d translation = Eigen::Vector2d::Zero();  // mm
  double lift = 0;                                  // mm along +z (superior)
  double twist = 0;                                 // rad, roll about the anteroposterior axis
};

/// Every number that makes one jaw. Lengths in mm, angles in rad.
struct JawParameters {
  CleftDiagnosis diagnosis;
  std::uint64_t seed = 0;  // for the undulation, rugae and bumps

  // Arch (healthy crest curve, model frame): tuberosities at (∓half_width, 0), incisal point at
  // (0, depth).
  double half_width_left = 17.5, half_width_right = 17.5;
  double depth = 25;
  double exponent = 2.6;      // superellipse exponent: larger is a squarer U
  double canine_depth = 8.5;  // incisal point to canine, along y
  double tuberosity_rise = 1.2;  // crest z at the tuberosities above the incisal crest

  // Transverse profile.
  double ridge_half_width = 2.8;  // region label: |d| within this is ridge
  double palatal_width = 4.0;     // scale of the palatal slope
  double vault_height = 6.0;      // vault above the crest
  double buccal_rise = 4.5;       // vestibular fold above the crest
  double fold_distance = 5.5;     // crest to vestibular fold, horizontally
  double cheek_drop = 4.0;        // fall of the cheek/lip wall beyond the fold
  double cheek_width = 3.0;
  double posterior_border = -4.0;  // y of the posterior end of the scanned palate

  // Cleft groove.
  double cleft_position = 0.6;     // arch parameter (0 right tuberosity, 0.5 incisal, 1 left)
  double ridge_gap = 7.0;          // target gap between the crest ends at the ridge
  double palatal_offset = 3.0;     // palatal cleft centreline from the midline (towards the cleft side)
  double posterior_widening = 3.0;  // extra half-width at the posterior border
  double wall_width = 2.0;         // horizontal run of the sloping cleft walls
  double nasal_depth = 13.0;       // nasal floor above the crest
  double vomer_drop = 6.0;         // vomer's lower edge below the nasal floor
  double vomer_width = 1.6;
  double apex_distance = 16.0;     // cp/prs: apex ahead of the posterior border
  double posterior_cleft_width = 9.0;  // cp/prs: width at the posterior border

  SegmentMotion greater, lesser, premaxilla;  // uclp: greater/lesser; bclp: lesser = both laterals
  SegmentMotion right_lateral;                // bclp: the right lateral segment (lesser is the left)

  // Small-scale relief.
  double undulation = 0.25;   // amplitude of the smooth undulation
  double rugae_height = 0.4;  // palatal rugae, towards the tongue
  // The lateral sulcus: a transverse groove across the gum pad at each canine point (the canine
  // landmark is where it meets the crest), with the canine eminence behind it. Each side's depth
  // is this times a random factor in [0.6, 1.4].
  double lateral_sulcus_depth = 0.4;
};

/// A random jaw of this diagnosis, deterministic for a seed. Rejection sampling keeps the arch
/// measures in the newborn ranges (intertuberosity 30–40 mm, intercanine 25–37 mm, depth
/// 20–30 mm) and a ridge cleft's gap in 3–15 mm.
JawParameters sample_jaw(const CleftDiagnosis& diagnosis, std::uint64_t seed);

/// The mean jaw of a diagnosis (templates are made from it).
JawParameters mean_jaw(const CleftDiagnosis& diagnosis);

/// What the model says about one point of the oral plane.
struct JawSample {
  double height = 0;        // z of the tissue surface
  Region region = Region::Outside;
  double cleft_weight = 0;  // 0 on tissue, 1 in the groove core; the walls in between
  double buccal_distance = 0;  // signed distance from the crest in the segment's healthy frame (+ buccal)
  double arch_parameter = 0;   // 0 right tuberosity, 0.5 incisal, 1 left tuberosity
};

/// The frame a JawModel answers in. Mirrored is the canonical frame's mirror image x → −x, with
/// every landmark keeping its name: phantoms and templates are drawn there and mirrored at the end,
/// so that each is exactly the mirror image of what generator version 2 drew while the canonical
/// frame itself was mirrored (DESIGN.md §2 before 2026-12-15).
enum class JawFrame { Canonical, Mirrored };

class JawModel {
public:
  explicit JawModel(const JawParameters& parameters, JawFrame frame = JawFrame::Canonical);
  ~JawModel();
  JawModel(JawModel&&) noexcept;
  JawModel& operator=(JawModel&&) noexcept;

  const JawParameters& parameters() const;

  /// The surface at (x, y) of the model's frame (canonical unless asked otherwise).
  JawSample sample(const Eigen::Vector2d& xy) const;
  /// The same without the groove: the healthy tissue of each segment, seams included.
  JawSample sample_uncarved(const Eigen::Vector2d& xy) const;

  /// bclp: y (canonical) where the premaxilla's palatal part ends and the palatal cleft begins.
  double premaxilla_back() const;

  /// Landmarks on the analytic surface (exactly those of the diagnosis).
  const Landmarks& landmarks() const;

  /// A point inside the jaw from which the outline is star-shaped.
  Eigen::Vector2d outline_centre() const;
  /// Distance from outline_centre() along `angle` to the outline at which the tissue reaches
  /// `beyond_fold(s)` mm beyond the vestibular fold (negative: short of it), or the posterior
  /// border. `beyond_fold` takes the arch parameter.
  double outline_radius(double angle, const std::function<double(double)>& beyond_fold) const;

private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// Arch measures from landmarks (mm): intertuberosity and intercanine distances, and arch depth
/// (incisal point to the line through the tuberosities).
struct ArchMeasures {
  double intertuberosity = 0, intercanine = 0, depth = 0;
};
ArchMeasures arch_measures(const Landmarks& landmarks);

}  // namespace cleftplate
