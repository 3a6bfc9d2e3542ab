// The web GUI's REST API against a running server (in this process, on a free loopback port):
// upload, design, poll, download, new versions, a restart that keeps everything and runs what was
// left queued, a broken scan that fails its job and not the server, the token.
#include "app/server.h"

#include "app/case_store.h"
#include "app/commands.h"

#include "anatomy/phantom.h"
#include "landmarks/landmarker.h"
#include "mesh/io.h"
#include "plate/printability.h"
#include "support/shapes.h"

#include <gtest/gtest.h>
#include <httplib.h>
#include <nlohmann/json.hpp>

#include <chrono>
#include <filesystem>
#include <thread>

namespace cleftplate::app {
namespace {

using nlohmann::json;

/// A server on a free port, serving from its own thread until it goes out of scope.
class RunningServer {
public:
  explicit RunningServer(ServerOptions options) : server_(std::make_unique<DesignServer>(std::move(options))) {
    port_ = server_->bind();
    thread_ = std::thread([this] { server_->run(); });
  }
  ~RunningServer() {
    server_->stop();
    thread_.join();
    server_.reset();  // waits for the design that runs, if any
  }
  httplib::Client client() const {
    httplib::Client c("127.0.0.1", port_);
    c.set_read_timeout(60, 0);
    return c;
  }

private:
  std::unique_ptr<DesignServer> server_;
  std::thread thread_;
  int port_ = 0;
};

ServerOptions options_in(const std::filesystem::path& dir) {
  ServerOptions o;
  o.port = 0;
  o.data_dir = dir;
  return o;
}

std::filesystem::path fresh_dir(const std::string& name) {
  const auto dir = std::filesystem::temp_directory_path() / ("cleftplate-server-test-" + name + "-" + std::to_string(getpid()));
  std::filesystem::remove_all(dir);
  return dir;
}

json body_of(const httplib::Result& r) {
  EXPECT_TRUE(r) << "no answer";
  return r ? json::parse(r->body, nullptr, false) : json();
}

json post_json(httplib::Client& c, const std::string& path, const json& body, int expected) {
  auto r = c.Post(path.c_str(), body.dump(), "application/json");
  EXPECT_TRUE(r);
  if (!r) return json();
  EXPECT_EQ(r->status, expected) << path << ": " << r->body;
  return json::parse(r->body, nullptr, false);
}

httplib::Result upload(httplib::Client& c, int64_t case_id, const std::string& bytes, const std::string& name) {
  httplib::MultipartFormDataItems items = {{"scan", bytes, name, "application/octet-stream"}};
  return c.Post(("/api/cases/" + std::to_string(case_id) + "/scans").c_str(), items);
}

/// Polls a design until it is done or failed; the statuses seen on the way, in order.
json wait_for(httplib::Client& c, int64_t design_id, std::vector<std::string>* seen = nullptr) {
  const auto start = std::chrono::steady_clock::now();
  for (;;) {
    json d = body_of(c.Get(("/api/designs/" + std::to_string(design_id)).c_str()));
    if (seen && (seen->empty() || seen->back() != d["status"])) seen->push_back(d["status"]);
    if (d["status"] == "done" || d["status"] == "failed") return d;
    if (std::chrono::steady_clock::now() - start > std::chrono::minutes(3)) {
      ADD_FAILURE() << "design " << design_id << " did not finish: " << d.dump();
      return d;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
}

std::string phantom_stl(std::uint64_t seed) {
  PhantomOptions options;
  options.diagnosis = {CleftType::Uclp, Side::Left};
  options.seed = seed;
  options.noise = 0.03;
  options.triangles = 30000;
  return serialize_mesh(make_phantom(options).scan, MeshFormat::Stl);
}

TEST(Server, UploadDesignPollDownloadRestartAndListAgain) {
  const auto dir = fresh_dir("round-trip");
  const std::string scan = phantom_stl(7);
  std::string first_plate;
  int64_t case_id = 0, scan_id = 0;
  {
    RunningServer server(options_in(dir));
    auto c = server.client();
    const json created = post_json(c, "/api/cases", {{"pseudonym", "T-001"}, {"notes", "round trip"}, {"cleft_type", "uclp"}}, 201);
    case_id = created["id"].get<int64_t>();
    auto r = upload(c, case_id, scan, "jaw.stl");
    ASSERT_TRUE(r);
    ASSERT_EQ(r->status, 201) << r->body;
    const json s = json::parse(r->body);
    scan_id = s["id"].get<int64_t>();
    EXPECT_EQ(s["filename"], "jaw.stl");
    EXPECT_EQ(s["bytes"].get<size_t>(), scan.size());
    EXPECT_GT(s["triangles"].get<int>(), 25000);

    const json queued = post_json(c, "/api/cases/" + std::to_string(case_id) + "/designs",
                                  {{"scan_id", scan_id}, {"parameters", {{"buccal_extension", 1.0}}}}, 202);
    EXPECT_EQ(queued["version"], 1);
    EXPECT_EQ(queued["parameters"]["thickness"], 2.0);  // defaults filled in
    // Outputs are refused until the design is done.
    std::vector<std::string> seen;
    const int64_t first = queued["id"].get<int64_t>();
    r = c.Get(("/api/designs/" + std::to_string(first) + "/plate.stl").c_str());
    ASSERT_TRUE(r);
    if (r->status != 200) EXPECT_EQ(r->status, 409);
    // The server answers while the design runs.
    EXPECT_EQ(body_of(c.Get("/api/health"))["status"], "ok");
    const json done = wait_for(c, first, &seen);
    ASSERT_EQ(done["status"], "done") << done.dump();
    EXPECT_EQ(seen.back(), "done");
    EXPECT_EQ(done["progress"], 1.0);
    EXPECT_TRUE(done["result"]["printable"].get<bool>()) << done.dump();
    EXPECT_EQ(done["result"]["cleft"]["type"], "uclp");
    EXPECT_LE(done["result"]["fit_mm"]["median"].get<double>(), 0.1);

    r = c.Get(("/api/designs/" + std::to_string(first) + "/plate.stl").c_str());
    ASSERT_TRUE(r);
    ASSERT_EQ(r->status, 200);
    EXPECT_NE(r->get_header_value("Content-Disposition").find("T-001-v1-plate.stl"), std::string::npos);
    first_plate = r->body;
    // The server designs from the scan it keeps read and indexed; the command line reads it
    // afresh. The plate is the same, byte for byte.
    {
      const auto cli = dir / "cli";
      std::filesystem::create_directories(cli);
      write_file_atomically((cli / "jaw.stl").string(), scan);
      app::DesignArguments args;
      args.type = queued["parameters"]["type"].get<std::string>();
      args.side = queued["parameters"]["side"].get<std::string>();
      args.buccal_extension = 1.0;
      app::design_one(args, (cli / "jaw.stl").string(), "", (cli / "out").string(), nullptr);
      EXPECT_EQ(read_file((cli / "out" / "plate.stl").string()), first_plate);
    }
    const Mesh plate = parse_indexed_mesh(first_plate, MeshFormat::Stl);
    EXPECT_GT(plate.num_triangles(), 1000);
    const json report = body_of(c.Get(("/api/designs/" + std::to_string(first) + "/report.json").c_str()));
    EXPECT_EQ(report["parameters"]["buccal_extension_mm"], 1.0);
    EXPECT_TRUE(report["plate"]["printable"].get<bool>());
    EXPECT_TRUE(check_printability(plate).closed);
    r = c.Get(("/api/designs/" + std::to_string(first) + "/report.html").c_str());
    ASSERT_TRUE(r);
    EXPECT_EQ(r->status, 200);
    EXPECT_NE(r->body.find("<html"), std::string::npos);
    const json view = body_of(c.Get(("/api/designs/" + std::to_string(first) + "/view.json").c_str()));
    EXPECT_TRUE(view.contains("plate") && view.contains("intaglio") && view.contains("landmarks"));
    EXPECT_EQ(view["intaglio"]["value"].size() * 3, view["intaglio"]["v"].size());

    // A changed parameter is a new version; the first stays as it was.
    const json second = post_json(c, "/api/cases/" + std::to_string(case_id) + "/designs",
                                  {{"scan_id", scan_id}, {"parameters", {{"thickness", 2.5}}}}, 202);
    EXPECT_EQ(second["version"], 2);
    EXPECT_EQ(wait_for(c, second["id"].get<int64_t>())["status"], "done");
    const json listed = body_of(c.Get(("/api/cases/" + std::to_string(case_id)).c_str()));
    ASSERT_EQ(listed["designs"].size(), 2u);
    EXPECT_EQ(listed["designs"][0]["parameters"]["buccal_extension"], 1.0);
    EXPECT_EQ(listed["designs"][1]["parameters"]["thickness"], 2.5);
    EXPECT_NEAR(listed["designs"][1]["result"]["thickness_mm"]["median"].get<double>(), 2.5, 0.15);

    // Two more, the last still queued when the server stops (one worker): the next server runs it.
    post_json(c, "/api/cases/" + std::to_string(case_id) + "/designs", {{"scan_id", scan_id}, {"parameters", {{"buccal_extension", 1.0}}}}, 202);
    post_json(c, "/api/cases/" + std::to_string(case_id) + "/designs", {{"scan_id", scan_id}, {"parameters", {{"nasal_stent", true}}}}, 202);
  }

  RunningServer restarted(options_in(dir));
  auto c = restarted.client();
  const json cases = body_of(c.Get("/api/cases"));
  ASSERT_EQ(cases["cases"].size(), 1u);
  EXPECT_EQ(cases["cases"][0]["pseudonym"], "T-001");
  EXPECT_EQ(cases["cases"][0]["designs"], 4);
  const json listed = body_of(c.Get(("/api/cases/" + std::to_string(case_id)).c_str()));
  ASSERT_EQ(listed["designs"].size(), 4u);
  ASSERT_EQ(listed["scans"].size(), 1u);
  for (const json& d : listed["designs"]) {
    const json finished = wait_for(c, d["id"].get<int64_t>());
    EXPECT_EQ(finished["status"], "done") << finished.dump();
  }
  // The same scan and parameters give the same plate, byte for byte, before and after the restart.
  auto r = c.Get(("/api/designs/" + listed["designs"][0]["id"].dump() + "/plate.stl").c_str());
  ASSERT_TRUE(r);
  EXPECT_EQ(r->body, first_plate);
  r = c.Get(("/api/designs/" + listed["designs"][2]["id"].dump() + "/plate.stl").c_str());
  ASSERT_TRUE(r);
  EXPECT_EQ(r->body, first_plate);
  // That third design reused the first one's landmarks and registration (only the plate's
  // parameters may differ), and its plate is still the one a full design gives, byte for byte.
  const json third = body_of(c.Get(("/api/designs/" + listed["designs"][2]["id"].dump() + "/report.json").c_str()));
  const json first_report = body_of(c.Get(("/api/designs/" + listed["designs"][0]["id"].dump() + "/report.json").c_str()));
  EXPECT_TRUE(third.contains("reused"));
  EXPECT_FALSE(first_report.contains("reused"));
  EXPECT_EQ(third["landmarks"], first_report["landmarks"]);
  EXPECT_EQ(third["cleft"], first_report["cleft"]);
  // The stent version (run by the restarted server) has a stent.
  const json stent = body_of(c.Get(("/api/designs/" + listed["designs"][3]["id"].dump() + "/report.json").c_str()));
  EXPECT_EQ(stent["nasal_stent"]["sides"].size(), 1u);

  // The network's landmarks for review, then a design from the reviewed set: one landmark moved,
  // one left out (the network gives it back), the review on record in the report.
  const json predicted = post_json(c, "/api/scans/" + std::to_string(scan_id) + "/landmarks", json::object(), 200);
  ASSERT_EQ(predicted["jaw"], true) << predicted.dump();
  EXPECT_EQ(predicted["unsure"], false);
  EXPECT_EQ(predicted["cleft"]["type"], "uclp");
  EXPECT_EQ(predicted["cleft"]["side"], "left");
  ASSERT_EQ(predicted["landmarks"].size(), 7u);
  ASSERT_EQ(predicted["view"].size(), 9u);  // the oral view
  json reviewed = predicted["landmarks"];
  reviewed.erase("incisal");
  const json moved = predicted["all_landmarks"]["canine_left"];
  reviewed["canine_left"] = {moved[0].get<double>() + 0.5, moved[1], moved[2]};
  const json review = {{"canine_left", {{"source", "clinician"}, {"moved_mm", 0.5}}}};
  const json queued = post_json(c, "/api/cases/" + std::to_string(case_id) + "/designs",
                                {{"scan_id", scan_id}, {"parameters", {{"landmarks", reviewed}, {"landmark_review", review}}}}, 202);
  const json done = wait_for(c, queued["id"].get<int64_t>());
  ASSERT_EQ(done["status"], "done") << done.dump();
  const json report = body_of(c.Get(("/api/designs/" + queued["id"].dump() + "/report.json").c_str()));
  EXPECT_EQ(report["landmarks"]["canine_left"], reviewed["canine_left"]);
  EXPECT_EQ(report["landmark_sources"]["canine_left"], "given");
  EXPECT_EQ(report["landmark_sources"]["incisal"], "network");
  EXPECT_EQ(report["landmark_review"], review);
  EXPECT_TRUE(std::filesystem::exists(dir / "designs" / queued["id"].dump() / "landmarks.json"));
  std::filesystem::remove_all(dir);
}

// Other weights (a clinic's fine-tuned network) make their own landmark answers and reuse no state
// that the shipped weights made.
TEST(Server, OtherWeightsReuseNothingTheShippedOnesMade) {
  const auto dir = fresh_dir("weights");
  int64_t case_id = 0, scan_id = 0;
  {
    RunningServer server(options_in(dir));
    auto c = server.client();
    case_id = post_json(c, "/api/cases", {{"pseudonym", "W-1"}}, 201)["id"].get<int64_t>();
    auto r = upload(c, case_id, phantom_stl(9), "jaw.stl");
    ASSERT_TRUE(r);
    scan_id = json::parse(r->body)["id"].get<int64_t>();
    post_json(c, "/api/scans/" + std::to_string(scan_id) + "/landmarks", json::object(), 200);
    const json first = post_json(c, "/api/cases/" + std::to_string(case_id) + "/designs", {{"scan_id", scan_id}}, 202);
    ASSERT_EQ(wait_for(c, first["id"].get<int64_t>())["status"], "done");
  }
  ServerOptions other = options_in(dir);
  other.network = (dir / "clinic.pt").string();
  std::filesystem::copy_file(default_network_path(), other.network);
  RunningServer server(other);
  auto c = server.client();
  post_json(c, "/api/scans/" + std::to_string(scan_id) + "/landmarks", json::object(), 200);
  int answers = 0;
  for (const auto& entry : std::filesystem::directory_iterator(dir / "scans" / std::to_string(scan_id)))
    answers += entry.path().filename().string().rfind("landmarks-", 0) == 0;
  EXPECT_EQ(answers, 2);  // one per set of weights
  const json second = post_json(c, "/api/cases/" + std::to_string(case_id) + "/designs",
                                {{"scan_id", scan_id}, {"parameters", {{"thickness", 2.5}}}}, 202);
  ASSERT_EQ(wait_for(c, second["id"].get<int64_t>())["status"], "done");
  EXPECT_FALSE(body_of(c.Get(("/api/designs/" + second["id"].dump() + "/report.json").c_str())).contains("reused"));
  std::filesystem::remove_all(dir);
}

TEST(Server, BadRequestsGetAClientErrorAndABrokenScanFailsOnlyItsJob) {
  const auto dir = fresh_dir("errors");
  ServerOptions options = options_in(dir);
  options.max_upload_bytes = 2u << 20;
  // A front end beside the store, so that a path climbing out of it would reach the database.
  options.web_dir = dir / "web";
  std::filesystem::create_directories(options.web_dir);
  write_file_atomically((options.web_dir / "index.html").string(), "<!doctype html><title>gui</title>");
  RunningServer server(options);
  auto c = server.client();
  post_json(c, "/api/cases", {{"notes", "no pseudonym"}}, 400);
  post_json(c, "/api/cases", {{"pseudonym", "E-1"}, {"cleft_type", "xyz"}}, 400);
  auto r = c.Post("/api/cases", "{not json", "application/json");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 400);
  EXPECT_TRUE(json::parse(r->body).contains("error"));
  const int64_t case_id = post_json(c, "/api/cases", {{"pseudonym", "E-1"}}, 201)["id"].get<int64_t>();

  r = c.Post(("/api/cases/" + std::to_string(case_id) + "/scans").c_str(), "raw bytes", "application/octet-stream");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 400);  // not multipart
  r = upload(c, case_id, "solid nothing\nendsolid\n", "empty.stl");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 422);  // no triangles
  r = upload(c, case_id, "hello", "notes.docx");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 415);
  r = upload(c, case_id, std::string(3u << 20, 'x'), "huge.stl");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 413);
  r = upload(c, 999, serialize_mesh(testing::box({0, 0, 0}, {1, 1, 1}), MeshFormat::Stl), "box.stl");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 404);

  // Reviewed landmarks must name known landmarks and be points.
  r = upload(c, case_id, phantom_stl(12), "jaw.stl");
  ASSERT_TRUE(r);
  ASSERT_EQ(r->status, 201) << r->body;
  const int64_t jaw = json::parse(r->body)["id"].get<int64_t>();
  const std::string jaw_designs = "/api/cases/" + std::to_string(case_id) + "/designs";
  post_json(c, jaw_designs, {{"scan_id", jaw}, {"parameters", {{"landmarks", {{"nose_tip", {1, 2, 3}}}}}}}, 400);
  post_json(c, jaw_designs, {{"scan_id", jaw}, {"parameters", {{"landmarks", {{"incisal", {1, 2}}}}}}}, 400);
  post_json(c, jaw_designs, {{"scan_id", jaw}, {"parameters", {{"landmarks", {{"incisal", {1, "a", 3}}}}}}}, 400);
  post_json(c, jaw_designs, {{"scan_id", jaw}, {"parameters", {{"landmark_review", {{"incisal", 3}}}}}}, 400);
  post_json(c, jaw_designs, {{"scan_id", jaw}, {"parameters", {{"units", "yd"}}}}, 400);

  // The same jaw in inches: the review says why it is not read (the units, and how to name
  // them); told the units, the network reads it, its landmarks in inches.
  {
    PhantomOptions options;
    options.diagnosis = {CleftType::Uclp, Side::Left};
    options.seed = 12;
    options.noise = 0.03;
    options.triangles = 30000;
    Mesh inches = make_phantom(options).scan;
    inches.vertices /= 25.4;
    r = upload(c, case_id, serialize_mesh(inches, MeshFormat::Stl), "jaw-inches.stl");
    ASSERT_TRUE(r);
    ASSERT_EQ(r->status, 201) << r->body;
  }
  const std::string inches_landmarks = "/api/scans/" + json::parse(r->body)["id"].dump() + "/landmarks";
  const json unread = post_json(c, inches_landmarks, json::object(), 200);
  EXPECT_EQ(unread["jaw"], false);
  EXPECT_NE(unread["why"].get<std::string>().find("--units in"), std::string::npos) << unread.dump();
  post_json(c, inches_landmarks, {{"units", "feet"}}, 400);
  const json read = post_json(c, inches_landmarks, {{"units", "in"}}, 200);
  const json millimetres = post_json(c, "/api/scans/" + std::to_string(jaw) + "/landmarks", json::object(), 200);
  ASSERT_EQ(read["jaw"], true) << read.dump();
  EXPECT_EQ(read["cleft"], millimetres["cleft"]);
  for (const auto& [name, point] : millimetres["landmarks"].items())
    for (int k = 0; k < 3; ++k)
      EXPECT_NEAR(read["landmarks"][name][k].get<double>() * 25.4, point[k].get<double>(), 0.05) << name;

  // A mesh that reads but is no jaw: accepted as a scan, its design fails with the reason.
  r = upload(c, case_id, serialize_mesh(testing::icosphere(20, 5), MeshFormat::Stl), "ball.stl");
  ASSERT_TRUE(r);
  ASSERT_EQ(r->status, 201) << r->body;
  const int64_t ball = json::parse(r->body)["id"].get<int64_t>();
  const std::string designs = "/api/cases/" + std::to_string(case_id) + "/designs";
  post_json(c, designs, {{"scan_id", ball}, {"parameters", {{"thickness", 9.0}}}}, 400);
  post_json(c, designs, {{"scan_id", ball}, {"parameters", {{"colour", "red"}}}}, 400);
  post_json(c, designs, {{"scan_id", ball}, {"parameters", {{"type", "cp"}, {"include_premaxilla", true}}}}, 400);
  post_json(c, designs, {{"scan_id", 12345}}, 404);
  // Its landmarks for review: an answer, not an error, that says the network does not recognise it.
  const json ball_landmarks = post_json(c, "/api/scans/" + std::to_string(ball) + "/landmarks", json::object(), 200);
  EXPECT_EQ(ball_landmarks["jaw"], false);
  EXPECT_EQ(ball_landmarks["unsure"], false);  // its landmarks have no jaw's shape either
  EXPECT_TRUE(ball_landmarks.contains("why"));
  post_json(c, "/api/scans/4242/landmarks", json::object(), 404);
  const json queued = post_json(c, designs, {{"scan_id", ball}}, 202);
  const json failed = wait_for(c, queued["id"].get<int64_t>());
  EXPECT_EQ(failed["status"], "failed");
  EXPECT_NE(failed["error"].get<std::string>().find("jaw"), std::string::npos) << failed.dump();
  r = c.Get(("/api/designs/" + queued["id"].dump() + "/plate.stl").c_str());
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 409);
  EXPECT_FALSE(std::filesystem::exists(dir / "designs" / queued["id"].dump()));
  EXPECT_FALSE(std::filesystem::exists(dir / "designs" / (queued["id"].dump() + ".partial")));
  EXPECT_EQ(body_of(c.Get("/api/health"))["status"], "ok");

  r = c.Get("/");
  ASSERT_TRUE(r);
  EXPECT_NE(r->body.find("<title>gui</title>"), std::string::npos);
  for (const char* path : {"/api/designs/77", "/api/cases/77", "/api/scans/77/view.json", "/api/nothing"}) {
    r = c.Get(path);
    ASSERT_TRUE(r);
    EXPECT_EQ(r->status, 404) << path;
  }
  for (const char* path : {"/../cleftplate.sqlite", "/%2e%2e/cleftplate.sqlite", "/..%2fcleftplate.sqlite", "/a/../../cleftplate.sqlite"}) {
    r = c.Get(path);
    ASSERT_TRUE(r);
    EXPECT_NE(r->status, 200) << path;
    EXPECT_EQ(r->body.find("SQLite format"), std::string::npos) << path;
  }
  std::filesystem::remove_all(dir);
}

