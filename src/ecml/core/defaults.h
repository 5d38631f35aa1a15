#pragma once
/// The paper's working constants, in one place: every default of a resolution or a tile size
/// refers here, so that a change (or a reader of the code) meets them once.

namespace ecml {

/// Metres per pixel of the BEV and the satellite map (paper Sec. IV: 1.83 m/px).
inline constexpr double kDefaultMpp = 1.83;
/// Side of the BEV and of the satellite tile, pixels (paper: 64 x 64).
inline constexpr int kDefaultTilePx = 64;
/// Ceiling of a tile's or a BEV's side, pixels, checked before a network or a training
/// configuration allocates anything (a hostile or broken file must not cost gigabytes).
inline constexpr int kMaxTilePx = 1024;
/// Height above the ground of the sensor the paper's BEV (z > 0) assumes: KITTI's Velodyne, and
/// the simulator's default training sensor, metres.
inline constexpr double kDefaultMountHeightM = 1.73;
/// The above-ground occupancy raster every simulated world writes beside its image: 8-bit, 255
/// where the surface stands more than kOccupancyHeightM above the bare ground (what the z > 0
/// BEV of a roof-mounted sensor sees). Training reads it beside a map (optim.geometry_weight).
inline constexpr const char* kOccupancyFile = "occupancy.tif";
inline constexpr double kOccupancyHeightM = 2.0;
/// Largest angle by which a dense model may turn one heading's lidar template to score nearby
/// headings (EnergyNet::set_template_turn_deg), degrees.
inline constexpr double kMaxTemplateTurnDeg = 45.0;

}  // namespace ecml
