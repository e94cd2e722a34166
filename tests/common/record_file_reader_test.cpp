// SPDX-License-Identifier: Apache-2.0
#include "aonav/common/record_file_reader.hpp"

#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <functional>
#include <random>
#include <string>
#include <vector>

#include "aonav/common/errors.hpp"
#include "support/error_message.hpp"
#include "support/scratch_folder.hpp"

namespace aonav {
namespace {

namespace fs = std::filesystem;

using testing::message;

class RecordFileReaderTest : public testing::ScratchFolderTest {
 protected:
  RecordFileReaderTest() : ScratchFolderTest("aonav_record_reader") {}
  std::string write(const std::string& name, const std::string& bytes) {
    const std::string file = (folder_ / name).string();
    std::ofstream(file, std::ios::binary) << bytes;
    return file;
  }
  std::vector<std::string> lines(const std::string& file, const RecordFileLimits& limits = {}) {
    RecordFileReader reader(file, limits);
    std::vector<std::string> out;
    for (std::string line; reader.next(line);) out.push_back(line);
    return out;
  }
};

TEST_F(RecordFileReaderTest, ReturnsEveryLineAndWhetherTheLastOneWasTerminated) {
  const std::string file = write("a.jsonl", "one\n\nthree\nfour");
  RecordFileReader reader(file);
  std::string line;
  ASSERT_TRUE(reader.next(line));
  EXPECT_EQ(line, "one");
  EXPECT_TRUE(reader.lineTerminated());
  ASSERT_TRUE(reader.next(line));
  EXPECT_EQ(line, "");
  ASSERT_TRUE(reader.next(line));
  EXPECT_EQ(line, "three");
  ASSERT_TRUE(reader.next(line));
  EXPECT_EQ(line, "four");
  EXPECT_FALSE(reader.lineTerminated());
  EXPECT_EQ(reader.lineNumber(), 4u);
  EXPECT_FALSE(reader.next(line));
  EXPECT_TRUE(lines(write("empty.jsonl", "")).empty());
}

// Lines of random lengths across the reader's 1 MiB chunks come back exactly as written.
TEST_F(RecordFileReaderTest, LinesAcrossChunkBoundariesAreExact) {
  std::mt19937 random(7);
  std::vector<std::string> written;
  std::string bytes;
  for (int i = 0; i < 60; ++i) {
    const size_t length = std::uniform_int_distribution<size_t>(0, 200000)(random);
    written.push_back(std::string(length, static_cast<char>('a' + i % 26)));
    bytes += written.back() + "\n";
  }
  EXPECT_EQ(lines(write("big.jsonl", bytes)), written);
}

TEST_F(RecordFileReaderTest, ALineOverTheCapIsRefusedNamingFileLineAndCap) {
  RecordFileLimits limits;
  limits.max_line_bytes = 10;
  limits.line_limit_name = "limits.line";
  EXPECT_EQ(lines(write("ok.jsonl", "0123456789\n0123456789"), limits).size(), 2u);
  const std::string file = write("long.jsonl", "short\n" + std::string(3u << 20, 'x') + "\n");
  const std::string why = message([&] { lines(file, limits); });
  EXPECT_NE(why.find(file + ": line 2"), std::string::npos) << why;
  EXPECT_NE(why.find("limits.line = 10 bytes"), std::string::npos) << why;
  // Without a final newline too.
  const std::string torn = write("torn.jsonl", std::string(11, 'x'));
  EXPECT_NE(message([&] { lines(torn, limits); }).find("line 1"), std::string::npos);
}

TEST_F(RecordFileReaderTest, AFileOverTheCapIsRefusedBeforeItIsRead) {
  RecordFileLimits limits;
  limits.max_file_bytes = 100;
  const std::string file = write("large.jsonl", std::string(101, '\n'));
  const std::string why = message([&] { RecordFileReader reader(file, limits); });
  EXPECT_NE(why.find(file + ": 101 bytes is more than the record file limit (4 GiB) = 100 bytes"),
            std::string::npos)
      << why;
}

// Found by the hostile-input campaign (issue 27 item 4): a results.jsonl linked to /dev/zero grew
// past 6 GiB and a FIFO blocked the run forever.
TEST_F(RecordFileReaderTest, AFolderAFifoOrADeviceIsRefusedAtOnceAlsoThroughALink) {
  const std::string fifo = (folder_ / "fifo").string();
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0644), 0);
  const fs::path zero = folder_ / "zero.jsonl";
  fs::create_symlink("/dev/zero", zero);
  const auto start = std::chrono::steady_clock::now();
  for (const std::string& file : {fifo, zero.string(), folder_.string(), std::string("/dev/full")}) {
    const std::string why = message([&] { RecordFileReader reader(file); });
    EXPECT_NE(why.find(file + ": not a regular file"), std::string::npos) << why;
  }
  EXPECT_LT(std::chrono::steady_clock::now() - start, std::chrono::seconds(5));
  const std::string missing = (folder_ / "missing.jsonl").string();
  EXPECT_FALSE(recordFileExists(missing));
  EXPECT_TRUE(recordFileExists(fifo));
  EXPECT_NE(message([&] { RecordFileReader reader(missing); }).find(missing + ": cannot open"),
            std::string::npos);
}

}  // namespace
}  // namespace aonav
