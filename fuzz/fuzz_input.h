#pragma once
/// The fuzz input as a file: the readers take paths (as users give them), so each input is
/// written to a per-process file with the reader's extension. Only ecml::Error may escape a
/// reader; anything else (another exception, a crash, a sanitizer report) is a finding.
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <fstream>
#include <string>

#include "ecml/core/error.h"

namespace ecml::fuzz {

inline std::string InputFile(const uint8_t* data, size_t size, const std::string& extension) {
  const std::string path = "/tmp/ecml-fuzz-" + std::to_string(::getpid()) + extension;
  std::ofstream(path, std::ios::binary | std::ios::trunc).write(reinterpret_cast<const char*>(data),
                                                                static_cast<std::streamsize>(size));
  return path;
}

/// Runs fn(path); an ecml::Error is the reader refusing the input, which is fine.
template <typename Fn>
int Read(const uint8_t* data, size_t size, const std::string& extension, Fn&& fn) {
  const std::string path = InputFile(data, size, extension);
  try {
    fn(path);
  } catch (const Error&) {
  }
  return 0;
}

}  // namespace ecml::fuzz
