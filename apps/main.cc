// vigil: the command-line front end. See README.md for the commands.

#include <cstdlib>
#include <exception>
#include <iostream>
#include <new>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "apps/commands.h"
#include "robot/checks.h"
#include "robot/errors.h"

namespace {

// CLI11 reports both "vigil robot" and "vigil robot teleport" as "A
// subcommand is required"; say which command needs one, what it expected
// and which word it did not know.
std::string DescribeParseError(const CLI::App& app, const CLI::ParseError& error) {
  const CLI::App* deepest = &app;
  std::string path = app.get_name();
  while (!deepest->get_subcommands().empty()) {
    deepest = deepest->get_subcommands().front();
    path += " " + deepest->get_name();
  }
  const auto choices = deepest->get_subcommands({});
  if (choices.empty() || dynamic_cast<const CLI::RequiredError*>(&error) == nullptr) {
    return error.what();
  }
  std::string expected;
  for (const CLI::App* sub : choices) expected += (expected.empty() ? "" : ", ") + sub->get_name();
  const std::vector<std::string> unknown = deepest->remaining();
  if (unknown.empty()) return path + ": a command is required (one of: " + expected + ")";
  return path + ": unknown command '" + unknown.front() + "' (expected one of: " + expected + ")";
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "Vigil: workspace monitoring and collision-avoiding Cartesian NMPC for "
      "mobile manipulators",
      "vigil"};
  app.set_version_flag("--version", VIGIL_VERSION);
  app.require_subcommand(1);
  // Resource caps (robot/checks.h), before any subcommand runs; OpenCV's own
  // cap on decoded image pixels follows the image_pixels cap, so that an
  // oversized image is refused before it is decoded.
  const auto image_cap = [] {
    setenv("OPENCV_IO_MAX_IMAGE_PIXELS", std::to_string(vigil::Limits().image_pixels).c_str(), 1);
  };
  image_cap();
  app.add_option_function<std::vector<std::string>>(
         "--limit",
         [&](const std::vector<std::string>& assignments) {
           for (const std::string& a : assignments) vigil::SetLimit(a);
           image_cap();
         },
         "NAME=VALUE: raise or lower a resource cap, before the command (README: Limits)")
      ->type_name("NAME=VALUE");
  vigil::apps::RegisterRobotCommands(app);
  vigil::apps::RegisterInspectCommand(app);
  vigil::apps::RegisterMonitorCommand(app);
  vigil::apps::RegisterFilterCommand(app);
  vigil::apps::RegisterSimCommand(app);
  vigil::apps::RegisterPaperCommand(app);
  vigil::apps::RegisterBenchCommands(app);
  vigil::apps::RegisterAuditCommand(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    if (e.get_exit_code() == 0) return app.exit(e);  // --help
    std::cerr << "vigil: error: " << DescribeParseError(app, e) << "\n";
    return 2;
  } catch (const vigil::InputError& e) {
    std::cerr << "vigil: error: " << e.what() << "\n";
    return 1;
  } catch (const std::bad_alloc&) {
    // Caps are checked before allocating (robot/checks.h); this is a cap
    // raised with --limit, or a machine with less memory than the input needs.
    std::cerr << "vigil: error: out of memory (an input larger than this machine's memory, or a cap raised with "
                 "--limit)\n";
    return 1;
  } catch (const std::exception& e) {
    std::cerr << "vigil: internal error: " << e.what() << "\n";
    return 3;
  }
  return 0;
}
