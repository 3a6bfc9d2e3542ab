#pragma once
// Phantoms registered with their truth landmarks: the starting point of registration and plate tests.
#include "anatomy/phantom.h"
#include "anatomy/template.h"
#include "registration/register.h"

#include <string>
#include <vector>

namespace cleftplate::testing {

/// The five diagnoses, in the network's class order, and a label for each ("uclp-left").
inline const std::vector<CleftDiagnosis> kEveryDiagnosis = {{CleftType::Uclp, Side::Left}, {CleftType::Uclp, Side::Right},
                                                            {CleftType::Bclp, Side::None}, {CleftType::Cp, Side::None},
                                                            {CleftType::Prs, Side::None}};
inline std::string diagnosis_label(const CleftDiagnosis& d) { return std::string(type_name(d.type)) + "-" + side_name(d.side); }

struct RegisteredPhantom {
  Phantom phantom;
  Template t;
  RegistrationResult registration;
};

/// The phantom of these options, its type's template, and the template registered with the
/// phantom's truth landmarks.
RegisteredPhantom register_phantom(const PhantomOptions& options, const RegistrationOptions& registration = {});

/// The phantom's truth landmarks with `name` moved `mm` towards the landmark `towards`, then
/// back onto the scan: a click in the wrong place.
Landmarks moved_landmark(const Phantom& phantom, const std::string& name, const std::string& towards, double mm);

/// The phantom's scan without its palate, cleft and premaxilla (the triangles whose corners are all
/// ridge or buccal): a horseshoe, as a lower jaw's ridge.
Mesh arch_alone(const Phantom& phantom);

/// A phantom of `family` in a random pose at 30k triangles, on a cast base or as an intraoral scan:
/// the small case of the checks that read a whole jaw's shape.
PhantomOptions posed_phantom(PhantomFamily family, const CleftDiagnosis& diagnosis, std::uint64_t seed, bool cast_base);

/// A cast in a random pose with 0.05 mm noise: the standard hard case of the tests.
PhantomOptions noisy_cast(const CleftDiagnosis& diagnosis, std::uint64_t seed, int triangles = 60000);

/// Mean distance of the registered buccal handles from the crest, in the phantom's healthy frame
/// (mm): how far the plate border reaches up the buccal slope.
double buccal_reach(const Phantom& phantom, const Template& t, const Mesh& registered);

/// Share of the truth ridge crest, tuberosity to tuberosity, that the plate covers: the scan's
/// points within 0.3 mm of the crest (ridge and premaxilla) in 200 bins of the arch parameter; a
/// bin is covered when most of its points lie beneath the intaglio (their closest intaglio point
/// within 2 mm and not on its outline). A segment's crest ends where the cleft begins (the
/// crest-end landmarks, cleft weight 0.01): the walls falling into the cleft beyond are not crest.
/// Bins with no crest points (the cleft) do not count, nor, unless `with_premaxilla`, the
/// premaxilla's. The crest is the generator's (Phantom::crest_arc and crest_offset, which warps
/// keep); the sculpted family's ends at the crest-end landmarks.
double crest_coverage(const Phantom& phantom, const Mesh& intaglio, bool with_premaxilla = true);

/// The buccal border of a plate made from `registered` (a registration without extension): the
/// intaglio's outline vertices within 0.5 mm of a registered buccal handle and more than 1 mm
/// buccal of the crest. The posterior border, which the extension does not move, is not in it.
std::vector<int> buccal_border(const Phantom& phantom, const Template& t, const Mesh& registered, const Mesh& intaglio);

/// Mean distance (mm) from the listed vertices of `from` to the outline of `to`: how far the
/// border moved between two plates.
double border_shift(const Mesh& from, const std::vector<int>& vertices, const Mesh& to);

/// The vertex of `mesh` nearest to `p` (every vertex tried).
int nearest_vertex(const Mesh& mesh, const Eigen::Vector3d& p);

/// Share of the scan's points of a region that lie beneath the intaglio (as for the crest).
double region_coverage(const Phantom& phantom, const Mesh& intaglio, Region region);

/// The patient's axes of a jaw from first principles, in the jaw's own coordinates, with no sided
/// name in them: superior is opposite to the mean outward normal of the palatal vault (it faces
/// the tongue), anterior runs from the midpoint of the tuberosity pair to the incisal point
/// (made orthogonal to superior), and, the world being right-handed, left = superior × anterior.
/// `jaw` needs the "region" property; `landmarks` the incisal point and both tuberosities.
struct PatientAxes {
  Eigen::Vector3d origin, superior, anterior, left;  // origin: between the tuberosities
  /// mm towards the patient's left of `p`, from the origin.
  double leftward(const Eigen::Vector3d& p) const { return (p - origin).dot(left); }
};
PatientAxes patient_axes(const Mesh& jaw, const Landmarks& landmarks);

/// The area-weighted centroid of the faces of `jaw` whose three vertices are all in `region`.
Eigen::Vector3d region_centroid(const Mesh& jaw, Region region);

}  // namespace cleftplate::testing
