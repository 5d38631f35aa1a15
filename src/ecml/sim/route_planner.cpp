#include "ecml/sim/route_planner.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <queue>
#include <random>

#include "ecml/core/error.h"

namespace ecml::sim {
namespace {

/// The planning grid: coarse cells with a traversal cost (infinite = blocked).
struct CostGrid {
  int w = 0, h = 0, k = 1;  // k fine cells per coarse cell
  std::vector<float> cost;
  std::vector<float> road;
  bool Blocked(int i) const { return !std::isfinite(cost[static_cast<std::size_t>(i)]); }
};

CostGrid BuildCostGrid(const World& world, const RouteOptions& options) {
  CostGrid g;
  g.k = std::max(1, static_cast<int>(std::lround(options.grid_m / world.mpp)));
  g.w = world.width() / g.k;
  g.h = world.height() / g.k;
  const std::size_t n = static_cast<std::size_t>(g.w) * static_cast<std::size_t>(g.h);
  g.cost.assign(n, std::numeric_limits<float>::infinity());
  g.road.assign(n, 0.0f);
  std::vector<std::uint8_t> free(n, 0);
  for (int r = 0; r < g.h; ++r) {
    for (int c = 0; c < g.w; ++c) {
      int ok = 0;
      float road = 0;
      for (int y = r * g.k; y < (r + 1) * g.k; ++y)
        for (int x = c * g.k; x < (c + 1) * g.k; ++x) {
          ok += world.drivable[world.Index(x, y)];
          road += world.road[world.Index(x, y)];
        }
      const int cells = g.k * g.k;
      const std::size_t i = static_cast<std::size_t>(r) * static_cast<std::size_t>(g.w) + static_cast<std::size_t>(c);
      free[i] = ok * 10 >= cells * 9;
      g.road[i] = road / static_cast<float>(cells);
    }
  }
  // Distance to the nearest blocked coarse cell (chamfer, in cells) for clearance.
  std::vector<float> dist(n);
  for (std::size_t i = 0; i < n; ++i) dist[i] = free[i] ? 1e6f : 0.0f;
  auto relax = [&](int c, int r, int dc, int dr, float step) {
    const int cc = c + dc, rr = r + dr;
    if (cc < 0 || rr < 0 || cc >= g.w || rr >= g.h) return;
    float& d = dist[static_cast<std::size_t>(r) * g.w + c];
    d = std::min(d, dist[static_cast<std::size_t>(rr) * g.w + cc] + step);
  };
  for (int r = 0; r < g.h; ++r)
    for (int c = 0; c < g.w; ++c) {
      relax(c, r, -1, 0, 1.0f); relax(c, r, 0, -1, 1.0f); relax(c, r, -1, -1, 1.414f); relax(c, r, 1, -1, 1.414f);
    }
  for (int r = g.h - 1; r >= 0; --r)
    for (int c = g.w - 1; c >= 0; --c) {
      relax(c, r, 1, 0, 1.0f); relax(c, r, 0, 1, 1.0f); relax(c, r, 1, 1, 1.414f); relax(c, r, -1, 1, 1.414f);
    }
  const float off = world.off_road ? 1.0f : static_cast<float>(options.off_road_cost);
  for (std::size_t i = 0; i < n; ++i) {
    if (!free[i]) continue;
    const float road = std::clamp(g.road[i], 0.0f, 1.0f);
    g.cost[i] = (road + (1.0f - road) * off) * (1.0f + 4.0f / (dist[i] * dist[i]));
  }
  return g;
}

/// Single-source Dijkstra over 8-neighbours: path cost and predecessor of every cell.
void Dijkstra(const CostGrid& g, int source, std::vector<float>& cost, std::vector<int>& prev) {
  const std::size_t n = g.cost.size();
  cost.assign(n, std::numeric_limits<float>::infinity());
  prev.assign(n, -1);
  using Item = std::pair<float, int>;
  std::priority_queue<Item, std::vector<Item>, std::greater<Item>> open;
  cost[static_cast<std::size_t>(source)] = 0;
  open.push({0.0f, source});
  static const int dc[8] = {1, -1, 0, 0, 1, 1, -1, -1}, dr[8] = {0, 0, 1, -1, 1, -1, 1, -1};
  static const float len[8] = {1, 1, 1, 1, 1.41421356f, 1.41421356f, 1.41421356f, 1.41421356f};
  while (!open.empty()) {
    const auto [d, i] = open.top();
    open.pop();
    if (d > cost[static_cast<std::size_t>(i)]) continue;
    const int c = i % g.w, r = i / g.w;
    for (int k = 0; k < 8; ++k) {
      const int cc = c + dc[k], rr = r + dr[k];
      if (cc < 0 || rr < 0 || cc >= g.w || rr >= g.h) continue;
      const int j = rr * g.w + cc;
      if (g.Blocked(j)) continue;
      if (k >= 4 && (g.Blocked(r * g.w + cc) || g.Blocked(rr * g.w + c))) continue;  // no corner cutting
      const float nd = d + len[k] * 0.5f * (g.cost[static_cast<std::size_t>(i)] + g.cost[static_cast<std::size_t>(j)]);
      if (nd < cost[static_cast<std::size_t>(j)]) {
        cost[static_cast<std::size_t>(j)] = nd;
        prev[static_cast<std::size_t>(j)] = i;
        open.push({nd, j});
      }
    }
  }
}

/// Connected pieces of free coarse cells (8-neighbours, no corner cutting): each free cell's
/// piece in `label` (-1: blocked), and the size of every piece in cells.
std::vector<int> LabelPieces(const CostGrid& g, std::vector<int>* label) {
  label->assign(g.cost.size(), -1);
  std::vector<int> sizes;
  for (int s = 0; s < static_cast<int>(g.cost.size()); ++s) {
    if (g.Blocked(s) || (*label)[static_cast<std::size_t>(s)] >= 0) continue;
    const int id = static_cast<int>(sizes.size());
    int count = 0;
    std::vector<int> stack{s};
    (*label)[static_cast<std::size_t>(s)] = id;
    while (!stack.empty()) {
      const int i = stack.back();
      stack.pop_back();
      ++count;
      const int c = i % g.w, r = i / g.w;
      for (int dr = -1; dr <= 1; ++dr)
        for (int dc = -1; dc <= 1; ++dc) {
          const int cc = c + dc, rr = r + dr;
          if (cc < 0 || rr < 0 || cc >= g.w || rr >= g.h) continue;
          const int j = rr * g.w + cc;
          if (g.Blocked(j) || (*label)[static_cast<std::size_t>(j)] >= 0) continue;
          if (dr != 0 && dc != 0 && (g.Blocked(r * g.w + cc) || g.Blocked(rr * g.w + c))) continue;
          (*label)[static_cast<std::size_t>(j)] = id;
          stack.push_back(j);
        }
    }
    sizes.push_back(count);
  }
  return sizes;
}

/// Pieces at least this big (cells) may hold a route: 40 x 40 m, or 1/20 of the largest piece
/// if that is more (never more than the largest).
int MinRoutePieceCells(const std::vector<int>& sizes, double cell_m) {
  if (sizes.empty()) return 0;
  const int largest = *std::max_element(sizes.begin(), sizes.end());
  const int square = static_cast<int>(std::lround((40.0 / cell_m) * (40.0 / cell_m)));
  return std::max(std::min(largest, square), largest / 20);
}

/// Picks an index with probability proportional to `weights` (all zero: uniformly).
int PickWeighted(const std::vector<int>& items, const std::vector<double>& weights, std::mt19937_64& rng) {
  double total = 0;
  for (double v : weights) total += v;
  std::uniform_real_distribution<double> uni(0.0, total > 0 ? total : static_cast<double>(items.size()));
  double x = uni(rng);
  for (std::size_t i = 0; i < items.size(); ++i) {
    x -= total > 0 ? weights[i] : 1.0;
    if (x <= 0) return items[i];
  }
  return items.back();
}

std::vector<EastNorth> Resample(const std::vector<EastNorth>& path, double step) {
  std::vector<EastNorth> out;
  if (path.empty()) return out;
  out.push_back(path.front());
  double carry = 0;
  for (std::size_t i = 1; i < path.size(); ++i) {
    const double dx = path[i].easting - path[i - 1].easting, dy = path[i].northing - path[i - 1].northing;
    const double len = std::hypot(dx, dy);
    double s = step - carry;
    while (s <= len) {
      out.push_back({path[i - 1].easting + dx * s / len, path[i - 1].northing + dy * s / len});
      s += step;
    }
    carry = len - (s - step);
  }
  return out;
}

/// The centre of cell i of the cost grid, in the world's CRS.
EastNorth CellCentre(const World& world, const CostGrid& g, int i) {
  return world.ToCrs({(i % g.w + 0.5) * g.k, (i / g.w + 0.5) * g.k});
}

/// Where a route may go: the free cells of one connected piece of drivable ground (drawn among
/// the pieces big enough for a route), each weighted as a start or goal (road-like ones preferred).
struct RouteCells {
  std::vector<int> cells;
  std::vector<double> weights;
};

RouteCells RoutePiece(const World& world, const CostGrid& g, std::mt19937_64& rng) {
  const double cell_m = g.k * world.mpp;
  // Free cells, road-like ones weighted up.
  std::vector<int> free_cells;
  std::vector<double> weights;
  for (int i = 0; i < static_cast<int>(g.cost.size()); ++i)
    if (!g.Blocked(i)) {
      free_cells.push_back(i);
      weights.push_back(0.05 + std::pow(g.road[static_cast<std::size_t>(i)], 4.0));
    }
  if (free_cells.size() < 16) Fail("world ", world.name, ": almost no drivable ground for a route");
  // Keep one connected piece of drivable ground.
  {
    std::vector<int> label;
    const std::vector<int> sizes = LabelPieces(g, &label);
    // The route's piece: the piece of a start cell drawn over every piece big enough for a
    // route (40 x 40 m, or 1/20 of the largest piece if that is more), so that the drives of a
    // world whose drivable ground is cut into pieces (real rasters are) spread over all of
    // them instead of all staying in the largest one.
    const int min_size = MinRoutePieceCells(sizes, cell_m);
    std::vector<int> eligible;
    std::vector<double> eligible_weights;
    for (std::size_t k = 0; k < free_cells.size(); ++k)
      if (sizes[static_cast<std::size_t>(label[static_cast<std::size_t>(free_cells[k])])] >= min_size)
        eligible.push_back(free_cells[k]), eligible_weights.push_back(weights[k]);
    // One eligible piece: no draw, so single-piece worlds keep the routes they always had.
    bool one_piece = true;
    for (int cell : eligible) one_piece = one_piece && label[static_cast<std::size_t>(cell)] == label[static_cast<std::size_t>(eligible[0])];
    const int best = label[static_cast<std::size_t>(one_piece ? eligible[0] : PickWeighted(eligible, eligible_weights, rng))];
    std::vector<int> kept;
    std::vector<double> kept_weights;
    for (std::size_t k = 0; k < free_cells.size(); ++k)
      if (label[static_cast<std::size_t>(free_cells[k])] == best) kept.push_back(free_cells[k]), kept_weights.push_back(weights[k]);
    free_cells.swap(kept);
    weights.swap(kept_weights);
  }
  return {std::move(free_cells), std::move(weights)};
}

/// Legs from a random start to random far-apart goals ahead (shortest paths over the cost grid)
/// until the path is `needed_m` long: the cell centres passed, in order.
std::vector<EastNorth> DriveLegs(const World& world, const CostGrid& g, const RouteCells& piece,
                                 const RouteOptions& options, double needed_m, std::mt19937_64& rng) {
  const double cell_m = g.k * world.mpp;
  const std::vector<int>& free_cells = piece.cells;
  auto centre = [&](int i) { return CellCentre(world, g, i); };
  std::vector<EastNorth> path;
  std::vector<float> cost;
  std::vector<int> prev;
  int current = PickWeighted(free_cells, piece.weights, rng);
  double length_m = 0, heading = 0;
  bool have_heading = false;
  for (int leg = 0; length_m < needed_m; ++leg) {
    if (leg > 200) Fail("world ", world.name, ": cannot plan a route of ", needed_m, " m (drivable area too small)");
    Dijkstra(g, current, cost, prev);
    // Goals: reachable, far enough by path, road-like, and ahead of the current heading.
    std::vector<int> goals;
    std::vector<double> goal_weights;
    int farthest = -1;
    double far_len = 0;
    const EastNorth here = centre(current);
    for (int i : free_cells) {
      if (!std::isfinite(cost[static_cast<std::size_t>(i)])) continue;
      const EastNorth there = centre(i);
      const double straight = std::hypot(there.easting - here.easting, there.northing - here.northing);
      if (straight > far_len) far_len = straight, farthest = i;
      if (straight < options.min_leg_m) continue;
      double ahead = 1.0;
      if (have_heading) {
        const double cosang = ((there.easting - here.easting) * std::cos(heading) +
                               (there.northing - here.northing) * std::sin(heading)) / straight;
        ahead = cosang > 0 ? 1.0 : 0.05;
      }
      goals.push_back(i);
      goal_weights.push_back(ahead * (0.02 + std::pow(g.road[static_cast<std::size_t>(i)], 4.0)));
    }
    if (goals.empty()) {
      if (farthest < 0 || far_len < 2 * cell_m)
        Fail("world ", world.name, ": the drivable ground around the start is too small for a route");
      goals.push_back(farthest);
      goal_weights.push_back(1.0);
    }
    const int goal = PickWeighted(goals, goal_weights, rng);
    std::vector<int> cells;
    for (int i = goal; i != -1 && i != current; i = prev[static_cast<std::size_t>(i)]) cells.push_back(i);
    std::reverse(cells.begin(), cells.end());
    if (path.empty()) path.push_back(here);
    for (int i : cells) {
      const EastNorth p = centre(i);
      length_m += std::hypot(p.easting - path.back().easting, p.northing - path.back().northing);
      path.push_back(p);
    }
    const EastNorth& a = path[path.size() - std::min<std::size_t>(path.size(), 4)];
    heading = std::atan2(path.back().northing - a.northing, path.back().easting - a.easting);
    have_heading = true;
    current = goal;
  }

  return path;
}

/// The path resampled finely and smoothed by a moving average over options.smoothing_m.
std::vector<EastNorth> SmoothPath(const std::vector<EastNorth>& path, const RouteOptions& options) {
  const double fine = std::min(0.5, options.spacing_m / 2);
  std::vector<EastNorth> dense = Resample(path, fine);
  const int half = std::max(1, static_cast<int>(options.smoothing_m / fine / 2));
  std::vector<EastNorth> smooth(dense.size());
  for (int i = 0; i < static_cast<int>(dense.size()); ++i) {
    const int lo = std::max(0, i - half), hi = std::min(static_cast<int>(dense.size()) - 1, i + half);
    double e = 0, n = 0;
    for (int j = lo; j <= hi; ++j) e += dense[static_cast<std::size_t>(j)].easting, n += dense[static_cast<std::size_t>(j)].northing;
    smooth[static_cast<std::size_t>(i)] = {e / (hi - lo + 1), n / (hi - lo + 1)};
  }
  return smooth;
}

/// The frames' poses along positions at the frame spacing: the first ones (the smoothing window's
/// ramp-in) skipped, each facing the direction of travel, timed at the options' speed.
std::vector<RoutePose> PosesAlong(const std::vector<EastNorth>& frames_pos, int frames, const RouteOptions& options) {
  std::vector<RoutePose> poses;
  const int skip = std::min(static_cast<int>(frames_pos.size()) - frames - 1,
                            static_cast<int>(options.smoothing_m / options.spacing_m));
  for (int f = 0; f < frames; ++f) {
    const int i = skip + f;
    const EastNorth& p = frames_pos[static_cast<std::size_t>(i)];
    const EastNorth& before = frames_pos[static_cast<std::size_t>(std::max(0, i - 1))];
    const EastNorth& after = frames_pos[static_cast<std::size_t>(i + 1)];
    RoutePose pose;
    pose.position = p;
    pose.heading_rad = std::atan2(after.northing - before.northing, after.easting - before.easting);
    pose.time_s = f * options.spacing_m / options.speed_mps;
    poses.push_back(pose);
  }
  return poses;
}

}  // namespace

RoutePlanner::RoutePlanner(RouteOptions options) : options_(options) {
  if (!(options_.spacing_m > 0)) Fail("route: spacing_m must be > 0, got ", options_.spacing_m);
  if (!(options_.speed_mps > 0)) Fail("route: speed_mps must be > 0, got ", options_.speed_mps);
  if (!(options_.grid_m > 0)) Fail("route: planning grid must be > 0 m, got ", options_.grid_m);
}

DrivablePieces RoutePlanner::Pieces(const World& world) const {
  const CostGrid g = BuildCostGrid(world, options_);
  std::vector<int> label;
  const std::vector<int> sizes = LabelPieces(g, &label);
  const double cell_m2 = (g.k * world.mpp) * (g.k * world.mpp);
  const int min_size = MinRoutePieceCells(sizes, g.k * world.mpp);
  DrivablePieces p;
  p.pieces = static_cast<int>(sizes.size());
  long free = 0;
  for (int n : sizes) {
    free += n;
    p.largest_m2 = std::max(p.largest_m2, n * cell_m2);
    p.route_pieces += n >= min_size;
  }
  p.drivable_share = g.cost.empty() ? 0.0 : static_cast<double>(free) / static_cast<double>(g.cost.size());
  return p;
}

std::vector<RoutePose> RoutePlanner::Plan(const World& world, int frames, std::uint64_t seed) const {
  if (frames < 1) Fail("route: frames must be at least 1, got ", frames);
  const CostGrid g = BuildCostGrid(world, options_);
  // Smoothing shortens a winding path by more than its window: a route that came out short is
  // planned again from the same start, longer (the first try is the plan of the same seed as ever).
  const double needed_m = frames * options_.spacing_m + 2 * options_.smoothing_m;
  std::size_t poses = 0;
  for (double longer = 1.0; longer < 4.0; longer *= 1.5) {
    // One generator for the stages, in this order: the same seed gives the same route.
    std::mt19937_64 rng(seed);
    const RouteCells piece = RoutePiece(world, g, rng);
    const std::vector<EastNorth> path = DriveLegs(world, g, piece, options_, longer * needed_m, rng);
    const std::vector<EastNorth> frames_pos = Resample(SmoothPath(path, options_), options_.spacing_m);
    if (static_cast<int>(frames_pos.size()) >= frames + 1) return PosesAlong(frames_pos, frames, options_);
    poses = frames_pos.size();
  }
  Fail("world ", world.name, ": route too short after smoothing (", poses, " of ", frames + 1, " poses)");
}

}  // namespace ecml::sim
