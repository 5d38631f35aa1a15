#pragma once
/// CandidateSampler: the N_S candidate tiles of one training frame (paper Sec. III-B, as the
/// authors' code): a dense 1-px grid of (2r+1)^2 tiles around the truth, all inside one window
/// of side d + 2r centred on the truth, plus random tiles elsewhere on the map, plus
/// (optionally) distant tiles centred where other frames were: on the route. Those are the
/// negatives a satellite-only prior ("the vehicle is on a road") cannot tell from the truth,
/// so they push the model to use the scan.
#include <random>
#include <vector>

#include "ecml/core/defaults.h"
#include "ecml/geo/satellite_map.h"

namespace ecml::train {

struct CandidateOptions {
  int tile_px = kDefaultTilePx;     ///< d
  int dense_radius_px = 16;         ///< r
  int random = 330;                 ///< random distant tiles
  int random_min_distance_px = 32;  ///< Chebyshev distance of a random tile centre from the truth, at least
  int on_route = 0;                 ///< distant tiles centred on other frames' positions (same distance rule)
  int mined = 0;                    ///< distant tiles drawn from the frame's mined hard negatives
  /// The window may reach past the map's border (only the true tile must fit): the dense tiles
  /// that leave the map are not candidates (CandidateSet::dense_valid), so frames near a border
  /// keep a wide window instead of being dropped.
  bool mask_off_map = false;
};

/// Candidate tiles as tile-centre pixel corners on the map.
struct CandidateSet {
  int truth_cx = 0, truth_cy = 0;   ///< centre of the true tile (= centre of the window)
  int window_px = 0;                ///< d + 2r
  int dense_radius_px = 0;          ///< r
  struct Centre {
    int cx = 0, cy = 0;
  };
  std::vector<Centre> random;       ///< centres of the random tiles, then of the on-route, then of the mined tiles
  /// mask_off_map: per dense tile (row-major), whether it lies on the map; empty = all do.
  std::vector<bool> dense_valid;

  int dense_count() const { return (2 * dense_radius_px + 1) * (2 * dense_radius_px + 1); }
  /// Centre of dense tile i (row-major over dy, then dx, both from -r to r).
  Centre dense(int i) const;
};

class CandidateSampler {
 public:
  explicit CandidateSampler(CandidateOptions options);
  const CandidateOptions& options() const { return options_; }

  /// Candidates around the truth tile centred at (cx, cy). `route`: tile centres of the frames
  /// on this map, where on-route tiles are drawn (those nearer than the distance rule are
  /// skipped; with none left, on-route tiles are drawn like random ones). `mined`: the frame's
  /// hard negatives (MineHardNegatives), of which `mined` are drawn without replacement (all
  /// of them, then repeats, when there are fewer; drawn like random ones when there are none,
  /// e.g. before the first mining pass), so every example has the same number of candidates.
  /// Throws ecml::Error when the window does not fit the map or no random tile can be placed
  /// far enough away.
  CandidateSet Sample(const geo::SatelliteMap& map, int cx, int cy, std::mt19937_64& rng,
                      const std::vector<CandidateSet::Centre>* route = nullptr,
                      const std::vector<CandidateSet::Centre>* mined = nullptr) const;

 private:
  const CandidateOptions options_;
};

}  // namespace ecml::train
