#include "ecml/train/train_config.h"

#include <gtest/gtest.h>

#include <fstream>

#include "ecml/core/error.h"
#include "testing.h"

namespace ecml::train {
namespace {

TEST(TrainConfig, YamlRoundTripKeepsEveryField) {
  TrainConfig c;
  c.data.sources = {{"/d/drive_0000", "/d/map.tif"}, {"/e/drive_0001", "/e/map.tif"}};
  c.data.heading_noise_deg = 3.5;
  c.model.arch = "ecml-cnn";
  c.model.arch_options = {{"base_channels", 8}};
  c.model.bev_channels = {"occupancy", "max_height"};
  c.candidates.dense_radius_px = 7;
  c.candidates.random = 11;
  c.augment.flip = false;
  c.optim.lr = 1.25e-4;
  c.optim.loss = Loss::kSmoothL1;
  c.optim.bf16 = true;
  c.schedule.steps = 123456789012LL;
  c.schedule.seed = 18446744073709551615ull;
  c.validation.map_px = 96;
  c.validation.search = ValidationSearch::kExhaustive;
  c.validation.test_time_turns = 4;
  c.validation.test_time_mirror = true;
  c.out_dir = "/tmp/out";
  const TrainConfig back = ParseTrainConfig(TrainConfigToYaml(c), "round trip");
  EXPECT_EQ(TrainConfigToJson(back), TrainConfigToJson(c));
  EXPECT_EQ(back.schedule.seed, 18446744073709551615ull);
  EXPECT_EQ(back.data.sources.size(), 2u);
}

TEST(TrainConfig, TestTimeTurnsAreOneTwoOrFour) {
  TrainConfig c;
  for (int turns : {1, 2, 4}) {
    c.validation.test_time_turns = turns;
    EXPECT_NO_THROW(ValidateTrainConfig(c)) << turns;
  }
  c.validation.test_time_turns = 3;
  try {
    ValidateTrainConfig(c);
    FAIL() << "3 accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("validation.test_time_turns"), std::string::npos) << e.what();
  }
}

TEST(TrainConfig, FileOverridesOnlyWhatItSets) {
  testing::TempDir dir;
  std::ofstream(dir.file("c.yaml")) << "optim:\n  lr: 0.001\ncandidates:\n  random: 5\n";
  TrainConfig base;
  base.schedule.epochs = 7;
  const TrainConfig c = LoadTrainConfig(dir.file("c.yaml"), base);
  EXPECT_DOUBLE_EQ(c.optim.lr, 0.001);
  EXPECT_EQ(c.candidates.random, 5);
  EXPECT_EQ(c.schedule.epochs, 7);
  EXPECT_EQ(c.candidates.dense_radius_px, 16);
}

TEST(TrainConfig, UnknownKeyAndBadValueAreNamed) {
  try {
    ParseTrainConfig("optim:\n  learning_rate: 0.1\n", "c.yaml");
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("unknown setting 'optim.learning_rate'"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("c.yaml"), std::string::npos);
  }
  try {
    ParseTrainConfig("optim:\n  batch_frames: many\n", "c.yaml");
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("optim.batch_frames"), std::string::npos) << e.what();
  }
  EXPECT_THROW(LoadTrainConfig("/nonexistent/c.yaml"), Error);
  // Found by fuzz_train_config: a group that is a scalar, or a list where a number belongs, is an
  // ecml::Error naming the file (yaml-cpp's own exceptions never escape).
  for (const char* bad : {"data: 3\n", "data:\n  frame_stride: [1, 2]\n", "data:\n  sources: 7\n", "- a\n- b\n"}) {
    try {
      ParseTrainConfig(bad, "c.yaml");
      ADD_FAILURE() << "no error for " << bad;
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find("c.yaml"), std::string::npos) << e.what();
    }
  }
}

TEST(TrainConfig, TextThatIsNotUtf8IsAnErrorNamingTheByte) {
  // Found by fuzz_train_config: a stray Latin-1 byte inside a list given for arch_options made the
  // error message's JSON dump throw past every handler.
  for (const std::string& bad : {std::string("model:\n  arch_options: [occo, two-towe \x8b opt]\n"),
                                std::string("out_dir: /tmp/caf\xe9\n"), std::string("out_dir: /tmp/\xed\xa0\x80\n"),
                                std::string("out_dir: /tmp/\xe2\x82\n")}) {
    try {
      ParseTrainConfig(bad, "c.yaml");
      ADD_FAILURE() << "no error for " << bad;
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find("c.yaml: not UTF-8 text (byte "), std::string::npos) << e.what();
    }
  }
  // Well-formed multi-byte text is fine.
  EXPECT_EQ(ParseTrainConfig("out_dir: /tmp/caf\xc3\xa9/\xe2\x82\xac/\xf0\x9f\x9a\x97\n", "c.yaml").out_dir,
            "/tmp/caf\xc3\xa9/\xe2\x82\xac/\xf0\x9f\x9a\x97");
  // A list where a mapping belongs is named, with its content, whatever it holds.
  try {
    ParseTrainConfig("model:\n  arch_options: [occo, two]\n", "c.yaml");
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("must be a mapping of names to values"), std::string::npos) << e.what();
  }
}

