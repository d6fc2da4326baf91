// The bag reader through io::open_frame_source: topics found the way
// OpenRatSLAM names them, every image encoding it reads, the pairing of
// odometry with frames by timestamp, and nothing dropped.
#include <cmath>

#include <gtest/gtest.h>

#include <nav_msgs/Odometry.h>
#include <rosbag/bag.h>
#include <sensor_msgs/CompressedImage.h>
#include <sensor_msgs/Image.h>

#include "bag_test_util.hpp"
#include "ratslam_io/frame_source.hpp"
#include "tool_test_util.hpp"

namespace ratslam::bag_test {
namespace {

using tools_test::TempDir;

std::vector<io::Frame> read_all(const fs::path& bag, const io::BagTopics& topics = {}) {
    std::string error;
    const std::unique_ptr<io::FrameSource> source = io::open_frame_source(bag.string(), topics, error);
    EXPECT_TRUE(source) << error;
    std::vector<io::Frame> frames;
    if (!source) return frames;
    io::Frame f;
    while (source->next(f, error)) frames.push_back(f);
    EXPECT_EQ(error, "");
    EXPECT_EQ(frames.size(), source->size());
    return frames;
}

TEST(BagReader, DetectsBagsByExtensionOrMagic) {
    TempDir t;
    write_bag(t / "a.bag", make_recording(2), BagStyle{});
    fs::copy_file(t / "a.bag", t / "recording.dat");
    write_text(t / "other.dat", "#ROSBAG V1.2\n");
    EXPECT_TRUE(io::is_rosbag((t / "a.bag").string()));
    EXPECT_TRUE(io::is_rosbag((t / "recording.dat").string()));
    EXPECT_FALSE(io::is_rosbag((t / "other.dat").string()));
    EXPECT_FALSE(io::is_rosbag(t.path().string()));
    EXPECT_TRUE(io::have_rosbag_support());
    EXPECT_EQ(read_all(t / "recording.dat").size(), 2u);
}

TEST(BagReader, ReadsEveryFrameWithItsStampAndPairedOdometry) {
    TempDir t;
    const Recording rec = make_recording(25);
    write_bag(t / "a.bag", rec, BagStyle{});
    const std::vector<io::Frame> frames = read_all(t / "a.bag");
    ASSERT_EQ(frames.size(), 25u);
    for (std::size_t i = 0; i < frames.size(); ++i) {
        EXPECT_EQ(frames[i].index, i);
        EXPECT_EQ(frames[i].t, rec.stamps[i].toSec());
        EXPECT_EQ(frames[i].vtrans, rec.vtrans[i]) << i;
        EXPECT_EQ(frames[i].vrot, rec.vrot[i]) << i;
        EXPECT_EQ(frames[i].pixels, rec.frames[i]) << i;
    }
}

// Two odometry messages per frame interval: the frame gets their
// time-weighted mean, not the last one received.
TEST(BagReader, AveragesOdometryOverTheFrameInterval) {
    TempDir t;
    const Recording rec = make_recording(3);
    BagStyle style;
    style.odometry_topic = "";
    write_bag(t / "a.bag", rec, style);
    {
        rosbag::Bag bag;
        bag.open((t / "a.bag").string(), rosbag::bagmode::Append);
        auto odo = [&](const ros::Time& stamp, double v, double w) {
            nav_msgs::Odometry m;
            m.header.stamp = stamp;
            m.twist.twist.linear.x = v;
            m.twist.twist.angular.z = w;
            bag.write("/odom", stamp, m);
        };
        odo(rec.stamps[0], 1.0, 0.2);
        odo(rec.stamps[0] + ros::Duration(0.025), 2.0, 0.4);  // holds for 3/4 of frame 1's interval
        odo(rec.stamps[1], 0.3, -0.1);                         // holds for all of frame 2's
        bag.close();
    }
    const std::vector<io::Frame> frames = read_all(t / "a.bag");
    ASSERT_EQ(frames.size(), 3u);
    EXPECT_EQ(frames[0].vtrans, 0.0);  // no previous frame: no motion
    EXPECT_NEAR(frames[1].vtrans, 0.25 * 1.0 + 0.75 * 2.0, 1e-9);
    EXPECT_NEAR(frames[1].vrot, 0.25 * 0.2 + 0.75 * 0.4, 1e-9);
    EXPECT_EQ(frames[2].vtrans, 0.3);
    EXPECT_EQ(frames[2].vrot, -0.1);
}

TEST(BagReader, ZeroStampsFallBackToTheReceiveTime) {
    TempDir t;
    const Recording rec = make_recording(5);
    BagStyle style;
    style.zero_stamps = true;
    write_bag(t / "a.bag", rec, style);
    const std::vector<io::Frame> frames = read_all(t / "a.bag");
    ASSERT_EQ(frames.size(), 5u);
    for (std::size_t i = 0; i < frames.size(); ++i) {
        EXPECT_EQ(frames[i].t, rec.stamps[i].toSec());
        EXPECT_EQ(frames[i].vtrans, rec.vtrans[i]);
    }
}

// A red picture: rgb8 and bgr8 must not swap the channels (grey = 0.299 R).
TEST(BagReader, ColourEncodingsKeepTheirChannelOrder) {
    TempDir t;
    for (const char* encoding : {"rgb8", "bgr8"}) {
        rosbag::Bag bag;
        bag.open((t / (std::string(encoding) + ".bag")).string(), rosbag::bagmode::Write);
        sensor_msgs::Image m;
        m.header.stamp = ros::Time(10, 0);
        m.width = 4, m.height = 2, m.step = 12, m.encoding = encoding;
        for (int p = 0; p < 8; ++p)
            m.data.insert(m.data.end(), {std::uint8_t{255}, std::uint8_t{0}, std::uint8_t{0}});  // R, G, B if rgb8
        bag.write("/camera/image", m.header.stamp, m);
        bag.close();
    }
    const std::vector<io::Frame> rgb = read_all(t / "rgb8.bag"), bgr = read_all(t / "bgr8.bag");
    ASSERT_EQ(rgb.size(), 1u);
    ASSERT_EQ(bgr.size(), 1u);
    EXPECT_EQ(rgb[0].pixels, std::vector<std::uint8_t>(8, 76));  // 0.299 * 255
    EXPECT_EQ(bgr[0].pixels, std::vector<std::uint8_t>(8, 29));  // 0.114 * 255: the byte is blue
}

TEST(BagReader, CompressedImagesDecode) {
    TempDir t;
    const Recording rec = make_recording(4);
    for (ImageKind kind : {ImageKind::Jpeg, ImageKind::Png}) {
        BagStyle style;
        style.kind = kind;
        style.image_topic = "/camera/image/compressed";
        write_bag(t / "c.bag", rec, style);
        const Recording expected = as_read(rec, kind);
        const std::vector<io::Frame> frames = read_all(t / "c.bag");
        ASSERT_EQ(frames.size(), 4u);
        for (std::size_t i = 0; i < 4; ++i) EXPECT_EQ(frames[i].pixels, expected.frames[i]);
        fs::remove(t / "c.bag");
    }
}

// OpenRatSLAM's topic names under each shipped config's topic_root; the
// compressed topic is preferred when both are recorded.
TEST(BagReader, FindsTopicsFromTopicRoot) {
    TempDir t;
    const Recording rec = make_recording(3);
    struct Case {
        std::string root, image, odometry;
    };
    for (const Case& c : {Case{"irat_red", "/irat_red/camera/image/compressed", "/irat_red/odom"},
                          Case{"/newcollege/", "/newcollege/camera/image", "/newcollege/odom"},
                          Case{"", "/camera/image", "/odom"}, Case{"", "/image", "/odom"}}) {
        BagStyle style;
        style.kind = c.image.find("compressed") != std::string::npos ? ImageKind::Png : ImageKind::Mono8;
        style.image_topic = c.image;
        style.odometry_topic = c.odometry;
        write_bag(t / "r.bag", rec, style);
        std::string error;
        const auto source = io::open_frame_source((t / "r.bag").string(), io::BagTopics{"", "", c.root}, error);
        ASSERT_TRUE(source) << c.root << ": " << error;
        EXPECT_TRUE(source->has_odometry()) << c.root;
        EXPECT_EQ(source->description(), "bag topics: image " + c.image + ", odometry " + c.odometry);
        fs::remove(t / "r.bag");
    }
    BagStyle both;
    write_bag(t / "both.bag", rec, both);
    {
        rosbag::Bag bag;
        bag.open((t / "both.bag").string(), rosbag::bagmode::Append);
        sensor_msgs::CompressedImage m;
        m.header.stamp = rec.stamps[0];
        m.format = "png";
        bag.write("/camera/image/compressed", rec.stamps[0], m);
        bag.close();
    }
    std::string error;
    const auto source = io::open_frame_source((t / "both.bag").string(), io::BagTopics{}, error);
    EXPECT_FALSE(source) << "the (empty, undecodable) compressed topic should have been chosen";
    EXPECT_NE(error.find("/camera/image/compressed"), std::string::npos) << error;
}

TEST(BagReader, BagWithoutOdometryAsksForVisualOdometry) {
    TempDir t;
    BagStyle style;
    style.odometry_topic = "";
    write_bag(t / "a.bag", make_recording(3), style);
    std::string error;
    const auto source = io::open_frame_source((t / "a.bag").string(), io::BagTopics{}, error);
    ASSERT_TRUE(source) << error;
    EXPECT_FALSE(source->has_odometry());
    EXPECT_NE(source->description().find("visual odometry"), std::string::npos);
}

TEST(BagReader, LZ4CompressedChunksRead) {
    TempDir t;
    const Recording rec = make_recording(6);
    BagStyle style;
    style.lz4 = true;
    write_bag(t / "a.bag", rec, style);
    const std::vector<io::Frame> frames = read_all(t / "a.bag");
    ASSERT_EQ(frames.size(), 6u);
    EXPECT_EQ(frames[5].pixels, rec.frames[5]);
}

}  // namespace
}  // namespace ratslam::bag_test
