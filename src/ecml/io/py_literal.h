#pragma once
/// Internal: the subset of Python literals that NumPy .npy headers use (dicts, lists, tuples,
/// strings, integers, True/False/None), parsed with a nesting limit so hostile headers cannot
/// exhaust the stack.
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace ecml::io::detail {

struct PyValue {
  enum class Kind { kNone, kBool, kInt, kStr, kList, kTuple, kDict } kind = Kind::kNone;
  bool boolean = false;
  long long integer = 0;
  std::string str;
  std::vector<PyValue> items;                        ///< list/tuple elements
  std::vector<std::pair<PyValue, PyValue>> entries;  ///< dict entries

  /// The value of string key `key` in a dict, or nullptr.
  const PyValue* Get(const std::string& key) const;
};

/// Parses `text` as one Python literal; throws ecml::Error naming `path` when malformed.
PyValue ParsePyLiteral(std::string_view text, const std::string& path);

}  // namespace ecml::io::detail
