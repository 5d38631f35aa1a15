#include <algorithm>
#include <array>
#include <cmath>
#include <random>
#include <thread>
#include <vector>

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

/// Points of `n` within the inlier band of `plane`. Compiled for AVX2 too where the CPU has it
/// (four doubles a lane, no FMA: the same roundings, so the same counts, as the baseline build).
__attribute__((target_clones("avx2", "default"))) std::size_t CountInliers(const double* xs, const double* ys,
                                                                           const double* zs, std::size_t n,
                                                                           const GroundPlane& plane) {
  const double a = plane.a, b = plane.b, c = plane.c;
  std::size_t count = 0;
  for (std::size_t i = 0; i < n; ++i) count += std::abs(zs[i] - (a * xs[i] + b * ys[i] + c)) < kInlierM;
  return count;
}

}  // namespace

GroundPlane EstimateGroundPlane(const PointCloud& cloud) {
  // Candidates: nearby points below the sensor (the ground of a ground vehicle is below it).
  std::vector<const Point*> low;
  for (const Point& p : cloud)
    if (p.z < 0 && p.x * p.x + p.y * p.y < kRadiusM * kRadiusM) low.push_back(&p);
  GroundPlane best;  // default: flat ground 1.73 m below the sensor (KITTI)
  if (low.size() < 3) return best;
  std::mt19937 rng(42);  // deterministic: the same scan always gets the same plane
  std::uniform_int_distribution<std::size_t> pick(0, low.size() - 1);
  // The candidate planes, drawn in order before any is counted.
  std::vector<GroundPlane> candidates;
  candidates.reserve(kIterations);
  for (int it = 0; it < kIterations; ++it) {
    const Point &p0 = *low[pick(rng)], &p1 = *low[pick(rng)], &p2 = *low[pick(rng)];
    const double ux = p1.x - p0.x, uy = p1.y - p0.y, uz = p1.z - p0.z;
    const double vx = p2.x - p0.x, vy = p2.y - p0.y, vz = p2.z - p0.z;
    const double nx = uy * vz - uz * vy, ny = uz * vx - ux * vz, nz = ux * vy - uy * vx;
    const double norm = std::sqrt(nx * nx + ny * ny + nz * nz);
    if (norm < 1e-6 || std::abs(nz) / norm < kMinNormalZ) continue;
    candidates.push_back({-nx / nz, -ny / nz, p0.z + (nx * p0.x + ny * p0.y) / nz});
  }
  // The points' coordinates side by side (the counts below vectorize), and each candidate's count
  // given up once it can no longer beat the best so far: the same plane as counting every point.
  const std::size_t n = low.size();
  std::vector<double> xs(n), ys(n), zs(n);
  for (std::size_t i = 0; i < n; ++i) xs[i] = low[i]->x, ys[i] = low[i]->y, zs[i] = low[i]->z;
  // The first candidate of [begin, end) with the most inliers (a later one must have more).
  struct Winner {
    std::size_t index = 0, inliers = 0;
  };
  const auto search = [&](std::size_t begin, std::size_t end) {
    constexpr std::size_t kBlock = 1024;
    Winner w{end, 0};
    for (std::size_t k = begin; k < end; ++k) {
      const GroundPlane& cand = candidates[k];
      std::size_t inliers = 0;
      for (std::size_t b = 0; b < n && inliers + (n - b) > w.inliers; b += kBlock) {
        const std::size_t e = std::min(n, b + kBlock);
        inliers += CountInliers(xs.data() + b, ys.data() + b, zs.data() + b, e - b, cand);
      }
      if (inliers > w.inliers) w = {k, inliers};
    }
    return w;
  };
  // Two halves side by side (a scan mostly of ground keeps most candidates counting to the end):
  // the second half's winner wins only with more inliers than the first's, as in one pass.
  const std::size_t half = candidates.size() / 2;
  Winner second;
  std::thread worker;
  const bool split = n * candidates.size() >= (std::size_t{1} << 20) && std::thread::hardware_concurrency() > 1;
  if (split) worker = std::thread([&] { second = search(half, candidates.size()); });
  const Winner first = search(0, split ? half : candidates.size());
  if (split) worker.join();
  const Winner w = split && second.inliers > first.inliers ? second : first;
  if (w.inliers < 3) return w.index < candidates.size() ? candidates[w.index] : best;
  best = candidates[w.index];
  std::vector<const Point*> inlier_pts;
  for (const Point* p : low)
    if (std::abs(best.HeightAbove(p->x, p->y, p->z)) < kInlierM) inlier_pts.push_back(p);
  GroundPlane refined;
  if (FitPlane(inlier_pts, refined)) best = refined;
  return best;
}

}  // namespace ecml::bev
