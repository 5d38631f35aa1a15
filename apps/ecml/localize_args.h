#pragma once
/// `ecml localize`'s arguments, and the flags that bind to them (localize_flags.cpp).
#include <CLI/CLI.hpp>

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "ecml/localize/localizer.h"

namespace ecml::app {

/// What `ecml localize` was asked: the localizer's options and the inputs and outputs.
struct LocalizeArgs {
  const CLI::App* command = nullptr;  // for UserMessage
  localize::LocalizerOptions localizer;  // the models and the search (the flags bind to its fields)
  // Inputs.
  std::string map, scan, oxts, batch, drive;
  // Heading prior.
  std::optional<double> heading_deg;
  double heading_noise_deg = 0.0;
  std::uint64_t seed = 0;
  int max_frames = 0;
  // Outputs.
  bool json = false, no_progress = false, require_reliable = false;
  std::string heatmap, overlay;
  std::vector<double> truth, truth_latlon;
  std::string truth_oxts;
};

/// Registers every flag of `ecml localize` on `cmd`, bound to `a`, in their groups, with the
/// library fields they name (NameFields).
void AddLocalizeFlags(CLI::App* cmd, LocalizeArgs* a);

}  // namespace ecml::app
