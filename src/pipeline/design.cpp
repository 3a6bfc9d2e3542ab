#include "pipeline/design.h"

#include "mesh/error.h"
#include "pipeline/jaw_shape.h"
#include "registration/procrustes.h"

#include <tbb/parallel_invoke.h>

#include <algorithm>
#include <chrono>
#include <optional>
#include <cstdio>

namespace cleftplate {
namespace {

using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point start) { return std::chrono::duration<double>(Clock::now() - start).count(); }

std::string diagnosis_text(const CleftDiagnosis& d) { return class_name(class_of_diagnosis(d)); }

// mm, RMS against the template's crest landmarks: stage 1's and the final ones. On 100 held-out
// phantoms they reach 2.7 and 3.4 mm; on spheres of radius 12–30 mm, 5.2–6.9 and 10.9–15.7 mm.
constexpr double kMaxFitResidual = 6.0;
constexpr double kMinConfidence = 0.5;   // of the type and side
// mm: a tissue side standing farther than this off the scan, off the bridge, is a spike (the
// bound that the plate's own spike cut applies to the registered template).
constexpr double kStandOffToReview = 3.0;

}  // namespace

bool looks_like_a_jaw(const LandmarkPrediction& p, std::string* why, bool type_given) {
  char text[256];
  // Lost at stage 1 and unsure at stage 2: the reading in the arch's frame from the geometry is
  // no reading of this jaw (an untrained network's is so), and a clinician is better served by
  // placing the landmarks than by reviewing these.
  if (p.stage1_lost && p.confidence < kMinConfidence) {
    std::snprintf(text, sizeof text,
                  "stage 1 found no arch, and read in the arch's frame from the geometry the type is unclear (confidence %.2f)",
                  p.confidence);
    *why = text;
    return false;
  }
  const double residual = std::max(p.fit_residual, p.landmark_fit_residual);
  if (residual > kMaxFitResidual) {
    std::snprintf(text, sizeof text, "its landmarks do not have the shape of a jaw's (%.1f mm from the template's)", residual);
    *why = text;
    return false;
  }
  if (!type_given && p.confidence < kMinConfidence) {
    std::snprintf(text, sizeof text, "the cleft type is unclear (confidence %.2f)", p.confidence);
    *why = text;
    return false;
  }
  return true;
}

NetworkVerdict judge_network_reading(const LandmarkPrediction& p, const JawShape& shape, bool type_given) {
  NetworkVerdict verdict;
  // Whether the scan is an upper jaw at all is the geometry's verdict, not the network's: a jaw
  // unlike anything the network was trained on is still a jaw.
  if (!shape.upper_jaw) {
    verdict.refuse = true;
    verdict.reason = "the scan does not look like an upper jaw: " + shape.why +
                     " (with --landmarks FILE, even a partial one, the design goes on from the landmarks given)";
    return verdict;
  }
  std::string why;
  if (!looks_like_a_jaw(p, &why, type_given)) {
    if (!type_given) {
      verdict.refuse = true;
      verdict.reason = "the landmark network cannot read this jaw: " + why +
                       "; give the cleft type (--type, and --side for uclp) to design from its landmarks anyway, or place the "
                       "landmarks yourself (--landmarks FILE, or on the scan in cleftplate serve)";
      return verdict;
    }
    verdict.warnings.push_back("the network's landmarks do not have a jaw's shape (" + why +
                               "): the plate follows them as they are; review them (cleftplate serve) or give --landmarks");
  }
  if (p.ridge_diagnosis)
    verdict.warnings.push_back("the cleft type comes from the crest's own geometry, not from the network: " + p.ridge.summary +
                               "; review it, or give --type/--side");
  if (p.palatal_shape_diagnosis)
    verdict.warnings.push_back(std::string("the cleft type comes from the palatal cleft's own shape, ") +
                               (p.palatal_cleft.contradicts ? "against the network's surer reading: " : "outweighing the network: ") +
                               p.palatal_cleft.summary + "; review it, or give --type");
  if (p.ridge.contradicts)
    verdict.warnings.push_back("the crest's own geometry disagrees with the network's diagnosis " + diagnosis_text(p.diagnosis) +
                               ": " + p.ridge.summary);
  return verdict;
}

