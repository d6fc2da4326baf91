#include "ratslam_io/dataset.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <sstream>
#include <string>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "test_util.hpp"

namespace ratslam::io {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;
using test::TempDir;
using test::write_text;

// A grey test pattern that differs per frame.
cv::Mat pattern(int w, int h, int i) {
    cv::Mat m(h, w, CV_8UC1);
    for (int y = 0; y < h; ++y) {
        for (int x = 0; x < w; ++x) m.at<std::uint8_t>(y, x) = static_cast<std::uint8_t>((x * 7 + y * 13 + i * 29) & 255);
    }
    return m;
}

// A smooth pattern that survives JPEG compression.
cv::Mat smooth(int w, int h, int i) {
    cv::Mat m(h, w, CV_8UC1);
    for (int y = 0; y < h; ++y) {
        for (int x = 0; x < w; ++x) {
            const double v = 128 + 90 * std::sin(x / 9.0 + i * 0.7) * std::cos(y / 7.0);
            m.at<std::uint8_t>(y, x) = static_cast<std::uint8_t>(std::lround(v));
        }
    }
    return m;
}

std::string frame_name(int i, const char* ext) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%06d%s", i, ext);
    return buf;
}

double t_of(int i) { return 0.1 * i + 0.05; }

std::string odometry_text(int n) {
    std::ostringstream os;
    os.precision(17);
    os << "t,vtrans,vrot\n";
    for (int i = 0; i < n; ++i) os << t_of(i) << ',' << 0.5 * i << ',' << -0.01 * i << '\n';
    return os.str();
}

std::string groundtruth_text(int n) {
    std::ostringstream os;
    os.precision(17);
    os << "t,x,y,th\n";
    for (int i = 0; i < n; ++i) os << t_of(i) << ',' << i << ',' << 2 * i << ',' << 0.1 * i << '\n';
    return os.str();
}

// Writes a dataset of n frames w x h into dir.
void make_dataset(const TempDir& dir, int n, int w, int h, const char* ext = ".pgm",
                  bool groundtruth = false) {
    fs::create_directories(dir / "frames");
    for (int i = 0; i < n; ++i) {
        ASSERT_TRUE(cv::imwrite(dir / ("frames/" + frame_name(i, ext)), pattern(w, h, i)));
    }
    write_text(dir / "odometry.csv", odometry_text(n));
    if (groundtruth) write_text(dir / "groundtruth.csv", groundtruth_text(n));
}

std::string open_error(const std::string& path) {
    DatasetReader reader;
    std::string error;
    EXPECT_FALSE(reader.open(path, error)) << path;
    EXPECT_FALSE(reader.is_open());
    return error;
}

bool equal_pixels(const Frame& f, const cv::Mat& m) {
    if (f.width != m.cols || f.height != m.rows) return false;
    for (int y = 0; y < m.rows; ++y) {
        for (int x = 0; x < m.cols; ++x) {
            if (f.pixels[static_cast<std::size_t>(y * m.cols + x)] != m.at<std::uint8_t>(y, x)) return false;
        }
    }
    return true;
}

double mean_abs_diff(const Frame& f, const cv::Mat& m) {
    double sum = 0;
    for (int y = 0; y < m.rows; ++y) {
        for (int x = 0; x < m.cols; ++x) {
            sum += std::abs(f.pixels[static_cast<std::size_t>(y * m.cols + x)] - m.at<std::uint8_t>(y, x));
        }
    }
    return sum / (m.rows * m.cols);
}

