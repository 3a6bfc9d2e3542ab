#include "app/server.h"

#include "app/case_store.h"
#include "app/commands.h"
#include "app/report.h"
#include "landmarks/landmarker.h"
#include "pipeline/design.h"
#include "mesh/error.h"
#include "mesh/io.h"
#include "mesh/units.h"

#include <httplib.h>

#include <algorithm>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <cstdlib>
#include <deque>
#include <functional>
#include <fstream>
#include <random>
#include <set>
#include <sstream>
#include <thread>

#ifndef CLEFTPLATE_VERSION
#define CLEFTPLATE_VERSION "0.0.0"
#endif

namespace cleftplate::app {
namespace {

void send_json(httplib::Response& res, int status, const nlohmann::json& body) {
  res.status = status;
  res.set_content(body.dump(), "application/json");
}

void send_error(httplib::Response& res, int status, const std::string& message) {
  send_json(res, status, {{"error", message}});
}

/// A client's mistake, answered with `status` and the message.
struct RequestError : std::runtime_error {
  RequestError(int status, const std::string& message) : std::runtime_error(message), status(status) {}
  int status;
};

/// The id in the path (the route's first group).
int64_t id_of(const httplib::Request& req) { return std::stoll(req.matches[1].str()); }

nlohmann::json json_body(const httplib::Request& req) {
  nlohmann::json body = nlohmann::json::parse(req.body, nullptr, false);
  if (body.is_discarded() || !body.is_object()) throw RequestError(400, "the request body must be a JSON object");
  return body;
}

/// The `units` a request names: one of the command line's `--units`.
std::string checked_units(const nlohmann::json& units) {
  const auto& names = unit_names();
  if (units.is_string() && std::find(names.begin(), names.end(), units.get<std::string>()) != names.end())
    return units.get<std::string>();
  throw RequestError(400, "'units' cannot be " + units.dump() + ": use " + unit_list());
}

/// The design parameters the GUI may set, checked, with every default filled in.
nlohmann::json checked_parameters(const nlohmann::json& asked) {
  if (!asked.is_object()) throw RequestError(400, "'parameters' must be a JSON object");
  nlohmann::json p = {{"type", "auto"},       {"side", "auto"},          {"buccal_extension", 0.0}, {"thickness", 2.0},
                      {"include_premaxilla", false}, {"follow_hollows", false}, {"nasal_stent", false}, {"stent_side", "cleft"},
                      {"units", "auto"}, {"landmarks", nlohmann::json::object()},
                      {"landmark_review", nlohmann::json::object()}};
  for (const auto& [key, value] : asked.items()) {
    if (!p.contains(key)) throw RequestError(400, "unknown design parameter '" + key + "'");
    if (value.type() != p[key].type() && !(value.is_number() && p[key].is_number()))
      throw RequestError(400, "design parameter '" + key + "' has the wrong type");
    p[key] = value;
  }
  auto one_of = [&](const char* key, std::initializer_list<const char*> names) {
    for (const char* name : names)
      if (p[key] == name) return;
    throw RequestError(400, std::string("design parameter '") + key + "' cannot be '" + p[key].get<std::string>() + "'");
  };
  one_of("type", {"auto", "uclp", "bclp", "cp", "prs"});
  one_of("side", {"auto", "left", "right"});
  one_of("stent_side", {"cleft", "left", "right"});
  p["units"] = checked_units(p["units"]);
  const double extension = p["buccal_extension"].get<double>(), thickness = p["thickness"].get<double>();
  if (!(extension >= 0 && extension <= 3)) throw RequestError(400, "the buccal extension must be 0-3 mm");
  if (!(thickness >= 1.5 && thickness <= 3)) throw RequestError(400, "the thickness must be 1.5-3 mm");
  if (p["include_premaxilla"].get<bool>() && p["type"] != "auto" && p["type"] != "bclp")
    throw RequestError(400, "the premaxilla can be included for bilateral clefts (bclp) only");
  // Reviewed landmarks (the scan's units): the design keeps them and the network gives the rest.
  const auto& known = all_landmark_names();
  for (const auto& [name, point] : p["landmarks"].items()) {
    if (std::find(known.begin(), known.end(), name) == known.end()) throw RequestError(400, "unknown landmark '" + name + "'");
    if (!point.is_array() || point.size() != 3 || !std::all_of(point.begin(), point.end(), [](const nlohmann::json& c) {
          return c.is_number() && std::isfinite(c.get<double>());
        }))
      throw RequestError(400, "landmark '" + name + "' must be [x, y, z]");
  }
  for (const auto& [name, entry] : p["landmark_review"].items())
    if (!entry.is_object()) throw RequestError(400, "the review of landmark '" + name + "' must be an object");
  return p;
}

DesignArguments design_arguments(const nlohmann::json& p, const std::string& network) {
  DesignArguments args;
  args.type = p["type"].get<std::string>();
  args.side = p["side"].get<std::string>();
  args.buccal_extension = p["buccal_extension"].get<double>();
  args.thickness = p["thickness"].get<double>();
  args.include_premaxilla = p["include_premaxilla"].get<bool>();
  args.follow_hollows = p["follow_hollows"].get<bool>();
  args.nasal_stent = p["nasal_stent"].get<bool>();
  args.stent_side = p["stent_side"].get<std::string>();
  args.units = p["units"].get<std::string>();
  args.network = network;
  if (!p["landmark_review"].empty()) args.landmark_review = p["landmark_review"];
  return args;
}

/// The stage a progress line of `design_one` reports ("[k/4] …"), as a fraction of the whole.
double progress_of(const std::string& line) {
  int done = 0, of = 0;
  if (std::sscanf(line.c_str(), "[%d/%d]", &done, &of) != 2 || of <= 0) return -1;
  return (done + 1.0) / (of + 2.0);  // the outputs (report pictures) come after the last stage
}

const char* content_type_of(const std::string& file) {
  if (file.ends_with(".stl")) return "model/stl";
  if (file.ends_with(".html")) return "text/html; charset=utf-8";
  return "application/json";
}

}  // namespace

std::string safe_file_stem(const std::string& text) {
  std::string out;
  for (char c : text) out += std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '_' ? c : '_';
  return out.empty() ? std::string("case") : out.substr(0, 60);
}

bool is_loopback(const std::string& host) {
  return host == "localhost" || host == "::1" || host.rfind("127.", 0) == 0;
}

std::filesystem::path default_data_dir() {
  if (const char* xdg = std::getenv("XDG_DATA_HOME"); xdg && *xdg) return std::filesystem::path(xdg) / "cleftplate";
  if (const char* home = std::getenv("HOME"); home && *home)
    return std::filesystem::path(home) / ".local" / "share" / "cleftplate";
  return std::filesystem::current_path() / "cleftplate-data";
}

std::string random_token() {
  std::random_device entropy;
  std::string token;
  char digit[3];
  for (int i = 0; i < 16; ++i) {
    std::snprintf(digit, sizeof digit, "%02x", static_cast<unsigned>(entropy() & 0xff));
    token += digit;
  }
  return token;
}

struct DesignServer::Impl {
  explicit Impl(ServerOptions o) : options(std::move(o)), store(options.data_dir), network_id(network_identity()) {}

