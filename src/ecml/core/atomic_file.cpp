#include "ecml/core/atomic_file.h"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <random>

#include "ecml/core/error.h"

namespace ecml {
namespace {
namespace fs = std::filesystem;

/// fsync of a file or folder by path; false when it cannot be opened or synced.
bool Sync(const std::string& path, bool folder) {
  const int fd = ::open(path.c_str(), folder ? O_RDONLY | O_DIRECTORY : O_WRONLY);
  if (fd < 0) return false;
  const bool ok = ::fsync(fd) == 0;
  return ::close(fd) == 0 && ok;
}

void RemoveQuietly(const std::string& path) {
  std::error_code ec;
  fs::remove(path, ec);
}

}  // namespace

std::string TemporaryPathBeside(const std::string& path) {
  const fs::path target(path);
  static thread_local std::mt19937_64 rng(std::random_device{}());
  const std::string name = "." + target.stem().string() + ".tmp" + std::to_string(::getpid()) + "-" +
                           std::to_string(rng() % 1000000000) + target.extension().string();
  return (target.has_parent_path() ? target.parent_path() / name : fs::path(name)).string();
}

void WriteAtomically(const std::string& path, const std::function<void(const std::string& temporary)>& write) {
  const fs::path target(path);
  const fs::path folder = target.has_parent_path() ? target.parent_path() : fs::path(".");
  std::error_code ec;
  if (!fs::is_directory(folder, ec)) Fail("cannot write ", path, ": folder ", folder.string(), " does not exist");
  const std::string tmp = TemporaryPathBeside(path);
  try {
    write(tmp);
    if (!fs::exists(tmp, ec)) Fail("cannot write ", path, ": the writer left no file");
    if (!Sync(tmp, false)) Fail("cannot flush ", path, " (", std::strerror(errno), "; disk full?)");
  } catch (...) {
    RemoveQuietly(tmp);
    throw;
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    const int err = errno;
    RemoveQuietly(tmp);
    Fail("cannot move ", tmp, " to ", path, ": ", std::strerror(err));
  }
  Sync(folder.string(), true);  // the rename itself is durable (best effort: not every filesystem allows it)
}

void WriteFileAtomic(const std::string& path, const std::string& bytes) {
  WriteAtomically(path, [&](const std::string& tmp) {
    const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    if (fd < 0) Fail("cannot write ", path, ": ", std::strerror(errno));
    std::size_t written = 0;
    while (written < bytes.size()) {
      const ssize_t n = ::write(fd, bytes.data() + written, bytes.size() - written);
      if (n < 0) {
        if (errno == EINTR) continue;
        const int err = errno;
        ::close(fd);
        Fail("cannot write ", path, ": ", std::strerror(err), err == ENOSPC ? " (disk full)" : "");
      }
      written += static_cast<std::size_t>(n);
    }
    if (::close(fd) != 0) Fail("cannot write ", path, ": ", std::strerror(errno));
  });
}

}  // namespace ecml
