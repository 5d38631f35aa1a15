#include "ecml/io/file_bytes.h"

#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>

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
  namespace fs = std::filesystem;
  const fs::path target(path);
  const fs::path folder = target.has_parent_path() ? target.parent_path() : fs::path(".");
  std::error_code ec;
  if (!fs::is_directory(folder, ec)) Fail("file ", path, ": folder ", folder.string(), " does not exist");
  std::random_device rd;
  const fs::path temp = folder / ("." + target.filename().string() + ".tmp" + std::to_string(getpid()) + "_" +
                                  std::to_string(rd()));
  {
    std::ofstream out(temp, std::ios::binary | std::ios::trunc);
    if (!out) Fail("file ", path, ": cannot create temporary file ", temp.string());
    out.write(static_cast<const char*>(data), static_cast<std::streamsize>(size));
    out.flush();
    if (!out) {
      out.close();
      fs::remove(temp, ec);
      Fail("file ", path, ": write failed (disk full?)");
    }
  }
  fs::rename(temp, target, ec);
  if (ec) {
    std::error_code ignored;
    fs::remove(temp, ignored);
    Fail("file ", path, ": cannot rename temporary file into place: ", ec.message());
  }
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
