// `ratslam plot` pictures and `ratslam replay` of a video dataset.
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>

#include "tool_test_util.hpp"

namespace ratslam::tools_test {
namespace {

using ::testing::HasSubstr;
using ::testing::StartsWith;

std::size_t count_of(const std::string& text, const std::string& what) {
    std::size_t n = 0;
    for (std::size_t p = text.find(what); p != std::string::npos; p = text.find(what, p + what.size())) ++n;
    return n;
}

TEST(ToolsPlot, WritesPngAndSvg) {
    TempDir t;
    const fs::path logs = t / "logs";
    const fs::path sim = simulate_loop(t / "sim", 1);
    ASSERT_FALSE(sim.empty());
    // The first lap and a bit is enough to draw.
    const fs::path dataset = t / "lap";
    copy_dataset_range(sim, dataset, 0, 500);
    ASSERT_FALSE(HasFatalFailure());
    const fs::path map = t / "map";
    RunResult r = run_ratslam({"replay", dataset.string(), "--out", map.string(), "--no-progress", "--quiet"}, logs);
    ASSERT_EQ(r.code, 0) << r.err;
    const nlohmann::json summary = read_json(map / "summary.json");
    ASSERT_TRUE(summary.is_object());
    const auto experiences = summary.at("experiences").get<std::size_t>();
    ASSERT_GT(experiences, 5u);

    const fs::path png = t / "map.png";
    r = run_ratslam({"plot", map.string(), "-o", png.string()}, logs);
    ASSERT_EQ(r.code, 0) << r.err;
    const std::string png_bytes = read_text(png);
    ASSERT_GE(png_bytes.size(), 8u);
    EXPECT_EQ(png_bytes.substr(0, 8), std::string("\x89PNG\r\n\x1a\n", 8)) << "not a PNG file";
    const cv::Mat image = cv::imread(png.string(), cv::IMREAD_COLOR);
    ASSERT_FALSE(image.empty()) << "the PNG does not decode";
    EXPECT_GE(image.cols, 100);
    EXPECT_GE(image.rows, 100);
    // Something is drawn: the picture is not a single colour.
    cv::Scalar mean, stddev;
    cv::meanStdDev(image, mean, stddev);
    EXPECT_GT(stddev[0] + stddev[1] + stddev[2], 1.0) << "the PNG is blank";

    const fs::path svg = t / "map.svg";
    r = run_ratslam({"plot", map.string(), "-o", svg.string()}, logs);
    ASSERT_EQ(r.code, 0) << r.err;
    const std::string svg_text = read_text(svg);
    EXPECT_THAT(svg_text, StartsWith("<?xml"));
    EXPECT_THAT(svg_text, HasSubstr("<svg"));
    EXPECT_THAT(svg_text, HasSubstr("</svg>"));
    EXPECT_EQ(svg_text.find("\x89PNG"), std::string::npos);
    // One marker per experience at least.
    EXPECT_GE(count_of(svg_text, "<circle"), experiences);

    // With the ground truth overlaid, too.
    const fs::path svg_truth = t / "truth.svg";
    r = run_ratslam({"plot", map.string(), "-o", svg_truth.string(), "--truth", dataset.string()}, logs);
    ASSERT_EQ(r.code, 0) << r.err;
    EXPECT_THAT(read_text(svg_truth), HasSubstr("</svg>"));
    EXPECT_NE(read_text(svg_truth), svg_text);

    // A picture of an unknown format is refused.
    r = run_ratslam({"plot", map.string(), "-o", (t / "map.jpg").string()}, logs);
    EXPECT_NE(r.code, 0);
    EXPECT_FALSE(fs::exists(t / "map.jpg"));
}

// Final pose (x, y) of a trajectory.tum.
void last_pose(const fs::path& tum, double& x, double& y) {
    const std::vector<std::string> lines = read_lines(tum);
    ASSERT_FALSE(lines.empty()) << tum;
    double t = 0;
    std::istringstream in(lines.back());
    in >> t >> x >> y;
}

TEST(ToolsVideo, ReplaysAnMjpgAviWithRouteCsv) {
    TempDir t;
    const fs::path logs = t / "logs";
    const fs::path sim = simulate_loop(t / "sim", 1);
    ASSERT_FALSE(sim.empty());
    constexpr std::size_t kFrames = 150;
    const fs::path frames_dataset = t / "frames";
    copy_dataset_range(sim, frames_dataset, 0, kFrames);
    ASSERT_FALSE(HasFatalFailure());

    // Encode the frames into an MJPG .avi, with route.csv (the odometry) beside it
    // and no config.ini there: the configuration is given with --config.
    const fs::path video_dir = t / "video";
    fs::create_directories(video_dir);
    const fs::path video = video_dir / "route.avi";
    cv::VideoWriter writer;
    cv::Size size;
    for (std::size_t i = 0; i < kFrames; ++i) {
        char name[32];
        std::snprintf(name, sizeof name, "%06zu.pgm", i);
        const cv::Mat grey = cv::imread((frames_dataset / "frames" / name).string(), cv::IMREAD_GRAYSCALE);
        ASSERT_FALSE(grey.empty()) << name;
        if (i == 0) {
            size = grey.size();
            if (!writer.open(video.string(), cv::CAP_FFMPEG, cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), 10.0, size,
                             true) &&
                !writer.open(video.string(), cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), 10.0, size, true))
                GTEST_SKIP() << "OpenCV cannot write MJPG video here";
        }
        cv::Mat bgr;
        cv::merge(std::vector<cv::Mat>{grey, grey, grey}, bgr);
        writer.write(bgr);
    }
    writer.release();
    ASSERT_GT(fs::file_size(video), 1000u);
    fs::copy_file(frames_dataset / "odometry.csv", video_dir / "route.csv");
    const fs::path config = t / "config.ini";
    fs::copy_file(sim / "config.ini", config);

