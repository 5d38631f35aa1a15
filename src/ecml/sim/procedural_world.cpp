#include "ecml/sim/procedural_world.h"

#include <algorithm>
#include <cmath>
#include <random>

#include "ecml/core/error.h"
#include "ecml/sim/procedural_scene.h"

namespace ecml::sim {
namespace {

using scene::Box;
using scene::Rgb;
using scene::Scene;
using scene::Vec2;

/// Fractal value noise in [0, 1]: `octaves` lattices, the first `wavelength_cells` apart.
Image ValueNoise(int w, int h, double wavelength_cells, int octaves, std::mt19937_64& rng) {
  Image out(1, h, w, 0.0f);
  std::uniform_real_distribution<float> uni(0.0f, 1.0f);
  double amplitude = 1, total = 0, wl = std::max(2.0, wavelength_cells);
  for (int o = 0; o < octaves; ++o, amplitude *= 0.5, wl = std::max(2.0, wl / 2)) {
    const int gw = static_cast<int>(std::ceil(w / wl)) + 2, gh = static_cast<int>(std::ceil(h / wl)) + 2;
    std::vector<float> lattice(static_cast<std::size_t>(gw) * gh);
    for (float& v : lattice) v = uni(rng);
    for (int y = 0; y < h; ++y) {
      const double fy = y / wl;
      const int iy = static_cast<int>(fy);
      double ty = fy - iy;
      ty = ty * ty * (3 - 2 * ty);
      for (int x = 0; x < w; ++x) {
        const double fx = x / wl;
        const int ix = static_cast<int>(fx);
        double tx = fx - ix;
        tx = tx * tx * (3 - 2 * tx);
        const float* row0 = &lattice[static_cast<std::size_t>(iy) * gw];
        const float* row1 = row0 + gw;
        const double top = row0[ix] + tx * (row0[ix + 1] - row0[ix]);
        const double bottom = row1[ix] + tx * (row1[ix + 1] - row1[ix]);
        out.at(0, y, x) += static_cast<float>(amplitude * (top + ty * (bottom - top)));
      }
    }
    total += amplitude;
  }
  for (float& v : out.data) v = static_cast<float>(v / total);
  return out;
}

double Smoothstep(double a, double b, double x) {
  const double t = std::clamp((x - a) / (b - a), 0.0, 1.0);
  return t * t * (3 - 2 * t);
}

/// Vegetation turns from summer green towards dry-season brown with `dry` in [0, 1].
Rgb Season(Rgb c, double dry) {
  if (!(c[1] > c[0] && c[1] > c[2])) return c;
  return {static_cast<float>(c[0] + dry * 0.16), static_cast<float>(c[1] - dry * 0.03), static_cast<float>(c[2] - dry * 0.02)};
}

/// The rasters a scene is rendered into, one cell = mpp metres.
struct Canvas {
  int w = 0, h = 0;
  double mpp = 0.5;
  Image rgb, above, intensity;
  std::vector<std::uint8_t> water, drive;
  std::vector<float> road;
  std::size_t I(int x, int y) const { return static_cast<std::size_t>(y) * static_cast<std::size_t>(w) + static_cast<std::size_t>(x); }
  void Set(int x, int y, Rgb c, float alpha = 1) {
    for (int k = 0; k < 3; ++k) rgb.at(k, y, x) = rgb.at(k, y, x) * (1 - alpha) + c[static_cast<std::size_t>(k)] * alpha;
  }
  /// Calls f(x, y, local_x_m, local_y_m) for cells of the box (shifted by `offset` metres).
  template <typename F>
  void ForBox(const Box& box, Vec2 offset, F f) {
    Box b = box;
    b.centre = {box.centre.x + offset.x, box.centre.y + offset.y};
    const auto bb = b.Bounds();
    const int x0 = std::max(0, static_cast<int>(bb[0] / mpp)), y0 = std::max(0, static_cast<int>(bb[1] / mpp));
    const int x1 = std::min(w - 1, static_cast<int>(bb[2] / mpp)), y1 = std::min(h - 1, static_cast<int>(bb[3] / mpp));
    const double c = std::cos(b.angle_rad), s = std::sin(b.angle_rad);
    for (int y = y0; y <= y1; ++y)
      for (int x = x0; x <= x1; ++x) {
        const double px = (x + 0.5) * mpp - b.centre.x, py = (y + 0.5) * mpp - b.centre.y;
        const double along = px * c + py * s, across = -px * s + py * c;
        if (std::abs(along) <= b.half_length && std::abs(across) <= b.half_width) f(x, y, along, across);
      }
  }
  template <typename F>
  void ForDisc(Vec2 centre, double r, F f) {
    const int x0 = std::max(0, static_cast<int>((centre.x - r) / mpp)), y0 = std::max(0, static_cast<int>((centre.y - r) / mpp));
    const int x1 = std::min(w - 1, static_cast<int>((centre.x + r) / mpp)), y1 = std::min(h - 1, static_cast<int>((centre.y + r) / mpp));
    for (int y = y0; y <= y1; ++y)
      for (int x = x0; x <= x1; ++x) {
        const double d = std::hypot((x + 0.5) * mpp - centre.x, (y + 0.5) * mpp - centre.y);
        if (d <= r) f(x, y, d);
      }
  }
};

void RenderRoads(const Scene& s, Canvas& cv, const Image& texture, std::mt19937_64& rng) {
  std::vector<float> best(static_cast<std::size_t>(cv.w) * cv.h, 1e9f), along_at(best.size(), 0);
  std::vector<int> road_at(best.size(), -1), covers(best.size(), 0), stamp(best.size(), -1);
  for (int r = 0; r < static_cast<int>(s.roads.size()); ++r) {
    const scene::Road& road = s.roads[static_cast<std::size_t>(r)];
    double along0 = 0;
    for (std::size_t i = 1; i < road.points.size(); ++i) {
      const Vec2 a = road.points[i - 1], b = road.points[i];
      const double dx = b.x - a.x, dy = b.y - a.y, len = std::hypot(dx, dy);
      if (len <= 0) continue;
      const double reach = road.half_width_m + 0.5;
      const int x0 = std::max(0, static_cast<int>((std::min(a.x, b.x) - reach) / cv.mpp));
      const int y0 = std::max(0, static_cast<int>((std::min(a.y, b.y) - reach) / cv.mpp));
      const int x1 = std::min(cv.w - 1, static_cast<int>((std::max(a.x, b.x) + reach) / cv.mpp));
      const int y1 = std::min(cv.h - 1, static_cast<int>((std::max(a.y, b.y) + reach) / cv.mpp));
      for (int y = y0; y <= y1; ++y)
        for (int x = x0; x <= x1; ++x) {
          const double px = (x + 0.5) * cv.mpp - a.x, py = (y + 0.5) * cv.mpp - a.y;
          const double t = std::clamp((px * dx + py * dy) / (len * len), 0.0, 1.0);
          const double d = std::hypot(px - t * dx, py - t * dy);
          if (d > road.half_width_m) continue;
          const std::size_t k = cv.I(x, y);
          if (stamp[k] != r) stamp[k] = r, ++covers[k];
          if (d < best[k]) best[k] = static_cast<float>(d), along_at[k] = static_cast<float>(along0 + t * len), road_at[k] = r;
        }
      along0 += len;
    }
  }
  std::uniform_real_distribution<float> uni(0.0f, 1.0f);
  const float asphalt = 0.3f + 0.1f * uni(rng);
  for (int y = 0; y < cv.h; ++y)
    for (int x = 0; x < cv.w; ++x) {
      const std::size_t k = cv.I(x, y);
      if (road_at[k] < 0) continue;
      const scene::Road& road = s.roads[static_cast<std::size_t>(road_at[k])];
      const float tex = texture.at(0, y, x) - 0.5f;
      const double d = best[k], hw = road.half_width_m;
      if (road.paved) {
        cv.Set(x, y, {asphalt + 0.06f * tex, asphalt + 0.06f * tex, asphalt + 0.065f * tex});
        cv.intensity.at(0, y, x) = 0.08f + 0.04f * tex;
        if (road.marks && covers[k] == 1) {
          const bool dash = std::fmod(along_at[k], 9.0f) < 3.0f;
          const double centre = dash ? Smoothstep(0.35, 0.1, d) : 0.0;
          const double edge = hw > 3 ? Smoothstep(0.3, 0.05, std::abs(d - (hw - 0.5))) : 0.0;
          const float m = static_cast<float>(std::max(centre, edge));
          if (m > 0) {
            cv.Set(x, y, {0.92f, 0.92f, 0.88f}, m);
            cv.intensity.at(0, y, x) = std::max(cv.intensity.at(0, y, x), 0.75f * m);
          }
        }
        cv.road[k] = 1.0f;
      } else {
        const float edge = static_cast<float>(Smoothstep(hw, hw - 0.6, d));
        cv.Set(x, y, {0.68f + 0.08f * tex, 0.6f + 0.08f * tex, 0.5f + 0.06f * tex}, 0.7f * edge);
        cv.road[k] = 0.9f;
      }
      if (d < hw - 0.3) cv.drive[k] = 1;
    }
}

void RenderLots(const Scene& s, Canvas& cv, const Image& texture) {
  for (const scene::Lot& lot : s.lots) {
    const Box& a = lot.area;
    cv.ForBox(a, {0, 0}, [&](int x, int y, double along, double across) {
      const float tex = texture.at(0, y, x) - 0.5f;
      cv.Set(x, y, {0.36f + 0.05f * tex, 0.36f + 0.05f * tex, 0.37f + 0.05f * tex});
      cv.intensity.at(0, y, x) = 0.1f;
      const bool stall_row = std::abs(across) > a.half_width - 5.2 && std::abs(across) < a.half_width - 0.2;
      const double phase = std::fmod(along + a.half_length + 0.15, 2.7);
      if (stall_row && phase < 0.3) {
        cv.Set(x, y, {0.9f, 0.9f, 0.88f}, 0.8f);
        cv.intensity.at(0, y, x) = 0.6f;
      }
      cv.road[cv.I(x, y)] = 0.7f;
      cv.drive[cv.I(x, y)] = 1;
    });
  }
}

/// 1 where the sun is hidden by the surface model (march towards the sun over the DSM).
std::vector<std::uint8_t> CastShadows(const Image& dsm, double mpp, double sun_az, double sun_el) {
  const int w = dsm.width, h = dsm.height;
  std::vector<std::uint8_t> shadow(static_cast<std::size_t>(w) * h, 0);
  const float top = *std::max_element(dsm.data.begin(), dsm.data.end());
  const double dx = std::sin(sun_az), dy = -std::cos(sun_az), rise = std::tan(sun_el) * mpp;
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const double z0 = dsm.at(0, y, x);
      const int steps = static_cast<int>((top - z0) / rise) + 1;
      for (int k = 1; k <= steps; ++k) {
        const int sx = static_cast<int>(x + 0.5 + k * dx), sy = static_cast<int>(y + 0.5 + k * dy);
        if (sx < 0 || sy < 0 || sx >= w || sy >= h) break;
        if (dsm.at(0, sy, sx) > z0 + k * rise + 0.1) {
          shadow[static_cast<std::size_t>(y) * w + x] = 1;
          break;
        }
      }
    }
  return shadow;
}

/// A value drawn from U[0, 1) (the draws of every stage, in the order the stages run, make a
/// seed's world).
double Uniform(std::mt19937_64& rng) { return std::uniform_real_distribution<double>(0.0, 1.0)(rng); }

/// The canvas of the world's side, empty: nothing drawn, nothing raised, nothing drivable.
Canvas EmptyCanvas(const ProceduralOptions& options, const Scene& s) {
  Canvas cv;
  cv.mpp = options.mpp;
  cv.w = cv.h = static_cast<int>(std::lround(options.size_m / options.mpp));
  const std::size_t n = static_cast<std::size_t>(cv.w) * cv.h;
  cv.rgb = Image(3, cv.h, cv.w);
  cv.above = Image(1, cv.h, cv.w, 0.0f);
  cv.intensity = Image(1, cv.h, cv.w, s.ground_intensity);
  cv.water.assign(n, 0);
  cv.drive.assign(n, 0);
  cv.road.assign(n, 0.0f);
  return cv;
}

/// The bare ground: relief (the returned terrain model) and two materials mixed by noise, with
/// the fine texture that later stages reuse.
struct Ground {
  Image dtm, texture;
};

Ground DrawGround(const Scene& s, Canvas& cv, double dry, std::mt19937_64& rng) {
  const double base_height = s.kind == WorldKind::kDesert ? 700.0 : 120.0;
  const Image relief = ValueNoise(cv.w, cv.h, s.terrain_wavelength_m / cv.mpp, 4, rng);
  const Image mix = ValueNoise(cv.w, cv.h, 60 / cv.mpp, 4, rng);
  Ground g{Image(1, cv.h, cv.w), ValueNoise(cv.w, cv.h, 3 / cv.mpp, 2, rng)};
  const Rgb ga = Season(s.ground_a, dry), gb = Season(s.ground_b, dry);
  for (int y = 0; y < cv.h; ++y)
    for (int x = 0; x < cv.w; ++x) {
      g.dtm.at(0, y, x) = static_cast<float>(base_height + s.terrain_amplitude_m * 2 * (relief.at(0, y, x) - 0.5));
      const float m = static_cast<float>(Smoothstep(0.4, 0.6, mix.at(0, y, x)));
      const float tex = 0.08f * (g.texture.at(0, y, x) - 0.5f);
      cv.Set(x, y, {ga[0] * (1 - m) + gb[0] * m + tex, ga[1] * (1 - m) + gb[1] * m + tex, ga[2] * (1 - m) + gb[2] * m + tex});
      cv.intensity.at(0, y, x) = s.ground_intensity + 0.1f * (m - 0.5f) + tex;
      if (s.off_road) cv.drive[cv.I(x, y)] = 1, cv.road[cv.I(x, y)] = 0.25f;
    }
  return g;
}

/// Ponds: dark water, not drivable, a little below the ground.
void DrawWater(const Scene& s, Canvas& cv, Ground& g) {
  for (const scene::Pond& p : s.ponds) {
    cv.ForDisc(p.centre, std::max(p.rx, p.ry), [&](int x, int y, double) {
      const double px = (x + 0.5) * cv.mpp - p.centre.x, py = (y + 0.5) * cv.mpp - p.centre.y;
      const double c = std::cos(p.angle_rad), sn = std::sin(p.angle_rad);
      const double u = (px * c + py * sn) / p.rx, v = (-px * sn + py * c) / p.ry;
      if (u * u + v * v > 1) return;
      const float tex = g.texture.at(0, y, x) - 0.5f;
      cv.Set(x, y, {0.1f + 0.02f * tex, 0.17f + 0.02f * tex, 0.2f + 0.02f * tex});
      cv.water[cv.I(x, y)] = 1;
      cv.drive[cv.I(x, y)] = 0;
      g.dtm.at(0, y, x) -= 0.8f;
    });
  }
}

/// Rocks, buildings, trees and parked cars raised into the height above ground (and their lidar
/// intensity); returns the surface model, registered with the terrain model.
Image RaiseSurface(const Scene& s, Canvas& cv, const Ground& g) {
  const Image& texture = g.texture;
  for (const scene::Rock& r : s.rocks)
    cv.ForDisc(r.centre, r.radius_m, [&](int x, int y, double d) {
      const float hgt = static_cast<float>(r.height_m * (1 - (d / r.radius_m) * (d / r.radius_m)));
      cv.above.at(0, y, x) = std::max(cv.above.at(0, y, x), hgt);
      cv.Set(x, y, {0.45f, 0.4f, 0.36f}, 0.8f);
      cv.intensity.at(0, y, x) = 0.3f;
    });
  for (const scene::Building& b : s.buildings)
    cv.ForBox(b.footprint, {0, 0}, [&](int x, int y, double, double across) {
      float hgt = static_cast<float>(b.height_m);
      if (b.gable) {
        const double eave = 0.7 * b.height_m;
        hgt = static_cast<float>(eave + (b.height_m - eave) * (1 - std::abs(across) / b.footprint.half_width));
      }
      cv.above.at(0, y, x) = std::max(cv.above.at(0, y, x), hgt);
      cv.intensity.at(0, y, x) = b.intensity;
    });
  for (const scene::Tree& t : s.trees)
    cv.ForDisc(t.centre, t.radius_m, [&](int x, int y, double d) {
      const double q = d / t.radius_m;
      const float hgt = static_cast<float>(t.height_m * (0.55 + 0.45 * std::sqrt(std::max(0.0, 1 - q * q))) +
                                           0.6 * (texture.at(0, y, x) - 0.5));
      if (hgt > cv.above.at(0, y, x)) {
        cv.above.at(0, y, x) = hgt;
        cv.intensity.at(0, y, x) = 0.22f + 0.1f * texture.at(0, y, x);
      }
    });
  for (const scene::Car& c : s.cars)
    if (c.in_surface)
      cv.ForBox(c.body, {0, 0}, [&](int x, int y, double, double) {
        cv.above.at(0, y, x) = std::max(cv.above.at(0, y, x), 1.5f);
        cv.intensity.at(0, y, x) = 0.5f;
      });
  Image dsm(1, cv.h, cv.w);
  for (std::size_t i = 0; i < dsm.data.size(); ++i) dsm.data[i] = g.dtm.data[i] + cv.above.data[i];
  return dsm;
}

/// The sun's direction, drawn per world.
struct Sun {
  double azimuth_rad, elevation_rad;
};

/// Cast shadows on the flat layer, for a sun drawn here.
Sun DrawShadows(const Image& dsm, Canvas& cv, const NuisanceOptions& nz, std::mt19937_64& rng) {
  const double sun_az = DegToRad(110 + 140 * Uniform(rng));
  const double sun_el = DegToRad(35 + 30 * Uniform(rng));
  const std::vector<std::uint8_t> shadow = CastShadows(dsm, cv.mpp, sun_az, sun_el);
  for (int y = 0; y < cv.h; ++y)
    for (int x = 0; x < cv.w; ++x)
      if (shadow[cv.I(x, y)])
        for (int k = 0; k < 3; ++k) cv.rgb.at(k, y, x) *= static_cast<float>(1 - nz.shadow);
  return {sun_az, sun_el};
}

/// The raised things as the image sees them: drawn with the off-nadir lean (a direction drawn
/// here), lit by the sun, the lower buildings first.
void DrawRaisedThings(const Scene& s, Canvas& cv, const Ground& g, const NuisanceOptions& nz, double dry, const Sun& sun,
                      std::mt19937_64& rng) {
  const Image& texture = g.texture;
  const double sun_az = sun.azimuth_rad;
  const double lean_dir = Uniform(rng) * 2 * kPi;
  auto lean = [&](double height) {
    return Vec2{nz.building_lean_m_per_m * height * std::cos(lean_dir), nz.building_lean_m_per_m * height * std::sin(lean_dir)};
  };
  const Vec2 sun_dir{std::sin(sun_az), -std::cos(sun_az)};
  for (const scene::Car& c : s.cars)
    if (c.in_image)
      cv.ForBox(c.body, lean(1.5), [&](int x, int y, double along, double) {
        const bool glass = std::abs(along) < c.body.half_length * 0.35 && c.body.half_length > 1.5;
        cv.Set(x, y, glass ? Rgb{0.12f, 0.13f, 0.15f} : c.colour);
      });
  for (const scene::Tree& t : s.trees) {
    const Vec2 off = lean(t.height_m);
    const Rgb colour = Season(t.colour, dry * 0.7);
    cv.ForDisc({t.centre.x + off.x, t.centre.y + off.y}, t.radius_m, [&](int x, int y, double d) {
      const double px = (x + 0.5) * cv.mpp - t.centre.x - off.x, py = (y + 0.5) * cv.mpp - t.centre.y - off.y;
      const double lit = d > 0 ? (px * sun_dir.x + py * sun_dir.y) / t.radius_m : 0;
      const float f = static_cast<float>(0.8 + 0.35 * lit + 0.5 * (texture.at(0, y, x) - 0.5));
      cv.Set(x, y, {colour[0] * f, colour[1] * f, colour[2] * f});
    });
  }
  std::vector<const scene::Building*> by_height;
  for (const scene::Building& b : s.buildings) by_height.push_back(&b);
  std::stable_sort(by_height.begin(), by_height.end(), [](auto* a, auto* b) { return a->height_m < b->height_m; });
  for (const scene::Building* b : by_height) {
    const Vec2 roof_off = lean(b->height_m);
    const double sweep = std::hypot(roof_off.x, roof_off.y);
    const int steps = static_cast<int>(std::ceil(sweep / (cv.mpp * 0.5)));
    const Rgb wall{b->roof[0] * 0.55f + 0.15f, b->roof[1] * 0.55f + 0.15f, b->roof[2] * 0.55f + 0.15f};
    for (int k = 0; k < steps; ++k) {
      const double f = static_cast<double>(k) / steps;
      cv.ForBox(b->footprint, {roof_off.x * f, roof_off.y * f}, [&](int x, int y, double, double) { cv.Set(x, y, wall); });
    }
    const double c = std::cos(b->footprint.angle_rad), sn = std::sin(b->footprint.angle_rad);
    const double sun_across = -sun_dir.x * sn + sun_dir.y * c;
    cv.ForBox(b->footprint, roof_off, [&](int x, int y, double along, double across) {
      float f = 1.0f + 0.06f * (texture.at(0, y, x) - 0.5f);
      if (b->gable) f *= across * sun_across > 0 ? 1.12f : 0.78f;
      const bool rim = b->footprint.half_length - std::abs(along) < 0.6 || b->footprint.half_width - std::abs(across) < 0.6;
      if (!b->gable && rim) f *= 0.85f;
      cv.Set(x, y, {b->roof[0] * f, b->roof[1] * f, b->roof[2] * f});
    });
  }
}

/// Image-only nuisances: clouds, colour shift, misregistration, sensor noise -> the final image.
Image ApplyImageNuisances(const Canvas& cv, const NuisanceOptions& nz, std::mt19937_64& rng) {
  Image rgb(3, cv.h, cv.w);
  {
    const Image clouds = ValueNoise(cv.w, cv.h, 250 / cv.mpp, 3, rng);
    const double cover = 0.55 + 0.15 * Uniform(rng);
    float gain[3], offset[3];
    for (int k = 0; k < 3; ++k) {
      gain[k] = static_cast<float>(1 + nz.colour_shift * (2 * Uniform(rng) - 1));
      offset[k] = static_cast<float>(nz.colour_shift * 0.5 * (2 * Uniform(rng) - 1));
    }
    const double shift = nz.misregistration_m * Uniform(rng), shift_dir = Uniform(rng) * 2 * kPi;
    const double sx = shift * std::cos(shift_dir) / cv.mpp, sy = shift * std::sin(shift_dir) / cv.mpp;
    std::normal_distribution<float> grain(0.0f, 0.012f);
    for (int y = 0; y < cv.h; ++y)
      for (int x = 0; x < cv.w; ++x) {
        const double fx = std::clamp(x - sx, 0.0, cv.w - 1.001), fy = std::clamp(y - sy, 0.0, cv.h - 1.001);
        const int x0 = static_cast<int>(fx), y0 = static_cast<int>(fy);
        const float ax = static_cast<float>(fx - x0), ay = static_cast<float>(fy - y0);
        const float cloud = static_cast<float>(nz.cloud_shadow * Smoothstep(cover, cover + 0.08, clouds.at(0, y, x)));
        for (int k = 0; k < 3; ++k) {
          const float v = (1 - ay) * ((1 - ax) * cv.rgb.at(k, y0, x0) + ax * cv.rgb.at(k, y0, x0 + 1)) +
                          ay * ((1 - ax) * cv.rgb.at(k, y0 + 1, x0) + ax * cv.rgb.at(k, y0 + 1, x0 + 1));
          rgb.at(k, y, x) = std::clamp((v * gain[k] + offset[k]) * (1 - cloud) + grain(rng), 0.0f, 1.0f);
        }
      }
  }

  return rgb;
}

/// The world of the drawn layers: its georeference (a UTM zone, a few km around a fixed origin
/// per kind: Eugene, Oregon; the Mojave desert), rasters, and where a vehicle may drive.
World AssembleWorld(const ProceduralOptions& options, const Scene& s, Canvas& cv, Image rgb, Image dsm, Image dtm) {
  const std::size_t n = static_cast<std::size_t>(cv.w) * cv.h;
  World world;
  world.name = "procedural:" + WorldKindName(options.kind);
  world.mpp = options.mpp;
  world.off_road = s.off_road;
  const bool desert = options.kind == WorldKind::kDesert;
  world.crs_wkt = desert ? "EPSG:32611" : "EPSG:32610";
  const double east0 = (desert ? 560000.0 : 480000.0) + 1000.0 * static_cast<double>(options.seed % 40);
  const double north0 = (desert ? 3880000.0 : 4880000.0) + 1000.0 * static_cast<double>((options.seed / 40) % 40);
  world.transform = geo::GeoTransform{{east0, options.mpp, 0, north0, 0, -options.mpp}};
  world.rgb = std::move(rgb);
  world.dsm = std::move(dsm);
  world.dtm = std::move(dtm);
  world.intensity = std::move(cv.intensity);
  for (float& v : world.intensity.data) v = std::clamp(v, 0.0f, 1.0f);
  world.density = Image(1, cv.h, cv.w, 2.0f);
  world.drivable.assign(n, 0);
  world.road = cv.road;
  for (std::size_t i = 0; i < n; ++i) {
    if (cv.water[i]) world.density.data[i] = 0;
    world.drivable[i] = cv.drive[i] && !cv.water[i] && cv.above.data[i] < 0.3f;
  }
  world.Validate(world.name);
  return world;
}

}  // namespace

