// `cleftplate serve`: the web GUI on a local port (app/server.h).
#include "app/commands.h"
#include "app/server.h"
#include "mesh/error.h"

#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <unistd.h>
#include <thread>

#ifndef CLEFTPLATE_WEB_DIST
#define CLEFTPLATE_WEB_DIST "web/dist"
#endif

namespace cleftplate::app {
namespace {
int stop_pipe[2] = {-1, -1};  // written by the signal handler, read by the watcher thread
}  // namespace

Command add_serve_command(CLI::App& app) {
  struct Arguments {
    std::string host = "127.0.0.1", data_dir, token, web_dir, network;
    int port = 8080, workers = 1;
    double max_upload_mb = 256;
  };
  auto args = std::make_shared<Arguments>();
  CLI::App* cmd = app.add_subcommand("serve", "Serve the web GUI for clinicians (cases, scans, designs) on a local port.");
  cmd->add_option("--host", args->host, "interface to listen on; any other than 127.0.0.1 asks for a token");
  cmd->add_option("--port", args->port, "port (0: any free port, printed)")->check(CLI::Range(0, 65535));
  cmd->add_option("--data-dir", args->data_dir, "case store (default: $XDG_DATA_HOME/cleftplate)");
  cmd->add_option("--token", args->token, "token every API request must carry (default: none on 127.0.0.1, else generated)");
  cmd->add_option("--workers", args->workers, "designs run at once")->check(CLI::Range(1, 16));
  cmd->add_option("--max-upload-mb", args->max_upload_mb, "largest scan upload, MiB")->check(CLI::Range(1.0, 4096.0));
  cmd->add_option("--web-dir", args->web_dir, "built front end (default: the one built with cleftplate)");
  cmd->add_option("--network", args->network, "landmark network weights (default: the shipped ones)");
  return [args]() {
    ServerOptions options;
    options.host = args->host;
    options.port = args->port;
    options.data_dir = args->data_dir.empty() ? default_data_dir() : std::filesystem::path(args->data_dir);
    options.token = args->token;
    if (options.token.empty() && !is_loopback(options.host)) options.token = random_token();
    options.workers = args->workers;
    if (!args->network.empty()) LandmarkNetwork::load(args->network);  // a bad file is refused before the server starts
    options.network = args->network;
    options.max_upload_bytes = static_cast<size_t>(args->max_upload_mb * (1 << 20));
    options.web_dir = args->web_dir.empty() ? std::filesystem::path(CLEFTPLATE_WEB_DIST) : std::filesystem::path(args->web_dir);

    DesignServer server(options);
    const int port = server.bind();
    const std::string address = "http://" + options.host + ":" + std::to_string(port) + "/";
    std::printf("cleftplate serve: %s (cases in %s, %d worker%s)\n", address.c_str(), options.data_dir.c_str(), options.workers,
                options.workers == 1 ? "" : "s");
    if (!options.token.empty()) std::printf("token: %s (open %s?token=%s)\n", options.token.c_str(), address.c_str(), options.token.c_str());
    std::fflush(stdout);

    // SIGINT and SIGTERM stop the server cleanly. The handler only writes to a pipe (all that is
    // safe in a handler, whichever thread the signal lands on); a watcher thread reads it and stops
    // the server outside any request.
    if (pipe(stop_pipe) != 0) throw InputError("cannot set up the server's stop signal");
    struct sigaction action {};
    action.sa_handler = [](int) {
      const char byte = 1;
      [[maybe_unused]] auto written = write(stop_pipe[1], &byte, 1);
    };
    sigemptyset(&action.sa_mask);
    sigaction(SIGINT, &action, nullptr);
    sigaction(SIGTERM, &action, nullptr);
    std::thread watcher([&] {
      char byte = 0;
      if (read(stop_pipe[0], &byte, 1) == 1 && byte == 1)
        std::fprintf(stderr, "cleftplate serve: stopping (designs that are running finish first)\n");
      server.stop();
    });
    server.run();
    // run() also returns when listening fails: this byte ends the watcher then (after a signal it
    // is never read).
    const char done = 0;
    [[maybe_unused]] auto written = write(stop_pipe[1], &done, 1);
    watcher.join();
    return kSuccess;
  };
}

}  // namespace cleftplate::app
