/// `ecml eval`: the paper's experiment (Table I and its figures) with every method of its
/// comparison on the same waypoints, maps and priors, written as a report (eval/evaluation.h).
#include <algorithm>
#include <cstdio>
#include <memory>
#include <sstream>

#include "command.h"
#include "eval_args.h"
#include "ecml/localize/shipped_models.h"
#include "ecml/core/defaults.h"
#include "ecml/core/error.h"
#include "ecml/eval/evaluation.h"
#include "ecml/eval/report.h"
#include "ecml/protocol/cross_validation.h"

namespace ecml::app {
namespace {


std::vector<std::string> SplitCommas(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream in(s);
  for (std::string item; std::getline(in, item, ',');)
    if (!item.empty()) out.push_back(item);
  return out;
}

/// --protocol: every fold of the protocol (or --folds) through the same options.
void RunProtocol(EvalArgs& a) {
  if (!a.drives.empty() || !a.data_dirs.empty() || !a.routes.empty())
    Fail("--protocol brings its own places: give no --drive, --data or --route with it");
  protocol::ProtocolSpec spec = LoadProtocolArgs(a.protocol);
  if (a.waypoints_given) spec.evaluation.waypoints = a.options.protocol.waypoints;
  protocol::ProtocolRunOptions p;
  p.eval = a.options;
  p.report_dir = a.options.report_dir;
  p.folds = SplitCommas(a.folds);
  p.tracked_drives = a.tracked_drives;
  for (const auto& m : a.fold_models) {
    const auto colon = m.find(':'), eq = m.find('=');
    if (colon == std::string::npos || eq == std::string::npos || colon == 0 || eq < colon + 2 || eq + 1 == m.size())
      Fail("--fold-model ", m, ": expected FOLD:METHOD=FILE (e.g. --fold-model fields:siamese=out/fields/model.ecml)");
    p.fold_models[m.substr(0, colon)][m.substr(colon + 1, eq - colon - 1)] = m.substr(eq + 1);
  }
  const protocol::ProtocolResult r = protocol::RunProtocol(spec, p);
  std::printf("%s", protocol::ProtocolTableMarkdown(spec, r).c_str());
  std::printf("\nreport: %s/report.html (%.1f s)\n", p.report_dir.c_str(), r.seconds);
}

void Run(EvalArgs& a) {
  eval::EvalOptions& o = a.options;
  if (a.protocol.file.empty()) {
    o.sources = train::ResolveSources(a.drives, a.map, a.data_dirs, a.routes);
    if (o.sources.empty())
      Fail("no test data: give --drive DRIVE --map MAP, --drive DRIVE@MAP, --data SIMOUT, --route DIR or --protocol FILE");
  }
  o.methods = SplitCommas(a.methods);
  o.progress = !a.no_progress;
  for (const auto& m : a.models) {
    const auto eq = m.find('=');
    if (eq == std::string::npos || eq == 0 || eq + 1 == m.size())
      Fail("--model ", m, ": expected NAME=FILE (e.g. --model ecml-ct=models/ecml-ct.ecml)");
    o.models[m.substr(0, eq)] = m.substr(eq + 1);
  }
  // Learned methods without --model use the shipped model where there is one; `default` is
  // `ecml localize` with its defaults: the shipped dense model pooled with its partner.
  for (const auto& m : o.methods)
    if (eval::IsLearned(m) && !o.models.count(m))
      if (auto shipped = localize::FindShippedModel(m == "default" ? localize::kDefaultModel : m + ".ecml"))
        o.models[m] = *shipped;
  const localize::DefaultPartners partners = localize::FindDefaultPartners();
  o.default_ensemble_with = partners.files;
  o.default_test_time_turns = partners.test_time_turns;
  for (const auto& s : a.sweeps)
    for (const auto& name : SplitCommas(s)) o.sweeps.push_back(name);
  const bool cascade_swept = std::find(o.sweeps.begin(), o.sweeps.end(), "cascade") != o.sweeps.end();
  // The cascade's default proposals are `ecml localize`'s: the shipped pair at its views.
  if ((o.method.search == search::SearchKind::kCascade || cascade_swept) && o.method.proposal_model.empty()) {
    o.method.proposal_model =
        localize::ShippedModelPath(localize::kDefaultModel, "--search cascade needs --proposal-model");
    if (o.method.proposal_ensemble_with.empty()) {
      o.method.proposal_ensemble_with = partners.files;
      if (a.proposal_turns == 0) o.method.proposal_test_time_turns = partners.test_time_turns;
    }
  }
  if (a.proposal_turns > 0) o.method.proposal_test_time_turns = a.proposal_turns;
  o.method.proposal_ensemble_with = localize::ModelFilesIn(o.method.proposal_ensemble_with, "--proposal-ensemble-with");
  if (!a.protocol.file.empty()) return RunProtocol(a);
  const eval::EvalResult r = eval::RunEvaluation(o);
  std::printf("%s", eval::TableMarkdown(r).c_str());
  std::printf("\nreport: %s/report.html (%.1f s)\n", o.report_dir.c_str(), r.seconds);
}

void Setup(CLI::App& root) {
  auto a = std::make_shared<EvalArgs>();
  CLI::App* cmd = root.add_subcommand(
      "eval",
      "Evaluate localization methods under the paper's protocol (Sec. IV, Table I): waypoints spread over the "
      "test drives, a 192-px map around each with the vehicle at a random offset, a compass prior off by up to "
      "±10 deg; every method on the same maps and priors. Writes DIR/table.md, table.csv, speed.md, figures/, "
      "examples/, runs/METHOD.jsonl (per waypoint) and report.html. Learned methods without --model use the "
      "shipped models/METHOD.ecml; `default` is `ecml localize` with its defaults (models/siamese.ecml pooled "
      "with models/siamese-context96-v2.ecml, two views each); a method with no model is listed as skipped, "
      "with the reason.");
  AddEvalFlags(cmd, a.get());
  cmd->callback([a, cmd] {
    a->waypoints_given = cmd->count("--waypoints") > 0;
    std::ostringstream line;
    line << "ecml eval";
    for (const auto* opt : cmd->get_options())
      for (const auto& r : opt->results()) line << " " << opt->get_name() << " " << r;
    a->options.command_line = line.str();
    Run(*a);
  });
}

}  // namespace

ECML_COMMAND(Setup);

}  // namespace ecml::app