WorldKind ParseWorldKind(const std::string& name) {
  const std::vector<std::string> names = WorldKindNames();
  for (std::size_t i = 0; i < names.size(); ++i)
    if (names[i] == name) return static_cast<WorldKind>(i);
  Fail("unknown procedural world kind '", name, "': expected one of suburb, town, industrial, forest, desert");
}

std::vector<std::string> WorldKindNames() { return {"suburb", "town", "industrial", "forest", "desert"}; }
std::string WorldKindName(WorldKind kind) { return WorldKindNames()[static_cast<std::size_t>(kind)]; }

World GenerateProceduralWorld(const ProceduralOptions& options) {
  if (!(options.mpp >= 0.1 && options.mpp <= 5)) Fail("procedural world: mpp must be in [0.1, 5] m, got ", options.mpp);
  if (!(options.size_m >= 100 && options.size_m <= 5000))
    Fail("procedural world: size_m must be in [100, 5000] m, got ", options.size_m);
  // One generator for every stage, in this order: the same seed gives the same world.
  std::mt19937_64 rng(options.seed);
  const Scene s = scene::GenerateScene(options, rng);
  const NuisanceOptions& nz = options.nuisance;
  Canvas cv = EmptyCanvas(options, s);
  const double dry = nz.season ? Uniform(rng) : 0.0;
  Ground ground = DrawGround(s, cv, dry, rng);
  DrawWater(s, cv, ground);
  RenderRoads(s, cv, ground.texture, rng);
  RenderLots(s, cv, ground.texture);
  Image dsm = RaiseSurface(s, cv, ground);
  const Sun sun = DrawShadows(dsm, cv, nz, rng);
  DrawRaisedThings(s, cv, ground, nz, dry, sun, rng);
  Image rgb = ApplyImageNuisances(cv, nz, rng);
  return AssembleWorld(options, s, cv, std::move(rgb), std::move(dsm), std::move(ground.dtm));
}

}  // namespace ecml::sim
