#include "ecml/model/compute.h"

#include <gtest/gtest.h>
#include <torch/torch.h>

#include "ecml/core/cpu.h"

namespace ecml::model {
namespace {

TEST(Compute, Bf16RunsWhereItIsNativeAndFp32Elsewhere) {
  EXPECT_FALSE(Bf16WhereNative(false, torch::kCPU, "optim.bf16"));
  // On a CPU bf16 needs AMX or AVX512-BF16; an accelerator always has it.
  EXPECT_EQ(Bf16WhereNative(true, torch::kCPU, "optim.bf16"), ThisCpu().bf16);
  EXPECT_TRUE(Bf16WhereNative(true, torch::Device(torch::kCUDA, 0), "optim.bf16"));
  EXPECT_TRUE(Bf16IsNative(torch::Device(torch::kCUDA, 0)));
}

TEST(Compute, TheCpuIsDescribedByNameInstructionsAndFamily) {
  const CpuInfo& cpu = ThisCpu();
  const std::string isa = cpu.isa;
  EXPECT_TRUE(isa == "amx" || isa == "avx512_bf16" || isa == "avx512" || isa == "avx2" || isa == "other") << isa;
  EXPECT_EQ(cpu.bf16, isa == "amx" || isa == "avx512_bf16");
  EXPECT_NE(cpu.Describe().find(cpu.name), std::string::npos);
  EXPECT_NE(cpu.Describe().find(isa), std::string::npos);
}

TEST(Compute, ThreadsReachLibTorch) {
  const int before = torch::get_num_threads();
  SetComputeThreads(1);
  EXPECT_EQ(torch::get_num_threads(), 1);
  SetComputeThreads(0);  // at least one
  EXPECT_EQ(torch::get_num_threads(), 1);
  SetComputeThreads(2);
  EXPECT_EQ(torch::get_num_threads(), 2);
  SetComputeThreads(before);
}

}  // namespace
}  // namespace ecml::model
