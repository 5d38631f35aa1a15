// Library messages name options by field (`data`, `methods`); each command writes its own flag in
// their place (apps/ecml/command.h): the UserMessage rewrite itself, and the built CLI's errors
// for bad input caught deep in the library (train's data sources, eval's method list).
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "../../apps/ecml/command.h"
#include "testing.h"

namespace ecml::app {
namespace {

namespace fs = std::filesystem;

TEST(FieldFlags, TheCommandsFlagsReplaceTheFieldsItBinds) {
  CLI::App root, other;
  CLI::App* cmd = root.add_subcommand("train");
  NameField(cmd, "optim.lr", "--lr");
  NameField(cmd, "data", "--data");
  EXPECT_EQ(UserMessage(cmd, "the loss is not finite (nan); lower `optim.lr`?"),
            "the loss is not finite (nan); lower --lr?");
  EXPECT_EQ(UserMessage(cmd, "`data` /x: no map.tif in it (is it an `ecml simulate` output folder?)"),
            "--data /x: no map.tif in it (is it an `ecml simulate` output folder?)");
  // Fields the command does not bind, another command, and an unpaired backtick stay as written.
  EXPECT_EQ(UserMessage(cmd, "`optim.lr_min` and `optim.lr`"), "`optim.lr_min` and --lr");
  EXPECT_EQ(UserMessage(&other, "lower `optim.lr`?"), "lower `optim.lr`?");
  EXPECT_EQ(UserMessage(cmd, "`optim.lr` and a stray `"), "--lr and a stray `");
  EXPECT_EQ(UserMessage(cmd, "`not a field` then `optim.lr`"), "`not a field` then --lr");
  EXPECT_EQ(UserMessage(cmd, ""), "");
}

struct Outcome {
  int rc = -1;
  std::string err;
};

Outcome Ecml(const ecml::testing::TempDir& dir, const std::string& args) {
  const std::string err = dir.file("stderr.txt");
  const std::string cmd = std::string(ECML_BINARY_DIR) + "/ecml " + args + " >/dev/null 2>" + err;
  const int status = std::system(cmd.c_str());
  std::ifstream in(err);
  std::stringstream ss;
  ss << in.rdbuf();
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, ss.str()};
}

TEST(FieldFlags, TrainAndEvalErrorsNameTheirOwnFlags) {
  if (!fs::exists(std::string(ECML_BINARY_DIR) + "/ecml")) GTEST_SKIP() << "ecml not built";
  ecml::testing::TempDir dir;
  const std::string empty = dir.file("empty");
  fs::create_directories(empty);
  Outcome o = Ecml(dir, "train --data " + empty + " --out " + dir.file("run"));
  EXPECT_EQ(o.rc, 1) << o.err;
  EXPECT_NE(o.err.find("--data " + empty + ": no map.tif in it"), std::string::npos) << o.err;
  o = Ecml(dir, "train --drive " + empty + " --out " + dir.file("run"));
  EXPECT_NE(o.err.find("--drive " + empty + ": no map for it (give --map MAP, or the drive as DRIVE@MAP)"),
            std::string::npos)
      << o.err;
  // The architecture and its options are checked before any data is read.
  o = Ecml(dir, "train --out " + dir.file("run") + " --model transformer");
  EXPECT_EQ(o.rc, 1) << o.err;
  EXPECT_NE(o.err.find("--model: unknown model architecture 'transformer'"), std::string::npos) << o.err;
  o = Ecml(dir, "train --out " + dir.file("run") + " --arch-options '[1, 2]'");
  EXPECT_NE(o.rc, 0) << o.err;
  EXPECT_NE(o.err.find("--arch-options"), std::string::npos) << o.err;
  EXPECT_NE(o.err.find("must be a JSON object"), std::string::npos) << o.err;
  o = Ecml(dir, "train --out " + dir.file("run") + " --arch-options '{\"embed_dimm\": 32}'");
  EXPECT_EQ(o.rc, 1) << o.err;
  EXPECT_NE(o.err.find("arch_options of 'ecml-ct': unknown option 'embed_dimm'"), std::string::npos) << o.err;
  // A folder that passes for `ecml simulate` output until it is read: the method list is checked first.
  const std::string sim = dir.file("sim");
  fs::create_directories(sim + "/drive_0000");
  std::ofstream(sim + "/map.tif").put('x');
  o = Ecml(dir, "eval --data " + sim + " --report " + dir.file("report") + " --methods random,nonsense");
  EXPECT_EQ(o.rc, 1) << o.err;
  EXPECT_NE(o.err.find("--methods: unknown method 'nonsense'"), std::string::npos) << o.err;
  EXPECT_EQ(o.err.find("`methods`"), std::string::npos) << o.err;
}

}  // namespace
}  // namespace ecml::app
