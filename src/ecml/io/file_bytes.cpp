#include "ecml/io/file_bytes.h"

#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>

#include "ecml/core/atomic_file.h"
#include "ecml/core/error.h"

namespace ecml::io::detail {

std::vector<std::uint8_t> ReadFileBytes(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) Fail("file ", path, ": does not exist");
  if (std::filesystem::is_directory(path, ec)) Fail("file ", path, ": is a directory, not a file");
  std::ifstream in(path, std::ios::binary);
  if (!in) Fail("file ", path, ": cannot be opened for reading");
  in.seekg(0, std::ios::end);
  const std::streamoff size = in.tellg();
  if (size < 0) Fail("file ", path, ": cannot determine its size");
  if (size == 0) Fail("file ", path, ": is empty");
  in.seekg(0, std::ios::beg);
  std::vector<std::uint8_t> bytes(static_cast<std::size_t>(size));
  in.read(reinterpret_cast<char*>(bytes.data()), size);
  if (in.gcount() != size) Fail("file ", path, ": read failed after ", in.gcount(), " of ", size, " bytes");
  return bytes;
}

void WriteFileAtomically(const std::string& path, const void* data, std::size_t size) {
  WriteFileAtomic(path, std::string(static_cast<const char*>(data), size));
}

CloudBuilder::CloudBuilder(std::size_t expected, bool has_intensity) {
  cloud_.points.reserve(expected);
  cloud_.has_intensity = has_intensity;
}

std::string Lower(std::string s) {
  for (char& c : s)
    if (c >= 'A' && c <= 'Z') c = static_cast<char>(c - 'A' + 'a');
  return s;
}

}  // namespace ecml::io::detail
