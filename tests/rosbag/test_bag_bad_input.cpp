// Bad bags: each replay or convert fails with a non-zero exit, an error that
// names the bag and what is wrong with it (topic, encoding), and no output.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <rosbag/bag.h>
#include <sensor_msgs/CompressedImage.h>
#include <sensor_msgs/Image.h>

#include "bag_test_util.hpp"
#include "tool_test_util.hpp"

namespace ratslam::bag_test {
namespace {

using ::testing::HasSubstr;
using tools_test::list_tree;
using tools_test::run_ratslam;
using tools_test::RunResult;
using tools_test::TempDir;

class BagBadInput : public ::testing::Test {
protected:
    void SetUp() override {
        fs::create_directories(work_);
        write_text(work_ / "config.ini", tiny_config());
    }

    RunResult run_failing(std::vector<std::string> args) {
        const std::vector<std::string> before = list_tree(work_);
        RunResult r = run_ratslam(args, t_ / "logs");
        EXPECT_NE(r.code, 0) << "the run should have failed; stderr: " << r.err;
        EXPECT_LT(r.code, 128) << "killed by a signal: " << r.err;
        EXPECT_EQ(list_tree(work_), before) << "a failed run left files behind";
        return r;
    }
    RunResult replay_failing(const fs::path& bag, std::vector<std::string> extra = {}) {
        std::vector<std::string> args = {"replay", bag.string(), "--out", (work_ / "out").string(), "--no-progress"};
        args.insert(args.end(), extra.begin(), extra.end());
        return run_failing(args);
    }

    // A bag with one image of the given encoding (3 bytes a pixel).
    void write_one_image(const fs::path& file, const std::string& encoding) {
        rosbag::Bag bag;
        bag.open(file.string(), rosbag::bagmode::Write);
        sensor_msgs::Image m;
        m.header.stamp = ros::Time(5, 0);
        m.width = 64, m.height = 48, m.step = 64 * 3, m.encoding = encoding;
        m.data.assign(64 * 48 * 3, 100);
        bag.write("/camera/image", m.header.stamp, m);
        bag.close();
    }

