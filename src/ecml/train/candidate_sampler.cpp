#include "ecml/train/candidate_sampler.h"

#include <algorithm>
#include <cstdlib>

#include "ecml/core/error.h"

namespace ecml::train {

CandidateSet::Centre CandidateSet::dense(int i) const {
  const int side = 2 * dense_radius_px + 1;
  return {truth_cx + (i % side) - dense_radius_px, truth_cy + (i / side) - dense_radius_px};
}

CandidateSampler::CandidateSampler(CandidateOptions options) : options_(options) {
  if (options_.tile_px < 2 || options_.tile_px % 2 != 0) Fail("candidates: tile size must be even, got ", options_.tile_px);
  if (options_.dense_radius_px < 0 || options_.random < 0 || options_.on_route < 0 || options_.mined < 0)
    Fail("candidates: counts must be >= 0");
}

CandidateSet CandidateSampler::Sample(const geo::SatelliteMap& map, int cx, int cy, std::mt19937_64& rng,
                                      const std::vector<CandidateSet::Centre>* route,
                                      const std::vector<CandidateSet::Centre>* mined) const {
  const int d = options_.tile_px;
  CandidateSet set;
  set.truth_cx = cx;
  set.truth_cy = cy;
  set.dense_radius_px = options_.dense_radius_px;
  set.window_px = d + 2 * options_.dense_radius_px;
  if (options_.mask_off_map) {
    if (!map.TileFits(cx, cy, d))
      Fail("candidates: the true ", d, "-px tile around pixel (", cx, ", ", cy, ") leaves the ", map.width(), " x ",
           map.height(), " map");
    if (!map.TileFits(cx, cy, set.window_px)) {
      set.dense_valid.resize(static_cast<std::size_t>(set.dense_count()));
      for (int i = 0; i < set.dense_count(); ++i) {
        const CandidateSet::Centre c = set.dense(i);
        set.dense_valid[static_cast<std::size_t>(i)] = map.TileFits(c.cx, c.cy, d);
      }
    }
  } else if (!map.TileFits(cx, cy, set.window_px)) {
    Fail("candidates: the ", set.window_px, "-px window around pixel (", cx, ", ", cy, ") leaves the ",
         map.width(), " x ", map.height(), " map");
  }
  // Tile centres that fit: cx in [d/2, W - d/2], cy likewise.
  const int lo_x = d / 2, hi_x = map.width() - d / 2, lo_y = d / 2, hi_y = map.height() - d / 2;
  std::uniform_int_distribution<int> ux(lo_x, hi_x), uy(lo_y, hi_y);
  const int min_dist = std::max(options_.random_min_distance_px, options_.dense_radius_px + 1);
  const auto far_enough = [&](int x, int y) { return std::max(std::abs(x - cx), std::abs(y - cy)) >= min_dist; };
  // On-route centres far enough from the truth and whose tile fits.
  std::vector<CandidateSet::Centre> far_route;
  if (route && options_.on_route > 0)
    for (const auto& c : *route)
      if (far_enough(c.cx, c.cy) && c.cx >= lo_x && c.cx <= hi_x && c.cy >= lo_y && c.cy <= hi_y)
        far_route.push_back(c);
  // Mined centres far enough from the truth and whose tile fits (mining keeps to both rules).
  std::vector<CandidateSet::Centre> far_mined;
  if (mined && options_.mined > 0)
    for (const auto& c : *mined)
      if (far_enough(c.cx, c.cy) && c.cx >= lo_x && c.cx <= hi_x && c.cy >= lo_y && c.cy <= hi_y)
        far_mined.push_back(c);
  const int uniform = options_.random + (far_route.empty() ? options_.on_route : 0) +
                      (far_mined.empty() ? options_.mined : 0);
  set.random.reserve(static_cast<std::size_t>(options_.random + options_.on_route + options_.mined));
  for (int i = 0; i < uniform; ++i) {
    bool placed = false;
    for (int attempt = 0; attempt < 1000 && !placed; ++attempt) {
      const int x = ux(rng), y = uy(rng);
      if (!far_enough(x, y)) continue;
      set.random.push_back({x, y});
      placed = true;
    }
    if (!placed)
      Fail("candidates: the ", map.width(), " x ", map.height(), " map has no room for random tiles ", min_dist,
           " px away from (", cx, ", ", cy, ")");
  }
  if (!far_route.empty()) {
    std::uniform_int_distribution<std::size_t> pick(0, far_route.size() - 1);
    for (int i = 0; i < options_.on_route; ++i) set.random.push_back(far_route[pick(rng)]);
  }
  if (!far_mined.empty()) {
    // Without replacement: a shuffled pass over the pool, again when `mined` exceeds it.
    for (int i = 0; i < options_.mined; ++i) {
      const std::size_t k = static_cast<std::size_t>(i) % far_mined.size();
      if (k == 0) std::shuffle(far_mined.begin(), far_mined.end(), rng);
      set.random.push_back(far_mined[k]);
    }
  }
  return set;
}

}  // namespace ecml::train
