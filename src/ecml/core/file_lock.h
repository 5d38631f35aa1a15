#pragma once
/// An exclusive advisory lock on a file (flock), held for the object's lifetime: processes that
/// prepare the same folder (two `ecml train` runs sharing a protocol's places) take turns.
#include <string>

namespace ecml {

class FileLock {
 public:
  /// Creates `path` when missing and blocks until the lock is ours; throws ecml::Error naming
  /// the file when it cannot be opened or locked.
  explicit FileLock(const std::string& path);
  ~FileLock();
  FileLock(const FileLock&) = delete;
  FileLock& operator=(const FileLock&) = delete;

 private:
  int fd_ = -1;
};

}  // namespace ecml
