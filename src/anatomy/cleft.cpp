#include "anatomy/cleft.h"

#include "mesh/error.h"

#include <algorithm>

namespace cleftplate {

const char* type_name(CleftType type) {
  switch (type) {
    case CleftType::Uclp: return "uclp";
    case CleftType::Bclp: return "bclp";
    case CleftType::Cp: return "cp";
    case CleftType::Prs: return "prs";
  }
  return "uclp";
}

const char* side_name(Side side) {
  switch (side) {
    case Side::None: return "none";
    case Side::Left: return "left";
    case Side::Right: return "right";
  }
  return "none";
}

CleftType parse_type(const std::string& text) {
  if (text == "uclp") return CleftType::Uclp;
  if (text == "bclp") return CleftType::Bclp;
  if (text == "cp") return CleftType::Cp;
  if (text == "prs") return CleftType::Prs;
  throw InputError("unknown cleft type '" + text + "': use uclp, bclp, cp or prs");
}

Side parse_side(const std::string& text) {
  if (text == "left") return Side::Left;
  if (text == "right") return Side::Right;
  if (text == "none" || text.empty()) return Side::None;
  throw InputError("unknown side '" + text + "': use left or right");
}

CleftDiagnosis make_diagnosis(CleftType type, Side side) {
  if (type == CleftType::Uclp && side == Side::None)
    throw InputError("a unilateral cleft (uclp) needs --side left or --side right");
  if (type != CleftType::Uclp && side != Side::None)
    throw InputError(std::string("a ") + type_name(type) + " cleft has no side; leave out --side");
  return {type, side};
}

const std::vector<std::string>& all_landmark_names() {
  using namespace landmark;
  static const std::vector<std::string> names = {kTuberosityLeft,   kTuberosityRight,   kCanineLeft,
                                                 kCanineRight,      kIncisal,           kCleftLeftMedial,
                                                 kCleftLeftLateral, kCleftRightMedial,  kCleftRightLateral,
                                                 kCleftApex};
  return names;
}

std::vector<std::string> landmark_names(const CleftDiagnosis& d) {
  using namespace landmark;
  std::vector<std::string> names = {kTuberosityLeft, kTuberosityRight, kCanineLeft, kCanineRight, kIncisal};
  const bool left = (d.type == CleftType::Uclp && d.side == Side::Left) || d.type == CleftType::Bclp;
  const bool right = (d.type == CleftType::Uclp && d.side == Side::Right) || d.type == CleftType::Bclp;
  if (left) names.insert(names.end(), {kCleftLeftMedial, kCleftLeftLateral});
  if (right) names.insert(names.end(), {kCleftRightMedial, kCleftRightLateral});
  if (d.type == CleftType::Cp || d.type == CleftType::Prs) names.push_back(kCleftApex);
  return names;
}

std::string mirrored_landmark_name(const std::string& name) {
  // The side is a whole word of the name ("cleft_left_medial", "tuberosity_right").
  std::string out;
  std::string word;
  auto flush = [&] {
    out += word == "left" ? "right" : word == "right" ? "left" : word;
    word.clear();
  };
  for (char c : name) {
    if (c == '_') {
      flush();
      out += c;
    } else {
      word += c;
    }
  }
  flush();
  return out;
}

const char* region_name(Region region) {
  switch (region) {
    case Region::Outside: return "outside";
    case Region::Ridge: return "ridge";
    case Region::Palate: return "palate";
    case Region::Cleft: return "cleft";
    case Region::Buccal: return "buccal";
    case Region::Premaxilla: return "premaxilla";
  }
  return "outside";
}

std::optional<CleftDiagnosis> diagnosis_from_landmark_names(const Landmarks& landmarks) {
  const bool left = landmarks.count(landmark::kCleftLeftMedial) > 0, right = landmarks.count(landmark::kCleftRightMedial) > 0;
  if (left && right) return CleftDiagnosis{CleftType::Bclp, Side::None};
  if (left || right) return CleftDiagnosis{CleftType::Uclp, left ? Side::Left : Side::Right};
  return std::nullopt;
}

}  // namespace cleftplate