  ServerOptions options;
  CaseStore store;
  httplib::Server http;

  std::mutex mutex;  // guards queue, stopping
  std::condition_variable wake;
  std::deque<int64_t> queue;
  bool stopping = false;
  std::vector<std::thread> workers;
  // Which weights the landmarks come from (their path, size and time): cached landmark answers and
  // reusable design states are those of these weights only.
  std::string network_id;

  std::string network_identity() const {
    const std::string path = options.network.empty() ? default_network_path() : options.network;
    std::error_code error;
    const auto size = std::filesystem::file_size(path, error);
    const auto time = std::filesystem::last_write_time(path, error).time_since_epoch().count();
    char id[32];
    std::snprintf(id, sizeof id, "%016zx", std::hash<std::string>{}(path + "|" + std::to_string(size) + "|" + std::to_string(time)));
    return id;
  }

  // The scans designed last, read and indexed (a change of the plate's parameters, the GUI's
  // commonest request, then reads nothing again). Scan files never change once stored.
  std::mutex scans_mutex;
  std::deque<std::pair<std::string, std::shared_ptr<const PreparedScan>>> prepared_scans;
  static constexpr size_t kPreparedScans = 2;
  std::shared_ptr<const PreparedScan> prepared_scan(const std::string& path, const std::string& units);

