// `cleftplate batch`: a plate for every scan of a folder, in parallel, with a summary table.
#include "app/commands.h"
#include "landmarks/landmarker.h"
#include "mesh/error.h"
#include "mesh/io.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <mutex>
#include <sstream>
#include <thread>

namespace cleftplate::app {
namespace {

struct Row {
  std::string file, type, side, error;
  bool designed = false, valid = false;
  double fit_median = 0, fit_p95 = 0, seconds = 0;
};

std::string csv_field(const std::string& text) {
  if (text.find_first_of(",\"\n") == std::string::npos) return text;
  std::string quoted = "\"";
  for (char c : text) quoted += c == '"' ? std::string("\"\"") : std::string(1, c);
  return quoted + "\"";
}

}  // namespace

Command add_batch_command(CLI::App& app) {
  struct Arguments : DesignArguments {
    std::string input, output;
    int jobs = 0;
  };
  auto args = std::make_shared<Arguments>();
  CLI::App* cmd = app.add_subcommand("batch", "Design a plate for every scan in a folder: one folder of outputs per scan, "
                                              "summary.csv and summary.json.");
  cmd->add_option("INDIR", args->input, "folder of scans (STL, PLY, OBJ, OFF)")->required()->check(CLI::ExistingDirectory);
  cmd->add_option("-o,--output", args->output, "output folder")->required();
  cmd->add_option("--jobs", args->jobs, "scans designed at once (default: one per core)")->check(CLI::Range(1, 64));
  add_design_options(cmd, *args);
  return [args]() {
    std::vector<std::string> scans;
    for (const auto& entry : std::filesystem::directory_iterator(args->input)) {
      std::string ext = entry.path().extension().string();
      std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
      if (entry.is_regular_file() && (ext == ".stl" || ext == ".ply" || ext == ".obj" || ext == ".off"))
        scans.push_back(entry.path().string());
    }
    std::sort(scans.begin(), scans.end());
    if (scans.empty()) throw InputError("'" + args->input + "' holds no scan (.stl, .ply, .obj, .off)");
    std::filesystem::create_directories(args->output);

    const int jobs = args->jobs > 0 ? args->jobs : std::max(1u, std::thread::hardware_concurrency());
    std::vector<Row> rows(scans.size());
    std::atomic<size_t> next{0};
    std::atomic<int> finished{0};
    std::mutex print;
    const auto start = std::chrono::steady_clock::now();
    auto work = [&] {
      set_single_threaded_kernels();  // the parallelism is across scans
      for (size_t i = next++; i < scans.size(); i = next++) {
        Row& row = rows[i];
        const std::filesystem::path path(scans[i]);
        row.file = path.filename().string();
        const auto t0 = std::chrono::steady_clock::now();
        try {
          const nlohmann::json report =
              design_one(*args, scans[i], "", (std::filesystem::path(args->output) / path.stem()).string(), nullptr);
          row.designed = true;
          row.type = report["cleft"]["type"].get<std::string>();
          row.side = report["cleft"]["side"].is_string() ? report["cleft"]["side"].get<std::string>() : "";
          row.valid = report["plate"]["printable"].get<bool>();
          row.fit_median = report["plate"]["fit_mm"]["median"].get<double>();
          row.fit_p95 = report["plate"]["fit_mm"]["p95"].get<double>();
          if (!row.valid) row.error = "not printable";
        } catch (const std::exception& e) {
          // One scan's failure is reported in its row; the others go on.
          row.error = e.what();
        }
        row.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        std::lock_guard lock(print);
        std::printf("[%d/%zu] %s: %s (%.1f s)\n", ++finished, scans.size(), row.file.c_str(),
                    row.designed ? (row.valid ? ("printable, " + row.type + (row.side.empty() ? "" : "-" + row.side)).c_str()
                                              : "NOT printable")
                                 : ("failed: " + row.error).c_str(),
                    row.seconds);
        std::fflush(stdout);
      }
    };
    std::vector<std::thread> pool;
    for (int j = 0; j < std::min<int>(jobs, static_cast<int>(scans.size())); ++j) pool.emplace_back(work);
    for (auto& t : pool) t.join();

    std::ostringstream csv;
    csv << "file,type,side,valid,fit_median_mm,fit_p95_mm,time_s,error\n";
    nlohmann::json summary = nlohmann::json::array();
    int failed = 0, invalid = 0;
    for (const Row& r : rows) {
      failed += !r.designed;
      invalid += r.designed && !r.valid;
      char numbers[128];
      std::snprintf(numbers, sizeof numbers, "%.3f,%.3f,%.2f", r.fit_median, r.fit_p95, r.seconds);
      csv << csv_field(r.file) << ',' << r.type << ',' << r.side << ',' << (r.valid ? "yes" : "no") << ','
          << (r.designed ? std::string(numbers) : ",," + std::to_string(r.seconds).substr(0, 5)) << ',' << csv_field(r.error) << '\n';
      nlohmann::json j = {{"file", r.file}, {"valid", r.valid}, {"time_s", r.seconds}, {"error", r.error.empty() ? nlohmann::json(nullptr) : nlohmann::json(r.error)}};
      j["type"] = r.designed ? nlohmann::json(r.type) : nlohmann::json(nullptr);
      j["side"] = r.side.empty() ? nlohmann::json(nullptr) : nlohmann::json(r.side);
      j["fit_mm"] = r.designed ? nlohmann::json{{"median", r.fit_median}, {"p95", r.fit_p95}} : nlohmann::json(nullptr);
      summary.push_back(j);
    }
    write_file_atomically(args->output + "/summary.csv", csv.str());
    write_file_atomically(args->output + "/summary.json", nlohmann::json{{"scans", summary}}.dump(2) + "\n");
    const double total = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    std::printf("%zu scans in %.1f s: %zu printable, %d not printable, %d failed; summary in %s/summary.csv\n", scans.size(),
                total, scans.size() - failed - invalid, invalid, failed, args->output.c_str());
    return failed > 0 ? kInputError : invalid > 0 ? kNotPrintable : kSuccess;
  };
}

}  // namespace cleftplate::app
