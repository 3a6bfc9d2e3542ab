// Landmark network on held-out phantoms (seeds never used in training): every diagnosis, both
// scan styles, random pose, noise, holes, sparse buccal data, full-resolution scans. Prints the
// landmark error per diagnosis and per landmark for stage 1, stage 2 and after the local stage
// (the network's answer), and the type accuracy.
//
//   landmark_accuracy [--network FILE] [--scans N] [--triangles N] [--seeds held-out|validation] [--worst MM]
//                     [--family heightfield|sculpted] [--warp STRENGTH] [--calibration FILE.csv]
//                     [--only I] [--dump DIR] [--first I] [--errors FILE.csv]
//
// --family: the jaw family of the phantoms (a network trained on one family, measured on the
// other, shows what it learnt beyond one generator's look). --warp: every scan moved by a random
// smooth warp of that strength (random_warp). --calibration: one line per scan (confidence,
// whether type and side were right, where the diagnosis came from, the network's own class and
// the crest's gaps as side:width:depth), for a reliability diagram.
// --worst MM lists every scan with a stage-2 landmark error above MM, and every scan on which the arch
// checks replaced one of stage 2's points. --dump DIR writes each of
// those scans (DIR/scan-I.ply) with its truth and the predicted landmarks of every stage
// (DIR/scan-I.json), and both again in the phantom's canonical frame (DIR/scan-I-canonical.*), to be
// looked at; --only I runs scan I alone. --first I starts at held-out scan I (scans I to I + N - 1:
// others than the first N that rules were looked at on).
#include "anatomy/phantom.h"
#include "landmarks/landmarker.h"
#include "landmarks/training.h"
#include "mesh/io.h"
#include "mesh/mesh.h"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <string>
#include <vector>

namespace {
using namespace cleftplate;

struct Errors {
  std::vector<double> values;
  void add(double v) { values.push_back(v); }
  double mean() const {
    double s = 0;
    for (double v : values) s += v;
    return values.empty() ? 0 : s / values.size();
  }
  double percentile(double q) const {
    if (values.empty()) return 0;
    std::vector<double> sorted = values;
    std::sort(sorted.begin(), sorted.end());
    return sorted[std::min(sorted.size() - 1, static_cast<size_t>(q * (sorted.size() - 1) + 0.5))];
  }
  double max() const { return values.empty() ? 0 : *std::max_element(values.begin(), values.end()); }
};

void print_row(const std::string& label, const Errors& stage1, const Errors& stage2, const Errors& local) {
  std::printf("| %-22s | %5zu | %6.2f | %6.2f | %6.2f | %6.2f | %6.2f | %6.2f | %6.2f | %6.2f | %6.2f |\n", label.c_str(),
              local.values.size(), stage1.mean(), stage1.percentile(0.95), stage1.max(), stage2.mean(),
              stage2.percentile(0.95), stage2.max(), local.mean(), local.percentile(0.95), local.max());
}

}  // namespace

