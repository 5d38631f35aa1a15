#pragma once
/// BatchLoader: a background thread that prepares the batches of steps first, first + 1, ...
/// (reading scans, rendering BEVs, cropping and augmenting tiles) while the current one trains.
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <exception>
#include <functional>
#include <mutex>
#include <thread>

#include "ecml/train/example.h"

namespace ecml::train {

class BatchLoader {
 public:
  /// Calls make(step) for step = first .. end - 1 in order, keeping at most `prefetch` ready.
  BatchLoader(std::function<Batch(std::int64_t)> make, std::int64_t first, std::int64_t end, int prefetch = 2);
  ~BatchLoader();
  BatchLoader(const BatchLoader&) = delete;
  BatchLoader& operator=(const BatchLoader&) = delete;

  /// The next batch in step order (blocks while it is being made); rethrows the loader's error.
  Batch Next();

 private:
  void Run();
  std::function<Batch(std::int64_t)> make_;
  std::int64_t next_, end_;
  std::size_t prefetch_;
  std::mutex mutex_;
  std::condition_variable changed_;
  std::deque<Batch> ready_;
  std::exception_ptr error_;
  bool stop_ = false, done_ = false;
  std::thread thread_;
};

}  // namespace ecml::train
