#pragma once
/// The models shipped in the repository's models/ folder, found beside the executable
/// (build/ecml -> ../models) or in the source tree.
#include <algorithm>
#include <filesystem>
#include <optional>
#include <string>
#include <system_error>
#include <vector>

#include "ecml/core/error.h"

namespace ecml::app {

/// `ecml localize`'s default, which `ecml eval` reports as its `default` method: the shipped
/// dense model pooled with the shipped model that reads a 96-px BEV (176 m of scan) around each
/// 64-px tile, each seen at two views (as given and turned half way round). On the held-out
/// protocol 1.52 / 1.24 / 0.67 px against 4.15 / 6.73 / 1.60 for the dense model alone at four
/// quarter turns (models/README.md, "Session 14"). Without the partner in models/, the dense
/// model is searched alone.
inline constexpr const char* kDefaultModel = "siamese.ecml";
inline constexpr const char* kDefaultPartner = "siamese-context96-v2.ecml";
/// Two views per model lose nothing measurable against four (1.48 / 1.29 / 0.62 px), at half the cost.
inline constexpr int kDefaultPairTestTimeTurns = 2;
/// Dense models score each heading from the BEV at the nearest multiple of 4 degrees, the lidar
/// template turned by at most 2 degrees (--template-turn-deg): the default pair on the held-out
/// protocol 1.08 / 1.26 / 0.73 px against 1.52 / 1.24 / 0.67 exact, with 6 lidar-tower passes per
/// view instead of 21 (models/README.md, "Session 17").
inline constexpr double kDefaultTemplateTurnDeg = 2.0;
/// A dense model searched alone is seen at four quarter turns by default (test-time views): on
/// the held-out protocol 4.15 / 6.73 / 1.60 px against 5.01 / 10.68 / 3.62 px for one view, at
/// about four times the cost of one view (models/README.md).
inline constexpr int kDenseTestTimeTurns = 4;

/// The shipped default's partner files (kDefaultPartner, or none when it is not shipped) and the
/// views per model that go with them.
struct DefaultPartners {
  std::vector<std::string> files;
  int test_time_turns = kDenseTestTimeTurns;
};

/// Where a shipped model `name` (e.g. "siamese.ecml") is looked for, in order.
inline std::vector<std::filesystem::path> ShippedModelCandidates(const std::string& name) {
  namespace fs = std::filesystem;
  std::vector<fs::path> candidates;
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (!ec) {
    candidates.push_back(exe.parent_path() / ".." / "models" / name);
    candidates.push_back(exe.parent_path() / "models" / name);
  }
#ifdef ECML_SOURCE_DIR
  candidates.push_back(fs::path(ECML_SOURCE_DIR) / "models" / name);
#endif
  return candidates;
}

/// The shipped model `name`, or none when it is nowhere.
inline std::optional<std::string> FindShippedModel(const std::string& name) {
  std::error_code ec;
  for (const auto& c : ShippedModelCandidates(name))
    if (std::filesystem::is_regular_file(c, ec)) return c.lexically_normal().string();
  return std::nullopt;
}

/// The shipped model `name`; throws ecml::Error saying where it looked and what `instead` to do.
inline std::string ShippedModelPath(const std::string& name, const std::string& instead) {
  if (auto found = FindShippedModel(name)) return *found;
  std::string looked;
  for (const auto& c : ShippedModelCandidates(name))
    looked += (looked.empty() ? "" : ", ") + c.lexically_normal().string();
  Fail("no model: ", instead, " (no ", name, " in ", looked, ")");
}

inline DefaultPartners FindDefaultPartners() {
  DefaultPartners d;
  if (std::optional<std::string> partner = FindShippedModel(kDefaultPartner)) {
    d.files.push_back(*partner);
    d.test_time_turns = kDefaultPairTestTimeTurns;
  }
  return d;
}

/// Model files given on the command line (`flag`, for messages): each file as given, each folder
/// as its *.ecml files in name order. Throws ecml::Error for a folder without model files.
inline std::vector<std::string> ModelFilesIn(const std::vector<std::string>& given, const std::string& flag) {
  namespace fs = std::filesystem;
  std::vector<std::string> files;
  for (const std::string& g : given) {
    std::error_code ec;
    if (!fs::is_directory(g, ec)) {
      files.push_back(g);
      continue;
    }
    std::vector<std::string> in_folder;
    for (const fs::directory_entry& e : fs::directory_iterator(g, ec))
      if (e.path().extension() == ".ecml") in_folder.push_back(e.path().string());
    if (ec) Fail(flag, " ", g, ": cannot list the folder: ", ec.message());
    if (in_folder.empty()) Fail(flag, " ", g, ": a folder without .ecml model files");
    std::sort(in_folder.begin(), in_folder.end());
    files.insert(files.end(), in_folder.begin(), in_folder.end());
  }
  return files;
}

/// The models pooled with a search's own model and the views of each. `shipped_default` (no
/// --model, no --ensemble-with): the shipped partner and its views; else the `given` files. The
/// views: `asked_turns` when > 0, else the default pair's, four quarter turns for another dense
/// model (searched exhaustively), one otherwise. Shared by localize and bench so they cannot drift.
struct Pool {
  std::vector<std::string> files;
  int test_time_turns = 1;
};

inline Pool ResolvePool(bool shipped_default, const std::vector<std::string>& given, int asked_turns, bool dense) {
  const DefaultPartners partners = shipped_default ? FindDefaultPartners() : DefaultPartners{};
  Pool p;
  p.files = ModelFilesIn(shipped_default ? partners.files : given, "--ensemble-with");
  p.test_time_turns = asked_turns > 0      ? asked_turns
                      : shipped_default    ? partners.test_time_turns
                      : dense              ? kDenseTestTimeTurns
                                           : 1;
  return p;
}

}  // namespace ecml::app