int main(int argc, char** argv) {
  keep_freed_memory();  // as the command line does
  std::string network_path = default_network_path();
  int scans = 100, triangles = 150000;
  bool validation = false;  // the training's validation seeds (seed 1) instead of held-out ones
  double worst = 0;         // list the scans with a landmark error above this (0: none)
  PhantomFamily family = PhantomFamily::Heightfield;
  double warp = 0;
  std::string calibration, dump, errors_path;
  int only = -1, first = 0;
  for (int i = 1; i < argc; i += 2) {
    if (i + 1 == argc) {  // a lone flag (--help, say) would otherwise run the default evaluation
      std::fprintf(stderr, "%s: every option takes a value; the options are in this program's header comment\n", argv[i]);
      return 2;
    }
    if (!std::strcmp(argv[i], "--network")) network_path = argv[i + 1];
    else if (!std::strcmp(argv[i], "--scans")) scans = std::atoi(argv[i + 1]);
    else if (!std::strcmp(argv[i], "--triangles")) triangles = std::atoi(argv[i + 1]);
    else if (!std::strcmp(argv[i], "--seeds")) validation = !std::strcmp(argv[i + 1], "validation");
    else if (!std::strcmp(argv[i], "--worst")) worst = std::atof(argv[i + 1]);
    else if (!std::strcmp(argv[i], "--family")) family = parse_family(argv[i + 1]);
    else if (!std::strcmp(argv[i], "--warp")) warp = std::atof(argv[i + 1]);
    else if (!std::strcmp(argv[i], "--calibration")) calibration = argv[i + 1];
    else if (!std::strcmp(argv[i], "--dump")) dump = argv[i + 1];
    else if (!std::strcmp(argv[i], "--only")) only = std::atoi(argv[i + 1]);
    else if (!std::strcmp(argv[i], "--first")) first = std::atoi(argv[i + 1]);
    else if (!std::strcmp(argv[i], "--errors")) errors_path = argv[i + 1];
    else {
      std::fprintf(stderr, "unknown option %s\n", argv[i]);
      return 2;
    }
  }
  std::FILE* calibration_file = calibration.empty() ? nullptr : std::fopen(calibration.c_str(), "w");
  FILE* errors_file = nullptr;
  if (!errors_path.empty() && !(errors_file = std::fopen(errors_path.c_str(), "w"))) {
    std::fprintf(stderr, "cannot write %s\n", errors_path.c_str());
    return 1;
  }
  // The phantom's canonical frame (DESIGN.md §2): +x the patient's right, +y anterior, +z superior.
  if (errors_file) std::fprintf(errors_file, "scan,class,predicted,style,landmark,dx,dy,dz\n");
  if (calibration_file) std::fprintf(calibration_file, "scan,class,predicted,confidence,network_confidence,right,crest_contradicts,landmark_fit_mm,palatal_contradicts,frame_from_geometry,source,network_class,ridge_gaps\n");
  const LandmarkNetwork network = LandmarkNetwork::load(network_path);
  std::map<std::string, Errors> by_class1, by_class2, by_class3, by_landmark1, by_landmark2, by_landmark3;
  Errors all1, all2, all3, seconds, local_seconds, stage1_fits, landmark_fits;
  int right = 0, coarse_right = 0, missing = 0, ran = 0, geometric = 0, turned = 0;
  std::map<std::string, std::pair<int, int>> accuracy;  // class → (right, total)
  if (!dump.empty()) std::filesystem::create_directories(dump);
  for (int i = first; i < first + scans; ++i) {
    if (only >= 0 && i != only) continue;
    ++ran;
    // The training mix, at the full size of a clinical scan, on seeds of their own.
    const PhantomOptions options =
        training_phantom_options(validation ? validation_seed(1, i) : held_out_seed(i), i, triangles, triangles, family);
    Phantom phantom = make_phantom(options);
    if (warp > 0) random_warp(phantom, options.seed, warp);
    const std::string cls = class_name(class_of_diagnosis(phantom.diagnosis));
    LandmarkPrediction p;
    try {
      p = network.predict(phantom.scan);
    } catch (const std::exception& e) {
      std::printf("scan %d (%s): failed: %s\n", i, cls.c_str(), e.what());
      ++accuracy[cls].second;
      continue;
    }
    seconds.add(p.timings.total);
    if (worst > 0 && !p.replaced_points.empty()) {
      std::string names;
      for (const std::string& name : p.replaced_points) names += (names.empty() ? "" : ", ") + name;
      std::printf("scan %d (%s, %s): the arch checks replaced %s\n", i, cls.c_str(), options.cast_base ? "cast" : "intraoral",
                  names.c_str());
    }
    local_seconds.add(p.timings.local);
    geometric += p.geometric_frame;
    turned += p.turned_frame;
    if (worst > 0 && p.geometric_frame)
      std::printf("scan %d (%s, %s): read in the arch's frame from the geometry\n", i, cls.c_str(), options.cast_base ? "cast" : "intraoral");
    stage1_fits.add(p.fit_residual);
    landmark_fits.add(p.landmark_fit_residual);
    const bool ok = class_of_diagnosis(p.diagnosis) == class_of_diagnosis(phantom.diagnosis);
    if (calibration_file) {
      // Each gap in the crest as side:width:depth (mm), the patient's right first.
      std::string gaps;
      for (const RidgeGap& g : p.ridge.gaps) {
        char text[64];
        std::snprintf(text, sizeof text, "%s%c:%.1f:%.1f", gaps.empty() ? "" : " ", g.side == Side::Left ? 'L' : g.side == Side::Right ? 'R' : 'M',
                      g.width, g.depth);
        gaps += text;
      }
      int network_class = 0;
      for (int c = 1; c < kDiagnosisClasses; ++c)
        if (p.class_probabilities[c] > p.class_probabilities[network_class]) network_class = c;
      std::fprintf(calibration_file, "%d,%s,%s,%.4f,%.4f,%d,%d,%.3f,%d,%d,%s,%s,%s\n", i, cls.c_str(), class_name(class_of_diagnosis(p.diagnosis)).c_str(),
                   p.confidence, p.network_confidence, ok ? 1 : 0, p.ridge.contradicts ? 1 : 0, p.landmark_fit_residual,
                   p.palatal_cleft.contradicts ? 1 : 0, p.geometric_frame ? 1 : 0, p.diagnosis_source(),
                   class_name(network_class).c_str(), gaps.c_str());
    }
    right += ok;
    coarse_right += p.coarse_type == phantom.diagnosis.type;
    accuracy[cls].first += ok;
    ++accuracy[cls].second;
    // Where --dump writes this scan, once, at its first landmark over `worst`.
    char file_name[32];
    std::snprintf(file_name, sizeof file_name, "scan-%d", i);
    const std::string stem = dump.empty() ? std::string() : (std::filesystem::path(dump) / file_name).string();
    for (const auto& [name, truth] : phantom.landmarks) {
      const auto it1 = p.coarse_landmarks.find(name), it2 = p.stage2_landmarks.find(name), it3 = p.landmarks.find(name);
      if (it3 == p.landmarks.end() || it2 == p.stage2_landmarks.end() || it1 == p.coarse_landmarks.end()) {
        ++missing;
        continue;
      }
      const double e1 = (it1->second - truth).norm(), e2 = (it2->second - truth).norm(), e3 = (it3->second - truth).norm();
      if (worst > 0 && e3 > worst)
        std::printf("scan %d (%s, %s, %d triangles): %s stage 1 %.2f mm, stage 2 %.2f mm, local %.2f mm; stage 1 type %s, "
                    "fit residual %.2f mm\n",
                    i, cls.c_str(), options.cast_base ? "cast" : "intraoral", options.triangles, name.c_str(), e1, e2, e3,
                    type_name(p.coarse_type), p.fit_residual);
      if (!stem.empty() && worst > 0 && e3 > worst && !std::filesystem::exists(stem + ".ply")) {
        write_mesh(phantom.scan, stem + ".ply");
        // The same scan and points in the phantom's canonical frame, where the pictures' views are.
        const Eigen::Matrix4d to_canonical = phantom.pose.inverse();
        Mesh canonical = phantom.scan;
        transform(canonical, to_canonical);
        write_mesh(canonical, stem + "-canonical.ply");
        const auto points = [](const Landmarks& l, const Eigen::Matrix4d& pose) {
          nlohmann::json j = nlohmann::json::object();
          for (const auto& [n, q] : l) {
            const Eigen::Vector3d r = pose.topLeftCorner<3, 3>() * q + pose.topRightCorner<3, 1>();
            j[n] = {r.x(), r.y(), r.z()};
          }
          return j;
        };
        const auto write_points = [&](const std::string& file, const Eigen::Matrix4d& pose) {
          std::ofstream(file) << nlohmann::json{{"class", cls},
                                                {"predicted", class_name(class_of_diagnosis(p.diagnosis))},
                                                {"truth", points(phantom.landmarks, pose)},
                                                {"stage1", points(p.coarse_landmarks, pose)},
                                                {"stage2", points(p.stage2_landmarks, pose)},
                                                {"landmarks", points(p.landmarks, pose)}}
                                     .dump(1)
                              << "\n";
        };
        write_points(stem + ".json", Eigen::Matrix4d::Identity());
        write_points(stem + "-canonical.json", to_canonical);
      }
      if (errors_file) {
        const Eigen::Vector3d d = phantom.pose.inverse().topLeftCorner<3, 3>() * (it3->second - truth);
        std::fprintf(errors_file, "%d,%s,%s,%s,%s,%.3f,%.3f,%.3f\n", i, cls.c_str(), class_name(class_of_diagnosis(p.diagnosis)).c_str(),
                     options.cast_base ? "cast" : "intraoral", name.c_str(), d.x(), d.y(), d.z());
      }
      by_class1[cls].add(e1), by_class2[cls].add(e2), by_class3[cls].add(e3);
      by_landmark1[name].add(e1), by_landmark2[name].add(e2), by_landmark3[name].add(e3);
      all1.add(e1), all2.add(e2), all3.add(e3);
    }
  }
  if (calibration_file) std::fclose(calibration_file);
  if (errors_file) std::fclose(errors_file);
  std::printf("\n%d held-out phantoms of the %s family, %d triangles%s; network %s\n", ran, family_name(family), triangles,
              warp > 0 ? ", warped" : "", network_path.c_str());
  std::printf("type+side accuracy (stage 2): %.1f%% (%d/%d); type accuracy (stage 1): %.1f%%; landmarks missing "
              "because of a wrong type: %d\n",
              100.0 * right / std::max(1, ran), right, ran, 100.0 * coarse_right / std::max(1, ran), missing);
  for (const auto& [cls, ra] : accuracy) std::printf("  %-10s %d/%d\n", cls.c_str(), ra.first, ra.second);
  std::printf("read in the arch's frame from the geometry: %d scans; in stage 1's frame turned half round: %d\n", geometric, turned);
  std::printf("inference: mean %.2f s, max %.2f s per scan (the local stage: mean %.2f s, max %.2f s)\n", seconds.mean(),
              seconds.max(), local_seconds.mean(), local_seconds.max());
  std::printf("template fit (RMS, mm): stage 1 median %.2f, p95 %.2f, max %.2f; final crest landmarks median %.2f, "
              "p95 %.2f, max %.2f\n\n",
              stage1_fits.percentile(0.5), stage1_fits.percentile(0.95), stage1_fits.max(), landmark_fits.percentile(0.5),
              landmark_fits.percentile(0.95), landmark_fits.max());
  std::printf("| %-22s | %5s | %6s | %6s | %6s | %6s | %6s | %6s | %6s | %6s | %6s |\n", "landmark errors (mm)", "n",
              "s1 mean", "s1 p95", "s1 max", "s2 mean", "s2 p95", "s2 max", "mean", "p95", "max");
  std::printf("|%s|\n", std::string(121, '-').c_str());
  for (const auto& [cls, e] : by_class3) print_row(cls, by_class1[cls], by_class2[cls], e);
  for (const auto& [name, e] : by_landmark3) print_row(name, by_landmark1[name], by_landmark2[name], e);
  print_row("all", all1, all2, all3);
  return 0;
}
