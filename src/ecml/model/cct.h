#pragma once
/// ECML-CT: the Compact Convolutional Transformer (Hassani et al. 2021, "Escaping the Big Data
/// Paradigm with Compact Transformers") as in its authors' code (SHI-Labs/Compact-Transformers),
/// scoring one lidar ⊕ satellite pair. The default is CCT-2/3x2 (paper Sec. III-B): a two-conv
/// tokenizer, two pre-norm encoder blocks, sequence pooling and a linear head -> one score.
#include <torch/torch.h>

#include <string>
#include <vector>

#include "ecml/model/pair_network.h"

namespace ecml::model {

struct CctOptions {
  TORCH_ARG(int64_t, in_channels) = 4;       ///< lidar channels + 3 (RGB)
  TORCH_ARG(int64_t, image_size) = 64;       ///< d: input is d x d pixels
  TORCH_ARG(int64_t, embed_dim) = 128;       ///< token width
  TORCH_ARG(int64_t, conv_layers) = 2;       ///< tokenizer convs, each ReLU + MaxPool(3, 2, 1)
  TORCH_ARG(int64_t, conv_channels) = 64;    ///< width of the tokenizer's intermediate convs
  TORCH_ARG(int64_t, kernel_size) = 3;       ///< tokenizer conv kernel
  TORCH_ARG(int64_t, conv_stride) = 1;       ///< reference: max(1, k/2 - 1) (CctOptionsFor sets it)
  TORCH_ARG(int64_t, conv_padding) = 1;      ///< reference: max(1, k/2) (CctOptionsFor sets it)
  TORCH_ARG(int64_t, num_layers) = 2;        ///< encoder blocks
  TORCH_ARG(int64_t, num_heads) = 2;         ///< attention heads (embed_dim % heads == 0)
  TORCH_ARG(double, mlp_ratio) = 1.0;        ///< MLP width = mlp_ratio * embed_dim
  TORCH_ARG(double, attention_dropout) = 0.1;
  TORCH_ARG(double, dropout) = 0.0;          ///< after the positional embedding and in the MLP
  TORCH_ARG(double, stochastic_depth) = 0.1; ///< DropPath rate of the last block (0 for the first)
  TORCH_ARG(bool, learnable_positional_embedding) = true;  ///< else sinusoidal (fixed)

 public:
  /// Channels of each tokenizer conv's output: {conv_channels, ..., embed_dim}.
  std::vector<int64_t> conv_widths() const;
  /// Tokens after the tokenizer (each conv, then MaxPool(3, 2, 1)), squared side.
  int64_t sequence_length() const;
};

/// Named variants of the CCT paper: "cct-2" (= "ecml-ct"), "cct-4", "cct-6", "cct-7", "cct-14";
/// an optional "/KxN" suffix sets the tokenizer kernel and conv count ("cct-7/3x1").
/// Throws ecml::Error for an unknown name.
CctOptions CctOptionsFor(const std::string& name, int64_t in_channels = 4, int64_t image_size = 64);

/// Multi-head self-attention: qkv without bias, projection with bias. [B, N, C] -> [B, N, C].
class CctAttentionImpl : public torch::nn::Cloneable<CctAttentionImpl> {
 public:
  CctAttentionImpl(int64_t dim, int64_t heads, double attention_dropout, double projection_dropout);
  void reset() override;
  torch::Tensor forward(const torch::Tensor& x);

  int64_t dim, heads;
  double attention_dropout_p, projection_dropout_p;
  torch::nn::Linear qkv{nullptr}, proj{nullptr};
  torch::nn::Dropout attn_drop{nullptr}, proj_drop{nullptr};
};
TORCH_MODULE(CctAttention);

/// One encoder block (reference TransformerEncoderLayer):
/// x = x + DropPath(Attn(LN0(x))); x = LN1(x); x = x + DropPath(MLP(x)).  [B, N, C] -> [B, N, C].
class CctEncoderLayerImpl : public torch::nn::Cloneable<CctEncoderLayerImpl> {
 public:
  CctEncoderLayerImpl(int64_t dim, int64_t heads, int64_t mlp_dim, double dropout,
                      double attention_dropout, double drop_path);
  void reset() override;
  torch::Tensor forward(const torch::Tensor& x);

  int64_t dim, heads, mlp_dim;
  double dropout_p, attention_dropout_p, drop_path_p;
  torch::nn::LayerNorm pre_norm{nullptr}, norm1{nullptr};
  CctAttention self_attn{nullptr};
  torch::nn::Linear linear1{nullptr}, linear2{nullptr};
  torch::nn::Dropout dropout1{nullptr}, dropout2{nullptr};
};
TORCH_MODULE(CctEncoderLayer);

/// Stochastic depth: drops whole residual branches per sample in training, scaled by 1/keep.
torch::Tensor DropPath(const torch::Tensor& x, double drop_prob, bool training);

/// The CCT. forward: [B, in_channels, d, d] -> [B] scores.
class CctImpl : public torch::nn::Cloneable<CctImpl>, public PairNetwork {
 public:
  explicit CctImpl(CctOptions options = {});
  void reset() override;

  torch::Tensor forward(const torch::Tensor& x) override;  // [B, C, d, d] -> [B]
  /// The network after the first conv: `conv1_out` is first_conv()(x) (before its ReLU),
  /// [B, conv_widths()[0], d, d] -> [B]. Lets the first conv be split by input channel.
  torch::Tensor forward_from_first_conv(const torch::Tensor& conv1_out) override;
  torch::nn::Conv2d& first_conv() override { return convs[0]; }

  CctOptions options;
  std::vector<torch::nn::Conv2d> convs;  ///< tokenizer convs (no bias)
  torch::Tensor positional_embedding;    ///< [1, N, C]
  torch::nn::Dropout dropout{nullptr};
  torch::nn::ModuleList blocks{nullptr};
  torch::nn::LayerNorm norm{nullptr};
  torch::nn::Linear attention_pool{nullptr};  ///< SeqPool: d -> 1 token weight logits
  torch::nn::Linear fc{nullptr};              ///< head: d -> 1 score

 private:
  torch::Tensor Tokenize(torch::Tensor conv1_out);  // -> [B, N, C]
  torch::Tensor Encode(torch::Tensor tokens);       // -> [B]
};
TORCH_MODULE(Cct);

/// timm's trunc_normal_: N(mean, std) truncated to [a, b] (absolute bounds), in place.
void TruncNormal_(torch::Tensor& t, double mean, double std, double a = -2.0, double b = 2.0);

}  // namespace ecml::model
