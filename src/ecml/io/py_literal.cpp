#include "ecml/io/py_literal.h"

#include "ecml/core/error.h"

namespace ecml::io::detail {
namespace {

constexpr int kMaxDepth = 16;

class PyLiteralParser {
 public:
  PyLiteralParser(std::string_view text, const std::string& path) : text_(text), path_(path) {}

  PyValue ParseAll() {
    PyValue v = Parse(0);
    SkipSpace();
    if (pos_ != text_.size()) Bad("unexpected text after the header dict");
    return v;
  }

 private:
  [[noreturn]] void Bad(const char* what) const {
    Fail("file ", path_, ": malformed NumPy header (", what, " at character ", pos_, ")");
  }
  void SkipSpace() {
    while (pos_ < text_.size() && (text_[pos_] == ' ' || text_[pos_] == '\t' || text_[pos_] == '\n' ||
                                   text_[pos_] == '\r' || text_[pos_] == '\0'))
      ++pos_;
  }
  bool Eat(char c) {
    SkipSpace();
    if (pos_ < text_.size() && text_[pos_] == c) {
      ++pos_;
      return true;
    }
    return false;
  }
  bool Word(std::string_view w) {
    if (text_.substr(pos_, w.size()) != w) return false;
    pos_ += w.size();
    return true;
  }

  PyValue Parse(int depth) {
    if (depth > kMaxDepth) Bad("nesting too deep");
    SkipSpace();
    if (pos_ >= text_.size()) Bad("unexpected end");
    PyValue v;
    const char c = text_[pos_];
    if (c == '{') {
      ++pos_;
      v.kind = PyValue::Kind::kDict;
      while (!Eat('}')) {
        PyValue key = Parse(depth + 1);
        if (!Eat(':')) Bad("expected ':'");
        PyValue value = Parse(depth + 1);
        v.entries.emplace_back(std::move(key), std::move(value));
        if (!Eat(',')) {
          if (!Eat('}')) Bad("expected ',' or '}'");
          break;
        }
      }
    } else if (c == '[' || c == '(') {
      const char close = c == '[' ? ']' : ')';
      ++pos_;
      v.kind = c == '[' ? PyValue::Kind::kList : PyValue::Kind::kTuple;
      while (!Eat(close)) {
        v.items.push_back(Parse(depth + 1));
        if (!Eat(',')) {
          if (!Eat(close)) Bad("expected ',' or a closing bracket");
          break;
        }
      }
    } else if (c == '\'' || c == '"') {
      v.kind = PyValue::Kind::kStr;
      ++pos_;
      while (true) {
        if (pos_ >= text_.size()) Bad("unterminated string");
        const char ch = text_[pos_++];
        if (ch == c) break;
        if (ch == '\\') {
          if (pos_ >= text_.size()) Bad("unterminated string");
          v.str.push_back(text_[pos_++]);
        } else {
          v.str.push_back(ch);
        }
      }
    } else if (c == '-' || c == '+' || (c >= '0' && c <= '9')) {
      v.kind = PyValue::Kind::kInt;
      const bool negative = c == '-';
      if (c == '-' || c == '+') ++pos_;
      if (pos_ >= text_.size() || text_[pos_] < '0' || text_[pos_] > '9') Bad("expected a digit");
      unsigned long long n = 0;
      while (pos_ < text_.size() && text_[pos_] >= '0' && text_[pos_] <= '9') {
        if (n > (1ULL << 62)) Bad("integer too large");
        n = n * 10 + static_cast<unsigned>(text_[pos_++] - '0');
      }
      if (pos_ < text_.size() && text_[pos_] == 'L') ++pos_;  // Python 2 long
      v.integer = negative ? -static_cast<long long>(n) : static_cast<long long>(n);
    } else if (Word("True")) {
      v.kind = PyValue::Kind::kBool;
      v.boolean = true;
    } else if (Word("False")) {
      v.kind = PyValue::Kind::kBool;
    } else if (Word("None")) {
    } else {
      Bad("unexpected character");
    }
    return v;
  }

  std::string_view text_;
  std::size_t pos_ = 0;
  const std::string& path_;
};

}  // namespace

const PyValue* PyValue::Get(const std::string& key) const {
  for (const auto& [k, v] : entries)
    if (k.kind == Kind::kStr && k.str == key) return &v;
  return nullptr;
}

PyValue ParsePyLiteral(std::string_view text, const std::string& path) { return PyLiteralParser(text, path).ParseAll(); }

}  // namespace ecml::io::detail
