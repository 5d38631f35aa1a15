#pragma once
/// One name table per enum, converted at the edges (YAML, JSON, CLI) and nowhere else:
///   template <> struct EnumNames<Loss> { static const auto& Table() { ... {Loss::kL1, "l1"} ... } };
///   NameOf(Loss::kL1) == "l1";  ParseName<Loss>("l1", "optim.loss") == Loss::kL1
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "ecml/core/error.h"

namespace ecml {

/// Specialise with `static const std::vector<std::pair<E, std::string>>& Table()`: every value
/// once, in the order messages list them.
template <typename E>
struct EnumNames;

template <typename E>
std::string NameOf(E value) {
  for (const auto& [v, name] : EnumNames<E>::Table())
    if (v == value) return name;
  throw std::logic_error("an enum value without a name");
}

/// "a, b or c": the names, for messages.
template <typename E>
std::string NameList() {
  const auto& table = EnumNames<E>::Table();
  std::string out;
  for (std::size_t i = 0; i < table.size(); ++i)
    out += (i == 0 ? "" : i + 1 == table.size() ? " or " : ", ") + ("'" + table[i].second + "'");
  return out;
}

/// The value named `name`; throws ecml::Error "`what`: 'x' is not 'a', 'b' or 'c'" otherwise.
template <typename E>
E ParseName(const std::string& name, const std::string& what) {
  for (const auto& [v, n] : EnumNames<E>::Table())
    if (n == name) return v;
  Fail(what, ": '", name, "' is not ", NameList<E>());
}

}  // namespace ecml
