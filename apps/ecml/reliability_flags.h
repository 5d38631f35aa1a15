#pragma once
/// The thresholds of `reliable` (search/reliability.h) as flags, with their defaults shown.
#include <CLI/CLI.hpp>

#include "ecml/search/reliability.h"

namespace ecml::app {

inline void AddReliabilityFlags(CLI::App* cmd, search::ReliabilityThresholds* t) {
  cmd->add_option("--reliable-min-confidence", t->min_confidence, "unreliable (flat-posterior) below this confidence")
      ->capture_default_str()->check(CLI::Range(0.0, 1.0));
  cmd->add_option("--reliable-max-rival", t->max_rival_ratio,
                  "unreliable (multi-modal) when the second hypothesis has this share of the first one's probability")
      ->capture_default_str()->check(CLI::Range(0.0, 1.0));
  cmd->add_option("--reliable-min-bev-pixels", t->min_bev_pixels,
                  "unreliable (few-points) below this many occupied BEV pixels at the best heading")
      ->capture_default_str()->check(CLI::NonNegativeNumber);
  cmd->add_option("--reliable-min-texture", t->min_map_texture,
                  "unreliable (low-texture) below this mean grey gradient of the map")
      ->capture_default_str()->check(CLI::NonNegativeNumber);
}

}  // namespace ecml::app
