#pragma once
// The `vigil` subcommands. Each Register* adds its subcommands to the app;
// their callbacks throw vigil::InputError for bad input, which main() turns
// into one line on stderr and a non-zero exit.

#include <string>

#include <CLI/CLI.hpp>
#include <Eigen/Core>

namespace vigil::apps {

void RegisterRobotCommands(CLI::App& app);
void RegisterBenchCommands(CLI::App& app);
void RegisterInspectCommand(CLI::App& app);
void RegisterMonitorCommand(CLI::App& app);
void RegisterFilterCommand(CLI::App& app);
void RegisterSimCommand(CLI::App& app);
/// `vigil bench pipeline`, added to the `bench` subcommand.
void RegisterBenchPipelineCommand(CLI::App& bench);
void RegisterPaperCommand(CLI::App& app);
void RegisterAuditCommand(CLI::App& app);

/// A file of the embedded default data, e.g. DataPath("worlds/cell.yaml").
std::string DataPath(const std::string& relative);
/// The robot YAML used when a command is given none.
std::string DefaultRobotPath();
/// The sensor rig of the default robot (the paper's Fig. 2).
std::string DefaultRigPath();

/// Parses "v1,v2,...,vn" given to argument `arg` (e.g. "--q").
/// @throws InputError naming `arg` for an empty list or a non-number.
Eigen::VectorXd ParseNumberList(const std::string& text, const std::string& arg);

}  // namespace vigil::apps
