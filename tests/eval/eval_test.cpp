/// `ecml eval` end to end on a tiny simulated world: a tiny ECML-CT trained on one drive, the
/// protocol on another drive of the same world with every method, the report, resume and
/// determinism, the headless rendering of report.html and the CLI with the shipped models.
#include "ecml/eval/evaluation.h"

#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>

#include "ecml/eval/report.h"
#include "ecml/model/energy_net.h"
#include "ecml/model/model_file.h"
#include "ecml/train/trainer.h"
#include "testing.h"
#include "train/simulated_drives.h"

namespace ecml::eval {
namespace {
namespace fs = std::filesystem;

using ::ecml::testing::Slurp;

const MethodRow& Row(const EvalResult& r, const std::string& name) {
  for (const auto& row : r.rows)
    if (row.name == name) return row;
  throw std::runtime_error("no row " + name);
}

/// The world and its two drives (a few seconds); the test that needs a model trains it.
class EvalTest : public testing::SimulatedDrivesTest {
 protected:
  /// A tiny ECML-CT trained on drive_0000 only (about a minute on two cores).
  static std::string TrainTinyCct() {
    train::TrainConfig c = testing::TinyCctConfig(dir_->path().string(), {"drive_0000"}, dir_->file("run"));
    c.data.val_fraction = 0.1;
    c.data.max_val_frames = 4;
    // Epochs, not a time budget (a busy machine would cut the run short; see
    // TrainerTest.TinyModelBeatsRandomLocalizationOnHeldOutFrames), with a cosine decay.
    c.schedule.epochs = 5;
    c.optim.lr_schedule = train::LrSchedule::kCosine;
    c.optim.lr_min = 1e-4;
    c.schedule.time_limit_min = 8 * testing::kSanitizerSlowdown;  // only a guard against a hang
    c.schedule.val_every = 1000000;
    train::TrainRunOptions options;
    options.progress = false;
    const train::TrainSummary s = train::Train(c, options);
    std::printf("tiny ECML-CT: %lld steps in %.0f s\n", static_cast<long long>(s.steps_done), s.seconds);
    EXPECT_FALSE(s.stopped_by_time_limit) << "the guard cut the run: the machine is too slow for this test";
    return dir_->file("run/model.ecml");
  }

