#pragma once
/// Data-parallel training over LibTorch's c10d with the Gloo backend, with torchrun's
/// conventions (RANK, WORLD_SIZE, LOCAL_RANK, MASTER_ADDR, MASTER_PORT): rendezvous through a
/// TCPStore hosted by rank 0, state shared from rank 0, gradients summed in flat buckets. Every
/// collective is bounded by one timeout, and a peer that dies is noticed at once (its sockets
/// close), so a broken group stops with an ecml::Error instead of hanging.
///
/// c10d's headers stay in distributed.cpp: this header needs only <torch/torch.h>.
#include <torch/torch.h>

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace ecml::train {

struct DistOptions {
  int rank = 0;
  int world_size = 1;   ///< 1: a single process, no group
  int local_rank = 0;   ///< rank on this host (picks cuda:LOCAL_RANK when training on CUDA)
  std::string master_addr = "127.0.0.1";
  int master_port = 29500;
  double timeout_s = 60;  ///< any collective or rendezvous that waits longer fails

  bool distributed() const { return world_size > 1; }
};

/// torchrun's environment variables over `defaults` (unset ones keep the default); throws
/// ecml::Error naming the variable when one is not a number or out of range.
DistOptions DistOptionsFromEnvironment(const DistOptions& defaults = {});

/// Throws ecml::Error for a rank outside [0, world_size), a bad port or timeout.
void ValidateDistOptions(const DistOptions& options);

/// A TCP port that was free a moment ago on 127.0.0.1 (for local groups and tests).
int FreeTcpPort();

/// One rank's membership of the group. Construction is the rendezvous (it fails after the
/// timeout when a rank does not come). All methods are collective unless said otherwise: every
/// rank calls them in the same order. Errors (a peer gone, a timeout) throw ecml::Error naming
/// this rank and the operation.
class ProcessGroup {
 public:
  explicit ProcessGroup(const DistOptions& options);
  ~ProcessGroup();
  ProcessGroup(const ProcessGroup&) = delete;
  ProcessGroup& operator=(const ProcessGroup&) = delete;

  int rank() const { return options_.rank; }
  int size() const { return options_.world_size; }
  bool root() const { return options_.rank == 0; }

  /// Rank 0's `bytes` to every rank (through the store; up to some hundred MB).
  std::string ShareFromRoot(const std::string& key, const std::string& bytes);
  /// Rank 0's tensors copied in place into every rank's.
  void Broadcast(std::vector<torch::Tensor> tensors);
  /// Each tensor replaced by its sum over the ranks. Tensors are packed into flat buckets of at
  /// most `bucket_bytes`, all launched before the first is waited for.
  void AllReduceSum(std::vector<torch::Tensor> tensors, std::int64_t bucket_bytes = 8 << 20);
  /// The ranks other than 0 wait, without a collective, until rank 0 calls it too (rank 0 does
  /// long work alone meanwhile, e.g. validation). A rank 0 that dies or a network that fails
  /// stops the wait within the timeout; a rank 0 that is busy for hours does not.
  void WaitForRoot(const std::string& key);

 private:
  [[noreturn]] void Rethrow(const char* operation, const std::exception& e) const;
  struct Impl;
  DistOptions options_;
  std::unique_ptr<Impl> impl_;
};

}  // namespace ecml::train
