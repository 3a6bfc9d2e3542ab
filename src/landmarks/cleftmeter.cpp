#include "landmarks/cleftmeter.h"

#include "landmarks/landmarker.h"
#include "mesh/error.h"
#include "mesh/laplacian.h"

#include <fstream>
#include <map>
#include <sstream>

namespace cleftplate {
namespace {

std::string trim(const std::string& s) {
  const size_t a = s.find_first_not_of(" \t\r\n"), b = s.find_last_not_of(" \t\r\n");
  return a == std::string::npos ? std::string() : s.substr(a, b - a + 1);
}

}  // namespace

CleftMeterPoints parse_cleftmeter(const std::string& text, const Mesh& scan, const std::string& source) {
  std::map<std::string, Eigen::Vector3d> points;
  std::istringstream lines(text);
  std::string line;
  bool in_points = false, seen_points = false;
  int number = 0;
  while (std::getline(lines, line)) {
    ++number;
    const std::string t = trim(line);
    if (t.empty()) continue;
    if (t.front() == '[') {
      in_points = t == "[POINTS]";
      seen_points = seen_points || in_points;
      continue;
    }
    if (!in_points) continue;
    std::istringstream fields(t);
    std::string label;
    Eigen::Vector3d p;
    if (!(fields >> label >> p.x() >> p.y() >> p.z()) || !p.allFinite())
      throw InputError(source + ": line " + std::to_string(number) + " of [POINTS] is not 'LABEL x y z'");
    static const char* known[] = {"I", "P", "P'", "C", "C'", "T", "T'"};
    if (std::find(std::begin(known), std::end(known), label) == std::end(known))
      throw InputError(source + ": unknown CleftMeter label '" + label + "' (known: I, P, P', C, C', T, T')");
    points[label] = p;
  }
  if (!seen_points) throw InputError(source + ": no [POINTS] section: is this a CleftMeter point file?");
  for (const char* needed : {"I", "T", "T'"})
    if (!points.count(needed)) throw InputError(source + ": the CleftMeter point " + std::string(needed) + " is missing");

  const Eigen::VectorXd mass = lumped_mass(scan);
  if (!(mass.sum() > 0)) throw InputError(source + ": the scan has no surface to tell the sides from");
  const Eigen::Vector3d incisal = points.at("I");
  const Eigen::Vector3d middle = 0.5 * (points.at("T") + points.at("T'"));
  const Eigen::Vector3d left = patient_left(incisal, points.at("T"), points.at("T'"), scan.vertices, mass);
  const auto is_left = [&](const Eigen::Vector3d& p) { return (p - middle).dot(left) > 0; };

  CleftMeterPoints out;
  out.landmarks[landmark::kIncisal] = incisal;
  const auto pair = [&](const char* a, const char* b, const char* left_name, const char* right_name) {
    if (!points.count(a) || !points.count(b)) {
      if (points.count(a) || points.count(b))
        throw InputError(source + ": CleftMeter points " + a + " and " + b + " come in pairs; one is missing");
      return;
    }
    const bool a_left = (points.at(a) - middle).dot(left) > (points.at(b) - middle).dot(left);
    out.landmarks[left_name] = a_left ? points.at(a) : points.at(b);
    out.landmarks[right_name] = a_left ? points.at(b) : points.at(a);
  };
  pair("T", "T'", landmark::kTuberosityLeft, landmark::kTuberosityRight);
  pair("C", "C'", landmark::kCanineLeft, landmark::kCanineRight);
  if (points.count("P") != points.count("P'"))
    throw InputError(source + ": CleftMeter points P and P' come in pairs; one is missing");
  if (points.count("P")) {
    const bool on_left = is_left(0.5 * (points.at("P") + points.at("P'")));
    out.landmarks[on_left ? landmark::kCleftLeftMedial : landmark::kCleftRightMedial] = points.at("P");
    out.landmarks[on_left ? landmark::kCleftLeftLateral : landmark::kCleftRightLateral] = points.at("P'");
    out.diagnosis = make_diagnosis(CleftType::Uclp, on_left ? Side::Left : Side::Right);
    out.has_cleft_points = true;
  } else {
    out.diagnosis = make_diagnosis(CleftType::Cp, Side::None);
  }
  return out;
}

CleftMeterPoints read_cleftmeter(const std::string& path, const Mesh& scan) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError("cannot open '" + path + "'");
  std::stringstream text;
  text << in.rdbuf();
  return parse_cleftmeter(text.str(), scan, path);
}

}  // namespace cleftplate
