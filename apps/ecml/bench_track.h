#pragma once
/// `ecml bench --track`: the tracker's cost on this machine (bench_track.cpp).
#include <string>
#include <vector>

namespace ecml::app {

struct TrackBenchArgs {
  bool enabled = false;            ///< --track given
  std::string drive, map;          ///< a KITTI raw drive and its map
  std::vector<int> map_px{192, 768, 2304};  ///< map sides timed: the map cut or mirror-tiled to each
  int frames = 15;                 ///< frames tracked per map
  bool heading_unknown = false;    ///< also the cold start without a heading
  int threads = 0;
  bool json = false, progress = true;
};

/// Tracks the first frames of the drive on maps of each side (the drive's own map at the top-left
/// corner, mirrored beyond it, so that the truth holds) and prints the cold start and the
/// converged seconds per frame.
void RunTrackBench(const TrackBenchArgs& args);

}  // namespace ecml::app