    TempDir t_;
    fs::path work_ = t_ / "work";
};

TEST_F(BagBadInput, TruncatedBag) {
    write_bag(t_ / "full.bag", make_recording(30), BagStyle{});
    const std::string bytes = read_text(t_ / "full.bag");
    for (const std::size_t keep : {bytes.size() / 2, std::size_t{13}, bytes.size() - 100}) {
        SCOPED_TRACE(keep);
        fs::remove(work_ / "cut.bag");
        write_text(work_ / "cut.bag", bytes.substr(0, keep));
        const RunResult r = replay_failing(work_ / "cut.bag");
        EXPECT_THAT(r.err, HasSubstr((work_ / "cut.bag").string()));
        EXPECT_THAT(r.err, HasSubstr("truncated"));
    }
}

TEST_F(BagBadInput, NotABag) {
    write_text(work_ / "notes.bag", "these are not the bags you are looking for\n");
    const RunResult r = replay_failing(work_ / "notes.bag");
    EXPECT_THAT(r.err, HasSubstr((work_ / "notes.bag").string() + ": not a readable ROS bag"));
}

TEST_F(BagBadInput, MissingImageTopic) {
    BagStyle style;
    style.image_topic = "/cam0/image";
    write_bag(work_ / "a.bag", make_recording(3), style);
    RunResult r = replay_failing(work_ / "a.bag");
    EXPECT_THAT(r.err, HasSubstr("no image topic: none of /camera/image/compressed, /camera/image, /image"));
    EXPECT_THAT(r.err, HasSubstr("its topics: /cam0/image (sensor_msgs/Image) /odom (nav_msgs/Odometry)"));
    r = replay_failing(work_ / "a.bag", {"--image-topic", "/cam1/image"});
    EXPECT_THAT(r.err, HasSubstr((work_ / "a.bag").string() + ": image topic /cam1/image is not in the bag"));
}

TEST_F(BagBadInput, MissingOdometryTopicGivenByName) {
    write_bag(work_ / "a.bag", make_recording(3), BagStyle{});
    const RunResult r = replay_failing(work_ / "a.bag", {"--odom-topic", "/wheel_odom"});
    EXPECT_THAT(r.err, HasSubstr((work_ / "a.bag").string() + ": odometry topic /wheel_odom is not in the bag"));
}

TEST_F(BagBadInput, TopicOfTheWrongType) {
    write_bag(work_ / "a.bag", make_recording(3), BagStyle{});
    const RunResult r = replay_failing(work_ / "a.bag", {"--image-topic", "/odom"});
    EXPECT_THAT(r.err, HasSubstr("topic /odom holds nav_msgs/Odometry, not sensor_msgs/Image"));
}

TEST_F(BagBadInput, UnreadImageEncoding) {
    write_one_image(work_ / "a.bag", "bayer_rggb8");
    RunResult r = replay_failing(work_ / "a.bag");
    EXPECT_THAT(r.err, HasSubstr((work_ / "a.bag").string() + ": topic /camera/image, message 0"));
    EXPECT_THAT(r.err, HasSubstr("image encoding 'bayer_rggb8' is not read (mono8, rgb8 and bgr8 are)"));
    fs::remove(work_ / "a.bag");
    write_one_image(work_ / "a.bag", "16UC1");
    r = replay_failing(work_ / "a.bag");
    EXPECT_THAT(r.err, HasSubstr("image encoding '16UC1' is not read"));
}

TEST_F(BagBadInput, UnreadCompressedFormatAndCorruptData) {
    rosbag::Bag bag;
    bag.open((work_ / "a.bag").string(), rosbag::bagmode::Write);
    sensor_msgs::CompressedImage m;
    m.header.stamp = ros::Time(5, 0);
    m.format = "tiff";
    m.data.assign(100, 1);
    bag.write("/camera/image/compressed", m.header.stamp, m);
    m.format = "jpeg";
    m.header.stamp = ros::Time(6, 0);
    bag.write("/cam/jpeg", m.header.stamp, m);
    bag.close();
    RunResult r = replay_failing(work_ / "a.bag");
    EXPECT_THAT(r.err, HasSubstr("topic /camera/image/compressed, message 0"));
    EXPECT_THAT(r.err, HasSubstr("compressed image format 'tiff' is not read (JPEG and PNG are)"));
    r = replay_failing(work_ / "a.bag", {"--image-topic", "/cam/jpeg"});
    EXPECT_THAT(r.err, HasSubstr("topic /cam/jpeg, message 0"));
    EXPECT_THAT(r.err, HasSubstr("cannot decode the JPEG data (100 bytes)"));
}

// A bad frame in the middle: the error names it, and the replay writes nothing.
TEST_F(BagBadInput, BadFrameMidwayWritesNothing) {
    write_bag(work_ / "a.bag", make_recording(10), BagStyle{});
    {
        rosbag::Bag bag;
        bag.open((work_ / "a.bag").string(), rosbag::bagmode::Append);
        sensor_msgs::Image m;
        m.header.stamp = ros::Time(100, 550000000);
        m.width = 64, m.height = 48, m.step = 64, m.encoding = "mono16";
        m.data.assign(64 * 48, 0);
        bag.write("/camera/image", m.header.stamp, m);
        bag.close();
    }
    const RunResult r = replay_failing(work_ / "a.bag", {"--config", (work_ / "config.ini").string()});
    EXPECT_THAT(r.err, HasSubstr("topic /camera/image, message 6"));
    EXPECT_THAT(r.err, HasSubstr("'mono16'"));
}

TEST_F(BagBadInput, FrameStampsGoingBackwards) {
    Recording rec = make_recording(6);
    std::swap(rec.stamps[3], rec.stamps[4]);
    // Received in order, stamped out of order: the camera's clock went back.
    {
        rosbag::Bag bag;
        bag.open((work_ / "a.bag").string(), rosbag::bagmode::Write);
        for (std::size_t i = 0; i < rec.frames.size(); ++i) {
            sensor_msgs::Image m;
            m.header.stamp = rec.stamps[i];
            m.width = 64, m.height = 48, m.step = 64, m.encoding = "mono8";
            m.data = rec.frames[i];
            bag.write("/camera/image", ros::Time(100, 0) + ros::Duration(0.1 * static_cast<double>(i)), m);
        }
        bag.close();
    }
    const RunResult r = replay_failing(work_ / "a.bag", {"--config", (work_ / "config.ini").string()});
    EXPECT_THAT(r.err, HasSubstr("topic /camera/image, message 4: stamp 100.300000000 is not after the previous "
                                 "frame's 100.400000000"));
}

TEST_F(BagBadInput, ConvertOfABadBagWritesNothing) {
    write_text(work_ / "cut.bag", read_text(t_ / "nothing").append("#ROSBAG V2.0\nxx"));
    const RunResult r = run_failing({"convert", (work_ / "cut.bag").string(), "--out", (work_ / "ds").string()});
    EXPECT_THAT(r.err, HasSubstr((work_ / "cut.bag").string()));
}

TEST_F(BagBadInput, ConvertDatasetStartingAtZeroNeedsAnOffset) {
    Recording rec = make_recording(3);
    rec.stamps[0] = ros::Time();
    fs::create_directories(t_ / "ds");
    write_dataset(t_ / "ds", rec);
    const RunResult r = run_failing({"convert", (t_ / "ds").string(), "--out", (work_ / "out.bag").string()});
    EXPECT_THAT(r.err, HasSubstr("frame 0: time 0.000000000 s is not a ROS time"));
    EXPECT_THAT(r.err, HasSubstr("--time-offset"));
}

}  // namespace
}  // namespace ratslam::bag_test
