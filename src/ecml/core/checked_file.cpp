#include "ecml/core/checked_file.h"

#include <fcntl.h>
#include <unistd.h>

#include <array>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>

#include "ecml/core/error.h"

namespace ecml {
namespace {

std::array<std::uint32_t, 256> MakeCrcTable() {
  std::array<std::uint32_t, 256> table{};
  for (std::uint32_t i = 0; i < 256; ++i) {
    std::uint32_t c = i;
    for (int k = 0; k < 8; ++k) c = (c & 1u) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
    table[i] = c;
  }
  return table;
}

void AppendLe(std::string& out, std::uint64_t value, int bytes) {
  for (int i = 0; i < bytes; ++i) out.push_back(static_cast<char>((value >> (8 * i)) & 0xFFu));
}

std::uint64_t ReadLe(const std::string& in, std::size_t at, int bytes) {
  std::uint64_t value = 0;
  for (int i = 0; i < bytes; ++i)
    value |= static_cast<std::uint64_t>(static_cast<unsigned char>(in[at + static_cast<std::size_t>(i)])) << (8 * i);
  return value;
}

}  // namespace

std::uint32_t Crc32(const void* data, std::size_t size, std::uint32_t crc) {
  static const auto table = MakeCrcTable();
  const auto* p = static_cast<const unsigned char*>(data);
  crc = ~crc;
  for (std::size_t i = 0; i < size; ++i) crc = table[(crc ^ p[i]) & 0xFFu] ^ (crc >> 8);
  return ~crc;
}

void WriteFileAtomic(const std::string& path, const std::string& bytes) {
  const std::filesystem::path target(path);
  if (target.has_parent_path() && !std::filesystem::is_directory(target.parent_path()))
    Fail("cannot write ", path, ": folder ", target.parent_path().string(), " does not exist");
  const std::string tmp = path + ".tmp." + std::to_string(getpid());
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  if (fd < 0) Fail("cannot write ", tmp, ": ", std::strerror(errno));
  std::size_t written = 0;
  while (written < bytes.size()) {
    const ssize_t n = ::write(fd, bytes.data() + written, bytes.size() - written);
    if (n < 0) {
      if (errno == EINTR) continue;
      const int err = errno;
      ::close(fd);
      std::remove(tmp.c_str());
      Fail("cannot write ", tmp, ": ", std::strerror(err));
    }
    written += static_cast<std::size_t>(n);
  }
  if (::fsync(fd) != 0 || ::close(fd) != 0) {
    std::remove(tmp.c_str());
    Fail("cannot flush ", tmp, ": ", std::strerror(errno));
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    const int err = errno;
    std::remove(tmp.c_str());
    Fail("cannot rename ", tmp, " to ", path, ": ", std::strerror(err));
  }
}

void WriteCheckedFile(const std::string& path, const std::string& magic, const std::string& payload) {
  std::string out = magic;
  AppendLe(out, payload.size(), 8);
  out += payload;
  AppendLe(out, Crc32(payload.data(), payload.size()), 4);
  WriteFileAtomic(path, out);
}

std::string ReadCheckedFile(const std::string& path, const std::string& magic) {
  std::ifstream in(path, std::ios::binary);
  if (!in) Fail("cannot open ", path, ": ", std::strerror(errno));
  const std::string all((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (all.size() < magic.size() || all.compare(0, magic.size(), magic) != 0)
    Fail(path, ": not an ecml file of this kind (expected magic '", magic, "')");
  const std::size_t header = magic.size() + 8;
  if (all.size() < header + 4) Fail(path, ": truncated (", all.size(), " bytes)");
  const std::uint64_t length = ReadLe(all, magic.size(), 8);
  if (length != all.size() - header - 4)
    Fail(path, ": truncated or padded (header says ", length, " payload bytes, file holds ",
         all.size() - header - 4, ")");
  std::string payload = all.substr(header, static_cast<std::size_t>(length));
  const auto stored = static_cast<std::uint32_t>(ReadLe(all, header + static_cast<std::size_t>(length), 4));
  if (Crc32(payload.data(), payload.size()) != stored)
    Fail(path, ": checksum mismatch (the file is corrupted)");
  return payload;
}

}  // namespace ecml
