#pragma once
/// Pictures of a search, like the paper's Fig. 4: the energy surface over the map and the map
/// with the scan's BEV drawn at the estimate (red box) and the ground truth (green box).
#include <array>
#include <optional>

#include "ecml/core/image.h"
#include "ecml/core/pose.h"
#include "ecml/search/search.h"

namespace ecml::search {

/// The minimum over heading of the energy at every tile centre of the map (1 x H x W; NaN where
/// no pose was scored). Unscored positions of a two-stage search stay NaN.
Image MinEnergyOverHeading(const SearchResult& result, int map_width, int map_height);

/// The energy surface as RGB over the dimmed map (3 x H x W in [0, 1]): bright yellow = low
/// energy, dark purple = high; positions without a score (tiles that do not fit, two-stage gaps)
/// take the nearest scored position's colour within the coarse stride, else the dimmed map.
Image EnergyHeatmap(const SearchResult& result, const Image& map_rgb, int fill_radius_px = 2);

/// The heatmap's colour at t in [0, 1]: 0 the highest energy of the map (dark purple), 1 the
/// lowest (bright yellow), for a colour bar.
std::array<float, 3> EnergyColour(float t);

/// `pose` marked on `img` (the working grid): a cross of `colour` and a heading tick.
void MarkPose(Image* img, const MapPose& pose, const std::array<float, 3>& colour);

/// The map with the BEV (C x d x d, rendered at the estimate's heading; channel 0 drawn) in
/// red at `estimate`, its tile box in red, a heading tick, and the ground-truth tile box in green.
Image PoseOverlay(const Image& map_rgb, const Image& bev, const MapPose& estimate,
                  const std::optional<PixelXY>& truth);

}  // namespace ecml::search
