#pragma once
/// The models shipped in the repository's models/ folder, found beside the executable
/// (build/ecml -> ../models), where `make install` puts them (PREFIX/share/ecml/models) or in
/// the source tree, and the defaults of `ecml localize` built on
/// them: which models it pools and at how many views.
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace ecml::localize {

/// `ecml localize`'s default, which `ecml eval` reports as its `default` method: the shipped
/// dense model pooled with the shipped model that reads a 96-px BEV (176 m of scan) around each
/// 64-px tile, each seen at two views (as given and turned half way round). On the held-out
/// protocol 1.52 / 1.24 / 0.67 px against 4.15 / 6.73 / 1.60 for the dense model alone at four
/// quarter turns (the model notes in CHANGELOG.md). Without the partner in models/, the dense
/// model is searched alone.
inline constexpr const char* kDefaultModel = "siamese.ecml";
inline constexpr const char* kDefaultPartner = "siamese-context96-v2.ecml";
/// The cascade's default proposal model, pooled with kDefaultPartner as the dense search alone
/// pools them (ResolvePool).
inline constexpr const char* kDefaultProposalModel = "siamese.ecml";
/// Two views per model lose nothing measurable against four (1.48 / 1.29 / 0.62 px), at half the cost.
inline constexpr int kDefaultPairTestTimeTurns = 2;
/// Dense models score each heading from the BEV at the nearest multiple of 4 degrees, the lidar
/// template turned by at most 2 degrees (template_turn_deg): the default pair on the held-out
/// protocol 1.08 / 1.26 / 0.73 px against 1.52 / 1.24 / 0.67 exact, with 6 lidar-tower passes per
/// view instead of 21 (the model notes in CHANGELOG.md).
inline constexpr double kDefaultTemplateTurnDeg = 2.0;
/// A dense model searched alone is seen at four quarter turns by default (test-time views): on
/// the held-out protocol 4.15 / 6.73 / 1.60 px against 5.01 / 10.68 / 3.62 px for one view, at
/// about four times the cost of one view (the model notes in CHANGELOG.md).
inline constexpr int kDenseTestTimeTurns = 4;

/// Where a shipped model `name` (e.g. "siamese.ecml") is looked for, in order: each models folder,
/// then its baselines/ sub-folder (ecml-cnn, rsl, classifier).
std::vector<std::filesystem::path> ShippedModelCandidates(const std::string& name);

/// The shipped model `name`, or none when it is nowhere.
std::optional<std::string> FindShippedModel(const std::string& name);

/// The shipped model `name`; throws ecml::Error saying where it looked and what `instead` to do.
std::string ShippedModelPath(const std::string& name, const std::string& instead);

/// The shipped default's partner files (kDefaultPartner, or none when it is not shipped) and the
/// views per model that go with them.
struct DefaultPartners {
  std::vector<std::string> files;
  int test_time_turns = kDenseTestTimeTurns;
};
DefaultPartners FindDefaultPartners();

/// Model files given by the user (`what` names them in messages, e.g. "`ensemble_with`"): each
/// file as given, each folder as its *.ecml files in name order. Throws ecml::Error for a folder
/// without model files.
std::vector<std::string> ModelFilesIn(const std::vector<std::string>& given, const std::string& what);

/// The models pooled with a search's own model and the views of each.
struct Pool {
  std::vector<std::string> files;
  int test_time_turns = 1;
};

/// `shipped_default` (no model and no partners given): the shipped partner (kDefaultPartner, none
/// when it is not shipped) and its views; else the `given` files (ModelFilesIn, `what` names
/// them). The views: `asked_turns` when > 0, else the default pair's, four quarter turns for
/// another dense model (searched exhaustively), one otherwise. Shared by localize and bench so
/// they cannot drift.
Pool ResolvePool(bool shipped_default, const std::vector<std::string>& given, int asked_turns, bool dense,
                 const std::string& what = "`ensemble_with`");

}  // namespace ecml::localize
