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

}  // namespace ecml
