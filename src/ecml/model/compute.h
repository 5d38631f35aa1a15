#pragma once
/// How the models' arithmetic runs on this machine, set in one place: LibTorch's intra-op threads
/// with the BLAS it calls (core/cpu.h SetBlasThreads: OpenBLAS keeps a pool of its own), and
/// whether bf16 is native here.
#include <string>

namespace c10 {
struct Device;
}

namespace ecml::model {

/// LibTorch's intra-op threads and OpenBLAS's (when loaded) to `threads` (>= 1).
void SetComputeThreads(int threads);

/// Whether bf16 arithmetic is native on `device`: an accelerator, or a CPU with AMX or
/// AVX512-BF16. Elsewhere LibTorch emulates it: on a 2-core AMD EPYC (avx2, family 23) ECML-CT
/// trained 1.5 pairs/s under bf16 autocast (its bf16 GEMM ran at 2 GFLOP/s, `ecml bench`).
bool Bf16IsNative(const c10::Device& device);

/// `want` (bf16 asked for) where bf16 is native on `device`; otherwise false, after a warning
/// on stderr that names `what` (the option that asked, e.g. "optim.bf16") and the CPU.
bool Bf16WhereNative(bool want, const c10::Device& device, const std::string& what);

}  // namespace ecml::model