TEST(Server, WithATokenEveryApiRequestMustCarryIt) {
  const auto dir = fresh_dir("token");
  ServerOptions options = options_in(dir);
  options.token = random_token();
  EXPECT_EQ(options.token.size(), 32u);
  EXPECT_NE(options.token, random_token());
  RunningServer server(options);
  auto c = server.client();
  auto r = c.Get("/api/cases");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 401);
  r = c.Get(("/api/cases?token=" + options.token).c_str());
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 200);
  c.set_bearer_token_auth(options.token);
  r = c.Get("/api/cases");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 200);
  std::filesystem::remove_all(dir);
}

TEST(Server, LoopbackAndDataDirectory) {
  EXPECT_TRUE(is_loopback("127.0.0.1"));
  EXPECT_TRUE(is_loopback("localhost"));
  EXPECT_TRUE(is_loopback("::1"));
  EXPECT_FALSE(is_loopback("0.0.0.0"));
  EXPECT_FALSE(is_loopback("192.168.1.4"));
  setenv("XDG_DATA_HOME", "/tmp/xdg-test", 1);
  EXPECT_EQ(default_data_dir(), std::filesystem::path("/tmp/xdg-test/cleftplate"));
  unsetenv("XDG_DATA_HOME");
  setenv("HOME", "/home/clinic", 1);
  EXPECT_EQ(default_data_dir(), std::filesystem::path("/home/clinic/.local/share/cleftplate"));
}

}  // namespace
}  // namespace cleftplate::app

