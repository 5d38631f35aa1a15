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
    modes.push_back(Hypothesis{static_cast<double>(s.x_px), static_cast<double>(s.y_px), s.heading_deg, s.energy, 0.0});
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

Posterior ComputePosterior(const SearchResult& result, double mpp, double temperature,
                           const PosteriorOptions& options) {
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
  const double confidence_radius_px = options.confidence_radius_m / mpp;
  const double confidence_radius2 = confidence_radius_px * confidence_radius_px;
  // The searches score poses heading by heading: the cosine and sine change rarely.
  double heading = std::numeric_limits<double>::quiet_NaN(), cos_h = 0, sin_h = 0;
  for (std::size_t i = 0; i < scored.size(); ++i) {
    const ScoredPose& s = scored[i];
    if (DistanceSquaredPx(s, best.x_px, best.y_px) <= confidence_radius2 &&
        HeadingDifferenceDeg(s.heading_deg, best.heading_deg) <= options.confidence_heading_deg)
      post.confidence += p[i];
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
  post.confidence = std::min(post.confidence, 1.0);
  post.hypotheses = FindModes(scored, p, mpp, options);
  return post;
}

}  // namespace ecml::search
