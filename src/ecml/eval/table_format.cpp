#include "ecml/eval/table_format.h"

#include <cstdio>

namespace ecml::eval {

std::string Num(double v, int precision) {
  char b[64];
  std::snprintf(b, sizeof b, "%.*f", precision, v);
  return b;
}

std::string Pct(double share) { return share < 0 ? "-" : Num(100.0 * share, 0) + "%"; }

std::string HtmlEscape(const std::string& s) {
  std::string out;
  for (char c : s) {
    if (c == '&') out += "&amp;";
    else if (c == '<') out += "&lt;";
    else if (c == '>') out += "&gt;";
    else if (c == '"') out += "&quot;";
    else out += c;
  }
  return out;
}

std::string CsvCell(const std::string& s) {
  if (s.find_first_of(",\"\n") == std::string::npos) return s;
  std::string q = "\"";
  for (char c : s) q += c == '"' ? std::string("\"\"") : std::string(1, c);
  return q + "\"";
}

std::string HtmlTable(const std::vector<std::string>& header, const std::vector<std::vector<std::string>>& rows) {
  std::string s = "<table>\n<tr>";
  for (const auto& h : header) s += "<th>" + HtmlEscape(h) + "</th>";
  s += "</tr>\n";
  for (const auto& row : rows) {
    s += "<tr>";
    for (const auto& c : row) s += "<td>" + HtmlEscape(c) + "</td>";
    s += "</tr>\n";
  }
  return s + "</table>\n";
}

std::string FlaggedCell(double share, int n, int assessed) {
  if (assessed == 0) return "-";
  if (n == 0) return "none of 0";
  return Pct(share) + " of " + std::to_string(n);
}

}  // namespace ecml::eval
