#pragma once
/// `ecml train`'s flags over the fields of its config (train/train_config.h): given on the command
/// line, a flag overrides its field of --config's settings.
#include <CLI/CLI.hpp>

#include <memory>
#include <string>
#include <type_traits>

#include <nlohmann/json.hpp>

#include "command.h"
#include "train_args.h"

namespace ecml::app {

/// Registers a flag that, when given, overrides one config field (named once, as group and
/// field of TrainConfig); its help shows the field's default from the config struct.
/// (The field may belong to a base of the group: TrainConfig::Model is a model::NetworkSpec.)
template <typename Group, typename Owner, typename T>
inline CLI::Option* Flag(CLI::App& cmd, TrainArgs& a, const std::string& name, Group train::TrainConfig::*group,
                  T Owner::*field, const std::string& help) {
  static_assert(std::is_base_of_v<Owner, Group>);
  T& holder = a.flags.*group.*field;
  if constexpr (std::is_same_v<T, nlohmann::json>) {
    // A JSON object on the command line: kept as text, checked, parsed when applied.
    auto text = std::make_shared<std::string>(holder.dump());
    CLI::Option* o = cmd.add_option(name, *text, help);
    o->default_str(*text);
    o->check(CLI::Validator(
        [](std::string& input) -> std::string {
          try {
            if (nlohmann::json::parse(input).is_object()) return {};
          } catch (const nlohmann::json::exception&) {
          }
          return "must be a JSON object, e.g. '{\"embed_dim\": 32}', got '" + input + "'";
        },
        "JSON"));
    a.overrides.emplace_back(o, [group, field, text](train::TrainConfig& c) {
      c.*group.*field = nlohmann::json::parse(*text);
    });
    return o;
  } else {
    CLI::Option* o = cmd.add_option(name, holder, help);
    if constexpr (std::is_same_v<T, bool>) {
      o->default_str(holder ? "true" : "false");  // as the flag is written (CLI11 would show 0/1)
    } else if constexpr (std::is_enum_v<T>) {
      EnumNamesOf(o, holder);  // names only, from the enum's one name table
    } else {
      o->capture_default_str();
    }
    a.overrides.emplace_back(o, [group, field, &holder](train::TrainConfig& c) { c.*group.*field = holder; });
    return o;
  }
}


}  // namespace ecml::app
