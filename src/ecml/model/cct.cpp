#include "ecml/model/cct.h"

#include <algorithm>
#include <cmath>
#include <regex>

#include "ecml/core/error.h"
#include "ecml/model/fast_softmax.h"

namespace ecml::model {

namespace F = torch::nn::functional;

std::vector<int64_t> CctOptions::conv_widths() const {
  std::vector<int64_t> widths(static_cast<size_t>(conv_layers()), conv_channels());
  widths.back() = embed_dim();
  return widths;
}

int64_t CctOptions::sequence_length() const {
  int64_t side = image_size();
  for (int64_t i = 0; i < conv_layers(); ++i) {
    side = (side + 2 * conv_padding() - kernel_size()) / conv_stride() + 1;  // conv
    side = (side - 1) / 2 + 1;                                               // MaxPool(3, 2, 1)
  }
  return side * side;
}

CctOptions CctOptionsFor(const std::string& name, int64_t in_channels, int64_t image_size) {
  static const std::regex pattern(R"((ecml-ct|cct-(\d+))(/(\d+)x(\d+))?)");
  std::smatch m;
  if (!std::regex_match(name, m, pattern)) Fail("unknown CCT variant '", name, "' (cct-2, cct-4, cct-6, cct-7, cct-14, optional /KxN)");
  const int depth = m[2].matched ? std::stoi(m[2].str()) : 2;
  CctOptions o;
  o.in_channels(in_channels).image_size(image_size);
  // CCT paper Table 1 / reference cct.py: (layers, heads, mlp_ratio, embed_dim).
  switch (depth) {
    case 2: o.num_layers(2).num_heads(2).mlp_ratio(1).embed_dim(128); break;
    case 4: o.num_layers(4).num_heads(2).mlp_ratio(1).embed_dim(128); break;
    case 6: o.num_layers(6).num_heads(4).mlp_ratio(2).embed_dim(256); break;
    case 7: o.num_layers(7).num_heads(4).mlp_ratio(2).embed_dim(256); break;
    case 14: o.num_layers(14).num_heads(6).mlp_ratio(3).embed_dim(384); break;
    default: Fail("unknown CCT variant '", name, "': depth must be 2, 4, 6, 7 or 14");
  }
  if (m[3].matched) {
    const int64_t k = std::stoi(m[4].str());
    if (k < 1 || std::stoi(m[5].str()) < 1) Fail("CCT variant '", name, "': kernel and conv layers must be >= 1");
    // Reference _cct(): stride max(1, k/2 - 1), padding max(1, k/2).
    o.kernel_size(k).conv_layers(std::stoi(m[5].str()));
    o.conv_stride(std::max<int64_t>(1, k / 2 - 1)).conv_padding(std::max<int64_t>(1, k / 2));
  }
  return o;
}

void TruncNormal_(torch::Tensor& t, double mean, double std, double a, double b) {
  torch::NoGradGuard no_grad;
  // Inverse-CDF sampling, as timm: uniform in [cdf(a), cdf(b)] -> erfinv -> scale, clamp.
  auto cdf = [](double x) { return (1.0 + std::erf(x / std::sqrt(2.0))) / 2.0; };
  const double l = cdf((a - mean) / std), u = cdf((b - mean) / std);
  t.uniform_(2 * l - 1, 2 * u - 1);
  t.erfinv_();
  t.mul_(std * std::sqrt(2.0));
  t.add_(mean);
  t.clamp_(a, b);
}

torch::Tensor DropPath(const torch::Tensor& x, double drop_prob, bool training) {
  if (drop_prob == 0.0 || !training) return x;
  const double keep = 1.0 - drop_prob;
  std::vector<int64_t> shape(static_cast<size_t>(x.dim()), 1);
  shape[0] = x.size(0);
  auto mask = (keep + torch::rand(shape, x.options())).floor_();
  return x.div(keep) * mask;
}

// ---------------------------------------------------------------------------------------------
CctAttentionImpl::CctAttentionImpl(int64_t dim_, int64_t heads_, double attention_dropout,
                                   double projection_dropout)
    : dim(dim_), heads(heads_), attention_dropout_p(attention_dropout),
      projection_dropout_p(projection_dropout) {
  reset();
}

void CctAttentionImpl::reset() {
  TORCH_CHECK(dim % heads == 0, "embed_dim ", dim, " is not divisible by num_heads ", heads);
  qkv = register_module("qkv", torch::nn::Linear(torch::nn::LinearOptions(dim, 3 * dim).bias(false)));
  attn_drop = register_module("attn_drop", torch::nn::Dropout(attention_dropout_p));
  proj = register_module("proj", torch::nn::Linear(dim, dim));
  proj_drop = register_module("proj_drop", torch::nn::Dropout(projection_dropout_p));
}

torch::Tensor CctAttentionImpl::forward(const torch::Tensor& x) {
  const int64_t B = x.size(0), N = x.size(1), C = x.size(2);
  const double scale = 1.0 / std::sqrt(static_cast<double>(C / heads));
  // q, k and v contiguous: the batched products then skip LibTorch's strided path; the scale goes
  // on q ([B, h, N, C/h]) rather than on the N x N scores (exact for the power of two of 64-wide
  // heads, so the scores are equal to the bit).
  auto qkv_ = qkv(x).reshape({B, N, 3, heads, C / heads}).permute({2, 0, 3, 1, 4}).contiguous();
  auto q = qkv_[0] * scale, k = qkv_[1], v = qkv_[2];  // [B, h, N, C/h]
  auto attn = torch::matmul(q, k.transpose(-2, -1));   // [B, h, N, N]
  attn = attn_drop(SoftmaxLastDim(attn));  // ecml's softmax: twice LibTorch's speed here (fast_softmax.h)
  auto out = torch::matmul(attn, v).transpose(1, 2).reshape({B, N, C});
  return proj_drop(proj(out));
}

// ---------------------------------------------------------------------------------------------
CctEncoderLayerImpl::CctEncoderLayerImpl(int64_t dim_, int64_t heads_, int64_t mlp_dim_,
                                         double dropout, double attention_dropout, double drop_path)
    : dim(dim_), heads(heads_), mlp_dim(mlp_dim_), dropout_p(dropout),
      attention_dropout_p(attention_dropout), drop_path_p(drop_path) {
  reset();
}

void CctEncoderLayerImpl::reset() {
  pre_norm = register_module("pre_norm", torch::nn::LayerNorm(torch::nn::LayerNormOptions({dim})));
  self_attn = register_module("self_attn", CctAttention(dim, heads, attention_dropout_p, dropout_p));
  linear1 = register_module("linear1", torch::nn::Linear(dim, mlp_dim));
  dropout1 = register_module("dropout1", torch::nn::Dropout(dropout_p));
  norm1 = register_module("norm1", torch::nn::LayerNorm(torch::nn::LayerNormOptions({dim})));
  linear2 = register_module("linear2", torch::nn::Linear(mlp_dim, dim));
  dropout2 = register_module("dropout2", torch::nn::Dropout(dropout_p));
}

torch::Tensor CctEncoderLayerImpl::forward(const torch::Tensor& x) {
  auto src = x + DropPath(self_attn(pre_norm(x)), drop_path_p, is_training());
  src = norm1(src);  // the MLP branch starts from the normalised tokens (reference code)
  auto src2 = linear2(dropout1(F::gelu(linear1(src))));
  return src + DropPath(dropout2(src2), drop_path_p, is_training());
}

// ---------------------------------------------------------------------------------------------
namespace {

/// Fixed sinusoidal embedding of the reference (sinusoidal_embedding): [1, N, C].
torch::Tensor SinusoidalEmbedding(int64_t n, int64_t dim) {
  auto p = torch::arange(n, torch::kFloat).unsqueeze(1);
  auto i = torch::arange(dim, torch::kFloat).unsqueeze(0);
  auto pe = p / torch::pow(10000.0, 2.0 * torch::floor(i / 2) / static_cast<double>(dim));
  auto even = torch::arange(0, dim, 2), odd = torch::arange(1, dim, 2);
  pe.index_put_({torch::indexing::Slice(), even}, pe.index({torch::indexing::Slice(), even}).sin());
  pe.index_put_({torch::indexing::Slice(), odd}, pe.index({torch::indexing::Slice(), odd}).cos());
  return pe.unsqueeze(0);
}

}  // namespace

CctImpl::CctImpl(CctOptions options_) : options(std::move(options_)) { reset(); }

void CctImpl::reset() {
  const auto& o = options;
  TORCH_CHECK(o.conv_layers() >= 1 && o.kernel_size() >= 1 && o.conv_stride() >= 1 && o.sequence_length() >= 1,
              "CCT: bad tokenizer options");
  convs.clear();
  int64_t in = o.in_channels();
  const auto widths = o.conv_widths();
  for (size_t i = 0; i < widths.size(); ++i) {
    auto conv = torch::nn::Conv2d(torch::nn::Conv2dOptions(in, widths[i], o.kernel_size())
                                      .stride(o.conv_stride()).padding(o.conv_padding()).bias(false));
    convs.push_back(register_module("tokenizer_conv" + std::to_string(i), conv));
    torch::nn::init::kaiming_normal_(conv->weight);
    in = widths[i];
  }
  const int64_t n = o.sequence_length(), dim = o.embed_dim();
  if (o.learnable_positional_embedding()) {
    positional_embedding = register_parameter("positional_embedding", torch::zeros({1, n, dim}));
    TruncNormal_(positional_embedding, 0.0, 0.2);
  } else {
    positional_embedding = register_buffer("positional_embedding", SinusoidalEmbedding(n, dim));
  }
  dropout = register_module("dropout", torch::nn::Dropout(o.dropout()));
  blocks = register_module("blocks", torch::nn::ModuleList());
  const auto mlp_dim = static_cast<int64_t>(std::lround(o.mlp_ratio() * static_cast<double>(dim)));
  for (int64_t i = 0; i < o.num_layers(); ++i) {
    // Stochastic depth rises linearly 0 -> stochastic_depth (torch.linspace).
    const double rate = o.num_layers() == 1 ? 0.0
                        : o.stochastic_depth() * static_cast<double>(i) / static_cast<double>(o.num_layers() - 1);
    blocks->push_back(CctEncoderLayer(dim, o.num_heads(), mlp_dim, o.dropout(), o.attention_dropout(), rate));
  }
  norm = register_module("norm", torch::nn::LayerNorm(torch::nn::LayerNormOptions({dim})));
  attention_pool = register_module("attention_pool", torch::nn::Linear(dim, 1));
  fc = register_module("fc", torch::nn::Linear(dim, 1));
  // Reference init_weight: Linear trunc normal std 0.02, bias 0; LayerNorm weight 1, bias 0.
  for (auto& m : modules(/*include_self=*/false)) {
    if (auto* lin = m->as<torch::nn::Linear>()) {
      TruncNormal_(lin->weight, 0.0, 0.02);
      if (lin->bias.defined()) torch::nn::init::zeros_(lin->bias);
    } else if (auto* ln = m->as<torch::nn::LayerNorm>()) {
      torch::nn::init::ones_(ln->weight);
      torch::nn::init::zeros_(ln->bias);
    }
  }
}

torch::Tensor CctImpl::Tokenize(torch::Tensor x) {
  // NHWC lets oneDNN take its fast convolution kernels (measured 1.5-2x in fp32, 3-5x in bf16
  // on this CPU), and LibTorch's max pool is much faster on it; the values are the same.
  x = x.contiguous(at::MemoryFormat::ChannelsLast);
  for (size_t i = 0; i < convs.size(); ++i) {
    if (i > 0) x = convs[i](x);
    // ReLU after the pool, on a quarter of the values: the same result, since the maximum of
    // ReLUs is the ReLU of the maximum (ReLU is monotone; the pool pads with -inf).
    x = torch::relu(F::max_pool2d(x, F::MaxPool2dFuncOptions(3).stride(2).padding(1)));
  }
  return x.flatten(2).transpose(1, 2);  // [B, C, h, w] -> [B, h*w, C]
}

torch::Tensor CctImpl::Encode(torch::Tensor x) {
  x = dropout(x + positional_embedding);
  for (const auto& block : *blocks) x = block->as<CctEncoderLayer>()->forward(x);
  x = norm(x);
  // SeqPool: softmax over tokens of a learned weight, weighted sum of the tokens.
  auto weights = attention_pool(x).softmax(1);                      // [B, N, 1]
  auto pooled = torch::matmul(weights.transpose(-1, -2), x).squeeze(-2);  // [B, C]
  return fc(pooled).squeeze(-1);                                    // [B]
}

torch::Tensor CctImpl::forward_from_first_conv(const torch::Tensor& conv1_out) {
  return Encode(Tokenize(conv1_out));
}

torch::Tensor CctImpl::forward(const torch::Tensor& x) {
  TORCH_CHECK(x.dim() == 4 && x.size(1) == options.in_channels() && x.size(2) == options.image_size() &&
                  x.size(3) == options.image_size(),
              "CCT expects [B, ", options.in_channels(), ", ", options.image_size(), ", ",
              options.image_size(), "], got ", x.sizes());
  return forward_from_first_conv(convs[0](x.contiguous(at::MemoryFormat::ChannelsLast)));
}

}  // namespace ecml::model
