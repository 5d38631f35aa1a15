#pragma once
/// `ecml bench --track`: the tracker's cost on this machine (bench_track.cpp).
#include <cstdint>
#include <string>
#include <vector>

namespace ecml::app {

struct TrackBenchArgs {
  bool enabled = false;             ///< --track given
  std::string drive, map;           ///< a user's KITTI raw drive and its map: one more row
  std::vector<int> map_px{192, 768, 2304};  ///< sides of the procedural worlds simulated and tracked
  int frames = 15;                  ///< frames tracked per map
  bool heading_unknown = false;     ///< also the cold start without a heading
  std::uint64_t seed = 1;
  int threads = 0;
  int test_time_turns = 0;          ///< views per model (0: the default's)
  bool json = false, progress = true;
};

/// Simulates a procedural suburb of each side (a drive through it with the default sensor),
/// tracks its first frames with the shipped models, and prints the cold start and the converged
/// seconds per frame; then the same for --drive on --map when given.
void RunTrackBench(const TrackBenchArgs& args);

}  // namespace ecml::app
