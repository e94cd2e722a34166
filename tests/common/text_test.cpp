// SPDX-License-Identifier: Apache-2.0
#include "aonav/common/text.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <iterator>

#include <filesystem>
#include <fstream>
#include <functional>
#include <string>

#include "aonav/common/errors.hpp"
#include "aonav/common/path_io.hpp"
#include "support/error_message.hpp"
#include "support/file_size_cap.hpp"

namespace aonav {
namespace {

using testing::message;

TEST(ReadTextFile, RefusesAFileLargerThanItsLimitNamingTheLimit) {
  const std::string file = (std::filesystem::temp_directory_path() / "aonav_text_limit_test.txt").string();
  std::ofstream(file) << std::string(1000, 'x');
  EXPECT_EQ(readTextFile(file, 1000, "limits.x").size(), 1000u);
  const std::string why = message([&] { readTextFile(file, 999, "limits.x"); });
  EXPECT_NE(why.find(file), std::string::npos) << why;
  EXPECT_NE(why.find("1000 bytes"), std::string::npos) << why;
  EXPECT_NE(why.find("limits.x = 999"), std::string::npos) << why;
  std::filesystem::remove(file);
}

TEST(JsonNesting, CountsBracketsOutsideStringsOnly) {
  EXPECT_NO_THROW(requireJsonNesting("[[[1]]]", "a", 3));
  EXPECT_NE(message([] { requireJsonNesting("[[[[1]]]]", "doc.json", 3); }).find("doc.json"), std::string::npos);
  // Brackets and escaped quotes inside strings do not count.
  EXPECT_NO_THROW(requireJsonNesting(R"(["[[[[\"[[[[", {"k": "{{{{"}])", "a", 2));
}

TEST(JsonNesting, ADeepPathFileIsAnErrorNotAStackOverflow) {
  const std::string deep = "{\"points\": " + std::string(100000, '[') + std::string(100000, ']') + "}";
  const std::string why = message([&] { parsePathJson(deep, "deep.json"); });
  EXPECT_NE(why.find("deep.json"), std::string::npos) << why;
  EXPECT_NE(why.find("deeper than"), std::string::npos) << why;
}

TEST(ShortPrefix, CutsLongValuesAndSaysHowLongTheyWere) {
  EXPECT_EQ(shortPrefix("short", 80), "short");
  EXPECT_EQ(shortPrefix(std::string(200, 'a'), 10), std::string(10, 'a') + "... (200 bytes)");
  // Never cuts a UTF-8 character in half: "é" is two bytes.
  const std::string cut = shortPrefix("a\xc3\xa9" + std::string(20, 'b'), 2);
  EXPECT_EQ(cut.substr(0, 1), "a");
  EXPECT_EQ(cut.substr(1, 3), "...");
}

TEST(ShortPrefix, ShowsControlBytesEscaped) {
  EXPECT_EQ(shortPrefix(std::string("2.5\0\n\x1b[2J\x7f", 10)), "2.5\\x00\\x0a\\x1b[2J\\x7f");
  EXPECT_EQ(shortPrefix(std::string(3, '\0') + "abc", 2), "\\x00\\x00... (6 bytes)");
}

using testing::FileSizeCap;

class WriteFiles : public ::testing::Test {
 protected:
  void SetUp() override {
    folder_ = std::filesystem::temp_directory_path() /
              ("aonav_text_write_test_" + std::to_string(::getpid()) + "_" +
               ::testing::UnitTest::GetInstance()->current_test_info()->name());
    std::filesystem::remove_all(folder_);
    std::filesystem::create_directories(folder_);
  }
  void TearDown() override { std::filesystem::remove_all(folder_); }
  std::string file(const std::string& name) const { return (folder_ / name).string(); }
  size_t filesInFolder() const {
    return static_cast<size_t>(std::distance(std::filesystem::directory_iterator(folder_), {}));
  }
  std::filesystem::path folder_;
};

TEST_F(WriteFiles, AtomicWriteReplacesTheWholeFileAndLeavesNoTemporary) {
  const std::string target = file("map.bt");
  writeFileAtomic(target, std::string("old\0bytes", 9));
  EXPECT_EQ(readTextFile(target), std::string("old\0bytes", 9));
  writeFileAtomic(target, "new");
  EXPECT_EQ(readTextFile(target), "new");
  EXPECT_EQ(filesInFolder(), 1u);
}

TEST_F(WriteFiles, AFailedAtomicWriteNamesTheFileKeepsTheOldContentAndRemovesItsTemporary) {
  const std::string target = file("map.bt");
  writeFileAtomic(target, "old content");
  std::string why;
  {
    const FileSizeCap cap(1000);
    why = message([&] { writeFileAtomic(target, std::string(5000, 'x')); });
  }
  EXPECT_NE(why.find(target), std::string::npos) << why;
  EXPECT_NE(why.find(std::strerror(EFBIG)), std::string::npos) << why;
  EXPECT_EQ(readTextFile(target), "old content");
  EXPECT_EQ(filesInFolder(), 1u) << "the temporary file was left behind";
}

TEST_F(WriteFiles, AnAtomicWriteIntoAMissingFolderIsANamedError) {
  const std::string target = file("no/such/folder/x.png");
  EXPECT_NE(message([&] { writeFileAtomic(target, "x"); }).find(target), std::string::npos);
}

TEST_F(WriteFiles, DurableAppendAddsTheBytesAndCreatesTheFile) {
  const std::string target = file("results.jsonl");
  appendFileDurably(target, "{\"a\":1}\n");
  appendFileDurably(target, "{\"a\":2}\n");
  EXPECT_EQ(readTextFile(target), "{\"a\":1}\n{\"a\":2}\n");
}

TEST_F(WriteFiles, AFailedAppendNamesTheFileAndLeavesNoPartialRecord) {
  const std::string target = file("results.jsonl");
  appendFileDurably(target, std::string(600, 'a') + "\n");
  std::string why;
  {
    const FileSizeCap cap(1000);  // the next 601 bytes fit only in part
    why = message([&] { appendFileDurably(target, std::string(600, 'b') + "\n"); });
  }
  EXPECT_NE(why.find(target), std::string::npos) << why;
  EXPECT_NE(why.find(std::strerror(EFBIG)), std::string::npos) << why;
  EXPECT_EQ(readTextFile(target), std::string(600, 'a') + "\n");
}

TEST_F(WriteFiles, AnAppendToAFullDeviceIsAnError) {
  if (!std::filesystem::exists("/dev/full")) GTEST_SKIP() << "no /dev/full here";
  const std::string why = message([] { appendFileDurably("/dev/full", "x\n"); });
  EXPECT_NE(why.find("/dev/full"), std::string::npos) << why;
  EXPECT_NE(why.find(std::strerror(ENOSPC)), std::string::npos) << why;
}

// Issue 27: a record file planted as a symbolic link in the output folder (to a regular file
// anywhere) is neither appended to nor cut through: both refuse, naming the link, and the file it
// points to keeps its bytes. A regular file in the folder is appended to as before (the control).
TEST_F(WriteFiles, ARecordFileThatIsASymbolicLinkIsNeitherAppendedToNorCut) {
  const std::string outside = file("outside.jsonl");
  std::ofstream(outside, std::ios::binary) << "kept\ntorn";
  const std::string link = file("results.jsonl");
  std::filesystem::create_symlink(outside, link);
  const std::string appended = message([&] { appendFileDurably(link, "{\"a\":1}\n"); });
  EXPECT_NE(appended.find(link), std::string::npos) << appended;
  EXPECT_NE(appended.find("symbolic link"), std::string::npos) << appended;
  const std::string cut = message([&] { truncateTornLastLine(link); });
  EXPECT_NE(cut.find("symbolic link"), std::string::npos) << cut;
  EXPECT_EQ(readTextFile(outside), "kept\ntorn") << "the linked file was written through the link";
  const std::string regular = file("labels.jsonl");
  appendFileDurably(regular, "{\"a\":1}\n");
  EXPECT_EQ(readTextFile(regular), "{\"a\":1}\n");
}

TEST_F(WriteFiles, ATornLastLineIsCutAwayAndCompleteLinesStay) {
  const std::string target = file("results.jsonl");
  EXPECT_EQ(truncateTornLastLine(target), 0u);  // missing
  std::ofstream(target, std::ios::binary) << "one\ntwo\nthr";
  EXPECT_EQ(truncateTornLastLine(target), 3u);
  EXPECT_EQ(readTextFile(target), "one\ntwo\n");
  EXPECT_EQ(truncateTornLastLine(target), 0u);
  EXPECT_EQ(readTextFile(target), "one\ntwo\n");
  // A torn line longer than the scan block, and a file that is nothing but a torn line.
  std::ofstream(target, std::ios::binary | std::ios::app) << std::string(10000, 'x');
  EXPECT_EQ(truncateTornLastLine(target), 10000u);
  EXPECT_EQ(readTextFile(target), "one\ntwo\n");
  std::ofstream(target, std::ios::binary | std::ios::trunc) << "no newline at all";
  EXPECT_EQ(truncateTornLastLine(target), 17u);
  EXPECT_EQ(readTextFile(target), "");
}

// Issue 27: a server's error body that was not UTF-8 ended a whole run when its row was written.
TEST(ValidUtf8, KeepsWellFormedTextAsItIs) {
  for (const std::string text : {"", "plain ASCII", "caf\xc3\xa9", "\xe6\x97\xa5\xe6\x9c\xac", "\xf0\x9f\x98\x80",
                                 "\xef\xbf\xbd", "\xf4\x8f\xbf\xbf"}) {
    EXPECT_EQ(validUtf8(text), text);
  }
}

TEST(ValidUtf8, ReplacesEveryByteOfABrokenSequence) {
  const std::string r = "\xef\xbf\xbd";  // U+FFFD
  EXPECT_EQ(validUtf8("a\xff" "b"), "a" + r + "b");
  EXPECT_EQ(validUtf8("a\xc3"), "a" + r);                      // truncated at the end
  EXPECT_EQ(validUtf8("\xc3("), r + "(");                      // a lead byte without its continuation
  EXPECT_EQ(validUtf8("\x80\xbf"), r + r);                     // stray continuation bytes
  EXPECT_EQ(validUtf8("\xc0\xaf"), r + r);                     // overlong '/'
  EXPECT_EQ(validUtf8("\xe0\x80\xaf"), r + r + r);             // overlong, three bytes
  EXPECT_EQ(validUtf8("\xed\xa0\x80"), r + r + r);             // a UTF-16 surrogate
  EXPECT_EQ(validUtf8("\xf4\x90\x80\x80"), r + r + r + r);     // past U+10FFFF
  EXPECT_EQ(validUtf8("\xf8\x88\x80\x80\x80"), r + r + r + r + r);  // five-byte forms do not exist
  EXPECT_EQ(validUtf8("ok \xe6\x97 \xe6\x97\xa5"), "ok " + r + r + " \xe6\x97\xa5");
}

}  // namespace
}  // namespace aonav
