#pragma once
/// Cells of the reports' tables: numbers, shares, CSV and HTML escaping, one HTML table.
#include <string>
#include <vector>

namespace ecml::eval {

std::string Num(double v, int precision = 2);
/// "67%"; "-" for a negative share (none of that kind).
std::string Pct(double share);
std::string HtmlEscape(const std::string& s);
std::string CsvCell(const std::string& s);
std::string HtmlTable(const std::vector<std::string>& header, const std::vector<std::vector<std::string>>& rows);
/// "67% of 3": a share of `n` fixes; "-" when none was assessed.
std::string FlaggedCell(double share, int n, int assessed);

}  // namespace ecml::eval
