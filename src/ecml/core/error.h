#pragma once
/// Errors that users can cause (bad files, bad options) travel as ecml::Error with a message that
/// names the file and the problem; the CLI prints it and exits non-zero. Broken invariants use
/// ECML_CHECK, which survives release builds.
#include <sstream>
#include <stdexcept>
#include <string>

namespace ecml {

/// An expected failure with a user-facing message.
class Error : public std::runtime_error {
 public:
  explicit Error(const std::string& what) : std::runtime_error(what) {}
};

namespace detail {
template <typename... Args>
std::string Concat(const Args&... args) {
  std::ostringstream out;
  (out << ... << args);
  return out.str();
}
}  // namespace detail

/// Throws ecml::Error with the streamed arguments as its message.
template <typename... Args>
[[noreturn]] void Fail(const Args&... args) {
  throw Error(detail::Concat(args...));
}

}  // namespace ecml

/// Invariant check that stays in release builds (not for user input: use ecml::Fail there).
#define ECML_CHECK(cond, ...)                                                              \
  do {                                                                                     \
    if (!(cond))                                                                           \
      throw std::logic_error(::ecml::detail::Concat(__FILE__, ":", __LINE__, ": check '",  \
                                                    #cond, "' failed: ", ##__VA_ARGS__)); \
  } while (0)
