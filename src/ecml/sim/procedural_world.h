#pragma once
/// Procedural worlds: a seeded scene description (roads with lane marks, buildings with heights
/// and roof colours, trees, grass, soil, sand, parking lots, cars, water) rendered to BOTH the
/// satellite image and the surface model, so the two agree, plus the nuisances real imagery
/// has: misregistration, colour and season shifts, cars in one modality only, building lean,
/// cast and cloud shadows. Worlds sit in a UTM zone, so every output is georeferenced.
#include <cstdint>
#include <string>
#include <vector>

#include "ecml/sim/world.h"

namespace ecml::sim {

enum class WorldKind { kSuburb, kTown, kIndustrial, kForest, kDesert };

/// "suburb" | "town" | "industrial" | "forest" | "desert"; throws ecml::Error listing the kinds.
WorldKind ParseWorldKind(const std::string& name);
std::string WorldKindName(WorldKind kind);
std::vector<std::string> WorldKindNames();

/// What makes the satellite image differ from the surface model (0 turns each off).
struct NuisanceOptions {
  double misregistration_m = 2.0;  ///< image shifted against the surface model by up to this
  double colour_shift = 0.08;      ///< per-channel gain/offset jitter of the image
  bool season = true;              ///< vegetation green (summer) to brown (dry season)
  double one_modality_cars = 0.3;  ///< fraction of cars seen only in the image or only by lidar
  double building_lean_m_per_m = 0.1;  ///< image roofs displaced per metre of height (off-nadir)
  double cloud_shadow = 0.35;      ///< darkening of cloud shadows (0 = no clouds)
  double shadow = 0.45;            ///< darkening of cast shadows of buildings and trees
};

struct ProceduralOptions {
  WorldKind kind = WorldKind::kSuburb;
  std::uint64_t seed = 0;
  double size_m = 1000.0;          ///< the square map's side
  double mpp = 0.5;                ///< metres per cell
  NuisanceOptions nuisance;
};

/// Builds the world; deterministic for options.seed.
World GenerateProceduralWorld(const ProceduralOptions& options);

}  // namespace ecml::sim
