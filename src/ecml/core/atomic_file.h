#pragma once
/// The one way ecml writes a file: atomically. The content goes to a unique temporary file in the
/// destination's folder (same extension, so writers that pick a format by it still work), which is
/// fsynced, renamed over the destination and the folder fsynced; on any failure the temporary is
/// removed and the destination keeps its old content. A crash never leaves a half-written file
/// under the final name, and two writers of one folder never share a temporary.
#include <functional>
#include <string>

namespace ecml {

/// A fresh temporary name beside `path`: FOLDER/.NAME.tmpPID-RANDOM.EXT.
std::string TemporaryPathBeside(const std::string& path);

/// Writes `path` atomically: `write(temporary)` creates the content at the temporary path it is
/// given (any writer: GDAL, OpenCV, streams). Throws ecml::Error naming `path` when the folder does
/// not exist or the write, flush or rename fails; exceptions of `write` pass through.
void WriteAtomically(const std::string& path, const std::function<void(const std::string& temporary)>& write);

/// Writes `bytes` to `path` atomically.
void WriteFileAtomic(const std::string& path, const std::string& bytes);

}  // namespace ecml
