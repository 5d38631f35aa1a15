#include "ecml/search/temperature.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "ecml/core/error.h"

namespace ecml::search {

ValidationFrame MakeValidationFrame(const SearchResult& result, double truth_x_px, double truth_y_px,
                                    double truth_heading_deg) {
  ECML_CHECK(!result.scored.empty(), "no scored poses");
  ValidationFrame frame;
  frame.energies.reserve(result.scored.size());
  frame.weights.reserve(result.scored.size());
  double best_d2 = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < result.scored.size(); ++i) {
    const ScoredPose& s = result.scored[i];
    frame.energies.push_back(s.energy);
    frame.weights.push_back(s.weight);
    const double dx = s.x_px - truth_x_px, dy = s.y_px - truth_y_px;
    const double dh = WrapDeg(s.heading_deg - truth_heading_deg);
    const double d2 = dx * dx + dy * dy + dh * dh;
    if (d2 < best_d2) {
      best_d2 = d2;
      frame.truth_index = i;
    }
  }
  return frame;
}

double MeanLogLikelihood(const std::vector<ValidationFrame>& frames, double temperature) {
  ECML_CHECK(temperature > 0, "temperature ", temperature);
  double total = 0;
  for (const ValidationFrame& f : frames) {
    ECML_CHECK(!f.energies.empty() && f.energies.size() == f.weights.size() &&
                   f.truth_index < f.energies.size(),
               "malformed validation frame");
    const double e_min = *std::min_element(f.energies.begin(), f.energies.end());
    double z = 0;  // sum_i w_i exp(-(E_i - E_min) / T), >= 1 term of value w >= 1
    for (std::size_t i = 0; i < f.energies.size(); ++i)
      z += static_cast<double>(f.weights[i]) * std::exp(-(f.energies[i] - e_min) / temperature);
    total += -(f.energies[f.truth_index] - e_min) / temperature - std::log(z);
  }
  return total / static_cast<double>(frames.size());
}

double FitTemperature(const std::vector<ValidationFrame>& frames, const TemperatureFitOptions& options) {
  if (frames.empty()) Fail("temperature fit: no validation frames");
  if (!(options.min_temperature > 0) || !(options.max_temperature > options.min_temperature))
    Fail("temperature fit: bracket ", options.min_temperature, "..", options.max_temperature,
         " must satisfy 0 < min < max");
  // Golden-section search for the maximum over u = log T (unimodal: convex NLL in 1 / T).
  const double phi = (std::sqrt(5.0) - 1.0) / 2.0;
  double a = std::log(options.min_temperature), b = std::log(options.max_temperature);
  double c = b - phi * (b - a), d = a + phi * (b - a);
  double fc = MeanLogLikelihood(frames, std::exp(c)), fd = MeanLogLikelihood(frames, std::exp(d));
  for (int it = 0; it < options.iterations; ++it) {
    if (fc >= fd) {
      b = d;
      d = c;
      fd = fc;
      c = b - phi * (b - a);
      fc = MeanLogLikelihood(frames, std::exp(c));
    } else {
      a = c;
      c = d;
      fc = fd;
      d = a + phi * (b - a);
      fd = MeanLogLikelihood(frames, std::exp(d));
    }
  }
  return std::exp(0.5 * (a + b));
}

}  // namespace ecml::search
