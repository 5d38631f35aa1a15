#include "ecml/sim/procedural_world.h"

#include <gtest/gtest.h>

#include <cmath>

#include "ecml/sim/route_planner.h"

namespace ecml::sim {
namespace {

ProceduralOptions Small(WorldKind kind, std::uint64_t seed) {
  ProceduralOptions o;
  o.kind = kind;
  o.seed = seed;
  o.size_m = 250;
  return o;
}

TEST(ProceduralWorld, EveryKindHasGroundObjectsAndARoute) {
  for (const std::string& name : WorldKindNames()) {
    SCOPED_TRACE(name);
    const World w = GenerateProceduralWorld(Small(ParseWorldKind(name), 1));
    EXPECT_EQ(w.width(), 500);
    EXPECT_EQ(w.name, "procedural:" + name);
    std::size_t raised = 0, tall = 0, drivable = 0, water = 0;
    for (std::size_t i = 0; i < w.dsm.data.size(); ++i) {
      const float above = w.dsm.data[i] - w.dtm.data[i];
      ASSERT_GE(above, 0.0f);
      raised += above > 0.5f;
      tall += above > 4.0f;
      drivable += w.drivable[i];
      water += w.density.data[i] == 0;
      if (w.drivable[i]) {
        EXPECT_LT(above, 0.3f);
      }
    }
    EXPECT_GT(raised, w.dsm.data.size() / 500) << "buildings, trees or rocks";
    if (name == "suburb" || name == "town" || name == "industrial") {
      EXPECT_GT(tall, w.dsm.data.size() / 25) << "buildings";
    }
    EXPECT_GT(drivable, w.dsm.data.size() / 50);
    EXPECT_EQ(w.off_road, name == "desert");
    RouteOptions ro;
    ro.min_leg_m = 60;
    const auto route = RoutePlanner(ro).Plan(w, 30, 2);
    EXPECT_EQ(route.size(), 30u);
    const double lat_zone = name == "desert" ? 11 : 10;
    EXPECT_EQ(w.crs_wkt, "EPSG:326" + std::to_string(static_cast<int>(lat_zone)));
  }
}

TEST(ProceduralWorld, SameSeedSameWorldOtherSeedOtherWorld) {
  const World a = GenerateProceduralWorld(Small(WorldKind::kSuburb, 5));
  const World b = GenerateProceduralWorld(Small(WorldKind::kSuburb, 5));
  const World c = GenerateProceduralWorld(Small(WorldKind::kSuburb, 6));
  EXPECT_EQ(a.rgb.data, b.rgb.data);
  EXPECT_EQ(a.dsm.data, b.dsm.data);
  EXPECT_EQ(a.drivable, b.drivable);
  EXPECT_NE(a.dsm.data, c.dsm.data);
}

/// Without nuisances the image and the surface model agree: tall cells are roofs or canopies
/// (not road grey), road cells are flat and grey.
TEST(ProceduralWorld, ImageAndSurfaceModelAgreeWithoutNuisances) {
  ProceduralOptions o = Small(WorldKind::kTown, 3);
  o.nuisance = {};
  o.nuisance.misregistration_m = o.nuisance.colour_shift = o.nuisance.one_modality_cars = 0;
  o.nuisance.building_lean_m_per_m = o.nuisance.cloud_shadow = 0;
  o.nuisance.season = false;
  const World w = GenerateProceduralWorld(o);
  int road_cells = 0, dark_roads = 0;
  double chroma_sum = 0;
  for (int r = 0; r < w.height(); ++r)
    for (int c = 0; c < w.width(); ++c) {
      const std::size_t i = w.Index(c, r);
      if (w.road[i] < 1.0f || !w.drivable[i]) continue;
      ++road_cells;
      const float red = w.rgb.at(0, r, c), green = w.rgb.at(1, r, c), blue = w.rgb.at(2, r, c);
      chroma_sum += std::max({red, green, blue}) - std::min({red, green, blue});
      dark_roads += red < 0.5f;
    }
  EXPECT_GT(road_cells, 5000);
  EXPECT_LT(chroma_sum / road_cells, 0.035);  // grey, up to the image grain
  EXPECT_GT(dark_roads, road_cells * 8 / 10);  // asphalt, apart from lane marks
  // with the default nuisances the same world's image differs (shift, lean, clouds, colours)
  const World n = GenerateProceduralWorld(Small(WorldKind::kTown, 3));
  EXPECT_NE(n.rgb.data, w.rgb.data);
}

TEST(ProceduralWorld, UnknownKindAndBadSizeAreErrors) {
  try {
    ParseWorldKind("city");
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("unknown procedural world kind 'city'"), std::string::npos) << e.what();
  }
  ProceduralOptions o;
  o.size_m = 10;
  EXPECT_THROW(GenerateProceduralWorld(o), Error);
}

}  // namespace
}  // namespace ecml::sim
