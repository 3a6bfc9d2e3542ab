#pragma once
// Cleft types, sides, landmark names and per-vertex regions: the vocabulary of DESIGN.md §2.
#include <Eigen/Core>

#include <map>
#include <optional>
#include <string>
#include <vector>

namespace cleftplate {

enum class CleftType { Uclp, Bclp, Cp, Prs };
enum class Side { None, Left, Right };

struct CleftDiagnosis {
  CleftType type = CleftType::Uclp;
  Side side = Side::Left;  // uclp only; None for the others
};

const char* type_name(CleftType type);
const char* side_name(Side side);
/// Parses "uclp", "bclp", "cp", "prs"; throws InputError otherwise.
CleftType parse_type(const std::string& text);
/// Parses "left", "right" (and "none" or "" for types without a side); throws InputError otherwise.
Side parse_side(const std::string& text);
/// A diagnosis with the side the type needs: uclp requires left or right, the others none.
/// Throws InputError when the combination is impossible.
CleftDiagnosis make_diagnosis(CleftType type, Side side);

/// Landmark names, exactly as DESIGN.md §2 spells them.
namespace landmark {
inline constexpr const char* kTuberosityLeft = "tuberosity_left";
inline constexpr const char* kTuberosityRight = "tuberosity_right";
inline constexpr const char* kCanineLeft = "canine_left";
inline constexpr const char* kCanineRight = "canine_right";
inline constexpr const char* kIncisal = "incisal";
inline constexpr const char* kCleftLeftMedial = "cleft_left_medial";
inline constexpr const char* kCleftLeftLateral = "cleft_left_lateral";
inline constexpr const char* kCleftRightMedial = "cleft_right_medial";
inline constexpr const char* kCleftRightLateral = "cleft_right_lateral";
inline constexpr const char* kCleftApex = "cleft_apex";
}  // namespace landmark

/// Every landmark name, in a fixed order (the network's output order).
const std::vector<std::string>& all_landmark_names();

/// The landmarks present for a diagnosis, in the order of all_landmark_names().
std::vector<std::string> landmark_names(const CleftDiagnosis& diagnosis);

/// Named points, millimetres.
using Landmarks = std::map<std::string, Eigen::Vector3d>;

/// The diagnosis the cleft landmarks' names imply: bclp with both sides' cleft points, uclp of
/// that side with one side's; nullopt without cleft points (cp and prs look alike by name).
std::optional<CleftDiagnosis> diagnosis_from_landmark_names(const Landmarks& landmarks);

/// Landmark names swapped left ↔ right (for mirroring).
std::string mirrored_landmark_name(const std::string& name);

/// Per-vertex anatomical regions of DESIGN.md §2 (stored as the integer vertex property
/// "region").
enum class Region : int { Outside = 0, Ridge = 1, Palate = 2, Cleft = 3, Buccal = 4, Premaxilla = 5 };
inline constexpr int kRegionCount = 6;
const char* region_name(Region region);

}  // namespace cleftplate
