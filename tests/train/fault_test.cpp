/// Training that survives faults: `ecml train` killed with SIGKILL at random moments
/// and resumed ends with the weights of an uninterrupted run, bit for bit on one thread, and never
/// leaves a half-written checkpoint; a non-finite loss stops with the step and the frames named,
/// before the optimiser step, keeping the last good checkpoint; an unusable output folder is
/// reported at start-up; a real disk that fills mid-run (a small tmpfs, as root) stops the run
/// naming the last good checkpoint, which resumes once there is space.
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <signal.h>
#include <sys/mount.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <thread>

#include "ecml/core/error.h"
#include "ecml/core/subprocess.h"
#include "ecml/model/model_file.h"
#include "ecml/train/checkpoint.h"
#include "ecml/train/trainer.h"
#include "simulated_drives.h"
#include "testing.h"

namespace ecml::train {
namespace {
namespace fs = std::filesystem;

std::string Binary() { return std::string(ECML_BINARY_DIR) + "/ecml"; }

class TrainFaults : public testing::SimulatedDrivesTest {
 protected:

  static TrainConfig Config(const std::string& out, std::int64_t steps) {
    return testing::ResumableTinyCctConfig(dir_->path().string(), out, steps);
  }
};

/// Starts `ecml train` with `args` (stdout and stderr to `log`); returns its pid.
pid_t Spawn(const std::vector<std::string>& args, const std::string& log) {
  std::vector<std::string> argv{Binary()};
  argv.insert(argv.end(), args.begin(), args.end());
  return SpawnProcess(argv, {}, log);
}

int WaitFor(pid_t pid) { return WaitProcess(pid); }

std::string ReadFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

std::int64_t CheckpointStep(const std::string& path) { return LoadCheckpoint(path).state.step; }

std::vector<torch::Tensor> Weights(const std::string& model) {
  return model::LoadModelFile(model, torch::kCPU)->parameters();
}

TEST_F(TrainFaults, SigkillAtRandomMomentsThenResumeEqualsAnUninterruptedRun) {
  if (!fs::exists(Binary())) GTEST_SKIP() << Binary() << " not built: build the ecml target first";
  const std::int64_t steps = 24;
  const std::string config = dir_->file("faults.yaml");
  {
    std::ofstream out(config);
    out << TrainConfigToYaml(Config("unused", steps));
  }
  const std::string log = dir_->file("train.log");
  auto args = [&](const std::string& out, bool resume) {
    std::vector<std::string> a{"train", "--config", config, "--out", out, "--threads", "1", "--no-progress"};
    if (resume) a.push_back("--resume");
    return a;
  };
  const std::string whole = dir_->file("whole"), killed = dir_->file("killed");
  const auto start = std::chrono::steady_clock::now();
  ASSERT_EQ(WaitFor(Spawn(args(whole, false), log)), 0) << ReadFile(log);
  const double run_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();

  // Kill it at random moments of its run (start-up, steps, checkpoint writes), several times.
  std::mt19937 rng(20261216);
  std::uniform_real_distribution<double> when(0.1 * run_s, 0.3 * run_s);  // each resume redoes less
  int kills = 0;
  for (int attempt = 0; attempt < 4; ++attempt) {
    const bool resume = !LatestCheckpoint(killed).empty();
    const pid_t pid = Spawn(args(killed, resume), log);
    std::this_thread::sleep_for(std::chrono::duration<double>(when(rng)));
    kill(pid, SIGKILL);
    kills += WaitFor(pid) == -SIGKILL;
    // Whatever it was doing, every checkpoint left is whole, and no temporary file remains under
    // a checkpoint's name.
    if (fs::exists(killed))
      for (const auto& e : fs::directory_iterator(killed)) {
        const std::string name = e.path().filename().string();
        if (e.path().extension() == ".ckpt") {
          EXPECT_NO_THROW(LoadCheckpoint(e.path().string())) << name << " after kill " << attempt;
        }
      }
  }
  EXPECT_GE(kills, 2) << "the runs ended before they could be killed: " << ReadFile(log);
  // Then to the end, resumed.
  ASSERT_EQ(WaitFor(Spawn(args(killed, !LatestCheckpoint(killed).empty()), log)), 0) << ReadFile(log);
  const auto a = Weights(whole + "/model.ecml"), b = Weights(killed + "/model.ecml");
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) EXPECT_TRUE(torch::equal(a[i], b[i])) << "parameter " << i;
  EXPECT_EQ(CheckpointStep(LatestCheckpoint(killed)), steps);
}

TEST_F(TrainFaults, ANonFiniteLossStopsBeforeTheStepNamingItAndKeepsTheLastCheckpoint) {
  TrainConfig c = Config(dir_->file("nan"), 12);
  TrainRunOptions o;
  o.progress = false;
  o.final_validation = false;
  o.loss_hook = [](std::int64_t step, double& loss) {
    if (step == 5) loss = std::nan("");
  };
  try {
    Train(c, o);
    FAIL() << "no error";
  } catch (const Error& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("step 6"), std::string::npos) << what;
    EXPECT_NE(what.find("not finite"), std::string::npos) << what;
    EXPECT_NE(what.find(".bin"), std::string::npos) << what;  // the frames' scans
    EXPECT_NE(what.find("ckpt_00000004.ckpt"), std::string::npos) << what;
  }
  // The kept checkpoint is whole and resumes: the run continues past the bad step once the
  // fault is gone.
  EXPECT_EQ(CheckpointStep(LatestCheckpoint(c.out_dir)), 4);
  o.loss_hook = nullptr;
  o.resume = true;
  const TrainSummary s = Train(c, o);
  EXPECT_EQ(s.start_step, 4);
  EXPECT_EQ(s.start_step + s.steps_done, 12);
}

