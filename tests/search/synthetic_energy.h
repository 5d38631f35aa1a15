#pragma once
/// Synthetic energies with a known optimum for the search tests: Gaussian wells over
/// (x px, y px, heading deg) plus seeded, deterministic per-pose noise.
#include <cmath>
#include <cstdint>
#include <vector>

#include "ecml/core/pose.h"
#include "ecml/search/search.h"

namespace ecml::search::testing {

struct Well {
  double x_px = 0, y_px = 0, heading_deg = 0;
  double depth = 1;          ///< energy at the centre: -depth
  double sigma_px = 6;       ///< spatial width
  double sigma_deg = 6;      ///< heading width
};

struct SyntheticEnergy {
  std::vector<Well> wells;
  double noise = 0.0;        ///< uniform in [-noise, noise], a hash of the pose and the seed
  std::uint64_t seed = 42;
  int calls = 0;             ///< energy calls made
  std::size_t poses = 0;     ///< poses scored

  double Noise(int x, int y, double h) const {
    std::uint64_t k = seed ^ (static_cast<std::uint64_t>(x) * 0x9E3779B97F4A7C15ull) ^
                      (static_cast<std::uint64_t>(y) * 0xC2B2AE3D27D4EB4Full) ^
                      (static_cast<std::uint64_t>(std::llround(WrapDeg(h) * 16)) * 0x165667B19E3779F9ull);
    k ^= k >> 33;
    k *= 0xff51afd7ed558ccdull;
    k ^= k >> 33;
    k *= 0xc4ceb9fe1a85ec53ull;
    k ^= k >> 33;
    return (static_cast<double>(k >> 11) / 9007199254740992.0 * 2.0 - 1.0) * noise;
  }
  float At(int x, int y, double h) const {
    double e = Noise(x, y, h);
    for (const Well& w : wells) {
      const double dh = WrapDeg(h - w.heading_deg);
      const double r2 = ((x - w.x_px) * (x - w.x_px) + (y - w.y_px) * (y - w.y_px)) / (w.sigma_px * w.sigma_px) +
                        dh * dh / (w.sigma_deg * w.sigma_deg);
      e -= w.depth * std::exp(-0.5 * r2);
    }
    return static_cast<float>(e);
  }
  PoseEnergyFn Fn() {
    return [this](const std::vector<GridPose>& batch) {
      ++calls;
      poses += batch.size();
      std::vector<float> out;
      for (const GridPose& p : batch) out.push_back(At(p.x_px, p.y_px, p.heading_deg));
      return out;
    };
  }
};

}  // namespace ecml::search::testing
