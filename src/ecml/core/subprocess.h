#pragma once
/// Child processes for `ecml train --nproc` (one rank each) and for tests that run the CLI:
/// spawn with extra environment variables and an optional log file, wait, kill.
#include <sys/types.h>

#include <string>
#include <utility>
#include <vector>

namespace ecml {

/// Starts argv[0] (a path) with argv and the current environment plus `env` (overriding);
/// stdout and stderr go to `log` (appended) when it is not empty. Throws ecml::Error when the
/// process cannot be started.
pid_t SpawnProcess(const std::vector<std::string>& argv,
                   const std::vector<std::pair<std::string, std::string>>& env = {}, const std::string& log = "");

/// Waits for `pid`: its exit status, or -signal when a signal ended it.
int WaitProcess(pid_t pid);

/// The path of the running executable (/proc/self/exe).
std::string SelfExecutable();

}  // namespace ecml
