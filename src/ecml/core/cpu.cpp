#include "ecml/core/cpu.h"

#include <cstdlib>
#include <fstream>
#include <limits>

#if defined(__GLIBC__)
#include <malloc.h>
#endif

namespace ecml {

const CpuInfo& ThisCpu() {
  static const CpuInfo info = [] {
    CpuInfo c;
    std::ifstream in("/proc/cpuinfo");
    std::string line;
    bool named = false;
    while (std::getline(in, line)) {
      const auto colon = line.find(':');
      if (!named && line.rfind("model name", 0) == 0 && colon != std::string::npos) {
        c.name = line.substr(line.find_first_not_of(" \t", colon + 1));
        named = true;
      }
      if (line.rfind("flags", 0) == 0 && (line.find(" avx512_bf16") != std::string::npos ||
                                          line.find(" amx_bf16") != std::string::npos))
        c.bf16 = true;
    }
    return c;
  }();
  return info;
}

bool KeepFreedMemoryForReuse() {
#if defined(__GLIBC__)
  // ECML_MALLOC_DEFAULT=1 keeps glibc's defaults (to measure the difference: scripts/malloc_reuse.sh).
  if (const char* keep = std::getenv("ECML_MALLOC_DEFAULT"); keep && std::string(keep) == "1") return false;
  // Blocks up to 1 GiB come from the heap, and up to 2 GiB of free heap top stays mapped.
  return mallopt(M_MMAP_THRESHOLD, 1 << 30) == 1 && mallopt(M_TRIM_THRESHOLD, std::numeric_limits<int>::max()) == 1;
#else
  return false;
#endif
}

}  // namespace ecml
