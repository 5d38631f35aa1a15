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
/// Largest angle by which a dense model may turn one heading's lidar template to score nearby
/// headings (EnergyNet::set_template_turn_deg), degrees.
inline constexpr double kMaxTemplateTurnDeg = 45.0;

}  // namespace ecml
