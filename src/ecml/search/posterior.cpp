#include "ecml/search/posterior.h"

#include <algorithm>
#include <cmath>
#include <numeric>

#include "ecml/core/error.h"

namespace ecml::search {
namespace {

double HeadingDifferenceDeg(double a, double b) { return std::abs(WrapDeg(a - b)); }

double DistancePx(const ScoredPose& a, double x_px, double y_px) {
  return std::hypot(a.x_px - x_px, a.y_px - y_px);
}

/// Greedy non-maximum suppression: poses by increasing energy; a pose joins the first mode
/// within the mode radius and heading, else opens a new mode.
std::vector<Hypothesis> FindModes(const std::vector<ScoredPose>& scored, const std::vector<double>& p,
                                  double mpp, const PosteriorOptions& options) {
  std::vector<std::size_t> order(scored.size());
  std::iota(order.begin(), order.end(), std::size_t{0});
  std::stable_sort(order.begin(), order.end(),
                   [&scored](std::size_t a, std::size_t b) { return scored[a].energy < scored[b].energy; });
  const double radius_px = options.mode_radius_m / mpp;
  // Open more modes than reported: small ones are dropped afterwards.
  const std::size_t max_modes = static_cast<std::size_t>(std::max(1, options.max_hypotheses)) * 4;
  std::vector<Hypothesis> modes;
  for (std::size_t i : order) {
    const ScoredPose& s = scored[i];
    bool assigned = false;
    for (Hypothesis& mode : modes)
      if (DistancePx(s, mode.x_px, mode.y_px) <= radius_px &&
          HeadingDifferenceDeg(s.heading_deg, mode.heading_deg) <= options.mode_heading_deg) {
        mode.probability += p[i];
        assigned = true;
        break;
      }
    if (!assigned && modes.size() < max_modes)
      modes.push_back(Hypothesis{static_cast<double>(s.x_px), static_cast<double>(s.y_px),
                                 s.heading_deg, s.energy, p[i]});
  }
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
  ECML_CHECK(mpp > 0, "mpp ", mpp);
  const std::vector<ScoredPose>& scored = result.scored;
  const std::vector<double> p = BoltzmannProbabilities(scored, temperature);
  const ScoredPose& best = scored.at(result.best_index);

  Posterior post;
  post.temperature = temperature;
  double mean_x = 0, mean_y = 0, cos_sum = 0, sin_sum = 0;
  for (std::size_t i = 0; i < scored.size(); ++i) {
    const ScoredPose& s = scored[i];
    if (DistancePx(s, best.x_px, best.y_px) * mpp <= options.confidence_radius_m &&
        HeadingDifferenceDeg(s.heading_deg, best.heading_deg) <= options.confidence_heading_deg)
      post.confidence += p[i];
    mean_x += p[i] * s.x_px;
    mean_y += p[i] * s.y_px;
    cos_sum += p[i] * std::cos(DegToRad(s.heading_deg));
    sin_sum += p[i] * std::sin(DegToRad(s.heading_deg));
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
