// cleftplate: automatic design of presurgical plates for newborns with cleft lip and palate.
#include "app/commands.h"
#include "landmarks/landmarker.h"
#include "mesh/error.h"

#include <cstdio>
#include <exception>
#include <map>
#include <new>

#ifndef CLEFTPLATE_VERSION
#define CLEFTPLATE_VERSION "0.0.0"
#endif

namespace {
int report_error(const char* message, int code) {
  std::fprintf(stderr, "error: %s\n", message);
  return code;
}
}  // namespace

int main(int argc, char** argv) {
  using namespace cleftplate::app;
  cleftplate::keep_freed_memory();
  CLI::App app{"cleftplate " CLEFTPLATE_VERSION
               ": designs 3D-printable presurgical plates for newborns with cleft lip and palate\n"
               "from an intraoral scan or a digitised cast. Units are millimetres.",
               "cleftplate"};
  app.set_version_flag("--version", "cleftplate " CLEFTPLATE_VERSION);
  app.require_subcommand(0, 1);
  app.footer("Run 'cleftplate help COMMAND' for the options of one command.");

  std::map<const CLI::App*, Command> commands;
  auto remember = [&](Command command) { commands[app.get_subcommands({}).back()] = std::move(command); };
  remember(add_design_command(app));
  remember(add_check_command(app));
  remember(add_phantom_command(app));
  remember(add_templates_command(app));
  remember(add_register_command(app));
  remember(add_picture_command(app));
  remember(add_landmarks_command(app));
  remember(add_train_command(app));
  remember(add_convert_network_command(app));
  remember(add_export_network_command(app));
  remember(add_export_annotations_command(app));
  remember(add_batch_command(app));
  remember(add_serve_command(app));

  std::string help_topic;
  CLI::App* help = app.add_subcommand("help", "Show the options of a command, or this overview.");
  help->add_option("COMMAND", help_topic, "command to describe");

  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::fprintf(stderr, "error: %s\nRun 'cleftplate help' for usage.\n", e.what());
    return kUsageError;
  }

  if (help->parsed() || app.get_subcommands().empty()) {
    if (help_topic.empty()) {
      std::printf("%s", app.help().c_str());
      return app.get_subcommands().empty() ? kUsageError : kSuccess;
    }
    for (const auto& [sub, command] : commands)
      if (sub->get_name() == help_topic) {
        std::printf("%s", sub->help().c_str());
        return kSuccess;
      }
    std::fprintf(stderr, "error: no command '%s'; run 'cleftplate help' for the list\n", help_topic.c_str());
    return kUsageError;
  }

  try {
    return commands.at(app.get_subcommands().front())();
  } catch (const cleftplate::InputError& e) {
    return report_error(e.what(), kInputError);
  } catch (const std::bad_alloc&) {
    return report_error("out of memory while processing the input", kInputError);
  } catch (const std::exception& e) {
    // Not an input problem the user can fix: say so plainly, still without a crash.
    std::string message = std::string("internal failure: ") + e.what();
    return report_error(message.c_str(), kInputError);
  }
}
