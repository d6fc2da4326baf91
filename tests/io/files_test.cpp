#include "ratslam_io/files.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <sys/stat.h>

#include <filesystem>
#include <string>
#include <vector>

#include "test_util.hpp"

namespace ratslam::io {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;
using test::read_text;
using test::TempDir;

std::vector<std::string> entries(const std::string& dir) {
    std::vector<std::string> names;
    for (const auto& e : fs::directory_iterator(dir)) names.push_back(e.path().filename().string());
    return names;
}

TEST(Files, AtomicWriteCreatesFile) {
    TempDir dir;
    const std::string path = dir / "summary.txt";
    std::string error;
    ASSERT_TRUE(write_file_atomic(path, "hello\n", error)) << error;
    EXPECT_EQ(read_text(path), "hello\n");
    EXPECT_EQ(entries(dir.path()), std::vector<std::string>{"summary.txt"});  // no temp file
}

TEST(Files, AtomicWriteReplacesAndKeepsMode) {
    TempDir dir;
    const std::string path = dir / "map.rsm";
    std::string error;
    ASSERT_TRUE(write_file_atomic(path, std::string(100000, 'a'), error)) << error;
    ASSERT_EQ(::chmod(path.c_str(), 0640), 0);
    const std::string binary("\0\1\2\xff", 4);
    ASSERT_TRUE(write_file_atomic(path, binary, error)) << error;
    EXPECT_EQ(read_text(path), binary);
    struct stat st {};
    ASSERT_EQ(::stat(path.c_str(), &st), 0);
    EXPECT_EQ(st.st_mode & 0777, 0640u);
    EXPECT_EQ(entries(dir.path()), std::vector<std::string>{"map.rsm"});
    ASSERT_TRUE(write_file_atomic(path, "", error)) << error;
    EXPECT_EQ(read_text(path), "");
}

TEST(Files, AtomicWriteNewFileIsReadable) {
    TempDir dir;
    const std::string path = dir / "new.txt";
    std::string error;
    ASSERT_TRUE(write_file_atomic(path, "x", error)) << error;
    struct stat st {};
    ASSERT_EQ(::stat(path.c_str(), &st), 0);
    const mode_t mask = ::umask(022);
    ::umask(mask);
    EXPECT_EQ(st.st_mode & 0777, 0666u & ~mask);
}

TEST(Files, AtomicWriteRelativePath) {
    TempDir dir;
    const fs::path old = fs::current_path();
    fs::current_path(dir.path());
    std::string error;
    const bool ok = write_file_atomic("rel.txt", "relative", error);
    fs::current_path(old);
    ASSERT_TRUE(ok) << error;
    EXPECT_EQ(read_text(dir / "rel.txt"), "relative");
}

TEST(Files, AtomicWriteErrorsNameThePath) {
    TempDir dir;
    const std::string path = dir / "no_such_dir/out.txt";
    std::string error;
    EXPECT_FALSE(write_file_atomic(path, "x", error));
    EXPECT_THAT(error, HasSubstr(path));
    // The target is a directory: rename fails, nothing is left behind.
    fs::create_directory(dir / "sub");
    EXPECT_FALSE(write_file_atomic(dir / "sub", "x", error));
    EXPECT_THAT(error, HasSubstr(dir / "sub"));
    EXPECT_EQ(entries(dir.path()), std::vector<std::string>{"sub"});
}

TEST(Files, MakeDirectories) {
    TempDir dir;
    const std::string deep = dir / "a/b/c";
    std::string error;
    ASSERT_TRUE(make_directories(deep, error)) << error;
    EXPECT_TRUE(fs::is_directory(deep));
    ASSERT_TRUE(make_directories(deep, error)) << error;  // already there
    ASSERT_TRUE(write_file_atomic(dir / "a/file", "x", error)) << error;
    EXPECT_FALSE(make_directories(dir / "a/file", error));
    EXPECT_THAT(error, HasSubstr(dir / "a/file"));
    EXPECT_FALSE(make_directories(dir / "a/file/sub", error));
    EXPECT_THAT(error, HasSubstr(dir / "a/file/sub"));
    EXPECT_FALSE(make_directories("", error));
}

TEST(Files, ReadFile) {
    TempDir dir;
    std::string out;
    std::string error;
    EXPECT_FALSE(read_file(dir / "missing", out, error));
    EXPECT_THAT(error, HasSubstr(dir / "missing"));
    EXPECT_FALSE(read_file(dir.path(), out, error));
    EXPECT_THAT(error, HasSubstr("is a directory"));
    ASSERT_TRUE(write_file_atomic(dir / "f", std::string("a\0b", 3), error));
    ASSERT_TRUE(read_file(dir / "f", out, error)) << error;
    EXPECT_EQ(out, std::string("a\0b", 3));
}

}  // namespace
}  // namespace ratslam::io