void expect_reads_exactly(const char* ext) {
    TempDir dir;
    make_dataset(dir, 5, 40, 30, ext, true);
    DatasetReader reader;
    std::string error;
    ASSERT_TRUE(reader.open(dir.path(), error)) << error;
    EXPECT_FALSE(reader.is_video());
    EXPECT_EQ(reader.size(), 5u);
    EXPECT_EQ(reader.width(), 40);
    EXPECT_EQ(reader.height(), 30);
    EXPECT_TRUE(reader.has_groundtruth());
    ASSERT_EQ(reader.groundtruth().size(), 5u);
    EXPECT_DOUBLE_EQ(reader.groundtruth()[3].y, 6.0);
    EXPECT_EQ(reader.frame_path(2), dir / ("frames/" + frame_name(2, ext)));
    Frame f;
    const std::uint8_t* data = nullptr;
    for (int i = 0; i < 5; ++i) {
        ASSERT_TRUE(reader.next(f, error)) << error;
        EXPECT_TRUE(error.empty());
        EXPECT_EQ(f.index, static_cast<std::size_t>(i));
        EXPECT_DOUBLE_EQ(f.t, t_of(i));
        EXPECT_DOUBLE_EQ(f.vtrans, 0.5 * i);
        EXPECT_DOUBLE_EQ(f.vrot, -0.01 * i);
        ASSERT_EQ(f.pixels.size(), 40u * 30u);
        EXPECT_TRUE(equal_pixels(f, pattern(40, 30, i))) << "frame " << i;
        if (i == 0) data = f.pixels.data();
        EXPECT_EQ(f.pixels.data(), data) << "the pixel buffer was reallocated";
    }
    EXPECT_FALSE(reader.next(f, error));
    EXPECT_TRUE(error.empty()) << error;
    EXPECT_FALSE(reader.next(f, error));
    EXPECT_TRUE(error.empty()) << error;

    ASSERT_TRUE(reader.rewind(error)) << error;
    ASSERT_TRUE(reader.next(f, error)) << error;
    EXPECT_EQ(f.index, 0u);
    EXPECT_TRUE(equal_pixels(f, pattern(40, 30, 0)));
}

TEST(Dataset, ReadsPgmExactly) { expect_reads_exactly(".pgm"); }
TEST(Dataset, ReadsPngExactly) { expect_reads_exactly(".png"); }

TEST(Dataset, MixedExtensionsAndIgnoredFiles) {
    TempDir dir;
    make_dataset(dir, 3, 8, 6);
    fs::remove(dir / "frames/000001.pgm");
    ASSERT_TRUE(cv::imwrite(dir / "frames/000001.png", pattern(8, 6, 1)));
    write_text(dir / "frames/.hidden.png", "junk");
    write_text(dir / "frames/notes.txt", "not a frame");
    write_text(dir / "SOURCE.md", "test");
    fs::create_directory(dir / "frames/000003.png");  // a directory is not a frame
    DatasetReader reader;
    std::string error;
    ASSERT_TRUE(reader.open(dir.path(), error)) << error;
    EXPECT_FALSE(reader.has_groundtruth());
    Frame f;
    for (int i = 0; i < 3; ++i) {
        ASSERT_TRUE(reader.next(f, error)) << error;
        EXPECT_TRUE(equal_pixels(f, pattern(8, 6, i)));
    }
}

TEST(Dataset, ColourPngIsConvertedToGrey) {
    TempDir dir;
    fs::create_directories(dir / "frames");
    cv::Mat colour(10, 12, CV_8UC3);
    for (int y = 0; y < 10; ++y) {
        for (int x = 0; x < 12; ++x) {
            colour.at<cv::Vec3b>(y, x) = cv::Vec3b(static_cast<std::uint8_t>(x * 20),
                                                   static_cast<std::uint8_t>(y * 25),
                                                   static_cast<std::uint8_t>(255 - x * 10));
        }
    }
    ASSERT_TRUE(cv::imwrite(dir / "frames/000000.png", colour));
    write_text(dir / "odometry.csv", odometry_text(1));
    cv::Mat expected;
    cv::cvtColor(colour, expected, cv::COLOR_BGR2GRAY);
    DatasetReader reader;
    std::string error;
    ASSERT_TRUE(reader.open(dir.path(), error)) << error;
    Frame f;
    ASSERT_TRUE(reader.next(f, error)) << error;
    ASSERT_EQ(f.width, 12);
    ASSERT_EQ(f.height, 10);
    ASSERT_EQ(f.pixels.size(), 120u);
    EXPECT_LE(mean_abs_diff(f, expected), 1.0);
    for (int y = 0; y < 10; ++y) {
        for (int x = 0; x < 12; ++x) {
            EXPECT_NEAR(f.pixels[static_cast<std::size_t>(y * 12 + x)], expected.at<std::uint8_t>(y, x), 2);
        }
    }
}

