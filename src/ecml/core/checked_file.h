#pragma once
/// Corruption-proof files for models and checkpoints: magic, payload length, payload, CRC-32.
/// Written atomically (core/atomic_file.h), so a crash never leaves a half-written file under
/// the final name; the checksum is verified before use.
#include <cstdint>
#include <string>

#include "ecml/core/atomic_file.h"

namespace ecml {

/// CRC-32 (IEEE 802.3, as zlib) of `data`.
std::uint32_t Crc32(const void* data, std::size_t size, std::uint32_t crc = 0);

/// Writes [magic][u64 length][payload][u32 crc32(payload)] atomically.
void WriteCheckedFile(const std::string& path, const std::string& magic, const std::string& payload);

/// Reads a file written by WriteCheckedFile; throws ecml::Error naming the file when it is
/// missing, has another magic, is truncated, or fails its checksum.
std::string ReadCheckedFile(const std::string& path, const std::string& magic);

}  // namespace ecml
