#pragma once
/// Each subcommand lives in its own file and registers itself with ECML_COMMAND; main() builds
/// the CLI from the registry. Commands throw ecml::Error for user errors; main prints them.
#include <CLI/CLI.hpp>

#include <functional>
#include <string>
#include <vector>

namespace ecml::app {

/// Adds one subcommand (its options and its callback) to the root app.
using CommandSetup = void (*)(CLI::App& root);

inline std::vector<CommandSetup>& CommandRegistry() {
  static std::vector<CommandSetup> registry;
  return registry;
}

/// Thrown by a command that finished its work but must exit with a non-zero status (e.g.
/// `ecml localize --require-reliable` on an unreliable fix: 3); main() returns `code`.
struct ExitStatus {
  int code;
};

/// The process's own arguments (argv), set by main() before parsing: for commands that start
/// copies of themselves (`ecml train --nproc`).
inline std::vector<std::string>& RawArguments() {
  static std::vector<std::string> arguments;
  return arguments;
}

struct CommandRegistrar {
  explicit CommandRegistrar(CommandSetup setup) { CommandRegistry().push_back(setup); }
};

}  // namespace ecml::app

#define ECML_COMMAND(setup_fn) \
  static const ::ecml::app::CommandRegistrar ecml_registrar_##setup_fn(&setup_fn)
