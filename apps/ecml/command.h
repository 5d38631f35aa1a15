#pragma once
/// Each subcommand lives in its own file and registers itself with ECML_COMMAND; main() builds
/// the CLI from the registry. Commands throw ecml::Error for user errors; main prints them.
#include <CLI/CLI.hpp>

#include <cmath>
#include <functional>
#include <initializer_list>
#include <limits>
#include <map>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "ecml/core/enum_names.h"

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

/// A CLI11 check that a number is finite and within [lo, hi] (hi may be infinite); the message
/// says the range in the option's own terms: "must be within -360..360, got 400".
inline CLI::Validator Within(double lo, double hi = std::numeric_limits<double>::infinity()) {
  const auto show = [](double v) {  // whole numbers in full (2147483648, not 2.14748e+09)
    std::ostringstream s;
    if (v == std::floor(v) && std::abs(v) < 1e15)
      s << static_cast<long long>(v);
    else
      s << v;
    return s.str();
  };
  const std::string range = std::isinf(hi) ? ">= " + show(lo) : show(lo) + ".." + show(hi);
  return CLI::Validator(
      [=](std::string& input) -> std::string {
        double v = 0;
        if (!CLI::detail::lexical_cast(input, v) || !std::isfinite(v)) return "must be a finite number, got " + input;
        if (v < lo || v > hi) return "must be within " + range + ", got " + input;
        return {};
      },
      "[" + range + "]");
}

/// A CLI11 check that a number is finite and > 0.
inline CLI::Validator Positive() {
  return CLI::Validator(
      [](std::string& input) -> std::string {
        double v = 0;
        if (!CLI::detail::lexical_cast(input, v) || !std::isfinite(v) || !(v > 0)) return "must be > 0, got " + input;
        return {};
      },
      "[> 0]");
}

/// Why `input` is none of the names of T's one name table (core/enum_names.h); empty when it is one.
template <typename T>
std::string EnumNameError(const std::string& input) {
  for (const auto& [v, n] : EnumNames<T>::Table())
    if (n == input) return {};
  return "must be " + NameList<T>() + ", got '" + input + "'";
}

/// A check that a value is one of the names of T's table (options of several names).
template <typename T>
CLI::Validator EnumNameCheck() {
  return CLI::Validator([](std::string& input) { return EnumNameError<T>(input); }, "");
}

/// `o` (bound to a field of enum type T) reads the names of T's one name table and shows them
/// as its type, with `value` as its default by name (CLI11 itself reads numbers).
template <typename T>
CLI::Option* EnumNamesOf(CLI::Option* o, const T& value) {
  std::string names;
  for (const auto& [v, n] : EnumNames<T>::Table()) names += (names.empty() ? "" : "|") + n;
  o->transform(CLI::Validator(
      [](std::string& input) -> std::string {
        std::string error = EnumNameError<T>(input);
        if (error.empty()) input = std::to_string(static_cast<int>(ParseName<T>(input, "")));
        return error;
      },
      ""));
  o->type_name(names);
  o->default_str(NameOf(value));
  return o;
}

/// Library messages name an option by its field, in backticks (`optim.lr`, `source_mpp`); they
/// know no flags. A command that binds a flag to such a field says so with NameField, and the
/// errors it reports carry the flag instead: UserMessage (main() applies it to every
/// ecml::Error of the command that ran).
inline std::map<const CLI::App*, std::map<std::string, std::string>>& FieldFlags() {
  static std::map<const CLI::App*, std::map<std::string, std::string>> flags;
  return flags;
}

/// Within `command`, the field `field` is set by `flag` ("--lr").
/// Puts `flags` (registered already) under the heading `group` of `command`'s --help; throws
/// CLI11's OptionNotFound at start-up for a flag that does not exist.
inline void Group(CLI::App* command, const std::string& group, std::initializer_list<const char*> flags) {
  for (const char* flag : flags) command->get_option(flag)->group(group);
}

inline void NameField(const CLI::App* command, const std::string& field, const std::string& flag) {
  FieldFlags()[command][field] = flag;
}

/// NameField for each (field, flag) pair.
inline void NameFields(const CLI::App* command, std::initializer_list<std::pair<const char*, const char*>> pairs) {
  for (const auto& [field, flag] : pairs) NameField(command, field, flag);
}

/// `message` with every `field` that `command` binds to a flag written as that flag; other
/// fields keep their backticks.
inline std::string UserMessage(const CLI::App* command, const std::string& message) {
  const auto table = FieldFlags().find(command);
  if (table == FieldFlags().end()) return message;
  std::string out;
  std::size_t at = 0;
  while (at < message.size()) {
    const std::size_t open = message.find('`', at);
    const std::size_t close = open == std::string::npos ? open : message.find('`', open + 1);
    if (close == std::string::npos) break;
    const auto flag = table->second.find(message.substr(open + 1, close - open - 1));
    out += message.substr(at, open - at);
    out += flag == table->second.end() ? message.substr(open, close - open + 1) : flag->second;
    at = close + 1;
  }
  return out + message.substr(at);
}

struct CommandRegistrar {
  explicit CommandRegistrar(CommandSetup setup) { CommandRegistry().push_back(setup); }
};

}  // namespace ecml::app

#define ECML_COMMAND(setup_fn) \
  static const ::ecml::app::CommandRegistrar ecml_registrar_##setup_fn(&setup_fn)
