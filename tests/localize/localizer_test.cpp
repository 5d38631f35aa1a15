#include "ecml/localize/localizer.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <string>

#include "ecml/core/error.h"
#include "ecml/localize/shipped_models.h"
#include "testing.h"

namespace ecml::localize {
namespace {

/// A model file shipped in the source tree's models/ folder.
std::string Shipped(const std::string& name) { return std::string(ECML_SOURCE_DIR) + "/models/" + name; }

/// The message of the ecml::Error that `fn` throws ("" and a test failure when none).
template <class Fn>
std::string ErrorOf(Fn fn) {
  try {
    fn();
  } catch (const Error& e) {
    return e.what();
  }
  ADD_FAILURE() << "no ecml::Error thrown";
  return "";
}

TEST(ShippedModels, TheDefaultPoolIsTheShippedPairAtTwoViewsAndAGivenModelsItsOwnFiles) {
  const Pool shipped = ResolvePool(/*shipped_default=*/true, {}, /*asked_turns=*/0, /*dense=*/true);
  ASSERT_EQ(shipped.files.size(), 1u);
  EXPECT_EQ(std::filesystem::path(shipped.files[0]).filename(), kDefaultPartner);
  EXPECT_EQ(shipped.test_time_turns, kDefaultPairTestTimeTurns);
  // Given models: a dense one alone at four quarter turns, anything else at one view, unless asked.
  const std::string dense = Shipped("siamese.ecml");
  EXPECT_EQ(ResolvePool(false, {dense}, 0, /*dense=*/true).test_time_turns, kDenseTestTimeTurns);
  EXPECT_EQ(ResolvePool(false, {dense}, 0, /*dense=*/false).test_time_turns, 1);
  EXPECT_EQ(ResolvePool(false, {dense}, 2, /*dense=*/false).test_time_turns, 2);
  EXPECT_EQ(ResolvePool(false, {dense}, 0, true).files, std::vector<std::string>{dense});
}

TEST(ShippedModels, AFolderStandsForItsModelFilesAndAnEmptyOneIsRefusedByItsField) {
  testing::TempDir dir;
  const std::string message =
      ErrorOf([&] { ResolvePool(false, {dir.path().string()}, 0, true, "`proposal_ensemble_with`"); });
  EXPECT_NE(message.find("`proposal_ensemble_with` " + dir.path().string()), std::string::npos) << message;
  EXPECT_NE(message.find("without .ecml model files"), std::string::npos) << message;
  std::filesystem::copy_file(Shipped("siamese.ecml"), dir.file("b.ecml"));
  std::filesystem::copy_file(Shipped("siamese.ecml"), dir.file("a.ecml"));
  EXPECT_EQ(ModelFilesIn({dir.path().string()}, "`ensemble_with`"),
            (std::vector<std::string>{dir.file("a.ecml"), dir.file("b.ecml")}));
}

TEST(Localizer, OptionsThatCannotSearchAreRefusedByTheirFieldsNotByFlags) {
  // A CCT scorer pooled with others cannot be the cascade's scorer.
  LocalizerOptions pooled_cct;
  pooled_cct.model = Shipped("ecml-ct.ecml");
  pooled_cct.ensemble_with = {Shipped("ecml-ct.ecml")};
  std::string message = ErrorOf([&] { Localizer localizer(pooled_cct); });
  EXPECT_NE(message.find("`ensemble_with` pools energies"), std::string::npos) << message;
  EXPECT_NE(message.find("pass `search` two-stage or exhaustive"), std::string::npos) << message;
  EXPECT_EQ(message.find("--"), std::string::npos) << message;
  // The cascade's proposer must be dense.
  LocalizerOptions cct_proposer;
  cct_proposer.model = Shipped("ecml-ct.ecml");
  cct_proposer.proposal_model = Shipped("baselines/ecml-cnn.ecml");
  message = ErrorOf([&] { Localizer localizer(cct_proposer); });
  EXPECT_NE(message.find("`proposal_model` " + Shipped("baselines/ecml-cnn.ecml")), std::string::npos) << message;
  EXPECT_NE(message.find("need a dense one"), std::string::npos) << message;
  // The same CCT pooled in a two-stage search loads.
  pooled_cct.search = search::SearchKind::kTwoStage;
  EXPECT_NO_THROW(Localizer localizer(pooled_cct));
}

}  // namespace
}  // namespace ecml::localize
