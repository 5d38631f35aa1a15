#include <algorithm>
#include <array>
#include <cmath>
#include <random>

#include "ecml/bev/bev_renderer.h"

namespace ecml::bev {
namespace {

constexpr double kRadiusM = 30.0;       // only nearby points: the ground is planar locally
constexpr double kInlierM = 0.15;       // RANSAC inlier band
constexpr double kMinNormalZ = 0.9;     // reject planes steeper than ~25 deg
constexpr int kIterations = 200;

/// Least-squares z = a x + b y + c over `pts` (normal equations, 3x3 by Cramer's rule).
bool FitPlane(const std::vector<const Point*>& pts, GroundPlane& plane) {
  double sxx = 0, sxy = 0, syy = 0, sx = 0, sy = 0, sxz = 0, syz = 0, sz = 0;
  for (const Point* p : pts) {
    sxx += p->x * p->x; sxy += p->x * p->y; syy += p->y * p->y;
    sx += p->x; sy += p->y; sz += p->z; sxz += p->x * p->z; syz += p->y * p->z;
  }
  const double n = static_cast<double>(pts.size());
  const std::array<double, 9> m{sxx, sxy, sx, sxy, syy, sy, sx, sy, n};
  auto det3 = [](const std::array<double, 9>& a) {
    return a[0] * (a[4] * a[8] - a[5] * a[7]) - a[1] * (a[3] * a[8] - a[5] * a[6]) + a[2] * (a[3] * a[7] - a[4] * a[6]);
  };
  const double det = det3(m);
  if (std::abs(det) < 1e-9) return false;
  const std::array<double, 3> r{sxz, syz, sz};
  std::array<double, 3> sol{};
  for (int k = 0; k < 3; ++k) {
    auto mk = m;
    for (int row = 0; row < 3; ++row) mk[static_cast<std::size_t>(row * 3 + k)] = r[static_cast<std::size_t>(row)];
    sol[static_cast<std::size_t>(k)] = det3(mk) / det;
  }
  plane = {sol[0], sol[1], sol[2]};
  return true;
}

}  // namespace

GroundPlane EstimateGroundPlane(const PointCloud& cloud) {
  // Candidates: nearby points below the sensor (the ground of a ground vehicle is below it).
  std::vector<const Point*> low;
  for (const Point& p : cloud.points)
    if (p.z < 0 && p.x * p.x + p.y * p.y < kRadiusM * kRadiusM) low.push_back(&p);
  GroundPlane best;  // default: flat ground 1.73 m below the sensor (KITTI)
  if (low.size() < 3) return best;
  std::mt19937 rng(42);  // deterministic: the same scan always gets the same plane
  std::uniform_int_distribution<std::size_t> pick(0, low.size() - 1);
  // The candidates' coordinates side by side (the counts below vectorize), and each candidate's
  // count given up once it can no longer beat the best: the same plane as counting every point,
  // over ten times faster (BM_EstimateGroundPlane).
  const std::size_t n = low.size();
  std::vector<double> xs(n), ys(n), zs(n);
  for (std::size_t i = 0; i < n; ++i) xs[i] = low[i]->x, ys[i] = low[i]->y, zs[i] = low[i]->z;
  constexpr std::size_t kBlock = 1024;
  std::size_t best_inliers = 0;
  for (int it = 0; it < kIterations; ++it) {
    const Point &p0 = *low[pick(rng)], &p1 = *low[pick(rng)], &p2 = *low[pick(rng)];
    const double ux = p1.x - p0.x, uy = p1.y - p0.y, uz = p1.z - p0.z;
    const double vx = p2.x - p0.x, vy = p2.y - p0.y, vz = p2.z - p0.z;
    const double nx = uy * vz - uz * vy, ny = uz * vx - ux * vz, nz = ux * vy - uy * vx;
    const double norm = std::sqrt(nx * nx + ny * ny + nz * nz);
    if (norm < 1e-6 || std::abs(nz) / norm < kMinNormalZ) continue;
    const GroundPlane cand{-nx / nz, -ny / nz, p0.z + (nx * p0.x + ny * p0.y) / nz};
    std::size_t inliers = 0;
    for (std::size_t b = 0; b < n && inliers + (n - b) > best_inliers; b += kBlock) {
      const std::size_t e = std::min(n, b + kBlock);
      std::size_t count = 0;
      for (std::size_t i = b; i < e; ++i) count += std::abs(zs[i] - (cand.a * xs[i] + cand.b * ys[i] + cand.c)) < kInlierM;
      inliers += count;
    }
    if (inliers > best_inliers) {
      best_inliers = inliers;
      best = cand;
    }
  }
  if (best_inliers < 3) return best;
  std::vector<const Point*> inlier_pts;
  for (const Point* p : low)
    if (std::abs(best.HeightAbove(p->x, p->y, p->z)) < kInlierM) inlier_pts.push_back(p);
  GroundPlane refined;
  if (FitPlane(inlier_pts, refined)) best = refined;
  return best;
}

}  // namespace ecml::bev
