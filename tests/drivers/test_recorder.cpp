// The dataset recorder: files in the replay format, bounded, and atomic.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "ratslam_drivers/recorder.hpp"

namespace ratslam::drivers {
namespace {

namespace fs = std::filesystem;

std::string slurp(const fs::path& p) {
    std::ifstream in(p, std::ios::binary);
    std::ostringstream s;
    s << in.rdbuf();
    return s.str();
}

class Recorder : public ::testing::Test {
protected:
    void SetUp() override {
        root = fs::temp_directory_path() /
               ("ratslam-recorder-" + std::to_string(::getpid()) + "-" +
                ::testing::UnitTest::GetInstance()->current_test_info()->name());
        fs::remove_all(root);
        fs::create_directories(root);
        frame.allocate(3, 2);
    }
    void TearDown() override { fs::remove_all(root); }
    std::size_t entries() const {
        return static_cast<std::size_t>(std::distance(fs::directory_iterator(root), fs::directory_iterator()));
    }
    fs::path root;
    GreyFrame frame;
};

TEST_F(Recorder, WritesPgmFramesAndOdometryInTheReplayFormat) {
    DatasetRecorder rec;
    std::string error;
    const std::string dir = (root / "run").string();
    ASSERT_TRUE(rec.open(dir, 3, 2, 10, error)) << error;
    for (int i = 0; i < 2; ++i) {
        frame.t = 10.0 + 0.1 * i;
        for (std::size_t k = 0; k < 6; ++k) frame.pixels[k] = static_cast<std::uint8_t>(10 * i + k);
        ASSERT_EQ(rec.add(frame, {0.5 * i, -0.25}), RecordResult::kOk) << rec.last_error();
    }
    EXPECT_FALSE(fs::exists(dir));  // nothing appears before finish
    ASSERT_TRUE(rec.finish(error)) << error;
    EXPECT_EQ(slurp(fs::path(dir) / "frames/000001.pgm"),
              std::string("P5\n3 2\n255\n") + std::string("\x0a\x0b\x0c\x0d\x0e\x0f", 6));
    EXPECT_EQ(slurp(fs::path(dir) / "odometry.csv"),
              "t,vtrans,vrot\n10,0,-0.25\n10.1,0.5,-0.25\n");
    EXPECT_EQ(entries(), 1u);  // no hidden temporary left
}

TEST_F(Recorder, WritesTheCompassWhenEveryFrameHasAHeading) {
    std::string error;
    const std::string with = (root / "with").string(), partly = (root / "partly").string();
    DatasetRecorder a, b;
    ASSERT_TRUE(a.open(with, 3, 2, 10, error)) << error;
    ASSERT_TRUE(b.open(partly, 3, 2, 10, error)) << error;
    for (int i = 0; i < 2; ++i) {
        frame.t = 10.0 + 0.1 * i;
        ASSERT_EQ(a.add(frame, {0.5, 0.0, -1.5 + i}), RecordResult::kOk) << a.last_error();
        Motion m{0.5, 0.0};
        if (i == 1) m.compass = 0.5;  // the compass answered late
        ASSERT_EQ(b.add(frame, m), RecordResult::kOk) << b.last_error();
    }
    ASSERT_TRUE(a.finish(error)) << error;
    ASSERT_TRUE(b.finish(error)) << error;
    EXPECT_EQ(slurp(fs::path(with) / "compass.csv"), "t,heading\n10,-1.5\n10.1,-0.5\n");
    EXPECT_FALSE(fs::exists(fs::path(partly) / "compass.csv")) << "a compass.csv has a row for every frame";
    EXPECT_TRUE(fs::exists(fs::path(partly) / "odometry.csv"));
}

TEST_F(Recorder, StopsAtItsBound) {
    DatasetRecorder rec;
    std::string error;
    ASSERT_TRUE(rec.open((root / "run").string(), 3, 2, 2, error)) << error;
    for (int i = 0; i < 2; ++i) {
        frame.t = i;
        ASSERT_EQ(rec.add(frame, {}), RecordResult::kOk);
    }
    frame.t = 5;
    EXPECT_EQ(rec.add(frame, {}), RecordResult::kFull);
    ASSERT_TRUE(rec.finish(error)) << error;
    EXPECT_FALSE(fs::exists(root / "run/frames/000002.pgm"));
}

TEST_F(Recorder, TimeThatDoesNotIncreaseOrAnotherSizeIsRefused) {
    DatasetRecorder rec;
    std::string error;
    ASSERT_TRUE(rec.open((root / "run").string(), 3, 2, 5, error)) << error;
    frame.t = 1.0;
    ASSERT_EQ(rec.add(frame, {}), RecordResult::kOk);
    EXPECT_EQ(rec.add(frame, {}), RecordResult::kError);
    EXPECT_NE(rec.last_error().find("does not come after"), std::string::npos) << rec.last_error();
    GreyFrame big;
    big.allocate(4, 2);
    big.t = 2.0;
    EXPECT_EQ(rec.add(big, {}), RecordResult::kError);
    EXPECT_NE(rec.last_error().find("4x2"), std::string::npos) << rec.last_error();
    EXPECT_EQ(rec.frames(), 1u);
}

TEST_F(Recorder, AnExistingDirectoryIsNeverReplaced) {
    fs::create_directories(root / "run");
    DatasetRecorder rec;
    std::string error;
    EXPECT_FALSE(rec.open((root / "run").string(), 3, 2, 5, error));
    EXPECT_NE(error.find("already exists"), std::string::npos) << error;
}

TEST_F(Recorder, AnAbandonedRecordingLeavesNothing) {
    {
        DatasetRecorder rec;
        std::string error;
        ASSERT_TRUE(rec.open((root / "run").string(), 3, 2, 5, error)) << error;
        frame.t = 1.0;
        ASSERT_EQ(rec.add(frame, {}), RecordResult::kOk);
        EXPECT_EQ(entries(), 1u);  // the hidden temporary
    }
    EXPECT_EQ(entries(), 0u);
}

}  // namespace
}  // namespace ratslam::drivers
