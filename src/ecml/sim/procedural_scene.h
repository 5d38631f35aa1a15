#pragma once
/// The scene description a procedural world is rendered from (internal to ecml_sim). Positions
/// in local metres: x east from the map's west edge, y south from its north edge.
#include <array>
#include <cstdint>
#include <random>
#include <vector>

#include "ecml/sim/procedural_world.h"

namespace ecml::sim::scene {

struct Vec2 {
  double x = 0, y = 0;
};
using Rgb = std::array<float, 3>;

struct Road {
  std::vector<Vec2> points;  ///< centreline
  double half_width_m = 4;
  bool paved = true;         ///< asphalt (else a dirt track)
  bool marks = true;         ///< lane marks
};

/// An oriented rectangle: centre, half extents along its axes, angle of its long axis from +x.
struct Box {
  Vec2 centre;
  double half_length = 1, half_width = 1, angle_rad = 0;
  bool Contains(double x, double y) const;
  std::array<double, 4> Bounds() const;  ///< xmin, ymin, xmax, ymax
};

struct Building {
  Box footprint;
  double height_m = 6;
  bool gable = false;  ///< ridge along the long axis
  Rgb roof{};
  float intensity = 0.2f;
};

struct Tree {
  Vec2 centre;
  double radius_m = 3, height_m = 8;
  Rgb colour{};
};

struct Lot {
  Box area;  ///< a parking lot, stalls across its long axis
};

struct Car {
  Box body;
  Rgb colour{};
  bool in_image = true, in_surface = true;
};

struct Pond {
  Vec2 centre;
  double rx = 10, ry = 10, angle_rad = 0;
};

struct Rock {
  Vec2 centre;
  double radius_m = 1, height_m = 1;
};

struct Scene {
  WorldKind kind{};
  double size_m = 0;
  std::vector<Road> roads;
  std::vector<Building> buildings;
  std::vector<Tree> trees;
  std::vector<Lot> lots;
  std::vector<Car> cars;
  std::vector<Pond> ponds;
  std::vector<Rock> rocks;
  double terrain_amplitude_m = 2;   ///< relief of the ground
  double terrain_wavelength_m = 400;
  Rgb ground_a{}, ground_b{};       ///< the two ground materials mixed by noise
  float ground_intensity = 0.3f;
  bool off_road = false;
};

/// Lays out a scene of `options.kind` (roads first, then what fronts them).
Scene GenerateScene(const ProceduralOptions& options, std::mt19937_64& rng);

}  // namespace ecml::sim::scene
