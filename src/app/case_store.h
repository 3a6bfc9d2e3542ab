#pragma once
// The web GUI's case store: one SQLite database plus files under a data directory.
//
//   DATA/cleftplate.sqlite            cases, scans, designs
//   DATA/scans/<id>/<name>            an uploaded scan, as uploaded
//   DATA/designs/<id>/                plate.stl, report.json, report.html, view.json of a design
//
// A design is never changed once it has run: a new set of parameters is a new design (the next
// version of its case), and the old ones stay. Every method is safe to call from several threads.
#include <nlohmann/json.hpp>

#include <cstdint>
#include <filesystem>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

struct sqlite3;

namespace cleftplate::app {

struct CaseRecord {
  int64_t id = 0;
  std::string pseudonym;   // never the patient's name: the clinic's own code for the case
  std::string notes;
  std::string cleft_type;  // as the clinician recorded it ("" = not given): uclp, bclp, cp, prs
  std::string created;     // UTC, ISO 8601
};

struct ScanRecord {
  int64_t id = 0, case_id = 0;
  std::string filename;    // as uploaded (its name only, for display)
  std::filesystem::path path;
  int64_t bytes = 0;
  int vertices = 0, triangles = 0;
  std::string created;
};

/// queued → running → done (a plate was designed; it may still fail its checks) or failed (no plate).
enum class DesignStatus { Queued, Running, Done, Failed };
const char* status_name(DesignStatus status);

struct DesignRecord {
  int64_t id = 0, case_id = 0, scan_id = 0;
  int version = 0;             // 1, 2, … within its case
  nlohmann::json parameters;   // as asked, validated
  DesignStatus status = DesignStatus::Queued;
  double progress = 0;         // 0…1
  std::string stage;           // the last progress line
  std::string error;           // why it failed
  nlohmann::json report;       // report.json once done, else null
  std::string created, finished;
};

class CaseStore {
public:
  /// Opens (or creates) the store in `data_dir`. Throws InputError when the directory cannot be
  /// used. Designs left queued or running by an earlier server are queued again.
  explicit CaseStore(const std::filesystem::path& data_dir);
  ~CaseStore();
  CaseStore(const CaseStore&) = delete;
  CaseStore& operator=(const CaseStore&) = delete;

  CaseRecord create_case(const std::string& pseudonym, const std::string& notes, const std::string& cleft_type);
  std::vector<CaseRecord> cases() const;
  std::optional<CaseRecord> find_case(int64_t id) const;

  /// Stores the uploaded bytes of a scan that has already been read successfully.
  ScanRecord add_scan(int64_t case_id, const std::string& filename, const std::string& bytes, int vertices, int triangles);
  std::vector<ScanRecord> scans(int64_t case_id) const;
  std::optional<ScanRecord> find_scan(int64_t id) const;

  DesignRecord create_design(int64_t case_id, int64_t scan_id, const nlohmann::json& parameters);
  void set_running(int64_t id);
  void set_progress(int64_t id, double progress, const std::string& stage);
  void set_done(int64_t id, const nlohmann::json& report);
  void set_failed(int64_t id, const std::string& error);
  std::vector<DesignRecord> designs(int64_t case_id) const;
  std::optional<DesignRecord> find_design(int64_t id) const;
  /// The designs waiting to run, oldest first.
  std::vector<int64_t> queued_designs() const;

  std::filesystem::path design_dir(int64_t id) const;
  const std::filesystem::path& data_dir() const { return data_dir_; }

private:
  std::filesystem::path data_dir_;
  sqlite3* db_ = nullptr;
  mutable std::mutex mutex_;
};

nlohmann::json to_json(const CaseRecord& record);
nlohmann::json to_json(const ScanRecord& record);
nlohmann::json to_json(const DesignRecord& record);

}  // namespace cleftplate::app
