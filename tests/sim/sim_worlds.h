#pragma once
/// Small hand-made worlds for the simulator tests.
#include <cmath>

#include "ecml/sim/world.h"

namespace ecml::sim::testing {

/// A flat w x h world (ground at `ground_m`, grey image, all drivable) in UTM 10N.
inline World FlatWorld(int w, int h, double mpp = 0.5, float ground_m = 100.0f) {
  World world;
  world.name = "test:flat";
  world.mpp = mpp;
  world.crs_wkt = "EPSG:32610";
  world.transform = geo::GeoTransform{{490000.0, mpp, 0, 4880000.0, 0, -mpp}};
  world.rgb = Image(3, h, w, 0.4f);
  world.dsm = Image(1, h, w, ground_m);
  world.dtm = Image(1, h, w, ground_m);
  world.intensity = Image(1, h, w, 0.2f);
  world.drivable.assign(static_cast<std::size_t>(w) * h, 1);
  world.road.assign(static_cast<std::size_t>(w) * h, 1.0f);
  return world;
}

/// Raises the cells whose centres lie in [e0, e1] x [n0, n1] (CRS metres) to `height_m` above
/// the ground, marks them not drivable, paints them red with intensity `intensity`.
inline void AddBox(World& world, double e0, double n0, double e1, double n1, double height_m, float intensity = 0.6f) {
  for (int r = 0; r < world.height(); ++r)
    for (int c = 0; c < world.width(); ++c) {
      const EastNorth en = world.ToCrs({c + 0.5, r + 0.5});
      if (en.easting < e0 || en.easting > e1 || en.northing < n0 || en.northing > n1) continue;
      world.dsm.at(0, r, c) = world.dtm.at(0, r, c) + static_cast<float>(height_m);
      world.intensity.at(0, r, c) = intensity;
      world.drivable[world.Index(c, r)] = 0;
      world.rgb.at(0, r, c) = 0.8f;
    }
}

}  // namespace ecml::sim::testing
