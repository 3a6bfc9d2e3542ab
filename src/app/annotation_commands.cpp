// `cleftplate export-annotations`: the landmark sets a clinic reviewed in the GUI, with their
// scans, as annotated scans for `cleftplate train --data` (and for research).
#include "app/case_store.h"
#include "app/commands.h"
#include "app/server.h"
#include "mesh/error.h"
#include "mesh/io.h"

#include <cstdio>
#include <filesystem>
#include <map>
#include <memory>

namespace cleftplate::app {
namespace {

/// The CleftMeter point file of a landmark set (labels after Seckel et al. 1995; the reader tells
/// the sides apart from the scan), or "" for a bilateral cleft, which that format cannot hold.
std::string cleftmeter_text(const nlohmann::json& landmarks, const std::string& type) {
  if (type == "bclp") return "";
  std::string text = "[POINTS]\n";
  const auto point = [&](const char* label, const std::string& name) {
    if (!landmarks.contains(name)) return;
    const auto& p = landmarks[name];
    char line[160];
    std::snprintf(line, sizeof line, "%s\t%.6f\t%.6f\t%.6f\n", label, p[0].get<double>(), p[1].get<double>(), p[2].get<double>());
    text += line;
  };
  point("I", "incisal");
  point("T", "tuberosity_left");
  point("T'", "tuberosity_right");
  point("C", "canine_left");
  point("C'", "canine_right");
  for (const char* side : {"left", "right"}) {
    point("P", std::string("cleft_") + side + "_medial");
    point("P'", std::string("cleft_") + side + "_lateral");
  }
  return text;
}

}  // namespace

Command add_export_annotations_command(CLI::App& app) {
  struct Arguments {
    std::string data_dir, output;
  };
  auto args = std::make_shared<Arguments>();
  CLI::App* cmd = app.add_subcommand(
      "export-annotations", "Write the landmark sets reviewed in the GUI, with their scans, as annotated scans.");
  cmd->add_option("-o,--output", args->output, "folder to write NAME.<scan>, NAME.json and NAME.txt (CleftMeter) into")
      ->required();
  cmd->add_option("--data-dir", args->data_dir, "the GUI's case store (default: that of cleftplate serve)");
  return [args]() {
    const std::filesystem::path dir = args->data_dir.empty() ? default_data_dir() : std::filesystem::path(args->data_dir);
    if (!std::filesystem::exists(dir / "cleftplate.sqlite"))
      throw InputError("'" + dir.string() + "' holds no case store (cleftplate.sqlite)");
    const CaseStore store(dir);
    std::filesystem::create_directories(args->output);
    int written = 0;
    for (const CaseRecord& c : store.cases()) {
      // Of each scan, the last design made from reviewed landmarks: the set the clinic settled on.
      std::map<int64_t, DesignRecord> latest;
      for (const DesignRecord& d : store.designs(c.id))
        if (d.status == DesignStatus::Done && !d.parameters.value("landmarks", nlohmann::json::object()).empty())
          latest[d.scan_id] = d;
      for (const auto& [scan_id, d] : latest) {
        const auto scan = store.find_scan(scan_id);
        if (!scan) continue;
        const std::string name = safe_file_stem(c.pseudonym) + "-scan" + std::to_string(scan_id);
        const std::filesystem::path stem = std::filesystem::path(args->output) / name;
        std::filesystem::copy_file(scan->path, stem.string() + scan->path.extension().string(),
                                   std::filesystem::copy_options::overwrite_existing);
        // The landmarks the design used (the reviewed ones, and the network's where the set had
        // none), in the scan's units, and who placed each.
        const nlohmann::json& report = d.report;
        nlohmann::json annotation = {{"landmarks", report["landmarks"]},
                                     {"cleft", {{"type", report["cleft"]["type"]}, {"side", report["cleft"]["side"]}}},
                                     {"landmark_sources", report.value("landmark_sources", nlohmann::json::object())},
                                     {"landmark_review", report.value("landmark_review", nlohmann::json::object())},
                                     {"case", c.pseudonym},
                                     {"design_version", d.version}};
        write_file_atomically(stem.string() + ".json", annotation.dump(1) + "\n");
        const std::string points = cleftmeter_text(report["landmarks"], report["cleft"]["type"].get<std::string>());
        if (!points.empty()) write_file_atomically(stem.string() + ".txt", points);
        ++written;
      }
    }
    std::printf("%d annotated scan%s in %s\n", written, written == 1 ? "" : "s", args->output.c_str());
    return kSuccess;
  };
}

}  // namespace cleftplate::app
