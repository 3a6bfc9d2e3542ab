#pragma once
// `cleftplate serve`: the clinicians' web GUI. A REST API over the case store (app/case_store.h),
// designs run by a bounded pool of workers, and the front end (web/, built by vite) as static files.
//
//   GET  /api/health                          version, workers, queued designs
//   GET  /api/annotations                     how many scans have reviewed landmarks, and the commands
//                                             that export them and fine-tune the network on them
//   GET  /api/cases                           every case, with its counts of scans and designs
//   POST /api/cases                           {pseudonym, notes?, cleft_type?} → the case (201)
//   GET  /api/cases/{id}                      the case with its scans and designs
//   POST /api/cases/{id}/scans                multipart, field "scan" (STL, PLY, OBJ, OFF) → the scan (201)
//   GET  /api/scans/{id}/view.json            the scan as the 3D view draws it
//   POST /api/scans/{id}/landmarks            the network's landmarks for review (as `cleftplate landmarks`
//                                             writes them, with "jaw": false and "why" when it does not
//                                             recognise the scan, and "unsure": true when only the type
//                                             is unclear)
//   POST /api/cases/{id}/designs              {scan_id, parameters{…}} → the queued design (202); the
//                                             parameters may carry reviewed "landmarks" {name: [x, y, z]}
//                                             (the scan's units; the network gives the rest) and the
//                                             "landmark_review" {name: {source, moved_mm, …}}, kept in the report
//   GET  /api/designs/{id}                    status, progress, stage, result or error
//   GET  /api/designs/{id}/{plate.stl,report.json,report.html,view.json}
//
// Errors are JSON {"error": "…"} with a 4xx status for the client's mistakes (413 for an upload
// over the size limit) and 5xx only for the server's own. When a token is set, every /api request
// must carry it, as "Authorization: Bearer TOKEN" or "?token=TOKEN".
#include <cstddef>
#include <filesystem>
#include <memory>
#include <string>

namespace cleftplate::app {

struct ServerOptions {
  std::string host = "127.0.0.1";  // the interface to listen on
  int port = 8080;                 // 0 = any free port
  std::filesystem::path data_dir;  // the case store
  std::filesystem::path web_dir;   // the built front end (web/dist); "" = API only
  std::string token;               // "" = no token asked
  int workers = 1;                 // designs run at once
  int max_queued = 32;             // designs waiting beyond that are refused (503)
  size_t max_upload_bytes = 256u << 20;  // a larger upload gets 413
  std::string network;             // landmark network weights ("" = the shipped ones)
};

/// True for the loopback interface (127.0.0.0/8, ::1, localhost).
bool is_loopback(const std::string& host);

/// The default data directory: $XDG_DATA_HOME/cleftplate, else ~/.local/share/cleftplate.
std::filesystem::path default_data_dir();

/// A random token of 32 hex digits, from the system's entropy.
std::string random_token();

class DesignServer {
public:
  /// Opens the case store, starts the workers and queues again what an earlier server left.
  /// Throws InputError when the data directory cannot be used.
  explicit DesignServer(ServerOptions options);
  ~DesignServer();
  DesignServer(const DesignServer&) = delete;
  DesignServer& operator=(const DesignServer&) = delete;

  /// Binds the socket; returns the port (useful with port 0). Throws InputError when it cannot.
  int bind();
  /// Serves until stop(); returns once the server has stopped.
  void run();
  /// Stops listening (from any thread). Designs that are running finish first, in the destructor.
  void stop();

private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace cleftplate::app