TEST(Dataset, SixteenBitPngIsConvertedTo8Bit) {
    TempDir dir;
    fs::create_directories(dir / "frames");
    cv::Mat deep(4, 5, CV_16UC1);
    for (int y = 0; y < 4; ++y) {
        for (int x = 0; x < 5; ++x) deep.at<std::uint16_t>(y, x) = static_cast<std::uint16_t>((x * 50 + y * 3) * 256 + 128);
    }
    ASSERT_TRUE(cv::imwrite(dir / "frames/000000.png", deep));
    write_text(dir / "odometry.csv", odometry_text(1));
    DatasetReader reader;
    std::string error;
    ASSERT_TRUE(reader.open(dir.path(), error)) << error;
    Frame f;
    ASSERT_TRUE(reader.next(f, error)) << error;
    for (int y = 0; y < 4; ++y) {
        for (int x = 0; x < 5; ++x) {
            EXPECT_NEAR(f.pixels[static_cast<std::size_t>(y * 5 + x)], x * 50 + y * 3, 1) << x << "," << y;
        }
    }
}

TEST(DatasetErrors, MissingFrameIsNamed) {
    TempDir dir;
    make_dataset(dir, 5, 8, 6);
    fs::remove(dir / "frames/000002.pgm");
    const std::string error = open_error(dir.path());
    EXPECT_THAT(error, HasSubstr(dir / "frames/000002.pgm"));
    EXPECT_THAT(error, HasSubstr("missing frame"));
}

TEST(DatasetErrors, MissingLastFrameIsNamed) {
    TempDir dir;
    make_dataset(dir, 5, 8, 6, ".png");
    fs::remove(dir / "frames/000004.png");
    const std::string error = open_error(dir.path());
    EXPECT_THAT(error, HasSubstr(dir / "frames/000004.png"));
    EXPECT_THAT(error, HasSubstr("missing frame"));
}

TEST(DatasetErrors, MoreFramesThanOdometryRows) {
    TempDir dir;
    make_dataset(dir, 5, 8, 6);
    write_text(dir / "odometry.csv", odometry_text(4));
    const std::string error = open_error(dir.path());
    EXPECT_THAT(error, HasSubstr("5 frames but"));
    EXPECT_THAT(error, HasSubstr("has 4 rows"));
    EXPECT_THAT(error, HasSubstr("000004.pgm"));
}

TEST(DatasetErrors, TwoFilesForOneFrame) {
    TempDir dir;
    make_dataset(dir, 3, 8, 6);
    ASSERT_TRUE(cv::imwrite(dir / "frames/000001.png", pattern(8, 6, 1)));
    const std::string error = open_error(dir.path());
    EXPECT_THAT(error, HasSubstr("two files for frame 1"));
}

TEST(DatasetErrors, BadFrameName) {
    TempDir dir;
    make_dataset(dir, 3, 8, 6);
    ASSERT_TRUE(cv::imwrite(dir / "frames/0000001.pgm", pattern(8, 6, 1)));
    EXPECT_THAT(open_error(dir.path()), HasSubstr(dir / "frames/0000001.pgm"));
    fs::remove(dir / "frames/0000001.pgm");
    ASSERT_TRUE(cv::imwrite(dir / "frames/frame1.pgm", pattern(8, 6, 1)));
    EXPECT_THAT(open_error(dir.path()), HasSubstr(dir / "frames/frame1.pgm"));
}

