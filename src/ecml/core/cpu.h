#pragma once
/// What the CPU this runs on is: its name and whether it has bf16 matrix instructions (AVX512-BF16
/// or AMX), which decide the fast precision of the models (`--precision auto`).
#include <string>

namespace ecml {

struct CpuInfo {
  std::string name = "unknown";  ///< /proc/cpuinfo's model name
  bool bf16 = false;             ///< avx512_bf16 or amx_bf16 listed in the flags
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

}  // namespace ecml
