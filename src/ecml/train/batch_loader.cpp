#include "ecml/train/batch_loader.h"

#include "ecml/core/error.h"

namespace ecml::train {

BatchLoader::BatchLoader(std::function<Batch(std::int64_t)> make, std::int64_t first, std::int64_t end, int prefetch)
    : make_(std::move(make)), next_(first), end_(end), prefetch_(static_cast<std::size_t>(std::max(1, prefetch))) {
  thread_ = std::thread([this] { Run(); });
}

BatchLoader::~BatchLoader() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_ = true;
  }
  changed_.notify_all();
  thread_.join();
}

void BatchLoader::Run() {
  try {
    for (;;) {
      std::int64_t step = 0;
      {
        std::unique_lock<std::mutex> lock(mutex_);
        changed_.wait(lock, [this] { return stop_ || ready_.size() < prefetch_; });
        if (stop_ || next_ >= end_) break;
        step = next_++;
      }
      Batch batch = make_(step);
      {
        std::lock_guard<std::mutex> lock(mutex_);
        ready_.push_back(std::move(batch));
      }
      changed_.notify_all();
    }
  } catch (...) {
    std::lock_guard<std::mutex> lock(mutex_);
    error_ = std::current_exception();
  }
  {
    std::lock_guard<std::mutex> lock(mutex_);
    done_ = true;
  }
  changed_.notify_all();
}

Batch BatchLoader::Next() {
  std::unique_lock<std::mutex> lock(mutex_);
  changed_.wait(lock, [this] { return !ready_.empty() || done_; });
  if (ready_.empty()) {
    if (error_) std::rethrow_exception(error_);
    Fail("batch loader: no batch left (the run has ", end_, " steps)");
  }
  Batch batch = std::move(ready_.front());
  ready_.pop_front();
  lock.unlock();
  changed_.notify_all();
  return batch;
}

}  // namespace ecml::train
