#pragma once
/// The batch manifest of `ecml localize --batch`: a CSV file with a header naming (at least) the
/// columns map, scan and heading_deg, one frame per line. Relative paths are relative to the
/// manifest's folder; an empty heading_deg means "no prior" (the full circle is searched).
#include <optional>
#include <string>
#include <vector>

namespace ecml::io {

struct ManifestEntry {
  std::string map, scan;              ///< resolved paths
  std::optional<double> heading_deg;  ///< degrees counter-clockwise from east, within +-360
  int line = 0;                       ///< line number in the manifest (the header is line 1)
};

/// Reads the manifest at `path`; throws ecml::Error naming the file, the line and the problem
/// (missing columns, a wrong number of cells, an empty path, a heading that is not a number or
/// outside +-360 degrees, no frame at all).
std::vector<ManifestEntry> ReadManifest(const std::string& path);

}  // namespace ecml::io
