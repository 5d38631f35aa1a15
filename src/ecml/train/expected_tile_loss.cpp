#include "ecml/train/expected_tile_loss.h"

#include <ATen/autocast_mode.h>

#include <cmath>
#include <limits>
#include <vector>

#include "ecml/core/error.h"

namespace ecml::train {
namespace {

/// Top-left pixels [N, 2] (x, y) of the dense tiles in the window, row-major over (dy, dx).
torch::Tensor DenseTopLeft(int radius) {
  const int side = 2 * radius + 1;
  auto xs = torch::arange(side, torch::kInt64).repeat({side});
  auto ys = torch::arange(side, torch::kInt64).repeat_interleave(side);
  return torch::stack({xs, ys}, 1);
}

/// One contiguous range of candidates [begin, end): dense ones via the window, random ones as tiles.
torch::Tensor ScoreRange(model::EnergyNet& net, const Example& ex, const torch::Tensor& top_left, int64_t begin,
                         int64_t end) {
  const int64_t n_dense = top_left.size(0);
  std::vector<torch::Tensor> parts;
  if (begin < n_dense) {
    const int64_t e = std::min(end, n_dense);
    const torch::Tensor tl = top_left.slice(0, begin, e);
    if (ex.context_window.defined()) {  // the same tiles in the window grown by the template's context
      const int64_t p = (ex.context_window.size(-1) - ex.window.size(-1)) / 2;
      parts.push_back(net.ScoreWindow(ex.lidar, ex.context_window, tl + p, static_cast<int>(e - begin)));
    } else {
      parts.push_back(net.ScoreWindow(ex.lidar, ex.window, tl, static_cast<int>(e - begin)));
    }
  }
  if (end > n_dense) {
    const int64_t b = std::max(begin, n_dense) - n_dense, e = end - n_dense;
    parts.push_back(net.ScoreTiles(ex.lidar.to(net.device()), ex.random_tiles.slice(0, b, e).to(net.device())));
  }
  return parts.size() == 1 ? parts[0] : torch::cat(parts);
}

/// Runs `fn` with bf16 CPU autocast on or off (restoring the previous state).
template <typename Fn>
auto WithAutocast(bool bf16, Fn&& fn) {
  const bool was = at::autocast::is_cpu_enabled();
  at::autocast::set_cpu_enabled(bf16);
  if (bf16) at::autocast::set_autocast_cpu_dtype(at::kBFloat16);
  struct Restore {
    bool was;
    ~Restore() {
      at::autocast::set_cpu_enabled(was);
      at::autocast::clear_cache();
    }
  } restore{was};
  return fn();
}

/// RSL's generator on the example's window, cut to the true tile: [Cl, d, d] in (0, 1).
torch::Tensor GeneratedTrueTile(model::EnergyNet& net, const Example& ex, bool bf16) {
  if (!net.generative())
    Fail("train: `optim.loss` generator-l1 needs a generative model (`model.arch` rsl), not ", net.spec().arch);
  auto generated = WithAutocast(bf16, [&] { return net.MapFeatures(ex.window); });  // [Cl, H, W]
  const int64_t r = ex.dense_radius_px, d = ex.tile_px();
  using torch::indexing::Slice;
  return generated.index({Slice(), Slice(r, r + d), Slice(r, r + d)}).to(torch::kFloat).cpu();
}

}  // namespace

torch::Tensor GeneratorL1(const torch::Tensor& generated, const torch::Tensor& bev) {
  TORCH_CHECK(generated.sizes() == bev.sizes(), "GeneratorL1: generated ", generated.sizes(), " and BEV ",
              bev.sizes(), " differ");
  auto error = (generated - bev.to(generated.dtype())).abs();
  const auto occupied = bev > 0;
  const int64_t n_occupied = occupied.sum().item<int64_t>(), n = bev.numel();
  if (n_occupied == 0 || n_occupied == n) return error.mean();
  // Occupied and empty pixels weigh the same in total (a BEV is mostly empty).
  return 0.5 * (error.masked_select(occupied).mean() + error.masked_select(~occupied).mean());
}

torch::Tensor ScoreCandidates(model::EnergyNet& net, const Example& example, int chunk) {
  torch::NoGradGuard no_grad;
  const auto top_left = DenseTopLeft(example.dense_radius_px);
  const int64_t n = example.candidates();
  if (net.dense()) chunk = static_cast<int>(n);  // one pass over the window scores every position
  std::vector<torch::Tensor> scores;
  for (int64_t b = 0; b < n; b += chunk) scores.push_back(ScoreRange(net, example, top_left, b, std::min<int64_t>(n, b + chunk)));
  return torch::cat(scores).to(torch::kFloat32).cpu();
}

torch::Tensor PredictedTile(const Example& ex, const torch::Tensor& beta) {
  const int64_t r = ex.dense_radius_px, side = 2 * r + 1, n_dense = side * side;
  // Dense part: a correlation of the window with the beta grid, per colour channel.
  auto kernel = beta.slice(0, 0, n_dense).reshape({1, 1, side, side});
  auto dense = torch::conv2d(ex.window.unsqueeze(1), kernel).squeeze(1);  // [3, d, d]
  if (beta.size(0) == n_dense) return dense;
  auto w = beta.slice(0, n_dense).reshape({-1, 1, 1, 1});
  return dense + (w * ex.random_tile_centres()).sum(0);
}

torch::Tensor TileLoss(const torch::Tensor& predicted, const torch::Tensor& truth, Loss loss) {
  if (loss == Loss::kL1) return torch::l1_loss(predicted, truth);
  if (loss == Loss::kSmoothL1) return torch::smooth_l1_loss(predicted, truth);
  Fail("train: loss ", NameOf(loss), " is not a tile distance (l1 | smoothl1)");
}

bool IsCandidateSoftmax(Loss loss) { return loss != Loss::kBce && loss != Loss::kGeneratorL1; }

int64_t TrueCandidateIndex(const Example& example) {
  const int64_t r = example.dense_radius_px, side = 2 * r + 1;
  return r * side + r;
}

torch::Tensor Objective(const Example& example, const torch::Tensor& scores_in, Loss loss,
                        torch::Tensor* predicted_tile) {
  if (loss == Loss::kGeneratorL1) Fail("train: loss generator-l1 is not a function of the scores (AccumulateExampleGradient)");
  // Candidates off the map (a window past the border) take no part: zero weight in the softmax,
  // and no place among the classifier's negatives.
  torch::Tensor valid = example.candidate_mask();
  if (valid.defined()) valid = valid.to(scores_in.device());
  const torch::Tensor scores =
      valid.defined() ? scores_in.masked_fill(valid.logical_not(), -std::numeric_limits<float>::infinity()) : scores_in;
  const auto beta = torch::softmax(scores, 0);
  const bool tile_loss = loss == Loss::kL1 || loss == Loss::kSmoothL1;
  if (predicted_tile || tile_loss) {
    auto predicted = PredictedTile(example, beta);
    if (predicted_tile) *predicted_tile = predicted.detach();
    if (tile_loss) return TileLoss(predicted, example.true_tile(), loss);
  }
  if (loss == Loss::kBce) {
    // The classifier baseline: the true pair is a match, every other candidate is not; the two
    // classes weigh the same (one positive against hundreds of negatives).
    const int64_t t = TrueCandidateIndex(example);
    const auto labels = torch::zeros_like(scores_in).index_put_({t}, 1.0);
    auto per = torch::binary_cross_entropy_with_logits(scores_in, labels, {}, {}, torch::Reduction::None);
    int64_t count = scores_in.size(0);
    if (valid.defined()) {
      per = per * valid.to(per.scalar_type());
      count = valid.sum().item<int64_t>();
    }
    const auto negatives = (per.sum() - per[t]) / std::max<int64_t>(1, count - 1);
    return 0.5 * (per[t] + negatives);
  }
  // Cross-entropy of the true tile among the candidates (InfoNCE): -log beta_true.
  return -torch::log_softmax(scores, 0)[TrueCandidateIndex(example)];
}

ExampleLoss AccumulateExampleGradient(model::EnergyNet& net, const Example& example, const LossOptions& options,
                                      double scale) {
  const auto top_left = DenseTopLeft(example.dense_radius_px);
  const int64_t n = example.candidates();
  if (options.loss == Loss::kGeneratorL1) {
    // RSL: the generator's BEV of the true tile against the real one; no candidate is scored.
    auto loss = GeneratorL1(GeneratedTrueTile(net, example, options.bf16), example.lidar);
    const double loss_value = loss.item<double>();
    if (!std::isfinite(loss_value)) Fail("train: the loss is not finite (", loss_value, "); lower `optim.lr`?");
    (loss * scale).backward();
    return {loss_value, 1};
  }
  if (net.dense()) {
    // A dense net scores the whole window in one pass of two towers: plain autograd, one graph.
    auto scores = WithAutocast(options.bf16, [&] { return ScoreRange(net, example, top_left, 0, n); });
    auto loss = Objective(example, scores.to(torch::kFloat32).cpu(), options.loss, nullptr);
    if (options.geometry_weight > 0 && example.occupancy.defined() && net.has_geometry_head()) {
      // The map tower also says what stands above the ground, from the window's colours alone.
      auto logits = net.GeometryLogits(example.window.to(net.device())).cpu();
      loss = loss + options.geometry_weight *
                        torch::binary_cross_entropy_with_logits(logits, example.occupancy.to(logits.scalar_type()));
    }
    const double loss_value = loss.item<double>();
    if (!std::isfinite(loss_value)) Fail("train: the loss is not finite (", loss_value, "); lower `optim.lr`?");
    (loss * scale).backward();
    return {loss_value, static_cast<int>(n)};
  }
  if (n <= options.graph_pairs) {
    // Few candidates: every chunk keeps its graph, one backward through all of them. The same
    // gradient as the two passes below, without their second forward.
    std::vector<torch::Tensor> chunks;
    for (int64_t b = 0; b < n; b += options.chunk)
      chunks.push_back(WithAutocast(options.bf16, [&] {
        return ScoreRange(net, example, top_left, b, std::min<int64_t>(n, b + options.chunk));
      }).to(torch::kFloat32).cpu());
    auto loss = Objective(example, torch::cat(chunks), options.loss, nullptr);
    const double loss_value = loss.item<double>();
    if (!std::isfinite(loss_value)) Fail("train: the loss is not finite (", loss_value, "); lower `optim.lr`?");
    (loss * scale).backward();
    return {loss_value, static_cast<int>(n)};
  }
  const bool cpu_rng = true;
  auto generator = at::detail::getDefaultCPUGenerator();
  // Pass 1: scores without a graph, remembering the RNG state before each chunk.
  std::vector<torch::Tensor> states, scores;
  {
    torch::NoGradGuard no_grad;
    for (int64_t b = 0; b < n; b += options.chunk) {
      if (cpu_rng) states.push_back(generator.get_state());
      scores.push_back(WithAutocast(options.bf16, [&] {
        return ScoreRange(net, example, top_left, b, std::min<int64_t>(n, b + options.chunk));
      }).to(torch::kFloat32).cpu());
    }
  }
  torch::Tensor end_state = generator.get_state();
  // dLoss/dscores through the softmax and the blend of tiles.
  auto s = torch::cat(scores).requires_grad_(true);
  auto loss = Objective(example, s, options.loss, nullptr);
  const double loss_value = loss.item<double>();
  if (!std::isfinite(loss_value)) Fail("train: the loss is not finite (", loss_value, "); lower `optim.lr`?");
  auto grad = torch::autograd::grad({loss}, {s})[0] * scale;
  // Pass 2: recompute each chunk with its graph (same dropout masks) and back-propagate.
  std::size_t k = 0;
  for (int64_t b = 0; b < n; b += options.chunk, ++k) {
    const int64_t e = std::min<int64_t>(n, b + options.chunk);
    generator.set_state(states[k]);
    auto chunk_scores = WithAutocast(options.bf16, [&] { return ScoreRange(net, example, top_left, b, e); });
    auto g = grad.slice(0, b, e).to(chunk_scores.device(), chunk_scores.scalar_type());
    chunk_scores.backward(g);
  }
  generator.set_state(end_state);
  return {loss_value, static_cast<int>(n)};
}

double ExampleLossValue(model::EnergyNet& net, const Example& example, const LossOptions& options,
                        torch::Tensor* predicted_tile) {
  torch::NoGradGuard no_grad;
  auto s = WithAutocast(options.bf16, [&] { return ScoreCandidates(net, example, options.chunk); });
  torch::Tensor predicted;
  if (options.loss == Loss::kGeneratorL1) {
    if (predicted_tile) *predicted_tile = PredictedTile(example, torch::softmax(s, 0));
    return GeneratorL1(GeneratedTrueTile(net, example, options.bf16), example.lidar).item<double>();
  }
  const double value = Objective(example, s, options.loss, &predicted).item<double>();
  if (predicted_tile) *predicted_tile = predicted;
  return value;
}

}  // namespace ecml::train