TEST(DatasetErrors, FrameOfAnotherSize) {
    TempDir dir;
    make_dataset(dir, 4, 40, 30);
    ASSERT_TRUE(cv::imwrite(dir / "frames/000002.pgm", pattern(41, 30, 2)));
    DatasetReader reader;
    std::string error;
    ASSERT_TRUE(reader.open(dir.path(), error)) << error;
    Frame f;
    ASSERT_TRUE(reader.next(f, error)) << error;
    ASSERT_TRUE(reader.next(f, error)) << error;
    EXPECT_FALSE(reader.next(f, error));
    EXPECT_THAT(error, HasSubstr(dir / "frames/000002.pgm"));
    EXPECT_THAT(error, HasSubstr("41x30"));
    EXPECT_THAT(error, HasSubstr("40x30"));
}

TEST(DatasetErrors, CorruptImage) {
    TempDir dir;
    make_dataset(dir, 3, 8, 6, ".png");
    write_text(dir / "frames/000001.png", "\x89PNG\r\n\x1a\n this is not really a png");
    DatasetReader reader;
    std::string error;
    ASSERT_TRUE(reader.open(dir.path(), error)) << error;
    Frame f;
    ASSERT_TRUE(reader.next(f, error)) << error;
    EXPECT_FALSE(reader.next(f, error));
    EXPECT_THAT(error, HasSubstr(dir / "frames/000001.png"));
    EXPECT_THAT(error, HasSubstr("corrupt"));

    write_text(dir / "frames/000000.png", "");  // the first frame: refused at open
    const std::string e0 = open_error(dir.path());
    EXPECT_THAT(e0, HasSubstr(dir / "frames/000000.png"));
}

TEST(DatasetErrors, MalformedOdometryLine) {
    TempDir dir;
    make_dataset(dir, 3, 8, 6);
    write_text(dir / "odometry.csv", "t,vtrans,vrot\n0,0,0\n0.1,1,0\n0.2,x,0\n");
    EXPECT_EQ(open_error(dir.path()), dir / "odometry.csv" + ":4: expected 3 numbers, got '0.2,x,0'");
}

TEST(DatasetErrors, WrongOdometryHeader) {
    TempDir dir;
    make_dataset(dir, 3, 8, 6);
    write_text(dir / "odometry.csv", "time,vtrans,vrot\n0,0,0\n0.1,1,0\n0.2,1,0\n");
    EXPECT_EQ(open_error(dir.path()),
              dir / "odometry.csv" + ":1: expected the header 't,vtrans,vrot', got 'time,vtrans,vrot'");
}

TEST(DatasetErrors, NonIncreasingTime) {
    TempDir dir;
    make_dataset(dir, 3, 8, 6);
    write_text(dir / "odometry.csv", "t,vtrans,vrot\n0,0,0\n0.2,1,0\n0.2,1,0\n");
    const std::string error = open_error(dir.path());
    EXPECT_THAT(error, HasSubstr(dir / "odometry.csv" + ":4: t 0.20000000000000001 is not greater"));
}

TEST(DatasetErrors, GroundtruthProblems) {
    TempDir dir;
    make_dataset(dir, 3, 8, 6, ".pgm", true);
    write_text(dir / "groundtruth.csv", groundtruth_text(2));
    std::string error = open_error(dir.path());
    EXPECT_THAT(error, HasSubstr(dir / "groundtruth.csv"));
    EXPECT_THAT(error, HasSubstr("2 rows"));
    EXPECT_THAT(error, HasSubstr("has 3"));

    write_text(dir / "groundtruth.csv", "t,x,y,th\n0.05,0,0,0\n0.15,0,0,0\n0.26,0,0,0\n");
    error = open_error(dir.path());
    EXPECT_THAT(error, HasSubstr(dir / "groundtruth.csv" + ":4: t 0.26000000000000001 differs"));

    write_text(dir / "groundtruth.csv", "t,x,y\n");
    EXPECT_THAT(open_error(dir.path()), HasSubstr(dir / "groundtruth.csv" + ":1: expected the header"));
}