namespace {

/// The sides that get a stent: a nasal stent needs a cleft of the lip and ridge.
std::vector<Side> nasal_stent_sides(const CleftDiagnosis& diagnosis, const NasalStentRequest& request) {
  check_nasal_stent_options(request.shape);
  if (diagnosis.type == CleftType::Uclp) {
    if (request.side && *request.side != diagnosis.side)
      throw InputError(std::string("the nasal stent goes on the cleft's side, and this cleft is on the ") +
                       side_name(diagnosis.side));
    return {diagnosis.side};
  }
  if (diagnosis.type == CleftType::Bclp) {
    if (request.side) return {*request.side};
    return {Side::Left, Side::Right};
  }
  throw InputError("a nasal stent is for clefts of the lip and ridge (uclp, bclp), and this is " + diagnosis_text(diagnosis));
}

/// Fuses a stent onto the plate on each side, beside that side's cleft landmarks. A plate that
/// is not printable gets none (a union needs a sound solid); either way the checks say so.
void add_nasal_stents(DesignResult& r, const std::vector<Side>& sides, const NasalStentOptions& shape) {
  if (!r.plate.checks.printable) {
    r.warnings.push_back("no nasal stent: the plate itself failed the printability checks");
    return;
  }
  const SimilarityTransform to_scan = r.scan_to_canonical.inverse();
  const Eigen::Vector3d anterior = to_scan.rotation * Eigen::Vector3d::UnitY();
  const Eigen::Vector3d superior = to_scan.rotation * Eigen::Vector3d::UnitZ();
  const double volume = r.plate.checks.volume_mm3;
  Mesh solid = r.plate.solid;
  try {
    for (Side side : sides) {
      const bool left = side == Side::Left;
      const auto medial = r.landmarks.find(left ? landmark::kCleftLeftMedial : landmark::kCleftRightMedial);
      const auto lateral = r.landmarks.find(left ? landmark::kCleftLeftLateral : landmark::kCleftRightLateral);
      if (medial == r.landmarks.end() || lateral == r.landmarks.end())
        throw InputError(std::string("the ") + side_name(side) + " cleft's ridge landmarks are missing");
      const NasalStentSite site = nasal_stent_site(solid, medial->second, lateral->second, anterior, superior);
      solid = fuse_union(solid, make_nasal_stent(site, shape));
      r.nasal_stents.push_back(side);
    }
  } catch (const InputError& e) {
    r.nasal_stents.clear();
    r.warnings.push_back(std::string("no nasal stent: ") + e.what());
    r.plate.checks.printable = false;
    r.plate.checks.problems.push_back(std::string("the nasal stent could not be added: ") + e.what());
    return;
  }
  r.plate.solid = solid;
  r.plate.checks = check_printability(solid);
  r.stent_volume_mm3 = r.plate.checks.volume_mm3 - volume;
}

}  // namespace

