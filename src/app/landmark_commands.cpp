// `cleftplate landmarks` (prediction) and `cleftplate train` (the landmark network).
#include "anatomy/phantom.h"
#include "app/commands.h"
#include "landmarks/landmarker.h"
#include "landmarks/plain_network.h"
#include "landmarks/training.h"
#include "mesh/error.h"
#include "mesh/io.h"

#include <nlohmann/json.hpp>

#include <cstdio>
#include <filesystem>
#include <memory>
#include <regex>

namespace cleftplate::app {
namespace {

/// JSON indented for a person to edit: every point [x, y, z] on one line.
std::string editable_json(const nlohmann::json& j) {
  static const std::regex point(R"(\[\s*(-?[0-9.eE+-]+),\s*(-?[0-9.eE+-]+),\s*(-?[0-9.eE+-]+)\s*\])");
  return std::regex_replace(j.dump(2), point, "[$1, $2, $3]") + "\n";
}

}  // namespace

nlohmann::json point_json(const Eigen::Vector3d& p) { return nlohmann::json::array({p.x(), p.y(), p.z()}); }

nlohmann::json ridge_json(const RidgeCheck& ridge, double millimetres_per_unit) {
  nlohmann::json gaps = nlohmann::json::array();
  for (const RidgeGap& g : ridge.gaps)
    gaps.push_back({{"side", side_name(g.side)}, {"depth_mm", g.depth}, {"width_mm", g.width},
                    {"centre", point_json(g.centre / millimetres_per_unit)}});
  return {{"measured", ridge.measured}, {"contradicts_diagnosis", ridge.contradicts}, {"summary", ridge.summary}, {"gaps", gaps}};
}

nlohmann::json palatal_cleft_json(const PalatalCleftShape& shape) {
  return {{"measured", shape.measured},         {"front_width_mm", shape.front_width}, {"back_width_mm", shape.back_width},
          {"length_mm", shape.length},          {"ratio", shape.ratio},                {"contradicts_network", shape.contradicts},
          {"summary", shape.summary}};
}

nlohmann::json prediction_json(const LandmarkPrediction& p, double millimetres_per_unit) {
  nlohmann::json j;
  j["landmarks"] = nlohmann::json::object();
  for (const auto& [name, point] : p.landmarks) j["landmarks"][name] = point_json(point / millimetres_per_unit);
  j["cleft"] = {{"type", type_name(p.diagnosis.type)}, {"side", side_name(p.diagnosis.side)}};
  j["cleft_from"] = p.diagnosis_source();  // the crest's gaps or the cleft's shape overruled the network (cross_check)
  j["confidence"] = p.confidence;
  j["network_confidence"] = p.network_confidence;
  j["cross_check"] = ridge_json(p.ridge, millimetres_per_unit);
  if (p.palatal_cleft.measured || !p.palatal_cleft.summary.empty()) j["palatal_cleft"] = palatal_cleft_json(p.palatal_cleft);
  for (int c = 0; c < kDiagnosisClasses; ++c) j["class_probabilities"][class_name(c)] = p.class_probabilities[c];
  for (const auto& [name, presence] : p.presence) j["presence"][name] = presence;
  j["stage1"]["type"] = type_name(p.coarse_type);
  j["stage1"]["confidence"] = p.coarse_confidence;
  // Stage 1's frame turned half round: its arch fitted back to front (run_landmark_stages).
  j["stage1"]["frame_turned"] = p.turned_frame;
  // Stage 1's frame overruled by the arch's frame read from the geometry (run_landmark_stages).
  j["stage1"]["frame_from_geometry"] = p.geometric_frame;
  for (const auto& [name, point] : p.coarse_landmarks) j["stage1"]["landmarks"][name] = point_json(point / millimetres_per_unit);
  for (const auto& [name, point] : p.stage2_landmarks) j["stage2"]["landmarks"][name] = point_json(point / millimetres_per_unit);
  j["stage2"]["replaced"] = p.replaced_points;
  for (const auto& [name, point] : p.all_landmarks) j["all_landmarks"][name] = point_json(point / millimetres_per_unit);
  j["timings_s"] = {{"operators", p.timings.operators}, {"stage1", p.timings.stage1}, {"stage2", p.timings.stage2},
                    {"local", p.timings.local},         {"total", p.timings.total}};
  return j;
}

Command add_landmarks_command(CLI::App& app) {
  struct Arguments {
    std::string scan, output, network, units = "auto";
  };
  auto args = std::make_shared<Arguments>();
  CLI::App* cmd = app.add_subcommand("landmarks", "Predict the landmarks, cleft type and side of a scan.");
  cmd->add_option("SCAN", args->scan, "scan file (STL, PLY, OBJ, OFF)")->required();
  cmd->add_option("-o,--output", args->output, "landmark file to write (JSON); default: standard output");
  cmd->add_option("--network", args->network, "weights written by 'cleftplate train' (default: the shipped ones)");
  add_units_option(cmd, args->units, "scan");
  return [args]() {
    const LandmarkNetwork network = LandmarkNetwork::load(args->network.empty() ? default_network_path() : args->network);
    const ScanInput input = load_scan(args->scan, args->units, "");
    const LandmarkPrediction prediction = network.predict(input.scan);
    const std::string text = editable_json(prediction_json(prediction, input.millimetres_per_unit));
    if (args->output.empty()) {
      std::fputs(text.c_str(), stdout);
    } else {
      write_file_atomically(args->output, text);
      std::printf("%s: %zu landmarks, %s (confidence %.3f), %.2f s\n", args->output.c_str(), prediction.landmarks.size(),
                  class_name(class_of_diagnosis(prediction.diagnosis)).c_str(), prediction.confidence,
                  prediction.timings.total);
    }
    return kSuccess;
  };
}

Command add_convert_network_command(CLI::App& app) {
  struct Arguments {
    std::string input, output;
  };
  auto args = std::make_shared<Arguments>();
  CLI::App* cmd = app.add_subcommand(
      "convert-network", "Convert landmark weights trained in the mirrored frame (before 2026-12-15) into the canonical one.");
  cmd->add_option("FROM", args->input, "weights trained while DESIGN.md §2 had +x on the patient's left")->required();
  cmd->add_option("-o,--output", args->output, "converted weights to write")->required();
  return [args]() {
    convert_mirrored_network(args->input, args->output);
    // The sidecar keeps how the weights were trained and adds how they were converted.
    std::filesystem::path from_sidecar(args->input), to_sidecar(args->output);
    from_sidecar.replace_extension(".json");
    to_sidecar.replace_extension(".json");
    nlohmann::json sidecar = std::filesystem::is_regular_file(from_sidecar)
                                 ? nlohmann::json::parse(read_file(from_sidecar.string()), nullptr, false)
                                 : nlohmann::json::object();
    if (!sidecar.is_object()) sidecar = nlohmann::json::object();  // none, or not JSON: only the conversion is recorded
    sidecar["converted"] = {{"command", "cleftplate convert-network " + args->input + " -o " + args->output},
                            {"frame", "canonical (DESIGN.md §2: +x the patient's right); trained in its mirror image"}};
    write_file_atomically(to_sidecar.string(), sidecar.dump(2) + "\n");
    std::printf("%s: converted into the canonical frame; sidecar %s\n", args->output.c_str(), to_sidecar.string().c_str());
    return kSuccess;
  };
}

Command add_export_network_command(CLI::App& app) {
  auto path = std::make_shared<std::string>();
  CLI::App* cmd = app.add_subcommand(
      "export-network", "Write the plain copy of landmark weights (WEIGHTS.plain), which the command line runs without libtorch.");
  cmd->add_option("WEIGHTS", *path, "landmark weights written by 'cleftplate train'")->required();
  return [path]() {
    export_plain_network(*path);
    std::printf("%s: plain copy of %s\n", plain_weights_path(*path).c_str(), path->c_str());
    return kSuccess;
  };
}

Command add_train_command(CLI::App& app) {
  auto options = std::make_shared<TrainingOptions>();
  CLI::App* cmd = app.add_subcommand("train", "Train the landmark network on phantoms or on a folder of annotated scans.");
  cmd->add_option("-o,--output", options->output, "weights file to write")->required();
  cmd->add_option("--seed", options->seed, "seed of the phantoms, the data order and the initial weights");
  cmd->add_option("--scans", options->train_scans, "training phantoms")->check(CLI::Range(2, 100000));
  cmd->add_option("--validation", options->validation_scans, "validation phantoms")->check(CLI::Range(1, 10000));
  cmd->add_option("--epochs", options->epochs, "passes over the training scans")->check(CLI::Range(1, 1000));
  cmd->add_option("--learning-rate", options->learning_rate, "Adam step size")->check(CLI::Range(1e-6, 1.0));
  cmd->add_option("--halving", options->halving_epochs, "epochs between halvings of the step size")->check(CLI::Range(1, 1000));
  cmd->add_option("--width", options->width, "channels of each DiffusionNet block")->check(CLI::Range(8, 512));
  cmd->add_option("--blocks", options->blocks, "DiffusionNet blocks")->check(CLI::Range(1, 16));
  cmd->add_option("--local-width", options->local_width, "channels of the local stage (0: none)")->check(CLI::Range(0, 512));
  cmd->add_option("--local-blocks", options->local_blocks, "blocks of the local stage")->check(CLI::Range(1, 16));
  cmd->add_option("--min-triangles", options->min_triangles, "smallest phantom scan")->check(CLI::Range(2000, 2000000));
  cmd->add_option("--max-triangles", options->max_triangles, "largest phantom scan")->check(CLI::Range(2000, 2000000));
  cmd->add_option("--threads", options->threads, "CPU threads")->check(CLI::Range(1, 256));
  auto families = std::make_shared<std::vector<std::string>>(std::vector<std::string>{"heightfield"});
  cmd->add_option("--families", *families, "phantom families, taken in turn: heightfield, sculpted")
      ->delimiter(',')
      ->check(CLI::IsMember({"heightfield", "sculpted"}));
  cmd->add_option("--warp", options->warp_fraction, "fraction of phantoms moved by a random smooth warp and anisotropic scale")
      ->check(CLI::Range(0.0, 1.0));
  cmd->add_option("--data", options->data_folder, "folder of scans with NAME.json landmark files, instead of phantoms")
      ->check(CLI::ExistingDirectory);
  cmd->add_flag("--resume", options->resume, "continue from the checkpoint beside the output");
  cmd->add_option("--fine-tune", options->fine_tune_from, "weights to start from (e.g. the shipped ones) instead of random ones")
      ->check(CLI::ExistingFile);
  cmd->add_option("--validation-data", options->validation_folder,
                  "with --data: annotated scans to validate on (default: every fifth of --data)");
  cmd->add_option("--mix-phantoms", options->mixed_phantoms, "with --data: phantoms trained on beside it")
      ->check(CLI::Range(0, 100000));
  return [options, families]() {
    options->families.clear();
    std::string family_list;
    for (const std::string& name : *families) {
      options->families.push_back(parse_family(name));
      family_list += (family_list.empty() ? "" : ",") + name;
    }
    options->progress = [](const std::string& line) {
      std::printf("%s\n", line.c_str());
      std::fflush(stdout);
    };
    const TrainingSummary summary = train_landmark_network(*options);
    // The sidecar records how the weights were made, so that they can be made again.
    std::string command = "cleftplate train -o " + options->output + " --seed " + std::to_string(options->seed);
    if (options->data_folder.empty())
      command += " --scans " + std::to_string(options->train_scans) + " --validation " + std::to_string(options->validation_scans) +
                 " --min-triangles " + std::to_string(options->min_triangles) + " --max-triangles " +
                 std::to_string(options->max_triangles) + " --families " + family_list;
    else
      command += " --data " + options->data_folder +
                 (options->validation_folder.empty() ? "" : " --validation-data " + options->validation_folder) +
                 (options->mixed_phantoms > 0 ? " --mix-phantoms " + std::to_string(options->mixed_phantoms) : "");
    if (!options->fine_tune_from.empty()) command += " --fine-tune " + options->fine_tune_from;
    char rate[32];
    if (options->warp_fraction > 0) {
      std::snprintf(rate, sizeof rate, "%g", options->warp_fraction);
      command += std::string(" --warp ") + rate;
    }
    std::snprintf(rate, sizeof rate, "%g", options->learning_rate);
    command += " --epochs " + std::to_string(options->epochs) + " --learning-rate " + rate + " --halving " +
               std::to_string(options->halving_epochs) + " --width " + std::to_string(options->width) + " --blocks " +
               std::to_string(options->blocks) + " --local-width " + std::to_string(options->local_width) +
               " --local-blocks " + std::to_string(options->local_blocks) + " --threads " + std::to_string(options->threads);
    nlohmann::json sidecar = {
        {"command", command},
        {"seed", options->seed},
        {"phantom_generator_version", kPhantomGeneratorVersion},
        {"sculpted_generator_version", kSculptedGeneratorVersion},
        {"data", options->data_folder.empty() ? "phantoms" : options->data_folder},
        {"families", *families},
        {"warp_fraction", options->warp_fraction},
        {"epochs", summary.epochs},
        {"validation", {{"stage1_mean_error_mm", summary.stage1_error},
                        {"stage2_mean_error_mm", summary.stage2_error},
                        {"local_mean_error_mm", summary.local_error},
                        {"type_side_accuracy", summary.type_accuracy}}},
        {"seconds", summary.seconds},
        {"resumed_after_epoch", summary.resumed_after},
    };
    if (!options->fine_tune_from.empty() && summary.before_local_error >= 0)
      sidecar["validation_before_fine_tuning"] = {{"stage2_mean_error_mm", summary.before_stage2_error},
                                                  {"local_mean_error_mm", summary.before_local_error},
                                                  {"type_side_accuracy", summary.before_type_accuracy}};
    std::filesystem::path sidecar_path(options->output);
    sidecar_path.replace_extension(".json");
    write_file_atomically(sidecar_path.string(), sidecar.dump(2) + "\n");
    if (summary.before_local_error >= 0)
      std::printf("before fine-tuning: validation: mean error %.2f mm (stage 2 %.2f mm), type+side %.1f%%\n",
                  summary.before_local_error, summary.before_stage2_error, 100 * summary.before_type_accuracy);
    std::printf("%s: trained in %.0f s; validation: mean error %.2f mm (stage 2 %.2f mm), type+side %.1f%%; sidecar %s\n",
                options->output.c_str(), summary.seconds, summary.local_error, summary.stage2_error, 100 * summary.type_accuracy,
                sidecar_path.string().c_str());
    return kSuccess;
  };
}

}  // namespace cleftplate::app
