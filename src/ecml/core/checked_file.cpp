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
