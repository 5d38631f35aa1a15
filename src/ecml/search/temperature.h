#pragma once
/// Fitting the temperature T of the posterior (paper Eq. 3) on validation frames with known
/// truth: the maximum-likelihood T of the true poses,
///   T* = argmax_T  sum_f log p_T(truth_f),   p_T(truth) = exp(-E_truth / T) / sum_i w_i exp(-E_i / T),
/// the probability of the grid candidate at the truth. The negative log-likelihood is convex in
/// 1 / T, so a golden-section search over log T finds the global optimum. Use exhaustive
/// searches for validation where possible: with the two-stage search an unrefined truth takes
/// the energy of its nearest scored pose.
#include <cstddef>
#include <vector>

#include "ecml/search/search.h"

namespace ecml::search {

/// The energies of one validation search and the scored pose nearest to the truth.
struct ValidationFrame {
  std::vector<float> energies;
  std::vector<float> weights;  ///< ScoredPose::weight
  std::size_t truth_index = 0;
};

/// Reduces a search with known truth (map pixel corner, heading) to a ValidationFrame: the
/// truth is matched to the scored pose minimising squared pixel + squared degree distance.
ValidationFrame MakeValidationFrame(const SearchResult& result, double truth_x_px, double truth_y_px,
                                    double truth_heading_deg);

struct TemperatureFitOptions {
  double min_temperature = 1e-4;  ///< search bracket (energy units); the result is clamped to it
  double max_temperature = 1e4;
  int iterations = 80;            ///< golden-section steps over log T
};

/// Mean log-likelihood of the true poses at `temperature`.
double MeanLogLikelihood(const std::vector<ValidationFrame>& frames, double temperature);

/// The maximum-likelihood temperature; throws ecml::Error when `frames` is empty.
double FitTemperature(const std::vector<ValidationFrame>& frames, const TemperatureFitOptions& options = {});

}  // namespace ecml::search
