#pragma once
/// What the CPU this runs on is: its name and whether it has bf16 matrix instructions (AVX512-BF16
/// or AMX), which decide the fast precision of the models (`--precision auto`).
#include <string>

namespace ecml {

struct CpuInfo {
  std::string name = "unknown";  ///< /proc/cpuinfo's model name
  bool bf16 = false;             ///< avx512_bf16 or amx_bf16 listed in the flags
  /// The widest vector instructions listed ("amx", "avx512_bf16", "avx512", "avx2" or "other") and
  /// the x86 family/model numbers: the model name alone ("AMD EPYC") names several generations.
  std::string isa = "other";
  int family = -1, model = -1;
  /// name, ISA and family/model in one line for reports, e.g. "AMD EPYC (avx2, family 23 model 1)".
  std::string Describe() const;
};

/// Read once from /proc/cpuinfo (on other systems: unknown, no bf16).
const CpuInfo& ThisCpu();

/// Makes glibc's malloc keep large freed blocks for reuse instead of handing each back to the
/// kernel (by default every block over 32 MB is its own mmap, so each training step faulted its
/// activations' pages in anew). Measured on the 2-core AMD EPYC (Zen 5), scripts/malloc_reuse.sh:
/// 6 steps of the siamese with a 128-px BEV trained in 61.4 s before, 10.0 s after (the whole
/// command 82.7 s with 58.9 s of system time, then 21.4 s with 4.8 s); peak memory 0.73 -> 1.06 GB
/// (the process keeps its peak). Returns false where malloc is not glibc's, refused, or
/// ECML_MALLOC_DEFAULT=1; call it once, first thing in main().
bool KeepFreedMemoryForReuse();

/// Sets the thread count of the BLAS that LibTorch's matrix products call, when that BLAS is
/// OpenBLAS (found at run time; Debian's libopenblas0-pthread): LibTorch's set_num_threads does
/// not reach it, and its own pool (one thread per core) busy-waits between calls. Measured on a
/// 2-core AMD EPYC (avx2, family 23), `ecml localize --threads 1` beside a one-thread trainer:
/// the spare OpenBLAS thread took 26% of the process's CPU samples, yielding in a loop. Returns
/// false when no OpenBLAS is loaded. Prefer model::SetComputeThreads, which also sets LibTorch's.
bool SetBlasThreads(int threads);

}  // namespace ecml
