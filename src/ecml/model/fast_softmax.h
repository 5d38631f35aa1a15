#pragma once
/// Softmax over the last dimension with a vectorized exponential, for the CCT's attention.
///
/// The 2 x 256 x 256 attention scores of every pair are the CCT encoder's largest elementwise
/// work, and LibTorch 1.13's CPU softmax takes about twice as long over them as this one
/// (bench/model_bench.cpp, BM_Softmax, one thread). This one computes in fp32 with Cephes'
/// degree-6 polynomial exp, built for AVX-512, AVX2 and plain x86-64 and chosen at load time; it
/// agrees with LibTorch's within 2e-6 in fp32 and one rounding in bf16
/// (tests/model/fast_softmax_test.cpp), and is differentiable (LibTorch's backward).
#include <torch/torch.h>

namespace ecml::model {

/// softmax(x, -1) for a CPU tensor of fp32 or bf16 (the result has x's type); any other tensor
/// (another device or type) goes to LibTorch's softmax.
torch::Tensor SoftmaxLastDim(const torch::Tensor& x);

}  // namespace ecml::model