  void routes();
  void work();
  void run_design(int64_t id);
  /// The design-state.json of the latest finished design of the same scan that differs from
  /// `design` only in the plate's parameters, or "".
  std::string earlier_state(const DesignRecord& design) const;
  nlohmann::json case_json(const CaseRecord& record) const;
};

std::shared_ptr<const PreparedScan> DesignServer::Impl::prepared_scan(const std::string& path, const std::string& units) {
  const std::string key = units + "|" + path;
  {
    std::lock_guard lock(scans_mutex);
    for (const auto& [k, scan] : prepared_scans)
      if (k == key) return scan;
  }
  std::shared_ptr<const PreparedScan> scan = prepare_scan(path, units);  // two workers may both read one: harmless
  std::lock_guard lock(scans_mutex);
  prepared_scans.emplace_front(key, scan);
  if (prepared_scans.size() > kPreparedScans) prepared_scans.pop_back();
  return scan;
}

void DesignServer::Impl::work() {
  if (options.workers > 1) set_single_threaded_kernels();  // the parallelism is across designs
  for (;;) {
    int64_t id;
    {
      std::unique_lock lock(mutex);
      wake.wait(lock, [&] { return stopping || !queue.empty(); });
      if (stopping) return;
      id = queue.front();
      queue.pop_front();
    }
    run_design(id);
  }
}

void DesignServer::Impl::run_design(int64_t id) {
  const std::filesystem::path dir = store.design_dir(id), partial = dir.string() + ".partial";
  auto fail = [&](const std::string& error) {
    std::error_code ignored;
    std::filesystem::remove_all(partial, ignored);  // a failed design leaves nothing behind
    store.set_failed(id, error);
  };
  try {
    const DesignRecord design = store.find_design(id).value();
    const ScanRecord scan = store.find_scan(design.scan_id).value();
    store.set_running(id);
    // The outputs appear whole or not at all: written beside, renamed at the end.
    std::filesystem::remove_all(partial);
    std::filesystem::remove_all(dir);
    const DesignArguments args = design_arguments(design.parameters, options.network);
    // Reviewed landmarks go in as a landmark file, kept with the design.
    std::string landmark_file;
    if (!design.parameters["landmarks"].empty()) {
      std::filesystem::create_directories(partial);
      landmark_file = (partial / "landmarks.json").string();
      write_file_atomically(landmark_file, nlohmann::json{{"landmarks", design.parameters["landmarks"]}}.dump(1) + "\n");
    }
    const std::string earlier = earlier_state(design);
    const std::shared_ptr<const PreparedScan> prepared = prepared_scan(scan.path.string(), args.units);
    const nlohmann::json report = design_one(args, scan.path.string(), landmark_file, partial.string(), [&](const std::string& line) {
      const double progress = progress_of(line);
      if (progress >= 0) store.set_progress(id, progress, line);
    }, /*with_view=*/true, earlier, prepared.get());
    write_file_atomically((partial / "network-id.txt").string(), network_id + "\n");
    std::filesystem::rename(partial, dir);
    store.set_done(id, report);
  } catch (const InputError& e) {
    fail(e.what());
  } catch (const std::exception& e) {
    fail(std::string("internal failure: ") + e.what());
  }
}

std::string DesignServer::Impl::earlier_state(const DesignRecord& design) const {
  // The parameters that only the plate stage reads; the rest (type, side, units, landmarks, buccal
  // extension) decide the landmarks and the registration.
  const auto registration_part = [](nlohmann::json p) {
    for (const char* key : {"thickness", "include_premaxilla", "follow_hollows", "nasal_stent", "stent_side", "landmark_review"}) p.erase(key);
    return p;
  };
  const nlohmann::json wanted = registration_part(design.parameters);
  const std::vector<DesignRecord> designs = store.designs(design.case_id);
  for (auto d = designs.rbegin(); d != designs.rend(); ++d) {
    if (d->id == design.id || d->scan_id != design.scan_id || d->status != DesignStatus::Done) continue;
    const std::filesystem::path state = store.design_dir(d->id) / "design-state.json";
    if (registration_part(d->parameters) != wanted || !std::filesystem::exists(state)) continue;
    // Only a state that these weights made: others may hold other landmarks.
    std::ifstream id(store.design_dir(d->id) / "network-id.txt");
    std::string made_by;
    if (id >> made_by && made_by == network_id) return state.string();
  }
  return "";
}

nlohmann::json DesignServer::Impl::case_json(const CaseRecord& record) const {
  nlohmann::json j = to_json(record);
  j["scans"] = nlohmann::json::array();
  for (const ScanRecord& s : store.scans(record.id)) j["scans"].push_back(to_json(s));
  j["designs"] = nlohmann::json::array();
  for (const DesignRecord& d : store.designs(record.id)) j["designs"].push_back(to_json(d));
  return j;
}

void DesignServer::Impl::routes() {
  // Every handler's exceptions become a JSON error: the client's (RequestError) a 4xx, the
  // server's a 500. Nothing a request sends can take the server down.
  auto guarded = [](auto handler) {
    return [handler](const httplib::Request& req, httplib::Response& res) {
      try {
        handler(req, res);
      } catch (const RequestError& e) {
        send_error(res, e.status, e.what());
      } catch (const InputError& e) {
        send_error(res, 422, e.what());
      } catch (const std::exception& e) {
        send_error(res, 500, std::string("internal failure: ") + e.what());
      }
    };
  };

  http.set_pre_routing_handler([this](const httplib::Request& req, httplib::Response& res) {
    if (options.token.empty() || req.path.rfind("/api/", 0) != 0) return httplib::Server::HandlerResponse::Unhandled;
    const std::string bearer = "Bearer " + options.token;
    if (req.get_header_value("Authorization") == bearer || req.get_param_value("token") == options.token)
      return httplib::Server::HandlerResponse::Unhandled;
    send_error(res, 401, "this server asks for its token: 'Authorization: Bearer TOKEN' or '?token=TOKEN'");
    return httplib::Server::HandlerResponse::Handled;
  });
  http.set_error_handler(httplib::Server::HandlerWithResponse([this](const httplib::Request&, httplib::Response& res) {
    if (!res.body.empty()) return httplib::Server::HandlerResponse::Unhandled;
    if (res.status == 413)
      send_error(res, 413, "the upload is larger than the server takes (" +
                               std::to_string(options.max_upload_bytes >> 20) + " MiB)");
    else if (res.status == 404)
      send_error(res, 404, "not found");
    else
      send_error(res, res.status, "the request failed (HTTP " + std::to_string(res.status) + ")");
    return httplib::Server::HandlerResponse::Handled;
  }));

  http.Get("/api/health", guarded([this](const httplib::Request&, httplib::Response& res) {
    std::lock_guard lock(mutex);
    send_json(res, 200, {{"status", "ok"}, {"version", CLEFTPLATE_VERSION}, {"workers", options.workers}, {"queued", queue.size()}});
  }));

  // The clinic's reviewed landmark sets (scans whose design used reviewed landmarks) and the
  // commands that turn them into a fine-tuned network.
  http.Get("/api/annotations", guarded([this](const httplib::Request&, httplib::Response& res) {
    std::set<int64_t> reviewed;
    for (const CaseRecord& c : store.cases())
      for (const DesignRecord& d : store.designs(c.id))
        if (d.status == DesignStatus::Done && !d.parameters.value("landmarks", nlohmann::json::object()).empty())
          reviewed.insert(d.scan_id);
    const std::string data = store.data_dir().string();
    send_json(res, 200, {{"reviewed_scans", reviewed.size()},
                         {"export", "cleftplate export-annotations --data-dir " + data + " -o annotations"},
                         {"fine_tune", "cleftplate train --fine-tune " +
                                           (options.network.empty() ? default_network_path() : options.network) +
                                           " --data annotations --mix-phantoms 200 -o clinic-network.pt"}});
  }));

  http.Get("/api/cases", guarded([this](const httplib::Request&, httplib::Response& res) {
    nlohmann::json list = nlohmann::json::array();
    for (const CaseRecord& c : store.cases()) {
      nlohmann::json j = to_json(c);
      const auto designs = store.designs(c.id);
      j["scans"] = store.scans(c.id).size();
      j["designs"] = designs.size();
      if (!designs.empty()) j["latest_design"] = to_json(designs.back());
      list.push_back(j);
    }
    send_json(res, 200, {{"cases", list}});
  }));

  http.Post("/api/cases", guarded([this](const httplib::Request& req, httplib::Response& res) {
    const nlohmann::json body = json_body(req);
    const std::string pseudonym = body.value("pseudonym", "");
    const std::string notes = body.value("notes", "");
    const std::string cleft_type = body.value("cleft_type", "");
    if (pseudonym.empty() || pseudonym.size() > 100) throw RequestError(400, "a case needs a pseudonym of 1-100 characters");
    if (notes.size() > 10000) throw RequestError(400, "the notes are longer than 10000 characters");
    if (!cleft_type.empty() && cleft_type != "uclp" && cleft_type != "bclp" && cleft_type != "cp" && cleft_type != "prs")
      throw RequestError(400, "cleft_type must be uclp, bclp, cp or prs");
    send_json(res, 201, case_json(store.create_case(pseudonym, notes, cleft_type)));
  }));

  http.Get(R"(/api/cases/(\d+))", guarded([this](const httplib::Request& req, httplib::Response& res) {
    const auto record = store.find_case(id_of(req));
    if (!record) throw RequestError(404, "no case " + req.matches[1].str());
    send_json(res, 200, case_json(*record));
  }));

  http.Post(R"(/api/cases/(\d+)/scans)", guarded([this](const httplib::Request& req, httplib::Response& res) {
    const int64_t case_id = id_of(req);
    if (!store.find_case(case_id)) throw RequestError(404, "no case " + req.matches[1].str());
    if (!req.is_multipart_form_data() || !req.has_file("scan"))
      throw RequestError(400, "send the scan as multipart/form-data in a field named 'scan'");
    const httplib::MultipartFormData file = req.get_file_value("scan");
    if (file.content.empty()) throw RequestError(400, "the uploaded scan is empty");
    const std::string name = std::filesystem::path(file.filename).filename().string();
    MeshFormat format;
    try {
      format = format_from_path(name);
    } catch (const InputError&) {
      throw RequestError(415, "'" + name + "' is not a scan file: send STL, PLY, OBJ or OFF");
    }
    const Mesh mesh = parse_indexed_mesh(file.content, format, name);  // InputError → 422
    send_json(res, 201, to_json(store.add_scan(case_id, name, file.content, mesh.num_vertices(), mesh.num_triangles())));
  }));

  http.Get(R"(/api/scans/(\d+)/view\.json)", guarded([this](const httplib::Request& req, httplib::Response& res) {
    const auto scan = store.find_scan(id_of(req));
    if (!scan) throw RequestError(404, "no scan " + req.matches[1].str());
    const std::filesystem::path cached = scan->path.parent_path() / "view.json";
    // In the scan's own units, like a design's view (whatever they are: the view needs none).
    if (!std::filesystem::exists(cached)) write_file_atomically(cached.string(), scan_view_json(read_mesh(scan->path.string())));
    res.set_content(read_file(cached), "application/json");
  }));

  // The network's landmarks of a scan for review, computed once and kept beside the scan. A scan
  // the network cannot read or does not recognise still answers 200, with "jaw": false and why:
  // the clinician then places the landmarks.
  http.Post(R"(/api/scans/(\d+)/landmarks)", guarded([this](const httplib::Request& req, httplib::Response& res) {
    const auto scan = store.find_scan(id_of(req));
    if (!scan) throw RequestError(404, "no scan " + req.matches[1].str());
    // The body may name the scan's units (as a design's parameters do); none: auto.
    const std::string units =
        req.body.empty() ? "auto" : checked_units(json_body(req).value("units", nlohmann::json("auto")));
    const std::filesystem::path cached =
        scan->path.parent_path() / ("landmarks-" + network_id + (units == "auto" ? "" : "-" + units) + ".json");
    if (!std::filesystem::exists(cached)) {
      nlohmann::json answer;
      try {
        const ScanInput input = load_scan(scan->path.string(), units, "");
        const LandmarkNetwork network = LandmarkNetwork::load(options.network.empty() ? default_network_path() : options.network);
        const LandmarkPrediction prediction = network.predict(input.scan);
        answer = prediction_json(prediction, input.millimetres_per_unit);
        std::string why, shape_why;
        answer["jaw"] = looks_like_a_jaw(prediction, &why);
        if (!answer["jaw"]) answer["why"] = why;
        // A jaw's shape with an unclear type: the landmarks are worth reviewing, the type is the
        // clinician's to set.
        const bool shape = looks_like_a_jaw(prediction, &shape_why, /*type_given=*/true);
        answer["unsure"] = shape && !answer["jaw"].get<bool>();
        // The oral view of the design's 3D view, from the network's fit to the template frame.
        if (shape) answer["view"] = oral_view(prediction.scan_to_template.topLeftCorner<3, 3>());
      } catch (const InputError& e) {
        answer = {{"landmarks", nlohmann::json::object()}, {"jaw", false}, {"unsure", false}, {"why", e.what()}};
      }
      write_file_atomically(cached.string(), answer.dump());
    }
    res.set_content(read_file(cached), "application/json");
  }));

  http.Post(R"(/api/cases/(\d+)/designs)", guarded([this](const httplib::Request& req, httplib::Response& res) {
    const int64_t case_id = id_of(req);
    if (!store.find_case(case_id)) throw RequestError(404, "no case " + req.matches[1].str());
    const nlohmann::json body = json_body(req);
    if (!body.contains("scan_id") || !body["scan_id"].is_number_integer())
      throw RequestError(400, "a design needs the scan_id of one of the case's scans");
    const auto scan = store.find_scan(body["scan_id"].get<int64_t>());
    if (!scan || scan->case_id != case_id)
      throw RequestError(404, "case " + std::to_string(case_id) + " has no scan " + body["scan_id"].dump());
    const nlohmann::json parameters = checked_parameters(body.value("parameters", nlohmann::json::object()));
    std::lock_guard lock(mutex);
    if (static_cast<int>(queue.size()) >= options.max_queued)
      throw RequestError(503, "the server has " + std::to_string(queue.size()) + " designs waiting: try again later");
    const DesignRecord design = store.create_design(case_id, scan->id, parameters);
    queue.push_back(design.id);
    wake.notify_one();
    res.set_header("Location", "/api/designs/" + std::to_string(design.id));
    send_json(res, 202, to_json(design));
  }));

  http.Get(R"(/api/designs/(\d+))", guarded([this](const httplib::Request& req, httplib::Response& res) {
    const auto design = store.find_design(id_of(req));
    if (!design) throw RequestError(404, "no design " + req.matches[1].str());
    send_json(res, 200, to_json(*design));
  }));

  http.Get(R"(/api/designs/(\d+)/(plate\.stl|report\.json|report\.html|view\.json))",
           guarded([this](const httplib::Request& req, httplib::Response& res) {
             const auto design = store.find_design(id_of(req));
             if (!design) throw RequestError(404, "no design " + req.matches[1].str());
             if (design->status != DesignStatus::Done)
               throw RequestError(409, "design " + req.matches[1].str() + " is " + status_name(design->status) +
                                           (design->error.empty() ? "" : ": " + design->error));
             const std::string file = req.matches[2].str();
             if (file == "plate.stl") {
               const auto record = store.find_case(design->case_id);
               const std::string name = safe_file_stem(record ? record->pseudonym : "case") + "-v" +
                                        std::to_string(design->version) + "-plate.stl";
               res.set_header("Content-Disposition", "attachment; filename=\"" + name + "\"");
             }
             res.set_content(read_file(store.design_dir(design->id) / file), content_type_of(file));
           }));

  if (!options.web_dir.empty() && std::filesystem::exists(options.web_dir / "index.html")) {
    http.set_mount_point("/", options.web_dir.string());
  } else {
    http.Get("/", [](const httplib::Request&, httplib::Response& res) {
      res.set_content("cleftplate serve: the front end is not built (scripts/build.sh builds it); the API is under /api/\n",
                      "text/plain");
    });
  }
}

DesignServer::DesignServer(ServerOptions options) : impl_(std::make_unique<Impl>(std::move(options))) {
  Impl& s = *impl_;
  if (s.options.workers < 1) throw InputError("the server needs at least one worker");
  s.http.set_payload_max_length(s.options.max_upload_bytes);
  // SO_REUSEADDR only: a restart may take the port back at once, but a second server cannot share
  // it (httplib's default, SO_REUSEPORT, would let two servers split the requests between them).
  s.http.set_socket_options([](socket_t sock) {
    int yes = 1;
    setsockopt(sock, SOL_SOCKET, SO_REUSEADDR, &yes, sizeof yes);
  });
  s.routes();
  for (int64_t id : s.store.queued_designs()) s.queue.push_back(id);
  for (int w = 0; w < s.options.workers; ++w) s.workers.emplace_back([&s] { s.work(); });
}

DesignServer::~DesignServer() {
  stop();
  {
    std::lock_guard lock(impl_->mutex);
    impl_->stopping = true;
  }
  impl_->wake.notify_all();
  for (auto& worker : impl_->workers) worker.join();
}

int DesignServer::bind() {
  Impl& s = *impl_;
  if (s.options.port == 0) {
    const int port = s.http.bind_to_any_port(s.options.host);
    if (port <= 0) throw InputError("cannot listen on " + s.options.host);
    return port;
  }
  if (!s.http.bind_to_port(s.options.host, s.options.port))
    throw InputError("cannot listen on " + s.options.host + ":" + std::to_string(s.options.port) +
                     " (in use? try --port 0 for any free port)");
  return s.options.port;
}

void DesignServer::run() { impl_->http.listen_after_bind(); }

void DesignServer::stop() { impl_->http.stop(); }

}  // namespace cleftplate::app
