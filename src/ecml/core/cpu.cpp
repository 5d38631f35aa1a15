#include "ecml/core/cpu.h"

#include <dlfcn.h>

#include <cstdlib>
#include <fstream>
#include <limits>
#include <sstream>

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
      const auto number = [&] { return colon == std::string::npos ? -1 : std::atoi(line.c_str() + colon + 1); };
      if (c.family < 0 && line.rfind("cpu family", 0) == 0) c.family = number();
      if (c.model < 0 && line.rfind("model\t", 0) == 0) c.model = number();
      if (line.rfind("flags", 0) == 0 && c.isa == "other") {
        const std::string flags = line + " ";
        const auto has = [&flags](const char* f) { return flags.find(std::string(" ") + f + " ") != std::string::npos; };
        c.bf16 = has("avx512_bf16") || has("amx_bf16");
        c.isa = has("amx_bf16") ? "amx" : has("avx512_bf16") ? "avx512_bf16" : has("avx512f") ? "avx512" : has("avx2") ? "avx2" : "other";
      }
    }
    return c;
  }();
  return info;
}

std::string CpuInfo::Describe() const {
  std::ostringstream s;
  s << name << " (" << isa;
  if (family >= 0) s << ", family " << family << " model " << model;
  s << ")";
  return s.str();
}

bool SetBlasThreads(int threads) {
  using SetThreads = void (*)(int);
  static const auto set = reinterpret_cast<SetThreads>(dlsym(RTLD_DEFAULT, "openblas_set_num_threads"));
  if (!set || threads < 1) return false;
  set(threads);
  return true;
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
