#include "ecml/localize/shipped_models.h"

#include <algorithm>
#include <system_error>

#include "ecml/core/error.h"

namespace ecml::localize {

namespace fs = std::filesystem;

std::vector<fs::path> ShippedModelCandidates(const std::string& name) {
  std::vector<fs::path> folders;
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (!ec) {
    folders.push_back(exe.parent_path() / ".." / "models");
    folders.push_back(exe.parent_path() / "models");
  }
#ifdef ECML_INSTALLED_MODELS_DIR
  folders.push_back(ECML_INSTALLED_MODELS_DIR);
#endif
#ifdef ECML_SOURCE_DIR
  folders.push_back(fs::path(ECML_SOURCE_DIR) / "models");
#endif
  std::vector<fs::path> candidates;
  for (const fs::path& f : folders) candidates.push_back(f / name);
  for (const fs::path& f : folders) candidates.push_back(f / "baselines" / name);  // Table I's baselines
  return candidates;
}

std::optional<std::string> FindShippedModel(const std::string& name) {
  std::error_code ec;
  for (const auto& c : ShippedModelCandidates(name))
    if (fs::is_regular_file(c, ec)) return c.lexically_normal().string();
  return std::nullopt;
}

std::string ShippedModelPath(const std::string& name, const std::string& instead) {
  if (auto found = FindShippedModel(name)) return *found;
  std::string looked;
  for (const auto& c : ShippedModelCandidates(name))
    looked += (looked.empty() ? "" : ", ") + c.lexically_normal().string();
  Fail("no model: ", instead, " (no ", name, " in ", looked, ")");
}

std::vector<std::string> ModelFilesIn(const std::vector<std::string>& given, const std::string& what) {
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
    if (ec) Fail(what, " ", g, ": cannot list the folder: ", ec.message());
    if (in_folder.empty()) Fail(what, " ", g, ": a folder without .ecml model files");
    std::sort(in_folder.begin(), in_folder.end());
    files.insert(files.end(), in_folder.begin(), in_folder.end());
  }
  return files;
}

DefaultPartners FindDefaultPartners() {
  DefaultPartners d;
  if (std::optional<std::string> partner = FindShippedModel(kDefaultPartner)) {
    d.files.push_back(*partner);
    d.test_time_turns = kDefaultPairTestTimeTurns;
  }
  return d;
}

Pool ResolvePool(bool shipped_default, const std::vector<std::string>& given, int asked_turns, bool dense,
                 const std::string& what) {
  const DefaultPartners partners = shipped_default ? FindDefaultPartners() : DefaultPartners{};
  Pool p;
  p.files = shipped_default ? partners.files : ModelFilesIn(given, what);
  p.test_time_turns = asked_turns > 0      ? asked_turns
                      : shipped_default    ? partners.test_time_turns
                      : dense              ? kDenseTestTimeTurns
                                           : 1;
  return p;
}

}  // namespace ecml::localize
