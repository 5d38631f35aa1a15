#pragma once
/// `ecml eval --protocol FILE` and `ecml train --protocol FILE --fold NAME`: the flags that name
/// a protocol (configs/protocols/*.yaml) and where its shared data lie.
#include <CLI/CLI.hpp>

#include <cstdlib>
#include <filesystem>
#include <string>

#include "ecml/protocol/protocol_spec.h"

namespace ecml::app {

struct ProtocolArgs {
  std::string file;       ///< --protocol
  std::string data_dir;   ///< --protocol-data: in place of the protocol's data_dir
  std::string shared;     ///< --shared: in place of $ECML_SHARED or ../shared
};

inline void AddProtocolFlags(CLI::App* cmd, ProtocolArgs* a, const std::string& what) {
  cmd->add_option("--protocol", a->file, what)->check(CLI::ExistingFile);
  cmd->add_option("--protocol-data", a->data_dir, "--protocol: prepared places go here (default: the protocol's data_dir)");
  cmd->add_option("--shared", a->shared,
                  "--protocol: the folder ${shared} names in it (default: $ECML_SHARED, else ../shared beside the "
                  "source tree, else ./../shared)");
}

/// The shared data folder: --shared, $ECML_SHARED, ../shared beside the sources, ../shared.
inline std::string SharedDir(const ProtocolArgs& a) {
  namespace fs = std::filesystem;
  if (!a.shared.empty()) return a.shared;
  if (const char* env = std::getenv("ECML_SHARED"); env && *env) return env;
  const fs::path beside = fs::path(ECML_SOURCE_DIR).parent_path() / "shared";
  if (fs::is_directory(beside)) return beside.string();
  return "../shared";
}

inline protocol::ProtocolSpec LoadProtocolArgs(const ProtocolArgs& a) {
  protocol::ProtocolSpec spec = protocol::LoadProtocol(a.file, SharedDir(a));
  if (!a.data_dir.empty()) spec.data_dir = a.data_dir;
  return spec;
}

}  // namespace ecml::app
