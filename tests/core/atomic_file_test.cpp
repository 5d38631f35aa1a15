/// The one atomic writer: content lands whole or not at all, temporaries never stay behind, and a
/// failing writer leaves the old file as it was.
#include "ecml/core/atomic_file.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <thread>
#include <vector>

#include "ecml/core/error.h"
#include "testing.h"

namespace ecml {
namespace {
namespace fs = std::filesystem;

std::string Read(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

int FilesIn(const std::string& dir) {
  int n = 0;
  for (const auto& e : fs::directory_iterator(dir)) n += e.is_regular_file();
  return n;
}

TEST(AtomicFile, WritesWholeFilesAndLeavesNoTemporary) {
  testing::TempDir dir;
  const std::string path = dir.file("table.md");
  WriteFileAtomic(path, "first\n");
  WriteFileAtomic(path, "second\n");
  EXPECT_EQ(Read(path), "second\n");
  // Any writer, given the temporary's path (which keeps the extension, for format sniffing).
  WriteAtomically(dir.file("image.png"), [&](const std::string& tmp) {
    EXPECT_EQ(fs::path(tmp).parent_path(), dir.path());
    EXPECT_EQ(fs::path(tmp).extension(), ".png");
    std::ofstream(tmp, std::ios::binary) << "png bytes";
  });
  EXPECT_EQ(Read(dir.file("image.png")), "png bytes");
  EXPECT_EQ(FilesIn(dir.path().string()), 2);
}

TEST(AtomicFile, AFailingWriterLeavesTheOldFileAndNoTemporary) {
  testing::TempDir dir;
  const std::string path = dir.file("model.ecml");
  WriteFileAtomic(path, "good");
  EXPECT_THROW(WriteAtomically(path,
                               [](const std::string& tmp) {
                                 std::ofstream(tmp) << "half";
                                 throw std::runtime_error("disk full");
                               }),
               std::runtime_error);
  EXPECT_EQ(Read(path), "good");
  EXPECT_EQ(FilesIn(dir.path().string()), 1);
  // A writer that writes nothing is an error too, and so is a missing folder.
  EXPECT_THROW(WriteAtomically(path, [](const std::string&) {}), Error);
  EXPECT_EQ(Read(path), "good");
  try {
    WriteFileAtomic(dir.file("no/such/folder/x.txt"), "x");
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("does not exist"), std::string::npos) << e.what();
  }
}

TEST(AtomicFile, ConcurrentWritersOfOneFolderNeverShareATemporary) {
  testing::TempDir dir;
  std::vector<std::thread> threads;
  for (int t = 0; t < 4; ++t)
    threads.emplace_back([&, t] {
      for (int i = 0; i < 50; ++i) WriteFileAtomic(dir.file("f" + std::to_string(t) + ".tif"), std::string(1000, 'a' + t));
    });
  for (auto& t : threads) t.join();
  for (int t = 0; t < 4; ++t) EXPECT_EQ(Read(dir.file("f" + std::to_string(t) + ".tif")), std::string(1000, 'a' + t));
  EXPECT_EQ(FilesIn(dir.path().string()), 4);
}

}  // namespace
}  // namespace ecml
