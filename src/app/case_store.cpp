#include "app/case_store.h"

#include "mesh/error.h"
#include "mesh/io.h"

#include <sqlite3.h>

#include <cassert>
#include <chrono>
#include <ctime>

namespace cleftplate::app {
namespace {

const char* kSchema = R"SQL(
CREATE TABLE IF NOT EXISTS cases (
  id INTEGER PRIMARY KEY, pseudonym TEXT NOT NULL, notes TEXT NOT NULL, cleft_type TEXT NOT NULL,
  created TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS scans (
  id INTEGER PRIMARY KEY, case_id INTEGER NOT NULL REFERENCES cases(id), filename TEXT NOT NULL,
  path TEXT NOT NULL, bytes INTEGER NOT NULL, vertices INTEGER NOT NULL, triangles INTEGER NOT NULL,
  created TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS designs (
  id INTEGER PRIMARY KEY, case_id INTEGER NOT NULL REFERENCES cases(id),
  scan_id INTEGER NOT NULL REFERENCES scans(id), version INTEGER NOT NULL, parameters TEXT NOT NULL,
  status TEXT NOT NULL, progress REAL NOT NULL, stage TEXT NOT NULL, error TEXT NOT NULL,
  report TEXT, created TEXT NOT NULL, finished TEXT NOT NULL);
)SQL";

std::string now_utc() {
  const std::time_t t = std::chrono::system_clock::to_time_t(std::chrono::system_clock::now());
  std::tm tm{};
  gmtime_r(&t, &tm);
  char text[32];
  std::strftime(text, sizeof text, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return text;
}

/// One prepared statement, bound by position (1-based), finalized on scope exit.
class Statement {
public:
  Statement(sqlite3* db, const char* sql) : db_(db) {
    if (sqlite3_prepare_v2(db, sql, -1, &stmt_, nullptr) != SQLITE_OK) fail();
  }
  ~Statement() { sqlite3_finalize(stmt_); }
  Statement(const Statement&) = delete;
  Statement& operator=(const Statement&) = delete;

  Statement& bind(int i, int64_t v) { return check(sqlite3_bind_int64(stmt_, i, v)); }
  Statement& bind(int i, double v) { return check(sqlite3_bind_double(stmt_, i, v)); }
  Statement& bind(int i, const std::string& v) {
    return check(sqlite3_bind_text(stmt_, i, v.data(), static_cast<int>(v.size()), SQLITE_TRANSIENT));
  }
  Statement& bind_null(int i) { return check(sqlite3_bind_null(stmt_, i)); }

  /// Steps once: true while there is a row to read.
  bool step() {
    const int rc = sqlite3_step(stmt_);
    if (rc == SQLITE_ROW) return true;
    if (rc != SQLITE_DONE) fail();
    return false;
  }
  int64_t integer(int c) const { return sqlite3_column_int64(stmt_, c); }
  double real(int c) const { return sqlite3_column_double(stmt_, c); }
  bool is_null(int c) const { return sqlite3_column_type(stmt_, c) == SQLITE_NULL; }
  std::string text(int c) const {
    const auto* p = reinterpret_cast<const char*>(sqlite3_column_text(stmt_, c));
    return p ? std::string(p, sqlite3_column_bytes(stmt_, c)) : std::string();
  }

private:
  Statement& check(int rc) {
    if (rc != SQLITE_OK) fail();
    return *this;
  }
  [[noreturn]] void fail() const { throw std::runtime_error(std::string("case store: ") + sqlite3_errmsg(db_)); }
  sqlite3* db_;
  sqlite3_stmt* stmt_ = nullptr;
};

/// The rows `sql` selects for `key` (its one parameter), each read by `read`.
template <typename Read>
auto select_rows(sqlite3* db, const std::string& sql, int64_t key, Read read) {
  Statement s(db, sql.c_str());
  s.bind(1, key);
  std::vector<decltype(read(s))> rows;
  while (s.step()) rows.push_back(read(s));
  return rows;
}

/// The row with this id, if there is one.
template <typename Read>
auto select_row(sqlite3* db, const std::string& sql, int64_t id, Read read) {
  auto rows = select_rows(db, sql, id, read);
  return rows.empty() ? std::nullopt : std::optional(std::move(rows.front()));
}

/// Runs `body` in one transaction: all of its writes land, or none.
template <typename Body>
void in_transaction(sqlite3* db, Body body) {
  Statement(db, "BEGIN IMMEDIATE").step();
  try {
    body();
    Statement(db, "COMMIT").step();
  } catch (...) {
    Statement(db, "ROLLBACK").step();
    throw;
  }
}

CaseRecord read_case(const Statement& s) {
  return CaseRecord{s.integer(0), s.text(1), s.text(2), s.text(3), s.text(4)};
}

ScanRecord read_scan(const Statement& s) {
  return ScanRecord{s.integer(0), s.integer(1), s.text(2), s.text(3), s.integer(4),
                    static_cast<int>(s.integer(5)), static_cast<int>(s.integer(6)), s.text(7)};
}

DesignStatus parse_status(const std::string& name) {
  for (DesignStatus s : {DesignStatus::Queued, DesignStatus::Running, DesignStatus::Done, DesignStatus::Failed})
    if (name == status_name(s)) return s;
  throw std::runtime_error("case store: unknown design status '" + name + "'");
}

DesignRecord read_design(const Statement& s) {
  DesignRecord d;
  d.id = s.integer(0);
  d.case_id = s.integer(1);
  d.scan_id = s.integer(2);
  d.version = static_cast<int>(s.integer(3));
  d.parameters = nlohmann::json::parse(s.text(4));
  d.status = parse_status(s.text(5));
  d.progress = s.real(6);
  d.stage = s.text(7);
  d.error = s.text(8);
  if (!s.is_null(9)) d.report = nlohmann::json::parse(s.text(9));
  d.created = s.text(10);
  d.finished = s.text(11);
  return d;
}

constexpr const char* kCaseColumns = "SELECT id, pseudonym, notes, cleft_type, created FROM cases";
constexpr const char* kScanColumns = "SELECT id, case_id, filename, path, bytes, vertices, triangles, created FROM scans";
constexpr const char* kDesignColumns =
    "SELECT id, case_id, scan_id, version, parameters, status, progress, stage, error, report, created, finished FROM designs";

/// The file name kept on disk: the upload's extension (lower case) on a fixed stem, so that no
/// uploaded name ever becomes a path.
std::string stored_name(const std::string& filename) {
  std::string ext = std::filesystem::path(filename).extension().string();
  for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  if (ext != ".stl" && ext != ".ply" && ext != ".obj" && ext != ".off") ext = ".stl";
  return "scan" + ext;
}

}  // namespace

const char* status_name(DesignStatus status) {
  switch (status) {
  case DesignStatus::Queued: return "queued";
  case DesignStatus::Running: return "running";
  case DesignStatus::Done: return "done";
  case DesignStatus::Failed: return "failed";
  }
  return "?";
}

CaseStore::CaseStore(const std::filesystem::path& data_dir) : data_dir_(data_dir) {
  std::error_code ec;
  std::filesystem::create_directories(data_dir_ / "scans", ec);
  std::filesystem::create_directories(data_dir_ / "designs", ec);
  if (ec) throw InputError("cannot use the data directory '" + data_dir_.string() + "': " + ec.message());
  const std::string file = (data_dir_ / "cleftplate.sqlite").string();
  if (sqlite3_open_v2(file.c_str(), &db_, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE | SQLITE_OPEN_FULLMUTEX, nullptr) !=
      SQLITE_OK) {
    const std::string why = db_ ? sqlite3_errmsg(db_) : "out of memory";
    sqlite3_close(db_);
    throw InputError("cannot open the case store '" + file + "': " + why);
  }
  sqlite3_busy_timeout(db_, 5000);
  char* message = nullptr;
  if (sqlite3_exec(db_, kSchema, nullptr, nullptr, &message) != SQLITE_OK) {
    const std::string why = message ? message : "unknown";
    sqlite3_free(message);
    sqlite3_close(db_);
    throw InputError("cannot set up the case store '" + file + "': " + why);
  }
  // A design that was running when the last server stopped has no outputs: it runs again.
  Statement(db_, "UPDATE designs SET status = 'queued', progress = 0, stage = '' WHERE status = 'running'").step();
}

CaseStore::~CaseStore() { sqlite3_close(db_); }

CaseRecord CaseStore::create_case(const std::string& pseudonym, const std::string& notes, const std::string& cleft_type) {
  std::lock_guard lock(mutex_);
  CaseRecord record{0, pseudonym, notes, cleft_type, now_utc()};
  Statement(db_, "INSERT INTO cases (pseudonym, notes, cleft_type, created) VALUES (?, ?, ?, ?)")
      .bind(1, pseudonym).bind(2, notes).bind(3, cleft_type).bind(4, record.created).step();
  record.id = sqlite3_last_insert_rowid(db_);
  return record;
}

std::vector<CaseRecord> CaseStore::cases() const {
  std::lock_guard lock(mutex_);
  return select_rows(db_, std::string(kCaseColumns) + " WHERE id > ? ORDER BY id", 0, read_case);
}

std::optional<CaseRecord> CaseStore::find_case(int64_t id) const {
  std::lock_guard lock(mutex_);
  return select_row(db_, std::string(kCaseColumns) + " WHERE id = ?", id, read_case);
}

ScanRecord CaseStore::add_scan(int64_t case_id, const std::string& filename, const std::string& bytes, int vertices,
                               int triangles) {
  std::lock_guard lock(mutex_);
  ScanRecord record{0, case_id, std::filesystem::path(filename).filename().string(), {}, static_cast<int64_t>(bytes.size()),
                    vertices, triangles, now_utc()};
  in_transaction(db_, [&] {
    Statement(db_, "INSERT INTO scans (case_id, filename, path, bytes, vertices, triangles, created) VALUES (?, ?, '', ?, ?, ?, ?)")
        .bind(1, case_id).bind(2, record.filename).bind(3, record.bytes).bind(4, static_cast<int64_t>(vertices))
        .bind(5, static_cast<int64_t>(triangles)).bind(6, record.created).step();
    record.id = sqlite3_last_insert_rowid(db_);
    const std::filesystem::path dir = data_dir_ / "scans" / std::to_string(record.id);
    std::filesystem::create_directories(dir);
    record.path = dir / stored_name(filename);
    write_file_atomically(record.path.string(), bytes);
    Statement(db_, "UPDATE scans SET path = ? WHERE id = ?").bind(1, record.path.string()).bind(2, record.id).step();
  });
  return record;
}

std::vector<ScanRecord> CaseStore::scans(int64_t case_id) const {
  std::lock_guard lock(mutex_);
  return select_rows(db_, std::string(kScanColumns) + " WHERE case_id = ? ORDER BY id", case_id, read_scan);
}

std::optional<ScanRecord> CaseStore::find_scan(int64_t id) const {
  std::lock_guard lock(mutex_);
  return select_row(db_, std::string(kScanColumns) + " WHERE id = ?", id, read_scan);
}

DesignRecord CaseStore::create_design(int64_t case_id, int64_t scan_id, const nlohmann::json& parameters) {
  std::lock_guard lock(mutex_);
  DesignRecord record;
  record.case_id = case_id;
  record.scan_id = scan_id;
  record.parameters = parameters;
  record.created = now_utc();
  in_transaction(db_, [&] {
    Statement count(db_, "SELECT COALESCE(MAX(version), 0) FROM designs WHERE case_id = ?");
    count.bind(1, case_id).step();
    record.version = static_cast<int>(count.integer(0)) + 1;
    Statement(db_,
              "INSERT INTO designs (case_id, scan_id, version, parameters, status, progress, stage, error, report, created, finished) "
              "VALUES (?, ?, ?, ?, 'queued', 0, '', '', NULL, ?, '')")
        .bind(1, case_id).bind(2, scan_id).bind(3, static_cast<int64_t>(record.version)).bind(4, parameters.dump())
        .bind(5, record.created).step();
    record.id = sqlite3_last_insert_rowid(db_);
  });
  return record;
}

void CaseStore::set_running(int64_t id) {
  std::lock_guard lock(mutex_);
  Statement(db_, "UPDATE designs SET status = 'running', progress = 0 WHERE id = ?").bind(1, id).step();
}

void CaseStore::set_progress(int64_t id, double progress, const std::string& stage) {
  std::lock_guard lock(mutex_);
  Statement(db_, "UPDATE designs SET progress = ?, stage = ? WHERE id = ?").bind(1, progress).bind(2, stage).bind(3, id).step();
}

void CaseStore::set_done(int64_t id, const nlohmann::json& report) {
  std::lock_guard lock(mutex_);
  Statement(db_, "UPDATE designs SET status = 'done', progress = 1, report = ?, finished = ? WHERE id = ?")
      .bind(1, report.dump()).bind(2, now_utc()).bind(3, id).step();
}

void CaseStore::set_failed(int64_t id, const std::string& error) {
  std::lock_guard lock(mutex_);
  Statement(db_, "UPDATE designs SET status = 'failed', error = ?, finished = ? WHERE id = ?")
      .bind(1, error).bind(2, now_utc()).bind(3, id).step();
}

std::vector<DesignRecord> CaseStore::designs(int64_t case_id) const {
  std::lock_guard lock(mutex_);
  return select_rows(db_, std::string(kDesignColumns) + " WHERE case_id = ? ORDER BY version", case_id, read_design);
}

std::optional<DesignRecord> CaseStore::find_design(int64_t id) const {
  std::lock_guard lock(mutex_);
  return select_row(db_, std::string(kDesignColumns) + " WHERE id = ?", id, read_design);
}

std::vector<int64_t> CaseStore::queued_designs() const {
  std::lock_guard lock(mutex_);
  return select_rows(db_, "SELECT id FROM designs WHERE status = 'queued' AND id > ? ORDER BY id", 0,
                     [](const Statement& s) { return s.integer(0); });
}

std::filesystem::path CaseStore::design_dir(int64_t id) const { return data_dir_ / "designs" / std::to_string(id); }

nlohmann::json to_json(const CaseRecord& r) {
  return {{"id", r.id}, {"pseudonym", r.pseudonym}, {"notes", r.notes}, {"cleft_type", r.cleft_type}, {"created", r.created}};
}

nlohmann::json to_json(const ScanRecord& r) {
  return {{"id", r.id},        {"case_id", r.case_id},     {"filename", r.filename}, {"bytes", r.bytes},
          {"vertices", r.vertices}, {"triangles", r.triangles}, {"created", r.created}};
}

nlohmann::json to_json(const DesignRecord& r) {
  nlohmann::json j = {{"id", r.id},           {"case_id", r.case_id},   {"scan_id", r.scan_id},
                      {"version", r.version}, {"parameters", r.parameters}, {"status", status_name(r.status)},
                      {"progress", r.progress}, {"stage", r.stage},     {"created", r.created}};
  if (!r.finished.empty()) j["finished"] = r.finished;
  if (r.status == DesignStatus::Failed) j["error"] = r.error;
  if (!r.report.is_null()) {
    // What the GUI lists; the whole report is one download away.
    const auto& plate = r.report["plate"];
    j["result"] = {{"printable", plate["printable"]},
                   {"closed", plate["closed"]},
                   {"manifold", plate["manifold"]},
                   {"self_intersections", plate["self_intersections"]},
                   {"thickness_mm", plate["thickness_mm"]},
                   {"fit_mm", plate["fit_mm"]},
                   {"volume_mm3", plate["volume_mm3"]},
                   {"problems", plate["problems"]},
                   {"cleft", r.report["cleft"]},
                   {"timings_s", r.report["timings_s"]},
                   {"warnings", r.report["warnings"]}};
  }
  return j;
}

}  // namespace cleftplate::app
