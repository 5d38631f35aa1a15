#pragma once
/// The self-supervised objective (paper Sec. III-C): the scores of the N_S candidates become a
/// Boltzmann distribution beta = softmax(scores); the predicted tile is sum_i beta_i * tile_i and
/// the loss is its L1 (or SmoothL1) distance to the true tile. Option "ce": the cross-entropy of
/// the true tile among the candidates, -log beta_true (InfoNCE), which penalises weight on a
/// wrong tile however much it looks like the true one. Option "bce" (the paper's classifier
/// baseline): each candidate's score is a match logit, the true pair labelled 1 and the others 0,
/// the positive and the mean negative term weighted equally. Option "generator-l1" (the paper's
/// RSL baseline, --model rsl): no candidate is scored; the generator's BEV of the true tile is
/// compared with the real BEV by L1, occupied and empty pixels weighted equally (GeneratorL1).
///
/// Memory: autograd over all 1,419 candidates at once would hold every activation. Instead the
/// scores are computed chunk by chunk without a graph, dL/dscore is taken through the cheap
/// softmax-and-blend, and each chunk is recomputed with its graph and back-propagated with
/// that gradient. The RNG state (dropout, stochastic depth) is restored per chunk, so both
/// passes see identical masks and the gradient equals full autograd.
#include <torch/torch.h>

#include <string>

#include "ecml/model/energy_net.h"
#include "ecml/train/example.h"

namespace ecml::train {

struct LossOptions {
  Loss loss = Loss::kL1;
  int chunk = 128;          ///< candidates per forward/backward pass
  bool bf16 = false;        ///< bf16 autocast for the candidate passes
  int graph_pairs = 256;    ///< at most this many candidates: one graph, no second forward (0: never)
  /// Weight of the geometry loss (TrainConfig::Optim::geometry_weight): dense nets with a
  /// geometry head, on examples with an occupancy target.
  double geometry_weight = 0.0;
};

/// Scores of all candidates of `example` [N]: dense grid (row-major, dy then dx) then random.
torch::Tensor ScoreCandidates(model::EnergyNet& net, const Example& example, int chunk);

/// sum_i beta_i * tile_i [3, d, d] for beta over (dense grid, random tiles); differentiable in beta.
torch::Tensor PredictedTile(const Example& example, const torch::Tensor& beta);

/// Tile distance of the objective (mean over pixels and channels): kL1 or kSmoothL1.
torch::Tensor TileLoss(const torch::Tensor& predicted, const torch::Tensor& truth, Loss loss);

/// Mean |generated - bev| [Cl, d, d], the occupied (bev > 0) and the empty pixels each weighing
/// half (a plain mean when either set is empty); differentiable in `generated`.
torch::Tensor GeneratorL1(const torch::Tensor& generated, const torch::Tensor& bev);

/// Index of the true tile among the candidates (the centre of the dense grid).
int64_t TrueCandidateIndex(const Example& example);

/// The training objective of `loss` (any but kGeneratorL1) from the candidates' scores [N];
/// differentiable in the scores. `predicted_tile`, when given, receives sum_i beta_i * tile_i.
torch::Tensor Objective(const Example& example, const torch::Tensor& scores, Loss loss, torch::Tensor* predicted_tile);

/// Whether `loss` is a function of a softmax over the candidates' scores (l1, smoothl1, ce).
bool IsCandidateSoftmax(Loss loss);

struct ExampleLoss {
  double loss = 0;
  int pairs = 0;  ///< candidate pairs scored (forward + backward)
};

/// Loss of one example; adds scale * dLoss/dθ to the parameters' gradients.
ExampleLoss AccumulateExampleGradient(model::EnergyNet& net, const Example& example, const LossOptions& options,
                                      double scale);

/// Loss of one example without gradients (validation).
double ExampleLossValue(model::EnergyNet& net, const Example& example, const LossOptions& options,
                        torch::Tensor* predicted_tile = nullptr);

}  // namespace ecml::train