TEST(Dataset, ACompassGivesEachFrameItsHeadingWrappedAndNoneWithoutIt) {
    TempDir dir;
    make_dataset(dir, 3, 8, 6, ".pgm", true);
    DatasetReader reader;
    std::string error;
    Frame f;
    ASSERT_TRUE(reader.open(dir.path(), error)) << error;
    ASSERT_TRUE(reader.next(f, error)) << error;
    EXPECT_TRUE(std::isnan(f.compass)) << "no compass.csv, no heading";
    // t as the odometry's (0.05 + 0.1 i); 4 rad wraps to 4 - 2 pi.
    write_text(dir / "compass.csv", "t,heading\n0.05,0.5\n0.15,-3\n0.25,4\n");
    ASSERT_TRUE(reader.open(dir.path(), error)) << error;
    const double expected[] = {0.5, -3.0, 4.0 - 2.0 * 3.141592653589793};
    for (double h : expected) {
        ASSERT_TRUE(reader.next(f, error)) << error;
        EXPECT_NEAR(f.compass, h, 1e-12);
    }
}

TEST(DatasetErrors, CompassProblems) {
    TempDir dir;
    make_dataset(dir, 3, 8, 6, ".pgm", true);
    write_text(dir / "compass.csv", "t,heading\n0.05,0\n0.15,0\n");
    std::string error = open_error(dir.path());
    EXPECT_THAT(error, HasSubstr(dir / "compass.csv" + ": 2 rows but"));
    EXPECT_THAT(error, HasSubstr("has 3"));
    write_text(dir / "compass.csv", "t,heading\n0.05,0\n0.15,0\n0.26,0\n");
    EXPECT_THAT(open_error(dir.path()), HasSubstr(dir / "compass.csv" + ":4: t 0.26000000000000001 differs"));
    write_text(dir / "compass.csv", "t,heading\n0.05,0\n0.15,nan\n0.25,0\n");
    EXPECT_THAT(open_error(dir.path()), HasSubstr(dir / "compass.csv" + ":3:"));
    write_text(dir / "compass.csv", "t,th\n");
    EXPECT_THAT(open_error(dir.path()), HasSubstr(dir / "compass.csv" + ":1: expected the header"));
}

TEST(Dataset, OdometryGapsMarkTheirFrames) {
    TempDir dir;
    make_dataset(dir, 6, 8, 6);
    write_text(dir / "odometry_gaps.csv", "frame\n2\n5\n");
    DatasetReader reader;
    std::string error;
    ASSERT_TRUE(reader.open(dir.path(), error)) << error;
    EXPECT_EQ(reader.odometry_gaps(), (std::vector<std::size_t>{2, 5}));
    Frame f;
    std::vector<bool> gap;
    while (reader.next(f, error)) gap.push_back(f.odometry_gap);
    ASSERT_TRUE(error.empty()) << error;
    EXPECT_EQ(gap, (std::vector<bool>{false, false, true, false, false, true}));
    // Without the file no frame is a gap.
    fs::remove(dir / "odometry_gaps.csv");
    ASSERT_TRUE(reader.open(dir.path(), error)) << error;
    while (reader.next(f, error)) EXPECT_FALSE(f.odometry_gap) << f.index;
}