    const fs::path out = t / "v";
    RunResult r = run_ratslam(
        {"replay", video.string(), "--config", config.string(), "--out", out.string(), "--no-progress"}, logs);
    ASSERT_EQ(r.code, 0) << r.err;
    const nlohmann::json s = read_json(out / "summary.json");
    ASSERT_TRUE(s.is_object());
    EXPECT_EQ(s.at("frames").get<std::size_t>(), kFrames);
    EXPECT_GT(s.at("experiences").get<unsigned>(), 1u);
    EXPECT_EQ(read_lines(out / "trajectory.tum").size(), kFrames);

    // The same frames as images: the odometry comes from route.csv, so the robot
    // ends in about the same place.
    const fs::path out_frames = t / "f";
    r = run_ratslam({"replay", frames_dataset.string(), "--config", config.string(), "--out", out_frames.string(),
                     "--no-progress", "--quiet"},
                    logs);
    ASSERT_EQ(r.code, 0) << r.err;
    double xv = 0, yv = 0, xf = 0, yf = 0;
    last_pose(out / "trajectory.tum", xv, yv);
    last_pose(out_frames / "trajectory.tum", xf, yf);
    EXPECT_GT(std::hypot(xf, yf), 1.0) << "the robot should have moved";
    EXPECT_LT(std::hypot(xv - xf, yv - yf), 0.5) << "video replay ends at (" << xv << ", " << yv
                                                 << "), image replay at (" << xf << ", " << yf << ")";

    // A route.csv with a row too many for the video is refused, naming both.
    std::ofstream(video_dir / "route.csv", std::ios::app) << "1000,0,0\n";
    const fs::path out_bad = t / "bad";
    r = run_ratslam({"replay", video.string(), "--config", config.string(), "--out", out_bad.string()}, logs);
    EXPECT_NE(r.code, 0);
    EXPECT_THAT(r.err, HasSubstr("route.avi"));
    EXPECT_FALSE(fs::exists(out_bad));
}

}  // namespace
}  // namespace ratslam::tools_test