namespace cleftplate::app {
namespace {

TEST(CaseStore, KeepsEverythingAcrossReopeningAndQueuesAgainWhatWasRunning) {
  const auto dir = fresh_dir("store");
  int64_t running = 0, waiting = 0, finished = 0;
  {
    CaseStore store(dir);
    const CaseRecord c = store.create_case("S-7", "notes with 'quotes'; DROP TABLE cases;", "bclp");
    const ScanRecord s = store.add_scan(c.id, "../../etc/passwd.stl", "bytes", 3, 1);
    EXPECT_EQ(s.filename, "passwd.stl");
    EXPECT_EQ(s.path.parent_path().parent_path(), dir / "scans");  // the upload's name never makes the path
    finished = store.create_design(c.id, s.id, {{"thickness", 2.0}}).id;
    running = store.create_design(c.id, s.id, {{"thickness", 2.5}}).id;
    waiting = store.create_design(c.id, s.id, {{"thickness", 3.0}}).id;
    store.set_running(finished);
    store.set_done(finished, {{"plate", {{"printable", true}}}});
    store.set_running(running);
    store.set_progress(running, 0.5, "[2/4] registered");
  }
  CaseStore store(dir);
  ASSERT_EQ(store.cases().size(), 1u);
  EXPECT_EQ(store.cases()[0].notes, "notes with 'quotes'; DROP TABLE cases;");
  const auto designs = store.designs(store.cases()[0].id);
  ASSERT_EQ(designs.size(), 3u);
  EXPECT_EQ(designs[0].version, 1);
  EXPECT_EQ(designs[2].version, 3);
  EXPECT_EQ(designs[0].status, DesignStatus::Done);
  EXPECT_EQ(designs[0].report["plate"]["printable"], true);
  EXPECT_EQ(store.queued_designs(), (std::vector<int64_t>{running, waiting}));
  EXPECT_EQ(store.find_design(running)->progress, 0.0);
  EXPECT_FALSE(store.find_case(99).has_value());
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace cleftplate::app
