#pragma once
/// The pictures `ecml localize --heatmap` and `--overlay` write: the library's figures on the
/// working grid (search/figures.h), scaled up to be read, with a key beneath (report/plot.h).
#include <array>
#include <vector>

#include "ecml/core/image.h"
#include "ecml/core/pose.h"
#include "ecml/localize/report.h"
#include "ecml/report/plot.h"
#include "ecml/search/figures.h"

namespace ecml::app {

inline constexpr std::array<float, 3> kEstimateColour{1.0f, 0.1f, 0.1f};

/// The energy surface with the estimate marked, a scale bar and the colour bar.
inline Image HeatmapFigure(Image heatmap, const localize::LocalizeReport& r, double mpp) {
  search::MarkPose(&heatmap, MapPose{r.best.working_px.x, r.best.working_px.y, DegToRad(r.best.heading_deg)},
                   {0.2f, 0.9f, 1.0f});
  report::MapFigureKey key;
  key.mpp = mpp;
  key.entries = {{{0.2f, 0.9f, 1.0f}, "estimate (cross, heading tick)"}};
  for (int i = 0; i < 64; ++i) key.colour_bar.push_back(search::EnergyColour(static_cast<float>(i) / 63.0f));
  key.colour_bar_left = "higher energy (less likely)";
  key.colour_bar_right = "lower energy (more likely)";
  return report::MapFigureWithKey(heatmap, key);
}

/// The overlay (the scan's BEV at the estimate, its tile, the truth's tile) with its key.
inline Image OverlayFigure(const Image& overlay, bool truth, double mpp) {
  report::MapFigureKey key;
  key.mpp = mpp;
  key.entries = {{kEstimateColour, "scan at the estimate, its tile"}, {{1.0f, 1.0f, 0.0f}, "heading"}};
  if (truth) key.entries.push_back({{0.1f, 1.0f, 0.2f}, "truth's tile"});
  return report::MapFigureWithKey(overlay, key);
}

}  // namespace ecml::app
