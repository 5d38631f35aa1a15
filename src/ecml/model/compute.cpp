#include "ecml/model/compute.h"

#include <torch/torch.h>

#include <algorithm>

#include "ecml/core/cpu.h"
#include "ecml/core/log.h"

namespace ecml::model {

void SetComputeThreads(int threads) {
  threads = std::max(1, threads);
  torch::set_num_threads(threads);
  SetBlasThreads(threads);
}

bool Bf16IsNative(const c10::Device& device) { return !device.is_cpu() || ThisCpu().bf16; }

bool Bf16WhereNative(bool want, const c10::Device& device, const std::string& what) {
  if (!want || Bf16IsNative(device)) return want;
  log::Warn(what, " asks for bf16, but this CPU (", ThisCpu().Describe(),
            ") has neither AMX nor AVX512-BF16: LibTorch would emulate it, tens of times slower than fp32; "
            "running in fp32");
  return false;
}

}  // namespace ecml::model
