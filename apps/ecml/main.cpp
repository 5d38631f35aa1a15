/// ecml: cross-modal (lidar <-> satellite) localization. Subcommands register themselves.
#include <CLI/CLI.hpp>

#include <cstdio>
#include <exception>
#include <string>

#include "command.h"
#include "ecml/core/cpu.h"
#include "ecml/core/error.h"
#include "ecml/core/log.h"

int main(int argc, char** argv) {
  ecml::KeepFreedMemoryForReuse();  // before the first large tensor (core/cpu.h)
  CLI::App app{
      "ecml: localize a ground vehicle without GPS by matching its lidar scan against a "
      "satellite image (energy-based models, ICRA 2023 ECML).\n"
      "Conventions: headings in degrees counter-clockwise from east (KITTI OXTS yaw); map pixels "
      "with (0, 0) at the top-left corner; distances in metres."};
  app.require_subcommand(1);
  app.set_version_flag("--version", "ecml 0.1.0");
  for (auto setup : ecml::app::CommandRegistry()) setup(app);
  ecml::app::RawArguments().assign(argv, argv + argc);
  // Library messages name fields; the command that runs names its flags instead (warnings too).
  ecml::log::SetRewrite([&app](const std::string& message) {
    const auto ran = app.get_subcommands();
    return ran.empty() ? message : ecml::app::UserMessage(ran.front(), message);
  });
  struct Unset {
    ~Unset() { ecml::log::SetRewrite({}); }  // before `app` goes
  } unset;
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  } catch (const ecml::app::ExitStatus& e) {
    return e.code;
  } catch (const ecml::Error& e) {
    // Library messages name fields; the command that ran names its flags instead.
    const auto ran = app.get_subcommands();
    const std::string message = ran.empty() ? e.what() : ecml::app::UserMessage(ran.front(), e.what());
    std::fprintf(stderr, "ecml: error: %s\n", message.c_str());
    return 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "ecml: internal error: %s\n", e.what());
    return 2;
  }
  return 0;
}