  /// The protocol on the other drive: 64-px maps (32-px tiles), compass ±5 deg.
  static EvalOptions Options(const std::string& report) {
    EvalOptions o;
    o.protocol.waypoints = 16;
    o.protocol.map_px = 64;
    o.protocol.tile_px = 32;
    o.protocol.heading_noise_deg = 5;
    o.protocol.seed = 3;
    o.sources.push_back({(dir_->path() / "drive_0001").string(), (dir_->path() / "map.tif").string()});
    o.methods = {"ecml-ct", "ecml-cnn", "canny", "random"};
    o.method.tile_px = 32;
    o.method.batch = 256;
    o.report_dir = report;
    o.progress = false;
    o.examples = 3;
    return o;
  }
};

TEST_F(EvalTest, EveryMethodHasARowAndTheTrainedModelBeatsRandom) {
  const std::string model = TrainTinyCct();
  EvalOptions o = Options(dir_->file("report"));
  o.models["ecml-ct"] = model;
  const EvalResult r = RunEvaluation(o);
  ASSERT_EQ(r.rows.size(), 4u);
  EXPECT_EQ(r.waypoints, 16);
  // A method without a model is a row that says so, not a missing row.
  const MethodRow& cnn = Row(r, "ecml-cnn");
  EXPECT_FALSE(cnn.ran);
  EXPECT_NE(cnn.description.find("no model"), std::string::npos) << cnn.description;
  const std::string table = Slurp(fs::path(o.report_dir) / "table.md");
  for (const char* name : {"ecml-ct", "ecml-cnn", "canny", "random"})
    EXPECT_NE(table.find("| " + std::string(name) + " |"), std::string::npos) << name << " missing from\n" << table;

  const MethodSummary& ct = Row(r, "ecml-ct").summary;
  const MethodSummary& random = Row(r, "random").summary;
  const MethodSummary& canny = Row(r, "canny").summary;
  std::printf("ecml-ct %.2f px (median %.2f, %.2f deg), canny %.2f px, random %.2f px (expected %.2f)\n",
              ct.error_px.mean, ct.error_px.median, ct.error_deg.mean, canny.error_px.mean, random.error_px.mean,
              random.random_error_px);
  ASSERT_EQ(ct.waypoints + ct.skipped, 16);
  EXPECT_LT(ct.error_px.mean, 0.5 * ct.random_error_px);
  EXPECT_LT(ct.error_px.mean, 0.5 * random.error_px.mean);
  // `random` lands near the mean error of a uniformly random position on the same maps.
  EXPECT_NEAR(random.error_px.mean, random.random_error_px, 0.35 * random.random_error_px);
  EXPECT_GT(random.error_deg.mean, 0.5);
  // Canny needs no model and scores every pose.
  EXPECT_EQ(canny.waypoints + canny.skipped, 16);
  EXPECT_GT(canny.mean_pairs, 1000);
  EXPECT_GE(ct.ssim, -1.0);
  EXPECT_LE(ct.ssim, 1.0);

  // Per-waypoint results, figures and examples exist; the HTML references only existing files.
  for (const char* f : {"table.csv", "speed.md", "speed.csv", "report.html", "protocol.json", "runs/ecml-ct.jsonl",
                        "figures/error_histogram.png", "figures/reliability.png", "figures/examples_ecml-ct.png",
                        "examples/canny_w000_pose.png", "examples/canny_w000_energy.png"})
    EXPECT_TRUE(fs::exists(fs::path(o.report_dir) / f)) << f;
  const std::string html = Slurp(fs::path(o.report_dir) / "report.html");
  const std::regex ref(R"re((?:src|href)="([^"]+)")re");
  int refs = 0;
  for (auto it = std::sregex_iterator(html.begin(), html.end(), ref); it != std::sregex_iterator(); ++it, ++refs)
    EXPECT_TRUE(fs::exists(fs::path(o.report_dir) / (*it)[1].str())) << (*it)[1].str();
  EXPECT_GE(refs, 6);

  // Seeded: a second run gives the same table. Resume: drop the last waypoints of one method's
  // results, continue, and the table is the same again.
  EvalOptions again = Options(dir_->file("report2"));
  again.models = o.models;
  RunEvaluation(again);
  EXPECT_EQ(Slurp(fs::path(o.report_dir) / "table.csv"), Slurp(fs::path(again.report_dir) / "table.csv"));
  const fs::path runs = fs::path(again.report_dir) / "runs" / "canny.jsonl";
  std::istringstream lines(Slurp(runs));
  std::string kept, line;
  for (int i = 0; i < 10 && std::getline(lines, line); ++i) kept += line + "\n";
  std::ofstream(runs, std::ios::trunc) << kept << "{\"index\": 11, \"cut";  // and a line cut short
  EvalOptions resume = again;
  resume.resume = true;
  const EvalResult resumed = RunEvaluation(resume);
  EXPECT_EQ(Row(resumed, "canny").results.size(), 16u);
  EXPECT_EQ(Slurp(fs::path(o.report_dir) / "table.csv"), Slurp(fs::path(again.report_dir) / "table.csv"));
  // Resume refuses a folder written under another protocol.
  EvalOptions other = resume;
  other.protocol.seed = 4;
  EXPECT_THROW(RunEvaluation(other), Error);

  // Test-time views (the map and scan also turned by a half turn) pool like ecml localize's;
  // the row says so, and the trained model still beats random by far.
  EvalOptions views = Options(dir_->file("report-views"));
  views.models = o.models;
  views.methods = {"ecml-ct"};
  views.method.test_time_turns = 2;
  const EvalResult v = RunEvaluation(views);
  const MethodRow& ct2 = Row(v, "ecml-ct");
  EXPECT_NE(ct2.description.find("2 test-time views"), std::string::npos) << ct2.description;
  EXPECT_LT(ct2.summary.error_px.mean, 0.5 * ct2.summary.random_error_px);
  std::printf("ecml-ct with 2 views %.2f px\n", ct2.summary.error_px.mean);

  // The cascade with pooled proposals: two dense models at two views each propose, the CCT
  // refines; the row names them all.
  model::ModelSpec dense;
  dense.arch = "siamese";
  dense.tile_px = 32;
  dense.arch_options = {{"hidden", 8}, {"embed", 4}, {"layers", 2}};
  const std::string first = dir_->file("proposal-a.ecml"), second = dir_->file("proposal-b.ecml");
  torch::manual_seed(11);
  model::SaveModelFile(first, *model::CreateEnergyNet(dense, torch::kCPU));
  dense.bev_px = 40;
  model::SaveModelFile(second, *model::CreateEnergyNet(dense, torch::kCPU));
  EvalOptions cascade = Options(dir_->file("report-cascade"));
  cascade.models = o.models;
  cascade.methods = {"ecml-ct"};
  cascade.protocol.waypoints = 4;
  cascade.method.search = search::SearchKind::kCascade;
  cascade.method.proposal_model = first;
  cascade.method.proposal_ensemble_with = {second};
  cascade.method.proposal_test_time_turns = 2;
  // The two-stage sweep of a cascade run searches without the cascade's proposals.
  cascade.sweeps = {"two-stage"};
  cascade.sweep_waypoints = 1;
  const EvalResult c = RunEvaluation(cascade);
  ASSERT_EQ(c.sweeps.size(), 1u);
  EXPECT_EQ(c.sweeps[0].method, "ecml-ct");
  EXPECT_EQ(c.sweeps[0].points.size(), 32u);
  const MethodRow& ct3 = Row(c, "ecml-ct");
  ASSERT_TRUE(ct3.ran) << ct3.description;
  EXPECT_NE(ct3.description.find("cascade search, proposals from " + first + " + " + second + " at 2 views each"),
            std::string::npos)
      << ct3.description;
  EXPECT_EQ(ct3.summary.waypoints + ct3.summary.skipped, 4);
  EXPECT_GT(ct3.summary.mean_pairs, 0);
  // A CCT among the proposals is refused, naming the file.
  cascade.method.proposal_ensemble_with = {model};
  cascade.report_dir = dir_->file("report-cascade-bad");
  try {
    RunEvaluation(cascade);
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find(model), std::string::npos) << e.what();
  }
}

TEST_F(EvalTest, SweepsVaryOneSettingAndDrawTheirFigures) {
  EvalOptions o = Options(dir_->file("sweeps"));
  o.methods = {"canny", "random"};
  o.protocol.waypoints = 3;
  o.sweeps = {"heading-noise", "map-size", "two-stage"};
  o.sweep_waypoints = 2;
  const EvalResult r = RunEvaluation(o);
  ASSERT_EQ(r.sweeps.size(), 3u);
  EXPECT_EQ(r.sweeps[0].method, "canny");  // no learned method ran
  EXPECT_EQ(r.sweeps[0].points.size(), 5u);
  EXPECT_GE(r.sweeps[1].points.size(), 1u);
  ASSERT_EQ(r.sweeps[2].points.size(), 32u);  // m 1..8 x n 1..4
  // A coarser two-stage search scores fewer poses.
  EXPECT_GT(r.sweeps[2].points[0].summary.mean_pairs, r.sweeps[2].points[7].summary.mean_pairs);
  for (const char* f : {"sweeps/heading-noise.csv", "sweeps/two-stage.csv", "figures/sweep_two-stage.png",
                        "figures/sweep_map-size.png"})
    EXPECT_TRUE(fs::exists(fs::path(o.report_dir) / f)) << f;
  o.sweeps = {"no-such-sweep"};
  EXPECT_THROW(RunEvaluation(o), Error);
}

// The two-stage sweep's replay from one exhaustive search per waypoint gives every setting the
// answers a live run of it gives, and times that grow with the pairs it scores.
TEST_F(EvalTest, TwoStageSweepReplayEqualsLiveRuns) {
  EvalOptions o = Options(dir_->file("sweep-replay"));
  o.methods = {"canny"};
  o.protocol.waypoints = 2;
  o.sweeps = {"two-stage"};
  o.sweep_waypoints = 2;
  const EvalResult replayed = RunEvaluation(o);
  o.report_dir = dir_->file("sweep-live");
  o.sweep_two_stage_live = true;
  const EvalResult live = RunEvaluation(o);
  ASSERT_EQ(replayed.sweeps.size(), 1u);
  ASSERT_EQ(live.sweeps.size(), 1u);
  const auto& r = replayed.sweeps[0].points;
  const auto& l = live.sweeps[0].points;
  ASSERT_EQ(r.size(), 32u);
  ASSERT_EQ(l.size(), 32u);
  EXPECT_FALSE(replayed.sweeps[0].note.empty());
  EXPECT_TRUE(live.sweeps[0].note.empty());
  for (std::size_t i = 0; i < r.size(); ++i) {
    EXPECT_EQ(r[i].label, l[i].label);
    EXPECT_EQ(r[i].summary.waypoints, l[i].summary.waypoints) << r[i].label;
    EXPECT_DOUBLE_EQ(r[i].summary.mean_pairs, l[i].summary.mean_pairs) << r[i].label;
    EXPECT_DOUBLE_EQ(r[i].summary.error_px.mean, l[i].summary.error_px.mean) << r[i].label;
    EXPECT_DOUBLE_EQ(r[i].summary.error_deg.mean, l[i].summary.error_deg.mean) << r[i].label;
    EXPECT_NEAR(r[i].summary.mean_confidence, l[i].summary.mean_confidence, 1e-9) << r[i].label;
    EXPECT_GT(r[i].summary.median_seconds, 0) << r[i].label;
  }
  // m = 1 scores every pose, m = 8 a sixty-fourth of them (n = 1 both): slower.
  EXPECT_GT(r[0].summary.median_seconds, r[7].summary.median_seconds);
  EXPECT_NE(Slurp(fs::path(dir_->file("sweep-replay")) / "report.html").find("replayed"), std::string::npos);
}

TEST_F(EvalTest, BadInputIsAnErrorNamingIt) {
  EvalOptions o = Options(dir_->file("bad"));
  o.methods = {"canny", "sift"};
  try {
    RunEvaluation(o);
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("sift"), std::string::npos) << e.what();
  }
  o.methods = {"ecml-ct"};
  o.models["ecml-ct"] = dir_->file("no_such.ecml");
  EXPECT_THROW(RunEvaluation(o), Error);
  o.models.clear();
  o.models["siamese"] = dir_->file("any.ecml");  // a model for a method not asked for
  EXPECT_THROW(RunEvaluation(o), Error);
}

TEST_F(EvalTest, WaypointResultsRoundTripThroughJson) {
  WaypointResult r;
  r.index = 7;
  r.scan = "/a/b.bin";
  r.error_px = 3.25;
  r.heading_deg = -12.5;
  r.pairs = 123456789;
  r.skipped = true;
  r.skip_reason = "no points";
  const WaypointResult back = ResultFromJsonLine(ResultToJsonLine(r));
  EXPECT_EQ(back.index, 7);
  EXPECT_EQ(back.scan, r.scan);
  EXPECT_DOUBLE_EQ(back.error_px, 3.25);
  EXPECT_DOUBLE_EQ(back.heading_deg, -12.5);
  EXPECT_EQ(back.pairs, 123456789);
  EXPECT_TRUE(back.skipped);
  EXPECT_EQ(back.skip_reason, "no points");
}

/// The report renders in a real browser (Chromium headless) and every image loads.
TEST_F(EvalTest, ReportRendersHeadlessWithEveryImageLoaded) {
  const char* candidates[] = {"/usr/bin/chromium", "/usr/bin/chromium-browser", "/usr/bin/google-chrome"};
  std::string browser;
  for (const char* c : candidates)
    if (fs::exists(c)) browser = c;
  if (browser.empty()) GTEST_SKIP() << "no Chromium (apt install chromium; scripts/setup.sh installs it)";
  EvalOptions o = Options(dir_->file("report_html"));
  o.methods = {"canny", "random"};
  o.protocol.waypoints = 4;
  RunEvaluation(o);
  const std::string dom = dir_->file("dom.html");
  const std::string cmd = browser + " --headless --no-sandbox --disable-gpu --allow-file-access-from-files "
                          "--virtual-time-budget=10000 --dump-dom file://" +
                          (fs::absolute(fs::path(o.report_dir)) / "report.html").string() + " > " + dom + " 2>/dev/null";
  const int status = std::system(cmd.c_str());
  ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << cmd;
  const std::string out = Slurp(dom);
  std::smatch m;
  ASSERT_TRUE(std::regex_search(out, m, std::regex(R"re(data-images="(\d+)")re"))) << out.substr(0, 2000);
  EXPECT_GE(std::stoi(m[1].str()), 5);
  EXPECT_NE(out.find("data-broken-images=\"0\""), std::string::npos) << "some images did not load";
}

/// The command line, with the shipped models picked up for `default`, `siamese`, `rsl` and
/// `classifier` (64-px tiles; the classifier refines the shipped siamese's cascade proposals); a
/// method without a model is listed as such (the library test above covers that row).
TEST_F(EvalTest, CliUsesTheShippedModelAndPrintsTheTable) {
  const fs::path shipped = fs::path(ECML_SOURCE_DIR) / "models" / "siamese.ecml";
  if (!fs::exists(shipped)) GTEST_SKIP() << "no shipped " << shipped;
  const std::string report = dir_->file("cli_report");
  const std::string cmd = std::string(ECML_BINARY_DIR) + "/ecml eval --data " + dir_->path().string() + " --report " +
                          report + " --methods default,siamese,rsl,classifier,random --waypoints 3 --map-px 96 --no-progress > " +
                          dir_->file("cli.txt") + " 2>&1";
  const int status = std::system(cmd.c_str());
  const std::string out = Slurp(dir_->file("cli.txt"));
  ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << out;
  EXPECT_NE(out.find("| siamese | 3 |"), std::string::npos) << out;
  // `default`: ecml localize's defaults, the shipped pair at two views each (or the dense model alone).
  EXPECT_NE(out.find("| default | 3 |"), std::string::npos) << out;
  const std::string table = Slurp(fs::path(report) / "table.md");
  if (fs::exists(shipped.parent_path() / "siamese-context96-v2.ecml")) {
    EXPECT_NE(table.find("siamese.ecml + " + (shipped.parent_path() / "siamese-context96-v2.ecml").lexically_normal().string() +
                         " (siamese, exhaustive search, 2 test-time views per model)"),
              std::string::npos) << table;
  }
  if (fs::exists(shipped.parent_path() / "baselines" / "rsl.ecml")) {
    EXPECT_NE(out.find("| rsl | 3 |"), std::string::npos) << out;
  }
  if (fs::exists(shipped.parent_path() / "baselines" / "classifier.ecml"))
    EXPECT_NE(out.find("| classifier | 3 |"), std::string::npos) << out;
  else
    EXPECT_NE(out.find("| classifier | 0 | no model"), std::string::npos) << out;
  EXPECT_NE(Slurp(fs::path(report) / "table.md").find("siamese.ecml (siamese, exhaustive search)"), std::string::npos);
  // A bad --model value names itself.
  const std::string bad = std::string(ECML_BINARY_DIR) + "/ecml eval --data " + dir_->path().string() + " --report " +
                          report + " --model ecml-ct > " + dir_->file("bad.txt") + " 2>&1";
  const int bad_status = std::system(bad.c_str());
  EXPECT_TRUE(WIFEXITED(bad_status) && WEXITSTATUS(bad_status) == 1);
  EXPECT_NE(Slurp(dir_->file("bad.txt")).find("--model ecml-ct: expected NAME=FILE"), std::string::npos);
}

}  // namespace
}  // namespace ecml::eval
