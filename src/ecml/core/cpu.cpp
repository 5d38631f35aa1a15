#include "ecml/core/cpu.h"

#include <fstream>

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

}  // namespace ecml