TEST(TrainConfig, ArchOptionsAreAMappingOrAJsonObjectString) {
  // A YAML mapping, with YAML's own scalar types.
  const TrainConfig m =
      ParseTrainConfig("model:\n  arch: ecml-cnn\n  arch_options:\n    final_relu: false\n    base_channels: 8\n"
                       "    name: 'x'\n",
                       "c.yaml");
  EXPECT_EQ(m.model.arch_options, nlohmann::json({{"final_relu", false}, {"base_channels", 8}, {"name", "x"}}));
  // The form configs used first: a JSON object written as a string. Both give the same spec.
  const TrainConfig s =
      ParseTrainConfig("model:\n  arch: ecml-cnn\n  arch_options: '{\"final_relu\": false, \"base_channels\": 8, "
                       "\"name\": \"x\"}'\n",
                       "c.yaml");
  EXPECT_EQ(s.model.arch_options, m.model.arch_options);
  EXPECT_EQ(ToJson(SpecFromConfig(s)), ToJson(SpecFromConfig(m)));
  // Written back as a mapping, read back equal.
  EXPECT_NE(TrainConfigToYaml(m).find("final_relu: false"), std::string::npos) << TrainConfigToYaml(m);
  EXPECT_EQ(ParseTrainConfig(TrainConfigToYaml(m), "back").model.arch_options, m.model.arch_options);
  EXPECT_EQ(TrainConfigToJson(m)["model"]["arch_options"]["base_channels"], 8);
  // Anything else is refused, naming the file and the field.
  for (const char* bad : {"model:\n  arch_options: '[1, 2]'\n", "model:\n  arch_options: 'embed_dim=32'\n",
                          "model:\n  arch_options: [1, 2]\n"}) {
    try {
      ParseTrainConfig(bad, "c.yaml");
      ADD_FAILURE() << "no error for " << bad;
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find("c.yaml: model.arch_options"), std::string::npos) << e.what();
    }
  }
}

TEST(TrainConfig, TheSpecIsTheModelSectionsNetwork) {
  TrainConfig c;
  c.model.arch = "siamese";
  c.model.arch_options = {{"hidden", 8}};
  c.model.tile_px = 32;
  c.model.bev_px = 48;
  c.model.bev_channels = {"occupancy", "intensity"};
  c.model.height_reference = "ground";
  c.model.min_height_m = 0.25;
  const model::ModelSpec spec = SpecFromConfig(c);
  EXPECT_EQ(model::NetworkDifference(spec, c.model), "");
  EXPECT_TRUE(spec.mean.empty());
  EXPECT_EQ(spec.temperature, 1.0);
  c.model.bev_px = 32;  // the tile's size: no context
  EXPECT_EQ(SpecFromConfig(c).bev_px, 0);
  // An architecture of no kind is refused by validation, naming the field.
  c.model.arch = "transformer";
  try {
    ValidateTrainConfig(c);
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("`model.arch`: unknown model architecture 'transformer'"), std::string::npos)
        << e.what();
  }
}

TEST(TrainConfig, EnumsAreReadAndWrittenByTheirOneNameTable) {
  const TrainConfig c = ParseTrainConfig("optim:\n  lr_schedule: cosine\nvalidation:\n  search: cascade\n", "c.yaml");
  EXPECT_EQ(c.optim.lr_schedule, LrSchedule::kCosine);
  EXPECT_EQ(c.validation.search, ValidationSearch::kCascade);
  EXPECT_EQ(TrainConfigToJson(c)["validation"]["search"], "cascade");
  EXPECT_NE(TrainConfigToYaml(c).find("lr_schedule: cosine"), std::string::npos);
  EXPECT_EQ(NameOf(ValidationSearch::kTwoStage), "two-stage");
  try {
    ParseTrainConfig("validation:\n  search: everywhere\n", "c.yaml");
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("c.yaml: validation.search: 'everywhere' is not 'two-stage', 'exhaustive' or "
                                         "'cascade'"),
              std::string::npos)
        << e.what();
  }
}

TEST(TrainConfig, ValidationNamesTheField) {
  TrainConfig c;
  c.optim.loss = Loss::kGeneratorL1;  // RSL's loss on the default ECML-CT
  try {
    ValidateTrainConfig(c);
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("optim.loss"), std::string::npos) << e.what();
  }
  // An unknown loss is refused where it is read, with the choices.
  try {
    ParseTrainConfig("optim:\n  loss: l2\n", "bad.yaml");
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("config bad.yaml: optim.loss: 'l2' is not 'l1', 'smoothl1', 'ce', 'bce' or "
                                         "'generator-l1'"),
              std::string::npos)
        << e.what();
  }
  TrainConfig ok;
  EXPECT_NO_THROW(ValidateTrainConfig(ok));
  // Sides past the ceiling of a model file (kMaxTilePx) are refused before anything is allocated.
  for (const char* field : {"model.tile_px", "model.bev_px"}) {
    TrainConfig big;
    big.model.arch = "siamese";
    (std::string(field) == "model.tile_px" ? big.model.tile_px : big.model.bev_px) = kMaxTilePx + 4;
    try {
      ValidateTrainConfig(big);
      FAIL() << field << ": no error";
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(std::string(field) + " must"), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find("1024"), std::string::npos) << e.what();
    }
  }
}

}  // namespace
}  // namespace ecml::train
