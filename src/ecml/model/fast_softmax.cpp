#include "ecml/model/fast_softmax.h"

#include <ATen/Parallel.h>

#include <cstdint>
#include <cstring>
#include <vector>

// The 64-byte vectors below never cross a call boundary (every helper is inlined into the
// target_clones kernels), so GCC's note that their ABI depends on AVX-512 does not apply.
#pragma GCC diagnostic ignored "-Wpsabi"

namespace ecml::model {
namespace {

// Sixteen lanes in GCC's vector extensions: one AVX-512 register, two AVX2 ones, four SSE ones.
typedef float VF __attribute__((vector_size(64)));
typedef std::uint32_t VU __attribute__((vector_size(64)));
typedef std::uint16_t VH __attribute__((vector_size(32)));
constexpr std::int64_t kLanes = 16;

// Bits as unsigned integers: the exponent arithmetic below wraps instead of overflowing, which
// only a NaN's bits can make it do (the NaN then stays a NaN through the product).
inline std::uint32_t Bits(float f) {
  std::uint32_t i;
  std::memcpy(&i, &f, sizeof i);
  return i;
}
inline float Float(std::uint32_t i) {
  float f;
  std::memcpy(&f, &i, sizeof f);
  return f;
}
inline VU Bits(VF f) {
  VU i;
  std::memcpy(&i, &f, sizeof i);
  return i;
}
inline VF Float(VU i) {
  VF f;
  std::memcpy(&f, &i, sizeof f);
  return f;
}

/// exp(x) for x <= 0 (a score minus its row's maximum), Cephes' single-precision polynomial:
/// x = n ln2 + r with |r| <= ln2 / 2, exp(r) by degree 6, 2^n into the exponent bits. Below
/// -87 (where exp leaves the normal floats) it gives exp(-87) ~ 1.6e-38; NaN stays NaN.
template <class F, class U>
inline __attribute__((always_inline)) F ExpNonPositive(F x) {
  const F lo = F{} - 87.0f;
  x = x < lo ? lo : x;
  // Round x / ln2 to the nearest integer by adding 1.5 * 2^23: the integer lands in the low bits.
  const float magic = 12582912.0f;
  const F t = x * 1.44269504088896341f + magic;
  const F n = t - magic;
  const F r = x - n * 0.693359375f - n * -2.12194440e-4f;
  F p = F{} + 1.9875691500e-4f;
  p = p * r + 1.3981999507e-3f;
  p = p * r + 8.3334519073e-3f;
  p = p * r + 4.1665795894e-2f;
  p = p * r + 1.6666665459e-1f;
  p = p * r + 5.0000001201e-1f;
  const F e = p * r * r + r + 1.0f;
  const U two_n = (Bits(t) - Bits(magic) + 127u) << 23;  // 2^n, n in [-126, 0]
  return e * Float(two_n);
}

inline VF LoadBf16(const std::uint16_t* p) {
  VH h;
  std::memcpy(&h, p, sizeof h);
  const VU u = __builtin_convertvector(h, VU) << 16;
  VF f;
  std::memcpy(&f, &u, sizeof f);
  return f;
}
inline float LoadBf16(std::uint16_t h) { return Float(std::uint32_t{h} << 16); }

/// Round to nearest even, as c10::BFloat16 does.
inline void StoreBf16(VF f, std::uint16_t* p) {
  VU u;
  std::memcpy(&u, &f, sizeof u);
  u = (u + 0x7FFFu + ((u >> 16) & 1u)) >> 16;
  VH h = __builtin_convertvector(u, VH);
  std::memcpy(p, &h, sizeof h);
}
inline std::uint16_t StoreBf16(float f) {
  std::uint32_t u;
  std::memcpy(&u, &f, sizeof u);
  return static_cast<std::uint16_t>((u + 0x7FFFu + ((u >> 16) & 1u)) >> 16);
}

inline VF Load(const float* p) {
  VF v;
  std::memcpy(&v, p, sizeof v);
  return v;
}
inline VF Load(const std::uint16_t* p) { return LoadBf16(p); }
inline float LoadOne(const float* p) { return *p; }
inline float LoadOne(const std::uint16_t* p) { return LoadBf16(*p); }
inline void Store(VF v, float* p) { std::memcpy(p, &v, sizeof v); }
inline void Store(VF v, std::uint16_t* p) { StoreBf16(v, p); }
inline void StoreOne(float v, float* p) { *p = v; }
inline void StoreOne(float v, std::uint16_t* p) { *p = StoreBf16(v); }

/// Rows [0, rows) of length n: max, exp(x - max) into `scratch` (n floats) with their sum, then
/// the scaled values into `out`. A NaN in a row makes the whole row NaN (through its exp and the
/// sum), whether or not the maximum saw it.
template <class T>
inline __attribute__((always_inline)) void SoftmaxRowsImpl(const T* in, T* out, float* scratch, std::int64_t rows,
                                                           std::int64_t n) {
  const std::int64_t full = n - n % kLanes;
  for (std::int64_t row = 0; row < rows; ++row, in += n, out += n) {
    float max = -__builtin_inff();
    if (full > 0) {
      VF m = Load(in);
      for (std::int64_t i = kLanes; i < full; i += kLanes) {
        const VF v = Load(in + i);
        m = v > m ? v : m;
      }
      for (std::int64_t l = 0; l < kLanes; ++l) max = m[l] > max ? m[l] : max;
    }
    for (std::int64_t i = full; i < n; ++i) {
      const float v = LoadOne(in + i);
      max = v > max ? v : max;
    }
    VF vsum = VF{};
    float sum = 0.0f;
    for (std::int64_t i = 0; i < full; i += kLanes) {
      const VF e = ExpNonPositive<VF, VU>(Load(in + i) - max);
      Store(e, scratch + i);
      vsum += e;
    }
    for (std::int64_t l = 0; l < kLanes; ++l) sum += vsum[l];
    for (std::int64_t i = full; i < n; ++i) {
      const float e = ExpNonPositive<float, std::uint32_t>(LoadOne(in + i) - max);
      scratch[i] = e;
      sum += e;
    }
    const float inv = 1.0f / sum;
    for (std::int64_t i = 0; i < full; i += kLanes) Store(Load(scratch + i) * inv, out + i);
    for (std::int64_t i = full; i < n; ++i) StoreOne(scratch[i] * inv, out + i);
  }
}

__attribute__((target_clones("avx512f", "avx2", "default"))) void SoftmaxRowsF32(const float* in, float* out,
                                                                                float* scratch, std::int64_t rows,
                                                                                std::int64_t n) {
  SoftmaxRowsImpl(in, out, scratch, rows, n);
}

__attribute__((target_clones("avx512f", "avx2", "default"))) void SoftmaxRowsBf16(const std::uint16_t* in,
                                                                                 std::uint16_t* out, float* scratch,
                                                                                 std::int64_t rows, std::int64_t n) {
  SoftmaxRowsImpl(in, out, scratch, rows, n);
}

torch::Tensor Kernel(const torch::Tensor& x_in) {
  const torch::Tensor x = x_in.contiguous();
  torch::Tensor y = torch::empty_like(x, at::MemoryFormat::Contiguous);
  const std::int64_t n = x.size(-1), rows = n == 0 ? 0 : x.numel() / n;
  if (rows == 0) return y;
  const bool bf16 = x.scalar_type() == torch::kBFloat16;
  const auto* in = static_cast<const char*>(x.data_ptr());
  auto* out = static_cast<char*>(y.data_ptr());
  const std::int64_t bytes = static_cast<std::int64_t>(x.element_size()) * n;
  // Intra-op threads as LibTorch's own kernels (this file is built with -fopenmp, see CMakeLists.txt).
  at::parallel_for(0, rows, std::max<std::int64_t>(1, 32768 / n), [&](std::int64_t begin, std::int64_t end) {
    std::vector<float> scratch(static_cast<std::size_t>(n));
    if (bf16)
      SoftmaxRowsBf16(reinterpret_cast<const std::uint16_t*>(in + begin * bytes),
                      reinterpret_cast<std::uint16_t*>(out + begin * bytes), scratch.data(), end - begin, n);
    else
      SoftmaxRowsF32(reinterpret_cast<const float*>(in + begin * bytes), reinterpret_cast<float*>(out + begin * bytes),
                     scratch.data(), end - begin, n);
  });
  return y;
}

struct SoftmaxFunction : torch::autograd::Function<SoftmaxFunction> {
  static torch::Tensor forward(torch::autograd::AutogradContext* ctx, const torch::Tensor& x) {
    torch::Tensor y = Kernel(x);
    ctx->save_for_backward({y});
    return y;
  }
  static torch::autograd::tensor_list backward(torch::autograd::AutogradContext* ctx,
                                               torch::autograd::tensor_list grad) {
    const torch::Tensor y = ctx->get_saved_variables()[0];
    return {torch::_softmax_backward_data(grad[0], y, -1, y.scalar_type())};
  }
};

}  // namespace

torch::Tensor SoftmaxLastDim(const torch::Tensor& x) {
  const bool ours = x.device().is_cpu() && x.layout() == torch::kStrided && x.dim() > 0 &&
                    (x.scalar_type() == torch::kFloat || x.scalar_type() == torch::kBFloat16);
  if (!ours) return x.softmax(-1);
  if (torch::GradMode::is_enabled() && x.requires_grad()) return SoftmaxFunction::apply(x);
  return Kernel(x);
}

}  // namespace ecml::model