/// A tmpfs of `megabytes` mounted on `dir` while it lives (root only: ok() is false otherwise).
class SmallDisk {
 public:
  SmallDisk(const std::string& dir, int megabytes) : dir_(dir) {
    fs::create_directories(dir);
    const std::string size = "size=" + std::to_string(megabytes) + "m";
    mounted_ = geteuid() == 0 && mount("tmpfs", dir.c_str(), "tmpfs", 0, size.c_str()) == 0;
  }
  ~SmallDisk() {
    if (mounted_) umount2(dir_.c_str(), MNT_DETACH);
  }
  bool ok() const { return mounted_; }

 private:
  std::string dir_;
  bool mounted_ = false;
};

/// Writes `path` until the disk refuses another byte.
void FillDisk(const std::string& path) {
  std::FILE* f = std::fopen(path.c_str(), "wb");
  ASSERT_NE(f, nullptr) << path;
  std::setvbuf(f, nullptr, _IONBF, 0);
  const std::vector<char> block(1 << 20, 'x');
  for (std::size_t chunk : {std::size_t{1} << 20, std::size_t{4096}, std::size_t{1}})
    while (std::fwrite(block.data(), 1, chunk, f) == chunk) {
    }
  std::fclose(f);
}

TEST_F(TrainFaults, ADiskThatFillsMidRunStopsNamingTheLastGoodCheckpointWhichResumes) {
  const std::string mount_point = dir_->file("small-disk");
  SmallDisk disk(mount_point, 96);  // the trainer wants 64 MB free at start-up
  if (!disk.ok()) GTEST_SKIP() << "cannot mount a tmpfs on " << mount_point << " (needs root): no real full disk";
  TrainConfig c = Config(mount_point + "/out", 12);
  TrainRunOptions o;
  o.progress = false;
  o.final_validation = false;
  const std::string filler = mount_point + "/filler";
  o.loss_hook = [&](std::int64_t step, double&) {
    if (step == 5) FillDisk(filler);  // after the checkpoint of step 4
  };
  try {
    Train(c, o);
    FAIL() << "no error on a full disk";
  } catch (const Error& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("disk full"), std::string::npos) << what;
    EXPECT_NE(what.find("the last good checkpoint is " + c.out_dir + "/ckpt_00000004.ckpt"), std::string::npos)
        << what;
  }
  // Every checkpoint left on the full disk is whole; the last one is step 4's.
  for (const auto& e : fs::directory_iterator(c.out_dir)) {
    if (e.path().extension() == ".ckpt") {
      EXPECT_NO_THROW(LoadCheckpoint(e.path().string())) << e.path();
    }
  }
  EXPECT_EQ(CheckpointStep(LatestCheckpoint(c.out_dir)), 4);
  // Space again: the run resumes from it and finishes, and every line of its log is whole JSON.
  fs::remove(filler);
  o.loss_hook = nullptr;
  o.resume = true;
  const TrainSummary s = Train(c, o);
  EXPECT_EQ(s.start_step, 4);
  EXPECT_EQ(s.start_step + s.steps_done, 12);
  std::istringstream log(ReadFile(c.out_dir + "/train_log.jsonl"));
  int lines = 0;
  for (std::string line; std::getline(log, line); ++lines) {
    if (!line.empty()) {
      EXPECT_TRUE(nlohmann::json::accept(line)) << "line " << lines << ": " << line;
    }
  }
  EXPECT_GT(lines, 8);
}

TEST_F(TrainFaults, AnUnusableOutputFolderIsReportedAtStartUp) {
  // A folder that cannot be created (its parent is a file): refused before any data is read.
  const std::string file = dir_->file("a-file");
  std::ofstream(file) << "x";
  TrainConfig c = Config(file + "/out", 4);
  TrainRunOptions o;
  o.progress = false;
  try {
    Train(c, o);
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("output folder"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find(file + "/out"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace ecml::train
