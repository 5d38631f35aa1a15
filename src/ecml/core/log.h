#pragma once
/// The library's messages to the user that are not errors (a skipped frame, an assumption made
/// about a file): one spdlog logger on stderr, printed as "warning: ..." and "info: ...", so the
/// library never writes to stderr by hand and an app can quiet it in one place.
#include <functional>
#include <string>

#include "ecml/core/error.h"

namespace ecml::log {

enum class Level { kInfo, kWarning, kOff };

/// The lowest level printed (default kInfo).
void SetLevel(Level level);

/// Rewrites every message before it is printed (an app naming its flags where the library names
/// fields, as it does for errors); empty: printed as given.
void SetRewrite(std::function<std::string(const std::string&)> rewrite);

void WriteWarning(const std::string& message);
void WriteInfo(const std::string& message);

/// The streamed arguments as one line ("warning: " + message).
template <typename... Args>
void Warn(const Args&... args) {
  WriteWarning(detail::Concat(args...));
}
/// The streamed arguments as one line ("info: " + message).
template <typename... Args>
void Info(const Args&... args) {
  WriteInfo(detail::Concat(args...));
}

}  // namespace ecml::log