TEST(DatasetErrors, OdometryGapProblemsAreNamed) {
    TempDir dir;
    make_dataset(dir, 4, 8, 6);
    const std::string gaps = dir / "odometry_gaps.csv";
    write_text(gaps, "frame\n0\n");  // frame 0 has no motion to lose
    EXPECT_THAT(open_error(dir.path()), HasSubstr(gaps + ":2: frame 0 is not a frame number 1..3"));
    write_text(gaps, "frame\n1\n4\n");
    EXPECT_THAT(open_error(dir.path()), HasSubstr(gaps + ":3: frame 4 is not a frame number 1..3"));
    write_text(gaps, "frame\n1.5\n");
    EXPECT_THAT(open_error(dir.path()), HasSubstr(gaps + ":2: frame 1.5 is not"));
    write_text(gaps, "frame\n2\n2\n");
    EXPECT_THAT(open_error(dir.path()), HasSubstr(gaps + ":3: frame 2 does not follow frame 2"));
    write_text(gaps, "gap\n2\n");
    EXPECT_THAT(open_error(dir.path()), HasSubstr(gaps + ":1: expected the header"));
}

TEST(DatasetErrors, NotADataset) {
    TempDir dir;
    EXPECT_THAT(open_error(dir / "nowhere"), HasSubstr(dir / "nowhere"));
    EXPECT_THAT(open_error(dir.path()), HasSubstr("no odometry.csv"));
    write_text(dir / "odometry.csv", odometry_text(2));
    EXPECT_THAT(open_error(dir.path()), HasSubstr("no frames/ directory"));
    write_text(dir / "odometry.csv", "t,vtrans,vrot\n");
    EXPECT_THAT(open_error(dir.path()), HasSubstr("no rows"));
}

TEST(Dataset, ReadGroundtruth) {
    TempDir dir;
    write_text(dir / "groundtruth.csv", groundtruth_text(4));
    std::vector<Pose> poses;
    std::string error;
    ASSERT_TRUE(read_groundtruth(dir.path(), poses, error)) << error;
    ASSERT_EQ(poses.size(), 4u);
    EXPECT_DOUBLE_EQ(poses[3].x, 3.0);
    EXPECT_DOUBLE_EQ(poses[3].th, 0.1 * 3);
    ASSERT_TRUE(read_groundtruth(dir / "groundtruth.csv", poses, error)) << error;
    EXPECT_EQ(poses.size(), 4u);
    EXPECT_FALSE(read_groundtruth(dir / "sub", poses, error));
}

// Writes an MJPG video of n smooth frames.
bool write_video(const std::string& path, int n, int w, int h) {
    cv::VideoWriter writer(path, cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), 10.0, cv::Size(w, h), true);
    if (!writer.isOpened()) return false;
    for (int i = 0; i < n; ++i) {
        cv::Mat bgr;
        cv::cvtColor(smooth(w, h, i), bgr, cv::COLOR_GRAY2BGR);
        writer.write(bgr);
    }
    writer.release();
    return true;
}

TEST(Video, ReadsMjpgAviWithRouteCsv) {
    TempDir dir;
    ASSERT_TRUE(write_video(dir / "route.avi", 8, 64, 48));
    write_text(dir / "route.csv", odometry_text(8));
    DatasetReader reader;
    std::string error;
    ASSERT_TRUE(reader.open(dir / "route.avi", error)) << error;
    EXPECT_TRUE(reader.is_video());
    EXPECT_EQ(reader.odometry_path(), dir / "route.csv");
    EXPECT_EQ(reader.size(), 8u);
    EXPECT_EQ(reader.width(), 64);
    EXPECT_EQ(reader.height(), 48);
    EXPECT_EQ(reader.frame_path(0), "");
    Frame f;
    for (int round = 0; round < 2; ++round) {
        for (int i = 0; i < 8; ++i) {
            ASSERT_TRUE(reader.next(f, error)) << error;
            EXPECT_EQ(f.index, static_cast<std::size_t>(i));
            EXPECT_DOUBLE_EQ(f.t, t_of(i));
            ASSERT_EQ(f.width, 64);
            ASSERT_EQ(f.height, 48);
            EXPECT_LT(mean_abs_diff(f, smooth(64, 48, i)), 4.0) << "frame " << i;
            if (i != 0) {
                EXPECT_GT(mean_abs_diff(f, smooth(64, 48, i - 1)), 10.0);
            }
        }
        EXPECT_FALSE(reader.next(f, error));
        EXPECT_TRUE(error.empty()) << error;
        ASSERT_TRUE(reader.rewind(error)) << error;
    }
}

