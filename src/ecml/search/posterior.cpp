#include "ecml/search/posterior.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>

#include "ecml/core/error.h"

namespace ecml::search {
namespace {

double HeadingDifferenceDeg(double a, double b) { return std::abs(WrapDeg(a - b)); }

/// Squared distance in pixels: compared with a squared radius (no square root per pose).
double DistanceSquaredPx(const ScoredPose& a, double x_px, double y_px) {
  const double dx = a.x_px - x_px, dy = a.y_px - y_px;
  return dx * dx + dy * dy;
}

/// Greedy non-maximum suppression: poses by increasing energy (ties: the earlier pose); a pose
/// joins the first mode within the mode radius and heading, else opens a new mode (at most
/// 4 x max_hypotheses; later poses outside them all count for none). Done without sorting every
/// pose: a pose that opens a mode is the lowest of the poses no earlier mode holds, and every
/// pose joins the first mode (in opening order) that holds it, which is opened before it.
std::vector<Hypothesis> FindModes(const std::vector<ScoredPose>& scored, const std::vector<double>& p,
                                  double mpp, const PosteriorOptions& options) {
  const double radius_px = options.mode_radius_m / mpp, radius2 = radius_px * radius_px;
  const auto holds = [&](const Hypothesis& mode, const ScoredPose& s) {
    return DistanceSquaredPx(s, mode.x_px, mode.y_px) <= radius2 &&
           HeadingDifferenceDeg(s.heading_deg, mode.heading_deg) <= options.mode_heading_deg;
  };
  // Open more modes than reported: small ones are dropped afterwards.
  const std::size_t max_modes =
      std::min<std::size_t>(static_cast<std::size_t>(std::max(1, options.max_hypotheses)) * 4, 65535);
  std::vector<Hypothesis> modes;
  // holder[i]: 1 + the mode that holds pose i (the first that does, in opening order), 0: none.
  // Two bytes a pose: a large map's query scores tens of millions.
  std::vector<std::uint16_t> holder(scored.size(), 0);
  while (modes.size() < max_modes) {
    std::size_t lowest = scored.size();
    for (std::size_t i = 0; i < scored.size(); ++i)
      if (!holder[i] && (lowest == scored.size() || scored[i].energy < scored[lowest].energy)) lowest = i;
    if (lowest == scored.size()) break;  // every pose is in a mode
    const ScoredPose& s = scored[lowest];
    modes.push_back(
        Hypothesis{static_cast<double>(s.x_px), static_cast<double>(s.y_px), s.heading_deg, s.energy, 0.0, lowest});
    for (std::size_t i = 0; i < scored.size(); ++i)
      if (!holder[i] && holds(modes.back(), scored[i])) holder[i] = static_cast<std::uint16_t>(modes.size());
  }
  for (std::size_t i = 0; i < scored.size(); ++i)
    if (holder[i]) modes[holder[i] - 1].probability += p[i];
  modes.erase(std::remove_if(modes.begin(), modes.end(),
                             [&options](const Hypothesis& h) { return h.probability < options.min_hypothesis_mass; }),
              modes.end());
  std::stable_sort(modes.begin(), modes.end(),
                   [](const Hypothesis& a, const Hypothesis& b) { return a.probability > b.probability; });
  if (modes.size() > static_cast<std::size_t>(std::max(0, options.max_hypotheses)))
    modes.resize(static_cast<std::size_t>(std::max(0, options.max_hypotheses)));
  return modes;
}

}  // namespace

std::vector<double> BoltzmannProbabilities(const std::vector<ScoredPose>& scored, double temperature) {
  ECML_CHECK(!scored.empty(), "no scored poses");
  if (!(temperature > 0) || !std::isfinite(temperature))
    Fail("posterior temperature ", temperature, ": must be a positive number");
  float e_min = scored.front().energy;
  for (const ScoredPose& s : scored) e_min = std::min(e_min, s.energy);
  std::vector<double> p(scored.size());
  double z = 0;
  for (std::size_t i = 0; i < scored.size(); ++i) {
    p[i] = static_cast<double>(scored[i].weight) *
           std::exp(-(static_cast<double>(scored[i].energy) - static_cast<double>(e_min)) / temperature);
    z += p[i];
  }
  for (double& v : p) v /= z;
  return p;
}

namespace {

/// The mass of `p` within the confidence radius and heading of (x_px, y_px, heading_deg).
double MassOf(const std::vector<ScoredPose>& scored, const std::vector<double>& p, double x_px, double y_px,
              double heading_deg, double mpp, const PosteriorOptions& options) {
  const double radius_px = options.confidence_radius_m / mpp, radius2 = radius_px * radius_px;
  double mass = 0;
  for (std::size_t i = 0; i < scored.size(); ++i)
    if (DistanceSquaredPx(scored[i], x_px, y_px) <= radius2 &&
        HeadingDifferenceDeg(scored[i].heading_deg, heading_deg) <= options.confidence_heading_deg)
      mass += p[i];
  return std::min(mass, 1.0);
}

double MassNear(const std::vector<ScoredPose>& scored, const std::vector<double>& p, const ScoredPose& best,
                double mpp, const PosteriorOptions& options) {
  return MassOf(scored, p, best.x_px, best.y_px, best.heading_deg, mpp, options);
}

/// p_i over the kept poses of a search, normalised by its sums over every pose.
std::vector<double> KeptProbabilities(const std::vector<ScoredPose>& scored, const PosteriorSums& sums,
                                      double temperature) {
  if (!(temperature > 0) || !std::isfinite(temperature))
    Fail("posterior temperature ", temperature, ": must be a positive number");
  if (std::abs(temperature - sums.temperature) > 1e-9 * sums.temperature)
    Fail("posterior temperature ", temperature, ": the search kept only its lowest energies and summed every pose at ",
         sums.temperature, " (SearchOptions::posterior_temperature)");
  std::vector<double> p(scored.size());
  for (std::size_t i = 0; i < scored.size(); ++i)
    p[i] = static_cast<double>(scored[i].weight) *
           std::exp(-(static_cast<double>(scored[i].energy) - sums.energy_ref) / temperature) / sums.z;
  return p;
}

/// The posterior of a search that kept only its lowest energies: the moments and the entropy from
/// the sums over every pose, the confidence and the modes over the poses kept.
Posterior PosteriorFromSums(const std::vector<ScoredPose>& scored, std::size_t best_index, const PosteriorSums& sums,
                            double mpp, double temperature, const PosteriorOptions& options) {
  ECML_CHECK(!scored.empty() && sums.z > 0, "no scored poses");
  const std::vector<double> p = KeptProbabilities(scored, sums, temperature);
  double kept = 0;
  for (double v : p) kept += v;
  Posterior post;
  post.temperature = temperature;
  post.kept_mass = std::min(kept, 1.0);
  post.confidence = MassNear(scored, p, scored.at(best_index), mpp, options);
  const double z = sums.z, mx = sums.x / z, my = sums.y / z;
  post.mean_x_px = mx;
  post.mean_y_px = my;
  const double m2 = mpp * mpp;
  const double ee = std::max(0.0, sums.xx / z - mx * mx) * m2, nn = std::max(0.0, sums.yy / z - my * my) * m2;
  const double en = -(sums.xy / z - mx * my) * m2;  // rows grow south
  post.covariance_m2 = {ee, en, en, nn};
  const double r = std::clamp(std::hypot(sums.cos, sums.sin) / z, 1e-300, 1.0);
  post.heading_std_deg = RadToDeg(std::sqrt(-2.0 * std::log(r)));
  post.entropy = sums.e / z + std::log(z);
  post.hypotheses = FindModes(scored, p, mpp, options);
  return post;
}

}  // namespace

Posterior ComputePosterior(const SearchResult& result, double mpp, double temperature,
                           const PosteriorOptions& options) {
  ECML_CHECK(mpp > 0, "mpp ", mpp);
  if (result.sums) return PosteriorFromSums(result.scored, result.best_index, *result.sums, mpp, temperature, options);
  return ComputePosterior(result.scored, result.best_index, mpp, temperature, options);
}

Posterior ComputePosterior(const std::vector<ScoredPose>& scored, std::size_t best_index, double mpp,
                           double temperature, const PosteriorOptions& options) {
  ECML_CHECK(mpp > 0, "mpp ", mpp);
  const std::vector<double> p = BoltzmannProbabilities(scored, temperature);
  const ScoredPose& best = scored.at(best_index);

  Posterior post;
  post.temperature = temperature;
  double mean_x = 0, mean_y = 0, cos_sum = 0, sin_sum = 0;
  // The searches score poses heading by heading: the cosine and sine change rarely.
  double heading = std::numeric_limits<double>::quiet_NaN(), cos_h = 0, sin_h = 0;
  for (std::size_t i = 0; i < scored.size(); ++i) {
    const ScoredPose& s = scored[i];
    mean_x += p[i] * s.x_px;
    mean_y += p[i] * s.y_px;
    if (s.heading_deg != heading) {
      heading = s.heading_deg;
      cos_h = std::cos(DegToRad(heading));
      sin_h = std::sin(DegToRad(heading));
    }
    cos_sum += p[i] * cos_h;
    sin_sum += p[i] * sin_h;
    // Entropy over grid candidates: each of the w candidates has probability p / w.
    if (p[i] > 0) post.entropy -= p[i] * std::log(p[i] / static_cast<double>(s.weight));
  }
  post.confidence = MassNear(scored, p, best, mpp, options);
  post.mean_x_px = mean_x;
  post.mean_y_px = mean_y;
  double ee = 0, en = 0, nn = 0;
  for (std::size_t i = 0; i < scored.size(); ++i) {
    const double de = (scored[i].x_px - mean_x) * mpp;
    const double dn = -(scored[i].y_px - mean_y) * mpp;  // rows grow south
    ee += p[i] * de * de;
    en += p[i] * de * dn;
    nn += p[i] * dn * dn;
  }
  post.covariance_m2 = {ee, en, en, nn};
  const double r = std::clamp(std::hypot(cos_sum, sin_sum), 1e-300, 1.0);
  post.heading_std_deg = RadToDeg(std::sqrt(-2.0 * std::log(r)));
  post.hypotheses = FindModes(scored, p, mpp, options);
  return post;
}

Posterior MoveBestToPosteriorMode(SearchResult& result, double mpp, double temperature,
                                  const PosteriorOptions& options) {
  Posterior post = ComputePosterior(result, mpp, temperature, options);
  if (post.hypotheses.empty() || post.hypotheses.front().index == result.best_index) return post;
  SetBestAt(&result, post.hypotheses.front().index);
  const ScoredPose& s = result.scored[result.best_index];
  post.confidence = MassNear(result.scored, result.sums, s.x_px, s.y_px, s.heading_deg, mpp, temperature, options);
  return post;
}

double MassNear(const std::vector<ScoredPose>& scored, const std::optional<PosteriorSums>& sums, double x_px,
                double y_px, double heading_deg, double mpp, double temperature, const PosteriorOptions& options) {
  ECML_CHECK(mpp > 0, "mpp ", mpp);
  // Every pose kept: normalised over them, as ComputePosterior does.
  const std::vector<double> p = sums && sums->poses > scored.size() ? KeptProbabilities(scored, *sums, temperature)
                                                                     : BoltzmannProbabilities(scored, temperature);
  return MassOf(scored, p, x_px, y_px, heading_deg, mpp, options);
}

PosteriorStream::PosteriorStream(const PoseGrid& grid, double temperature, std::size_t keep)
    : grid_(grid), keep_(keep), threshold_(std::numeric_limits<float>::infinity()) {
  if (!(temperature > 0) || !std::isfinite(temperature))
    Fail("posterior temperature ", temperature, ": must be a positive number");
  if (keep < 1) Fail("a posterior stream keeps at least one pose");
  sums_.temperature = temperature;
}

void PosteriorStream::AddWindow(int heading_index, int x0, int y0, int w, int h, const float* energies) {
  ECML_CHECK(w > 0 && h > 0 && heading_index >= 0 && heading_index < grid_.num_headings() &&
                 grid_.ContainsPosition(x0, y0) && grid_.ContainsPosition(x0 + w - 1, y0 + h - 1),
             "window x ", x0, " y ", y0, " ", w, " x ", h, " heading index ", heading_index, " is not in the grid");
  const std::size_t n = static_cast<std::size_t>(w) * static_cast<std::size_t>(h);
  float lowest = energies[0];
  for (std::size_t i = 0; i < n; ++i) {
    if (!std::isfinite(energies[i]))
      Fail("non-finite energy ", energies[i], " at x ", x0 + static_cast<int>(i % static_cast<std::size_t>(w)), " px, y ",
           y0 + static_cast<int>(i / static_cast<std::size_t>(w)), " px, heading ", grid_.HeadingDeg(heading_index), " deg");
    lowest = std::min(lowest, energies[i]);
  }
  const double t = sums_.temperature;
  if (sums_.poses == 0) {
    sums_.energy_ref = lowest;
  } else if (lowest < sums_.energy_ref) {
    // Every sum so far to the new reference: each weight shrinks by exp(-shift).
    const double shift = (sums_.energy_ref - static_cast<double>(lowest)) / t, f = std::exp(-shift);
    sums_.e = f * (sums_.e + sums_.z * shift);
    for (double* v : {&sums_.z, &sums_.x, &sums_.y, &sums_.xx, &sums_.xy, &sums_.yy, &sums_.cos, &sums_.sin}) *v *= f;
    sums_.energy_ref = lowest;
  }
  const double ref = sums_.energy_ref;
  double z = 0, sx = 0, sy = 0, sxx = 0, sxy = 0, syy = 0, se = 0;
  const std::size_t cap = keep_ + std::max<std::size_t>(keep_ / 2, 1);
  for (int j = 0; j < h; ++j) {
    const float* row = energies + static_cast<std::size_t>(j) * static_cast<std::size_t>(w);
    const double y = y0 + j;
    const std::uint64_t key0 = grid_.Key(x0, y0 + j, heading_index);
    double rz = 0, rx = 0, rxx = 0, re = 0;
    for (int i = 0; i < w; ++i) {
      const double de = (static_cast<double>(row[i]) - ref) / t, a = std::exp(-de), x = x0 + i;
      rz += a;
      rx += a * x;
      rxx += a * x * x;
      re += a * de;
      if (row[i] <= threshold_) {
        kept_.push_back(Kept{row[i], key0 + static_cast<std::uint64_t>(i)});
        if (kept_.size() >= cap) Prune();
      }
    }
    z += rz;
    sx += rx;
    sxx += rxx;
    sy += rz * y;
    syy += rz * y * y;
    sxy += rx * y;
    se += re;
  }
  const double heading = DegToRad(grid_.HeadingDeg(heading_index));
  sums_.z += z;
  sums_.x += sx;
  sums_.y += sy;
  sums_.xx += sxx;
  sums_.xy += sxy;
  sums_.yy += syy;
  sums_.cos += z * std::cos(heading);
  sums_.sin += z * std::sin(heading);
  sums_.e += se;
  sums_.poses += n;
}

void PosteriorStream::Prune() {
  if (kept_.size() <= keep_) return;
  const auto lower = [](const Kept& a, const Kept& b) { return a.energy < b.energy || (a.energy == b.energy && a.key < b.key); };
  std::nth_element(kept_.begin(), kept_.begin() + static_cast<std::ptrdiff_t>(keep_ - 1), kept_.end(), lower);
  threshold_ = kept_[keep_ - 1].energy;
  kept_.resize(keep_);
}

SearchResult PosteriorStream::Finish() {
  ECML_CHECK(sums_.poses > 0, "no poses added to the posterior stream");
  Prune();
  std::sort(kept_.begin(), kept_.end(), [](const Kept& a, const Kept& b) { return a.key < b.key; });
  SearchResult result;
  result.scored.reserve(kept_.size());
  for (const Kept& k : kept_) {
    const GridPose p = grid_.PoseAt(static_cast<std::size_t>(k.key));
    result.scored.push_back(ScoredPose{p.x_px, p.y_px, p.heading_deg, k.energy, 1.0f});
  }
  std::vector<Kept>().swap(kept_);
  SetBest(&result);
  result.sums = sums_;
  result.pairs_scored = sums_.poses;
  result.grid_size = grid_.size();
  return result;
}

}  // namespace ecml::search