DesignResult design_plate(const Mesh& scan, const DesignOptions& options) {
  const auto start = Clock::now();
  const auto say = [&](const std::string& line) {
    if (options.progress) options.progress(line);
  };
  if (options.plate.include_premaxilla && options.type && *options.type != CleftType::Bclp)
    throw InputError("--include-premaxilla is for bilateral clefts (bclp) only");
  DesignResult r;
  char line[512];

  // Landmarks and diagnosis.
  auto stage = Clock::now();
  // The scan's search structures, for the network, the registration, the plate stage and the fit
  // measure. Without landmarks the network's operators are needed too: computed beside the index
  // (their eigen-decomposition runs on one core).
  std::optional<NetworkOperators> operators;
  double operator_seconds = 0;
  const auto index = [&] {
    const auto start = Clock::now();
    r.scan_index = options.scan_index ? options.scan_index : std::make_shared<const ScanIndex>(scan);
    r.timings.scan_index = seconds_since(start);
  };
  if (!options.earlier && !options.landmarks) {
    tbb::parallel_invoke(index, [&] {
      const auto start = Clock::now();
      operators = compute_network_operators(scan);
      operator_seconds = seconds_since(start);
    });
  } else {
    index();
  }
  if (&r.scan_index->scan() != &scan) throw std::logic_error("design_plate: the scan index is of another scan");
  const ScanIndex& scan_index = *r.scan_index;
  const auto load_network = [&] {
    // Opened in the background (a libtorch module loads meanwhile where the weights need one).
    return LandmarkNetwork::open(options.network_path.empty() ? default_network_path() : options.network_path);
  };
  if (options.earlier) {
    r.diagnosis = options.earlier->diagnosis;
    r.diagnosis_source = options.earlier->diagnosis_source;
    r.landmarks = options.earlier->landmarks;
    r.landmark_sources = options.earlier->landmark_sources;
  } else if (options.landmarks) {
    // The user's landmarks are kept as given; the network supplies only what they leave open (the
    // type, when neither the options nor the file nor the names say it, and the landmarks of the
    // type that the file lacks), and never refuses the scan.
    r.landmarks = *options.landmarks;
    for (const auto& [name, p] : r.landmarks) r.landmark_sources[name] = "given";
    std::optional<CleftDiagnosis> named = diagnosis_from_landmark_names(r.landmarks);
    // A uclp given without its side takes the side of the file or of the names, else the network's.
    bool side_open = false;
    if (options.type) {
      r.diagnosis_source = "given";
      Side side = Side::None;
      if (*options.type == CleftType::Uclp) {
        if (options.side) side = *options.side;
        else if (options.landmark_diagnosis && options.landmark_diagnosis->type == CleftType::Uclp) side = options.landmark_diagnosis->side;
        else if (named && named->type == CleftType::Uclp) side = named->side;
        side_open = side == Side::None;
      }
      r.diagnosis = side_open ? CleftDiagnosis{CleftType::Uclp, Side::Left} : make_diagnosis(*options.type, side);
    } else if (options.landmark_diagnosis) {
      r.diagnosis_source = "landmark file";
      r.diagnosis = *options.landmark_diagnosis;
    } else if (named) {
      r.diagnosis_source = "landmark names";
      r.diagnosis = *named;
    }
    const bool diagnosis_open = r.diagnosis_source.empty();
    const auto missing_landmarks = [&] {
      std::vector<std::string> missing;
      for (const auto& name : landmark_names(r.diagnosis))
        if (!r.landmarks.count(name)) missing.push_back(name);
      return missing;
    };
    if (diagnosis_open || side_open || !missing_landmarks().empty()) {
      const LandmarkNetwork network = load_network();
      r.prediction = network.complete(scan, r.landmarks, &scan_index.locator());
      LandmarkPrediction& p = *r.prediction;
      if (side_open) {
        const double left = p.class_probabilities[class_of_diagnosis({CleftType::Uclp, Side::Left})];
        const double right = p.class_probabilities[class_of_diagnosis({CleftType::Uclp, Side::Right})];
        r.diagnosis = make_diagnosis(CleftType::Uclp, left >= right ? Side::Left : Side::Right);
        r.warnings.push_back(std::string("the cleft's side (") + side_name(r.diagnosis.side) +
                             ") is the network's: neither the options nor the landmarks say it");
      }
      if (diagnosis_open) {
        r.diagnosis = p.diagnosis;
        r.diagnosis_source = "network";
        std::snprintf(line, sizeof line, "the cleft type %s is the network's (confidence %.2f): the landmarks do not tell it",
                      diagnosis_text(r.diagnosis).c_str(), p.confidence);
        r.warnings.push_back(line);
      }
      network.refine(scan, r.diagnosis, p, &scan_index.locator());
      std::string why;
      if (!looks_like_a_jaw(p, &why, !diagnosis_open))
        r.warnings.push_back("the network does not recognise the scan as a jaw (" + why + "): check the landmarks it placed");
      const std::vector<std::string> missing = missing_landmarks();
      std::string listed;
      for (const auto& name : missing) {
        r.landmarks[name] = p.all_landmarks.at(name);
        r.landmark_sources[name] = "network";
        listed += (listed.empty() ? "" : ", ") + name;
      }
      if (!missing.empty()) r.warnings.push_back("landmarks from the network (not in the landmark file): " + listed);
    }
  } else {
    const LandmarkNetwork network = load_network();
    r.prediction = network.predict(scan, &scan_index.locator(), &*operators);
    r.prediction->timings.operators = operator_seconds;
    r.prediction->timings.total += operator_seconds;
    const LandmarkPrediction& p = *r.prediction;
    const NetworkVerdict verdict = judge_network_reading(p, assess_jaw_shape(scan), options.type.has_value());
    if (verdict.refuse) throw InputError(verdict.reason);
    r.warnings.insert(r.warnings.end(), verdict.warnings.begin(), verdict.warnings.end());
    if (p.confidence < kMinConfidence) {
      std::snprintf(line, sizeof line, "the network is unsure of the cleft type (confidence %.2f): the plate follows the given type",
                    p.confidence);
      r.warnings.push_back(line);
    }
    r.diagnosis = p.diagnosis;
    r.diagnosis_source = "network";
    if (options.type) {
      CleftDiagnosis given{*options.type, Side::None};
      if (*options.type == CleftType::Uclp)
        given.side = options.side.value_or(p.diagnosis.type == CleftType::Uclp ? p.diagnosis.side : Side::None);
      given = make_diagnosis(given.type, given.side);
      if (class_of_diagnosis(given) != class_of_diagnosis(p.diagnosis))
        r.warnings.push_back("the given cleft type " + diagnosis_text(given) + " disagrees with the network's " +
                             diagnosis_text(p.diagnosis) + " (confidence " + std::to_string(p.confidence).substr(0, 4) + ")");
      r.diagnosis = given;
      r.diagnosis_source = "given";
    } else if (options.side && p.diagnosis.type == CleftType::Uclp && *options.side != p.diagnosis.side) {
      r.warnings.push_back(std::string("the given side ") + side_name(*options.side) + " disagrees with the network's " +
                           side_name(p.diagnosis.side));
      r.diagnosis.side = *options.side;
      r.diagnosis_source = "given";
    }
    network.refine(scan, r.diagnosis, *r.prediction, &scan_index.locator());  // a given diagnosis's own landmarks
    for (const auto& name : landmark_names(r.diagnosis)) {
      r.landmarks[name] = p.all_landmarks.at(name);
      r.landmark_sources[name] = "network";
    }
  }
  // A landmark the arch checks took from another candidate than the network's first, or brought
  // down onto the crest (off the crest, out of the arch's order, a tuberosity near the midline):
  // the likeliest to need a look.
  if (r.prediction)
    for (const auto& name : r.prediction->replaced_points) {
      const auto source = r.landmark_sources.find(name);
      if (source == r.landmark_sources.end() || source->second != "network") continue;
      r.replaced_landmarks.push_back(name);
      r.warnings.push_back("landmark " + name +
                           ": the network's first choice failed the arch checks (off the crest, or out of the arch's order) "
                           "and another point was taken: check it");
    }
  if (options.plate.include_premaxilla && r.diagnosis.type != CleftType::Bclp)
    throw InputError("--include-premaxilla is for bilateral clefts (bclp) only, and this is " + diagnosis_text(r.diagnosis));
  const std::vector<Side> stent_sides = options.nasal_stent ? nasal_stent_sides(r.diagnosis, *options.nasal_stent) : std::vector<Side>{};
  r.timings.landmarks = seconds_since(stage);
  if (options.earlier)
    std::snprintf(line, sizeof line, "[1/4] landmarks: %zu of the earlier design, %s", r.landmarks.size(),
                  diagnosis_text(r.diagnosis).c_str());
  else if (r.prediction)
    std::snprintf(line, sizeof line, "[1/4] landmarks: %zu found, %s (confidence %.2f, %s) in %.2f s", r.landmarks.size(),
                  diagnosis_text(r.diagnosis).c_str(), r.prediction->confidence, r.diagnosis_source.c_str(), r.timings.landmarks);
  else
    std::snprintf(line, sizeof line, "[1/4] landmarks: %zu given, %s (from the %s)", r.landmarks.size(),
                  diagnosis_text(r.diagnosis).c_str(), r.diagnosis_source.c_str());
  say(line);

  {
    // The frame for views: the landmarks fitted rigidly to the template's (scan → canonical).
    std::vector<Eigen::Vector3d> source, target;
    for (const auto& [name, p] : reference_landmarks(r.diagnosis))
      if (r.landmarks.count(name)) {
        source.push_back(r.landmarks.at(name));
        target.push_back(p);
      }
    r.scan_to_canonical = weighted_procrustes(source, target, std::vector<double>(source.size(), 1.0), false);
  }
  if (options.on_frame) options.on_frame(r.scan_to_canonical.rotation);

  // Registration.
  stage = Clock::now();
  r.templ = load_template(default_template_directory(), r.diagnosis);
  if (options.earlier) {
    if (options.earlier->registered.rows() != r.templ.mesh.num_vertices())
      throw std::runtime_error("the earlier design's registered template does not match the template");
    r.registered = r.templ.mesh;
    r.registered.vertices = options.earlier->registered;
    r.timings.registration = seconds_since(stage);
    std::snprintf(line, sizeof line, "[2/4] the %s template as the earlier design registered it", type_name(r.diagnosis.type));
  } else {
    const RegistrationResult registered =
        register_template(r.templ, scan, r.landmarks, options.registration, &scan_index.locator());
    r.registered = registered.registered;
    r.registration_quality = registered.quality;
    r.timings.nicp = registered.nicp.timings;
    r.timings.nicp_solves = registered.nicp.iterations;
    r.timings.nicp_factorizations = registered.nicp.factorizations;
    // Folds and stretch are in the registration's report; what the plate made of them, in the
    // plate's. The landmarks it set aside or doubts need a look.
    for (const auto& warning : registered.quality.review) r.warnings.push_back(warning);
    r.timings.registration = seconds_since(stage);
    std::snprintf(line, sizeof line, "[2/4] registered the %s template (%d solves) in %.2f s", type_name(r.diagnosis.type),
                  registered.nicp.iterations, r.timings.registration);
  }
  say(line);

  // Plate (its printability checks run inside make_plate and are timed apart below).
  stage = Clock::now();
  r.plate = make_plate(r.templ, r.registered, scan, options.plate, &scan_index, options.plate_memo.get());
  r.thickness_within = r.plate.thickness_share;
  r.holes_through = r.plate.checks.holes_through;
  if (r.holes_through > 0) r.hole_outlines = holes_through(r.plate);
  if (!stent_sides.empty()) add_nasal_stents(r, stent_sides, options.nasal_stent->shape);
  r.timings.plate = seconds_since(stage);
  std::snprintf(line, sizeof line, "[3/4] plate cut, bridged and thickened in %.2f s", r.timings.plate);
  say(line);

  stage = Clock::now();
  r.fit = measure_fit(r.plate.intaglio, region_vertices(r.plate.intaglio, Region::Ridge), scan, &scan_index);
  r.stand_off = measure_stand_off(r.plate.intaglio, scan, &scan_index);
  r.timings.checks = seconds_since(stage);
  std::snprintf(line, sizeof line, "[4/4] plate %s; ridge fit median %.2f mm, p95 %.2f mm", r.plate.checks.printable ? "printable" : "NOT printable",
                r.fit.median, r.fit.p95);
  say(line);
  if (r.plate.cut_away_mm2 > 0) {
    std::snprintf(line, sizeof line, "%.0f mm² of the registered template stood more than 3 mm off the scan and was cut away: review the plate's outline there",
                  r.plate.cut_away_mm2);
    r.warnings.push_back(line);
  }
  if (r.stand_off.max_mm > kStandOffToReview) {
    std::snprintf(line, sizeof line,
                  "the plate's tissue side stands up to %.1f mm off the scan outside the cleft's bridge (%.0f mm² of it more than 1 mm "
                  "off): review the fit there",
                  r.stand_off.max_mm, r.stand_off.area_over_1mm_mm2);
    r.warnings.push_back(line);
  }
  if (r.plate.from_volume && r.plate.direct_self_intersections > 0)
    r.warnings.push_back("the plate's shell intersected itself in " + std::to_string(r.plate.direct_self_intersections) +
                         " places; it was made as a volume about its mid-surface instead: review its rim and the cleft's bridge");
  else if (r.plate.from_volume) {
    std::snprintf(line, sizeof line,
                  "the plate's shell kept the thickness within 10%% over only %.1f%% of its tissue side; it was made as a volume about "
                  "its mid-surface instead (%.1f%%): review its rim",
                  100 * r.plate.shell_thickness_within, 100 * r.thickness_within);
    r.warnings.push_back(line);
  }
  if (r.holes_through > 0) {
    std::snprintf(line, sizeof line, "the plate has %d hole%s through it", r.holes_through, r.holes_through == 1 ? "" : "s");
    std::string text = line;
    if (!r.hole_outlines.empty()) {
      std::snprintf(line, sizeof line, ", the widest about %.1f mm across", r.hole_outlines.front().width_mm);
      text += line;
    }
    r.warnings.push_back(text + " (report.json plate.holes_through): review it before printing");
  }
  if (!r.plate.checks.printable) r.warnings.push_back("the plate failed the printability checks: see plate.problems");
  r.timings.total = seconds_since(start);
  return r;
}

}  // namespace cleftplate
