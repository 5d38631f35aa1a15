#pragma once
/// `ecml track`'s arguments, and the flags that bind to them (track_flags.cpp).
#include <CLI/CLI.hpp>

#include <optional>
#include <string>

#include "ecml/localize/localizer.h"
#include "ecml/track/drive_tracker.h"

namespace ecml::app {

/// What `ecml track` was asked: the drive, the map, the filter's and the models' options.
struct TrackArgs {
  const CLI::App* command = nullptr;
  localize::LocalizerOptions localizer;
  track::DriveTrackerOptions tracker;
  std::string drive, map, out;
  std::optional<double> heading_deg;
  bool heading_unknown = false, no_progress = false;
  int start_frame = 0, max_frames = 0;
};

/// Registers every flag of `ecml track` on `cmd`, bound to `a`, in their groups.
void AddTrackFlags(CLI::App* cmd, TrackArgs* a);

}  // namespace ecml::app
