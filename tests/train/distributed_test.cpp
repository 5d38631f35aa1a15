/// Data-parallel training over c10d/Gloo: a group of ranks on 127.0.0.1 trains the
/// weights of one process that sees the union of their batches, every rank holds the same
/// weights, `ecml train --nproc 2` does it end to end, and a rank that dies, never comes or
/// brings another config makes the others stop with an error instead of hanging.
#include <gtest/gtest.h>
#include <signal.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <thread>

#include "ecml/core/error.h"
#include "ecml/core/subprocess.h"
#include "ecml/model/model_file.h"
#include "ecml/train/distributed.h"
#include "ecml/train/trainer.h"
#include "simulated_drives.h"
#include "testing.h"

namespace ecml::train {
namespace {
namespace fs = std::filesystem;

std::string Binary() { return std::string(ECML_BINARY_DIR) + "/ecml"; }

std::string ReadFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

double MaxDifference(const std::vector<torch::Tensor>& a, const std::vector<torch::Tensor>& b) {
  EXPECT_EQ(a.size(), b.size());
  double worst = 0;
  for (std::size_t i = 0; i < std::min(a.size(), b.size()); ++i)
    worst = std::max(worst, (a[i] - b[i]).abs().max().item<double>());
  return worst;
}

std::vector<torch::Tensor> Copy(model::EnergyNet& net) {
  std::vector<torch::Tensor> out;
  for (const auto& p : net.parameters()) out.push_back(p.detach().clone());
  return out;
}

class DistributedTraining : public testing::SimulatedDrivesTest {
 protected:
  /// Four frames per step (two per rank in a group of two), a few steps on one thread each.
  static TrainConfig Config(const std::string& out, std::int64_t steps) {
    TrainConfig c = testing::ResumableTinyCctConfig(dir_->path().string(), out, steps);
    c.optim.batch_frames = 4;
    c.schedule.checkpoint_every = 1000;
    return c;
  }
  static std::string WriteConfig(const std::string& name, const TrainConfig& c) {
    const std::string path = dir_->file(name);
    std::ofstream(path) << TrainConfigToYaml(c);
    return path;
  }
  static std::vector<std::string> Command(const std::vector<std::string>& args) {
    std::vector<std::string> argv{Binary(), "train"};
    argv.insert(argv.end(), args.begin(), args.end());
    return argv;
  }
  static std::vector<std::pair<std::string, std::string>> RankEnv(int rank, int world, int port) {
    return {{"RANK", std::to_string(rank)},
            {"WORLD_SIZE", std::to_string(world)},
            {"LOCAL_RANK", std::to_string(rank)},
            {"MASTER_ADDR", "127.0.0.1"},
            {"MASTER_PORT", std::to_string(port)}};
  }
};

TEST_F(DistributedTraining, TwoRanksHoldTheWeightsOfOneProcessThatSeesTheirUnion) {
  const std::int64_t steps = 4;
  // The model's own randomness is drawn from the process-wide generator, which two ranks in one
  // process (threads here) would share: this test trains without dropout; the CLI test below runs
  // the ranks as processes, with it.
  auto config = [&](const std::string& out) {
    TrainConfig c = Config(out, steps);
    c.model.arch_options = nlohmann::json::parse(
        R"({"embed_dim": 32, "conv_channels": 16, "num_layers": 1, "num_heads": 2, "attention_dropout": 0, "stochastic_depth": 0})");
    return c;
  };
  TrainRunOptions single;
  single.progress = false;
  single.final_validation = false;
  std::vector<torch::Tensor> one;
  single.on_finish = [&](model::EnergyNet& net) { one = Copy(net); };
  Train(config(dir_->file("one")), single);

  const int port = FreeTcpPort();
  std::vector<std::vector<torch::Tensor>> ranks(2);
  std::vector<std::string> errors(2);
  std::vector<TrainSummary> summaries(2);
  std::vector<std::thread> threads;
  for (int r = 0; r < 2; ++r)
    threads.emplace_back([&, r] {
      TrainRunOptions o = single;
      o.dist.rank = r;
      o.dist.world_size = 2;
      o.dist.master_port = port;
      o.dist.timeout_s = 60;
      o.on_finish = [&ranks, r](model::EnergyNet& net) { ranks[static_cast<std::size_t>(r)] = Copy(net); };
      try {
        summaries[static_cast<std::size_t>(r)] = Train(config(dir_->file("group")), o);
      } catch (const std::exception& e) {
        errors[static_cast<std::size_t>(r)] = e.what();
      }
    });
  for (auto& t : threads) t.join();
  ASSERT_EQ(errors[0], "");
  ASSERT_EQ(errors[1], "");
  EXPECT_EQ(summaries[0].steps_done, steps);
  EXPECT_EQ(summaries[1].steps_done, steps);
  EXPECT_EQ(summaries[0].world_size, 2);
  EXPECT_EQ(MaxDifference(ranks[0], ranks[1]), 0.0) << "the ranks' weights differ";
  EXPECT_LE(MaxDifference(ranks[0], one), 1e-5) << "the group trained other weights than one process";
  // Rank 0 alone wrote the group's output folder, and its model is rank 0's weights.
  EXPECT_EQ(MaxDifference(Copy(*model::LoadModelFile(dir_->file("group") + "/model.ecml", torch::kCPU)), ranks[0]), 0.0);
  EXPECT_EQ(summaries[1].model_path, "");
}

TEST_F(DistributedTraining, NprocTwoTrainsTheModelOfOneProcessEndToEnd) {
  if (!fs::exists(Binary())) GTEST_SKIP() << Binary() << " not built: build the ecml target first";
  const std::string config = WriteConfig("nproc.yaml", Config("unused", 4));  // with dropout
  const std::string log = dir_->file("nproc.log");
  const std::string one = dir_->file("nproc-one"), two = dir_->file("nproc-two");
  ASSERT_EQ(WaitProcess(SpawnProcess(Command({"--config", config, "--out", one, "--no-progress"}), {}, log)), 0)
      << ReadFile(log);
  ASSERT_EQ(WaitProcess(SpawnProcess(Command({"--config", config, "--out", two, "--nproc", "2", "--threads", "1",
                                              "--no-progress"}),
                                     {}, log)),
            0)
      << ReadFile(log);
  const auto a = model::LoadModelFile(one + "/model.ecml", torch::kCPU);
  const auto b = model::LoadModelFile(two + "/model.ecml", torch::kCPU);
  EXPECT_LE(MaxDifference(Copy(*a), Copy(*b)), 1e-5) << ReadFile(log);
  EXPECT_NE(ReadFile(two + "/train_log.jsonl").find("\"world_size\":2"), std::string::npos);
  EXPECT_NE(ReadFile(log).find("group of 2 ranks"), std::string::npos) << ReadFile(log);

  // A group may resume with another size: two ranks for half the steps, then one process.
  const std::string mixed = dir_->file("nproc-mixed");
  ASSERT_EQ(WaitProcess(SpawnProcess(Command({"--config", config, "--out", mixed, "--nproc", "2", "--threads", "1",
                                              "--steps", "2", "--no-progress"}),
                                     {}, log)),
            0)
      << ReadFile(log);
  ASSERT_EQ(WaitProcess(SpawnProcess(Command({"--config", config, "--out", mixed, "--resume", "--no-progress"}), {}, log)), 0)
      << ReadFile(log);
  const auto c = model::LoadModelFile(mixed + "/model.ecml", torch::kCPU);
  EXPECT_LE(MaxDifference(Copy(*a), Copy(*c)), 1e-5) << ReadFile(log);
}

TEST_F(DistributedTraining, ARankThatDiesStopsTheOtherWithinTheTimeout) {
  if (!fs::exists(Binary())) GTEST_SKIP() << Binary() << " not built: build the ecml target first";
  const std::string config = WriteConfig("long.yaml", Config("unused", 100000));
  const double timeout_s = 10;
  for (const int victim : {1, 0}) {
    SCOPED_TRACE("killed rank " + std::to_string(victim));
    const std::string out = dir_->file("dies-" + std::to_string(victim));
    const int port = FreeTcpPort();
    std::vector<pid_t> pids;
    std::vector<std::string> logs;
    for (int r = 0; r < 2; ++r) {
      logs.push_back(dir_->file("dies-" + std::to_string(victim) + "-rank" + std::to_string(r) + ".log"));
      pids.push_back(SpawnProcess(Command({"--config", config, "--out", out, "--threads", "1", "--no-progress",
                                           "--dist-timeout-s", "10"}),
                                  RankEnv(r, 2, port), logs.back()));
    }
    // Until the group trains (rank 0's log has step lines), then one rank dies.
    const std::string train_log = out + "/train_log.jsonl";
    const auto started = std::chrono::steady_clock::now();
    while (ReadFile(train_log).find("\"type\":\"step\"") == std::string::npos &&
           std::chrono::steady_clock::now() - started < std::chrono::seconds(120))
      std::this_thread::sleep_for(std::chrono::milliseconds(200));
    ASSERT_NE(ReadFile(train_log).find("\"type\":\"step\""), std::string::npos) << ReadFile(logs[0]) << ReadFile(logs[1]);
    kill(pids[static_cast<std::size_t>(victim)], SIGKILL);
    const auto killed = std::chrono::steady_clock::now();
    EXPECT_EQ(WaitProcess(pids[static_cast<std::size_t>(victim)]), -SIGKILL);
    const int survivor = 1 - victim;
    const int status = WaitProcess(pids[static_cast<std::size_t>(survivor)]);
    const double waited = std::chrono::duration<double>(std::chrono::steady_clock::now() - killed).count();
    EXPECT_NE(status, 0);
    EXPECT_LT(waited, timeout_s + 10) << "the survivor took " << waited << " s to stop";
    const std::string said = ReadFile(logs[static_cast<std::size_t>(survivor)]);
    EXPECT_NE(said.find("distributed training, rank " + std::to_string(survivor) + " of 2"), std::string::npos) << said;
  }
}

TEST_F(DistributedTraining, ARankThatNeverComesFailsTheRendezvousWithinTheTimeout) {
  if (!fs::exists(Binary())) GTEST_SKIP() << Binary() << " not built: build the ecml target first";
  const std::string config = WriteConfig("alone.yaml", Config("unused", 4));
  const std::string log = dir_->file("alone.log");
  const auto start = std::chrono::steady_clock::now();
  const int status = WaitProcess(SpawnProcess(
      Command({"--config", config, "--out", dir_->file("alone"), "--no-progress", "--dist-timeout-s", "3"}),
      RankEnv(0, 2, FreeTcpPort()), log));
  const double waited = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  EXPECT_EQ(status, 1) << ReadFile(log);
  EXPECT_LT(waited, 30.0);
  EXPECT_NE(ReadFile(log).find("rendezvous"), std::string::npos) << ReadFile(log);
}

TEST_F(DistributedTraining, RanksWithDifferentConfigsRefuseToTrain) {
  if (!fs::exists(Binary())) GTEST_SKIP() << Binary() << " not built: build the ecml target first";
  const std::string config = WriteConfig("mixed.yaml", Config("unused", 4));
  const int port = FreeTcpPort();
  std::vector<pid_t> pids;
  std::vector<std::string> logs;
  for (int r = 0; r < 2; ++r) {
    logs.push_back(dir_->file("mixed-rank" + std::to_string(r) + ".log"));
    std::vector<std::string> args{"--config", config, "--out", dir_->file("mixed"), "--threads", "1", "--no-progress",
                                  "--dist-timeout-s", "20"};
    if (r == 1) args.insert(args.end(), {"--lr", "0.01"});
    pids.push_back(SpawnProcess(Command(args), RankEnv(r, 2, port), logs.back()));
  }
  EXPECT_NE(WaitProcess(pids[1]), 0);
  EXPECT_NE(WaitProcess(pids[0]), 0);
  EXPECT_NE(ReadFile(logs[1]).find("config differs from rank 0"), std::string::npos) << ReadFile(logs[1]);
  EXPECT_NE(ReadFile(logs[1]).find("lr"), std::string::npos) << ReadFile(logs[1]);
}

TEST(DistOptions, ComeFromTorchrunsEnvironmentAndAreChecked) {
  setenv("WORLD_SIZE", "4", 1);
  setenv("RANK", "3", 1);
  setenv("MASTER_PORT", "29999", 1);
  setenv("MASTER_ADDR", "node-a", 1);
  DistOptions o = DistOptionsFromEnvironment();
  EXPECT_EQ(o.world_size, 4);
  EXPECT_EQ(o.rank, 3);
  EXPECT_EQ(o.master_port, 29999);
  EXPECT_EQ(o.master_addr, "node-a");
  EXPECT_NO_THROW(ValidateDistOptions(o));
  o.rank = 4;
  EXPECT_THROW(ValidateDistOptions(o), Error);
  setenv("RANK", "three", 1);
  try {
    DistOptionsFromEnvironment();
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("RANK=three"), std::string::npos) << e.what();
  }
  for (const char* v : {"WORLD_SIZE", "RANK", "MASTER_PORT", "MASTER_ADDR"}) unsetenv(v);
  EXPECT_FALSE(DistOptionsFromEnvironment().distributed());
}

}  // namespace
}  // namespace ecml::train
