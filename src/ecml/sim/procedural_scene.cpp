#include "ecml/sim/procedural_scene.h"

#include <algorithm>
#include <cmath>
#include <optional>
#include <vector>

#include "ecml/core/error.h"
#include "ecml/core/pose.h"

namespace ecml::sim::scene {

bool Box::Contains(double x, double y) const {
  const double dx = x - centre.x, dy = y - centre.y;
  const double c = std::cos(angle_rad), s = std::sin(angle_rad);
  return std::abs(dx * c + dy * s) <= half_length && std::abs(-dx * s + dy * c) <= half_width;
}

std::array<double, 4> Box::Bounds() const {
  const double c = std::abs(std::cos(angle_rad)), s = std::abs(std::sin(angle_rad));
  const double ex = half_length * c + half_width * s, ey = half_length * s + half_width * c;
  return {centre.x - ex, centre.y - ey, centre.x + ex, centre.y + ey};
}

namespace {

/// 1 m occupancy grid used while placing things so that nothing overlaps.
struct Occupancy {
  int n = 0;
  std::vector<std::uint8_t> cells;
  explicit Occupancy(double size_m) : n(static_cast<int>(std::ceil(size_m))), cells(static_cast<std::size_t>(n) * n, 0) {}
  template <typename Inside>
  bool Visit(const std::array<double, 4>& b, Inside inside, bool stamp) {
    const int x0 = std::max(0, static_cast<int>(b[0])), y0 = std::max(0, static_cast<int>(b[1]));
    const int x1 = std::min(n - 1, static_cast<int>(b[2])), y1 = std::min(n - 1, static_cast<int>(b[3]));
    if (b[0] < 0 || b[1] < 0 || b[2] >= n || b[3] >= n) return false;  // keep things inside the map
    for (int y = y0; y <= y1; ++y)
      for (int x = x0; x <= x1; ++x)
        if (inside(x + 0.5, y + 0.5)) {
          std::uint8_t& cell = cells[static_cast<std::size_t>(y) * n + x];
          if (stamp) cell = 1;
          else if (cell) return false;
        }
    return true;
  }
  bool TryBox(const Box& box, double margin) {
    Box grown = box;
    grown.half_length += margin;
    grown.half_width += margin;
    auto inside = [&](double x, double y) { return grown.Contains(x, y); };
    if (!Visit(grown.Bounds(), inside, false)) return false;
    auto inside_box = [&](double x, double y) { return box.Contains(x, y); };
    Visit(box.Bounds(), inside_box, true);
    return true;
  }
  bool TryDisc(Vec2 c, double r, bool stamp) {
    auto inside = [&](double x, double y) { return std::hypot(x - c.x, y - c.y) <= r; };
    const std::array<double, 4> b{c.x - r, c.y - r, c.x + r, c.y + r};
    if (!Visit(b, inside, false)) return false;
    if (stamp) Visit(b, inside, true);
    return true;
  }
};

double SegmentDistance(Vec2 p, Vec2 a, Vec2 b) {
  const double dx = b.x - a.x, dy = b.y - a.y, len2 = dx * dx + dy * dy;
  const double t = len2 > 0 ? std::clamp(((p.x - a.x) * dx + (p.y - a.y) * dy) / len2, 0.0, 1.0) : 0.0;
  return std::hypot(p.x - a.x - t * dx, p.y - a.y - t * dy);
}

void StampRoad(Occupancy& occ, const Road& road, double margin) {
  for (std::size_t i = 1; i < road.points.size(); ++i) {
    const Vec2 a = road.points[i - 1], b = road.points[i];
    const double r = road.half_width_m + margin;
    const std::array<double, 4> bb{std::max(0.0, std::min(a.x, b.x) - r), std::max(0.0, std::min(a.y, b.y) - r),
                                   std::min(occ.n - 1.0, std::max(a.x, b.x) + r), std::min(occ.n - 1.0, std::max(a.y, b.y) + r)};
    if (bb[0] > bb[2] || bb[1] > bb[3]) continue;
    for (int y = static_cast<int>(bb[1]); y <= static_cast<int>(bb[3]); ++y)
      for (int x = static_cast<int>(bb[0]); x <= static_cast<int>(bb[2]); ++x)
        if (SegmentDistance({x + 0.5, y + 0.5}, a, b) <= r) occ.cells[static_cast<std::size_t>(y) * occ.n + x] = 1;
  }
}

/// Straight roads of a rotated grid, optionally wavy, spanning the whole map.
void GridRoads(Scene& s, std::mt19937_64& rng, double spacing, double half_width, double wave_m, double angle) {
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  const double c = std::cos(angle), sn = std::sin(angle), mid = s.size_m / 2, reach = s.size_m * 0.75;
  for (int dir = 0; dir < 2; ++dir) {
    const double offset0 = uni(rng) * spacing;
    for (double off = -reach + offset0; off <= reach; off += spacing * (0.8 + 0.4 * uni(rng))) {
      Road road;
      road.half_width_m = half_width * (0.85 + 0.3 * uni(rng));
      const double phase = uni(rng) * 2 * kPi, lambda = 150 + 200 * uni(rng);
      for (double t = -reach; t <= reach; t += 10.0) {
        const double lateral = off + wave_m * std::sin(2 * kPi * t / lambda + phase);
        const double u = dir == 0 ? t : lateral, v = dir == 0 ? lateral : t;
        road.points.push_back({mid + u * c - v * sn, mid + u * sn + v * c});
      }
      s.roads.push_back(road);
    }
  }
}

/// A meandering road from one edge across the map.
void WindingRoad(Scene& s, std::mt19937_64& rng, double half_width, bool paved) {
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  std::normal_distribution<double> turn(0.0, 0.12);
  const int edge = static_cast<int>(uni(rng) * 4);
  const double along = (0.15 + 0.7 * uni(rng)) * s.size_m;
  Vec2 p = edge == 0 ? Vec2{along, 0} : edge == 1 ? Vec2{s.size_m, along} : edge == 2 ? Vec2{along, s.size_m} : Vec2{0, along};
  double heading = edge == 0 ? kPi / 2 : edge == 1 ? kPi : edge == 2 ? -kPi / 2 : 0;
  const double target = heading;
  Road road;
  road.half_width_m = half_width;
  road.paved = paved;
  road.marks = paved;
  for (int i = 0; i < 400; ++i) {
    road.points.push_back(p);
    heading += turn(rng) + 0.05 * std::remainder(target - heading, 2 * kPi);
    p = {p.x + 10 * std::cos(heading), p.y + 10 * std::sin(heading)};
    if (p.x < -20 || p.y < -20 || p.x > s.size_m + 20 || p.y > s.size_m + 20) break;
  }
  road.points.push_back(p);
  s.roads.push_back(road);
}

/// A point beside a random road, `offset` metres from its centreline, and the road's direction.
bool Frontage(const Scene& s, std::mt19937_64& rng, double offset, Vec2& at, double& angle) {
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  if (s.roads.empty()) return false;
  const Road& road = s.roads[static_cast<std::size_t>(uni(rng) * s.roads.size()) % s.roads.size()];
  if (road.points.size() < 2) return false;
  const std::size_t i = 1 + static_cast<std::size_t>(uni(rng) * (road.points.size() - 1)) % (road.points.size() - 1);
  const Vec2 a = road.points[i - 1], b = road.points[i];
  const double t = uni(rng), len = std::hypot(b.x - a.x, b.y - a.y);
  if (len <= 0) return false;
  const double nx = -(b.y - a.y) / len, ny = (b.x - a.x) / len, side = uni(rng) < 0.5 ? -1.0 : 1.0;
  const double d = road.half_width_m + offset;
  at = {a.x + t * (b.x - a.x) + side * d * nx, a.y + t * (b.y - a.y) + side * d * ny};
  angle = std::atan2(b.y - a.y, b.x - a.x);
  return true;
}

Rgb Pick(const std::vector<Rgb>& palette, std::mt19937_64& rng) {
  return palette[static_cast<std::size_t>(rng() % palette.size())];
}

Rgb CarColour(std::mt19937_64& rng) {
  static const std::vector<Rgb> palette{{0.9f, 0.9f, 0.92f}, {0.1f, 0.1f, 0.12f}, {0.55f, 0.56f, 0.6f},
                                        {0.6f, 0.1f, 0.1f},  {0.15f, 0.2f, 0.45f}, {0.75f, 0.75f, 0.78f}};
  return Pick(palette, rng);
}

void PlaceCars(Scene& s, std::mt19937_64& rng, const Box& stall, double one_modality) {
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  Car car;
  car.body = stall;
  car.colour = CarColour(rng);
  const double u = uni(rng);
  if (u < one_modality / 2) car.in_surface = false;
  else if (u < one_modality) car.in_image = false;
  s.cars.push_back(car);
}

void AddLot(Scene& s, Occupancy& occ, std::mt19937_64& rng, double one_modality) {
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  Lot lot;
  lot.area.half_length = 15 + 25 * uni(rng);
  lot.area.half_width = 8 + 8 * uni(rng);
  Vec2 at;
  double angle;
  if (!Frontage(s, rng, lot.area.half_width + 0.2, at, angle)) return;
  lot.area.centre = at;
  lot.area.angle_rad = angle;
  if (!occ.TryBox(lot.area, 0.5)) return;
  s.lots.push_back(lot);
  // Two rows of stalls (2.7 m wide, 5 m deep) along the long axis.
  const double c = std::cos(angle), sn = std::sin(angle);
  for (double along = -lot.area.half_length + 1.5; along <= lot.area.half_length - 1.5; along += 2.7) {
    for (double across : {-lot.area.half_width + 2.6, lot.area.half_width - 2.6}) {
      if (uni(rng) > 0.55) continue;
      Box body;
      body.centre = {at.x + along * c - across * sn, at.y + along * sn + across * c};
      body.half_length = 0.9;
      body.half_width = 2.25;
      body.angle_rad = angle;
      PlaceCars(s, rng, body, one_modality);
    }
  }
}

/// A uniform range [lo, hi].
struct Range {
  double lo = 0, hi = 0;
  double At(double u) const { return lo + (hi - lo) * u; }  ///< the value at u in [0, 1]
};

/// How a kind of world builds its houses, halls or sheds.
struct BuildingRecipe {
  double per_km2 = 0;
  Range length_m, height_m;  ///< footprint length; height (skewed low)
  Range setback_m;           ///< from the road's edge
  double gable_share = 0;    ///< share with a gable roof
  const std::vector<Rgb>* roofs = nullptr;
};

/// How a kind of world plants trees (or shrubs).
struct TreeRecipe {
  double per_km2 = 0;
  Range radius_m, height_m;
  bool street = false;  ///< along the roads, else anywhere
};

void AddBuildings(Scene& s, Occupancy& occ, std::mt19937_64& rng, int count, const BuildingRecipe& recipe) {
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  for (int tries = 0, placed = 0; placed < count && tries < count * 8; ++tries) {
    Building b;
    b.footprint.half_length = 0.5 * recipe.length_m.At(uni(rng));
    b.footprint.half_width = b.footprint.half_length * (0.5 + 0.45 * uni(rng));
    Vec2 at;
    double angle;
    if (!Frontage(s, rng, recipe.setback_m.At(uni(rng)) + b.footprint.half_width, at, angle)) continue;
    b.footprint.centre = at;
    b.footprint.angle_rad = angle + (uni(rng) < 0.5 ? 0 : kPi / 2) * (uni(rng) < 0.3);
    if (!occ.TryBox(b.footprint, 1.5)) continue;
    b.height_m = recipe.height_m.At(std::pow(uni(rng), 1.5));
    b.gable = uni(rng) < recipe.gable_share;
    b.roof = Pick(*recipe.roofs, rng);
    for (float& v : b.roof) v = std::clamp(v * static_cast<float>(0.85 + 0.3 * uni(rng)), 0.0f, 1.0f);
    b.intensity = static_cast<float>(0.1 + 0.35 * uni(rng));
    s.buildings.push_back(b);
    ++placed;
  }
}

void AddTrees(Scene& s, Occupancy& occ, std::mt19937_64& rng, int count, const TreeRecipe& recipe) {
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  static const std::vector<Rgb> greens{{0.16f, 0.3f, 0.12f}, {0.2f, 0.34f, 0.16f}, {0.12f, 0.24f, 0.1f}, {0.25f, 0.33f, 0.15f}};
  for (int tries = 0, placed = 0; placed < count && tries < count * 4; ++tries) {
    Tree t;
    t.radius_m = recipe.radius_m.At(uni(rng));
    double angle;
    if (recipe.street) {
      if (!Frontage(s, rng, 1.0 + 0.6 * t.radius_m, t.centre, angle)) continue;
    } else {
      t.centre = {uni(rng) * s.size_m, uni(rng) * s.size_m};
    }
    if (!occ.TryDisc(t.centre, 0.6 * t.radius_m, false)) continue;
    t.height_m = std::max(recipe.height_m.At(uni(rng)), t.radius_m * 0.8);
    t.colour = Pick(greens, rng);
    s.trees.push_back(t);
    ++placed;
  }
}

void AddPonds(Scene& s, Occupancy& occ, std::mt19937_64& rng, int count) {
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  for (int tries = 0, placed = 0; placed < count && tries < count * 20; ++tries) {
    Pond p;
    p.centre = {uni(rng) * s.size_m, uni(rng) * s.size_m};
    p.rx = 10 + 30 * uni(rng);
    p.ry = p.rx * (0.4 + 0.6 * uni(rng));
    p.angle_rad = uni(rng) * kPi;
    if (!occ.TryDisc(p.centre, std::max(p.rx, p.ry) + 3, true)) continue;
    s.ponds.push_back(p);
    ++placed;
  }
}

const std::vector<Rgb> kHouseRoofs{{0.55f, 0.25f, 0.18f}, {0.35f, 0.33f, 0.32f}, {0.25f, 0.24f, 0.26f},
                                  {0.6f, 0.5f, 0.4f},    {0.45f, 0.2f, 0.15f}};
const std::vector<Rgb> kFlatRoofs{{0.62f, 0.62f, 0.6f}, {0.45f, 0.45f, 0.45f}, {0.75f, 0.75f, 0.73f},
                                 {0.3f, 0.3f, 0.32f}, {0.5f, 0.42f, 0.36f}};
const std::vector<Rgb> kIndustrialRoofs{{0.8f, 0.8f, 0.8f}, {0.6f, 0.62f, 0.65f}, {0.4f, 0.45f, 0.5f},
                                       {0.7f, 0.68f, 0.6f}, {0.3f, 0.4f, 0.55f}};

/// What one kind of world is made of, in the order it is built: roads (a grid, or winding
/// roads), ground and terrain, car parks, buildings, ponds, trees, rocks. Counts per km² scale
/// with the world's area; the others are fixed.
struct KindRecipe {
  WorldKind kind;
  struct Grid {
    double spacing_m = 0, half_width_m = 0, wave_m = 0;
  };
  std::optional<Grid> grid;  ///< a road grid at a random angle, else winding roads
  int winding_roads = 0;
  double winding_half_width_m = 0;
  bool winding_paved = false;
  Rgb ground_a, ground_b;
  float ground_intensity = 0;
  double terrain_amplitude_m = 0, terrain_wavelength_m = 0;
  bool off_road = false;
  double road_margin_m = 0;  ///< kept free beside each road
  int lots = 0;              ///< car parks, fixed ...
  double lots_per_km2 = 0;   ///< ... and per km²
  BuildingRecipe buildings;
  int ponds = 0;
  std::vector<TreeRecipe> trees;
  double rocks_per_km2 = 0;
};

const std::vector<KindRecipe>& KindRecipes() {
  static const std::vector<KindRecipe> recipes = [] {
    std::vector<KindRecipe> r(5);
    KindRecipe& suburb = r[0];
    suburb.kind = WorldKind::kSuburb;
    suburb.grid = KindRecipe::Grid{110, 4.0, 12};
    suburb.ground_a = {0.3f, 0.45f, 0.2f}, suburb.ground_b = {0.42f, 0.4f, 0.3f}, suburb.ground_intensity = 0.35f;
    suburb.terrain_amplitude_m = 3, suburb.terrain_wavelength_m = 500;
    suburb.road_margin_m = 1.0;
    suburb.lots = 2;
    suburb.buildings = {700, {10, 18}, {4, 9}, {5, 10}, 0.8, &kHouseRoofs};
    suburb.ponds = 1;
    suburb.trees = {{900, {2.5, 5}, {6, 14}, true}, {900, {2, 4.5}, {5, 12}, false}};
    KindRecipe& town = r[1];
    town.kind = WorldKind::kTown;
    town.grid = KindRecipe::Grid{80, 6.0, 0};
    town.ground_a = {0.55f, 0.54f, 0.52f}, town.ground_b = {0.35f, 0.42f, 0.25f}, town.ground_intensity = 0.25f;
    town.terrain_amplitude_m = 1, town.terrain_wavelength_m = 600;
    town.road_margin_m = 1.5;
    town.lots_per_km2 = 40;
    town.buildings = {1500, {14, 35}, {8, 35}, {3.5, 6}, 0.1, &kFlatRoofs};
    town.trees = {{400, {2, 4}, {6, 12}, true}};
    KindRecipe& industrial = r[2];
    industrial.kind = WorldKind::kIndustrial;
    industrial.grid = KindRecipe::Grid{200, 7.0, 0};
    industrial.ground_a = {0.5f, 0.47f, 0.4f}, industrial.ground_b = {0.38f, 0.36f, 0.3f};
    industrial.ground_intensity = 0.3f;
    industrial.terrain_amplitude_m = 0.5, industrial.terrain_wavelength_m = 800;
    industrial.road_margin_m = 1.5;
    industrial.lots_per_km2 = 60;
    industrial.buildings = {150, {40, 120}, {7, 16}, {6, 20}, 0.0, &kIndustrialRoofs};
    industrial.ponds = 1;
    industrial.trees = {{200, {2, 4}, {5, 10}, false}};
    KindRecipe& forest = r[3];
    forest.kind = WorldKind::kForest;
    forest.winding_roads = 3, forest.winding_half_width_m = 3.5, forest.winding_paved = true;
    forest.ground_a = {0.22f, 0.32f, 0.15f}, forest.ground_b = {0.35f, 0.32f, 0.22f}, forest.ground_intensity = 0.3f;
    forest.terrain_amplitude_m = 10, forest.terrain_wavelength_m = 600;
    forest.road_margin_m = 1.5;
    forest.buildings = {20, {10, 16}, {4, 7}, {6, 15}, 0.9, &kHouseRoofs};
    forest.ponds = 2;
    forest.trees = {{9000, {2.5, 6}, {10, 25}, false}};
    KindRecipe& desert = r[4];
    desert.kind = WorldKind::kDesert;
    desert.winding_roads = 4, desert.winding_half_width_m = 1.8, desert.winding_paved = false;
    desert.ground_a = {0.78f, 0.68f, 0.52f}, desert.ground_b = {0.6f, 0.5f, 0.4f}, desert.ground_intensity = 0.4f;
    desert.terrain_amplitude_m = 6, desert.terrain_wavelength_m = 300;
    desert.off_road = true;
    desert.road_margin_m = 0.5;
    desert.buildings = {5, {8, 14}, {3, 5}, {5, 20}, 0.0, &kFlatRoofs};
    desert.trees = {{500, {0.6, 1.6}, {0.6, 2.0}, false}};  // shrubs
    desert.rocks_per_km2 = 250;
    return r;
  }();
  return recipes;
}

const KindRecipe& RecipeOf(WorldKind kind) {
  for (const KindRecipe& r : KindRecipes())
    if (r.kind == kind) return r;
  Fail("procedural world: no recipe for this kind");
}

}  // namespace

Scene GenerateScene(const ProceduralOptions& options, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  Scene s;
  s.kind = options.kind;
  s.size_m = options.size_m;
  const double area_km2 = options.size_m * options.size_m / 1e6;
  auto n = [&](double per_km2) { return static_cast<int>(std::lround(per_km2 * area_km2)); };
  const double one = options.nuisance.one_modality_cars;
  Occupancy occ(options.size_m);
  const KindRecipe& k = RecipeOf(options.kind);
  if (k.grid) GridRoads(s, rng, k.grid->spacing_m, k.grid->half_width_m, k.grid->wave_m, uni(rng) * kPi / 2);
  for (int i = 0; i < k.winding_roads; ++i) WindingRoad(s, rng, k.winding_half_width_m, k.winding_paved);
  s.ground_a = k.ground_a, s.ground_b = k.ground_b, s.ground_intensity = k.ground_intensity;
  s.terrain_amplitude_m = k.terrain_amplitude_m, s.terrain_wavelength_m = k.terrain_wavelength_m;
  s.off_road = k.off_road;
  for (const Road& r : s.roads) StampRoad(occ, r, k.road_margin_m);
  for (int i = 0; i < k.lots + n(k.lots_per_km2); ++i) AddLot(s, occ, rng, one);
  AddBuildings(s, occ, rng, n(k.buildings.per_km2), k.buildings);
  AddPonds(s, occ, rng, k.ponds);
  for (const TreeRecipe& t : k.trees) AddTrees(s, occ, rng, n(t.per_km2), t);
  for (int i = 0; i < n(k.rocks_per_km2); ++i) {
    Rock r;
    r.centre = {uni(rng) * s.size_m, uni(rng) * s.size_m};
    r.radius_m = 1 + 3 * uni(rng);
    r.height_m = 0.5 + 2 * uni(rng);
    if (occ.TryDisc(r.centre, r.radius_m + 1, true)) s.rocks.push_back(r);
  }
  // Cars parked at the kerb and driving in the lanes of paved roads.
  for (const Road& road : s.roads) {
    if (!road.paved) continue;
    for (std::size_t i = 1; i < road.points.size(); ++i) {
      if (uni(rng) > 0.12) continue;
      const Vec2 a = road.points[i - 1], b = road.points[i];
      const double len = std::hypot(b.x - a.x, b.y - a.y);
      if (len <= 0) continue;
      const double t = uni(rng), nx = -(b.y - a.y) / len, ny = (b.x - a.x) / len;
      const bool kerb = uni(rng) < 0.5;
      const double lateral = (uni(rng) < 0.5 ? -1 : 1) * (kerb ? road.half_width_m - 1.1 : road.half_width_m * 0.45);
      Car car;
      car.body.centre = {a.x + t * (b.x - a.x) + lateral * nx, a.y + t * (b.y - a.y) + lateral * ny};
      car.body.half_length = 2.25;
      car.body.half_width = 0.9;
      car.body.angle_rad = std::atan2(b.y - a.y, b.x - a.x);
      car.colour = CarColour(rng);
      // Moving traffic in the lanes is where the two modalities disagree most.
      if (!kerb) {
        const double u = uni(rng);
        car.in_surface = u < 1 - one;
        car.in_image = u >= one / 2;
      }
      s.cars.push_back(car);
    }
  }
  return s;
}

}  // namespace ecml::sim::scene
