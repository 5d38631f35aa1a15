#include "ecml/train/tile_metrics.h"

#include <cmath>

namespace ecml::train {

double Psnr(const torch::Tensor& a, const torch::Tensor& b) {
  const double mse = (a.to(torch::kFloat64) - b.to(torch::kFloat64)).pow(2).mean().item<double>();
  return mse <= 1e-10 ? 100.0 : 10.0 * std::log10(1.0 / mse);
}

double Ssim(const torch::Tensor& a, const torch::Tensor& b) {
  const int64_t k = 11;
  const double sigma = 1.5, c1 = 0.01 * 0.01, c2 = 0.03 * 0.03;
  auto x = torch::arange(k, torch::kFloat64) - (k - 1) / 2.0;
  auto g = torch::exp(-x.pow(2) / (2 * sigma * sigma));
  g = g / g.sum();
  auto window = torch::outer(g, g).reshape({1, 1, k, k});
  auto filter = [&](const torch::Tensor& t) { return torch::conv2d(t, window); };
  auto p = a.to(torch::kFloat64).unsqueeze(1), q = b.to(torch::kFloat64).unsqueeze(1);  // [C, 1, H, W]
  auto mu_p = filter(p), mu_q = filter(q);
  auto var_p = filter(p * p) - mu_p * mu_p, var_q = filter(q * q) - mu_q * mu_q;
  auto cov = filter(p * q) - mu_p * mu_q;
  auto map = ((2 * mu_p * mu_q + c1) * (2 * cov + c2)) / ((mu_p.pow(2) + mu_q.pow(2) + c1) * (var_p + var_q + c2));
  return map.mean().item<double>();
}

}  // namespace ecml::train