TEST(Video, FallsBackToOdometryCsv) {
    TempDir dir;
    ASSERT_TRUE(write_video(dir / "clip.avi", 3, 32, 24));
    write_text(dir / "odometry.csv", odometry_text(3));
    write_text(dir / "groundtruth.csv", groundtruth_text(3));
    DatasetReader reader;
    std::string error;
    ASSERT_TRUE(reader.open(dir / "clip.avi", error)) << error;
    EXPECT_EQ(reader.odometry_path(), dir / "odometry.csv");
    EXPECT_TRUE(reader.has_groundtruth());
    Frame f;
    int count = 0;
    while (reader.next(f, error)) ++count;
    EXPECT_TRUE(error.empty()) << error;
    EXPECT_EQ(count, 3);
}

TEST(Video, Errors) {
    TempDir dir;
    ASSERT_TRUE(write_video(dir / "route.avi", 5, 32, 24));
    EXPECT_THAT(open_error(dir / "route.avi"), HasSubstr("no odometry"));

    write_text(dir / "route.csv", odometry_text(7));
    std::string error = open_error(dir / "route.avi");
    EXPECT_THAT(error, HasSubstr(dir / "route.avi"));
    EXPECT_THAT(error, HasSubstr("5 frames"));
    EXPECT_THAT(error, HasSubstr("7 rows"));

    write_text(dir / "route.csv", "t,vtrans,vrot\n0,0,0\n0,0,0\n");
    EXPECT_THAT(open_error(dir / "route.avi"), HasSubstr(dir / "route.csv" + ":3: t 0 is not greater"));

    write_text(dir / "junk.avi", "not a video at all");
    write_text(dir / "junk.csv", odometry_text(2));
    EXPECT_THAT(open_error(dir / "junk.avi"), HasSubstr(dir / "junk.avi"));
}

TEST(RealData, Kitti07) {
    const std::string path = std::string(RATSLAM_SHARED_DIR) + "/datasets/kitti07-160";
    if (!fs::is_directory(path)) GTEST_SKIP() << path << " is not available";
    DatasetReader reader;
    std::string error;
    ASSERT_TRUE(reader.open(path, error)) << error;
    EXPECT_EQ(reader.size(), 160u);
    EXPECT_EQ(reader.width(), 1226);
    EXPECT_EQ(reader.height(), 370);
    ASSERT_TRUE(reader.has_groundtruth());
    EXPECT_EQ(reader.groundtruth().size(), 160u);
    std::vector<Pose> poses;
    ASSERT_TRUE(read_groundtruth(path, poses, error)) << error;
    EXPECT_EQ(poses.size(), 160u);
    Frame f;
    std::size_t count = 0;
    double last_t = -1;
    while (reader.next(f, error)) {
        EXPECT_EQ(f.index, count);
        EXPECT_EQ(f.width, 1226);
        EXPECT_EQ(f.height, 370);
        EXPECT_EQ(f.pixels.size(), 1226u * 370u);
        EXPECT_GT(f.t, last_t);
        last_t = f.t;
        ++count;
    }
    EXPECT_TRUE(error.empty()) << error;
    EXPECT_EQ(count, 160u);
    // Frame 0 is the PNG's grey values, unchanged.
    const cv::Mat first = cv::imread(path + "/frames/000000.png", cv::IMREAD_GRAYSCALE);
    ASSERT_TRUE(reader.rewind(error)) << error;
    ASSERT_TRUE(reader.next(f, error)) << error;
    EXPECT_TRUE(equal_pixels(f, first));
}

}  // namespace
}  // namespace ratslam::io
