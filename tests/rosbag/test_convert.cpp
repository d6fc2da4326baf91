// `ratslam convert`: BAG -> DATASET -> BAG keeps the frames and the paired
// odometry, the bag it writes is a plain ROS bag (read here with rosbag
// itself), and its replay is the same map as the original's.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <nav_msgs/Odometry.h>
#include <rosbag/bag.h>
#include <rosbag/view.h>
#include <sensor_msgs/Image.h>

#include "bag_test_util.hpp"
#include "tool_test_util.hpp"

namespace ratslam::bag_test {
namespace {

using ::testing::HasSubstr;
using tools_test::run_ratslam;
using tools_test::RunResult;
using tools_test::TempDir;

RunResult ratslam(const TempDir& t, std::vector<std::string> args) {
    return run_ratslam(args, t / "logs");
}

TEST(Convert, BagToDatasetIsTheDatasetOfTheSameData) {
    TempDir t;
    const Recording rec = make_recording(20);
    BagStyle style;
    style.odometry_late = true;
    write_bag(t / "a.bag", rec, style);
    write_dataset(t / "expected", rec);
    const RunResult r = ratslam(t, {"convert", (t / "a.bag").string(), "--out", (t / "ds").string()});
    ASSERT_EQ(r.code, 0) << r.err;
    EXPECT_EQ(read_text(t / "ds" / "odometry.csv"), read_text(t / "expected" / "odometry.csv"));
    for (const char* frame : {"000000.pgm", "000007.pgm", "000019.pgm"})
        EXPECT_EQ(read_text(t / "ds" / "frames" / frame), read_text(t / "expected" / "frames" / frame)) << frame;
    EXPECT_FALSE(fs::exists(t / "ds" / "frames" / "000020.pgm"));
}

TEST(Convert, DatasetToBagIsAPlainRosBag) {
    TempDir t;
    const Recording rec = make_recording(12);
    write_dataset(t / "ds", rec);
    const RunResult r = ratslam(t, {"convert", (t / "ds").string(), "--out", (t / "out.bag").string()});
    ASSERT_EQ(r.code, 0) << r.err;
    rosbag::Bag bag;
    bag.open((t / "out.bag").string(), rosbag::bagmode::Read);
    std::size_t images = 0, odometry = 0;
    for (const rosbag::MessageInstance& m : rosbag::View(bag)) {
        if (const auto image = m.instantiate<sensor_msgs::Image>()) {
            EXPECT_EQ(m.getTopic(), "/camera/image");
            EXPECT_EQ(image->encoding, "mono8");
            EXPECT_EQ(image->header.stamp, rec.stamps[images]);
            EXPECT_EQ(image->data, rec.frames[images]);
            ++images;
        } else if (const auto odo = m.instantiate<nav_msgs::Odometry>()) {
            EXPECT_EQ(m.getTopic(), "/odom");
            EXPECT_EQ(odo->twist.twist.linear.x, rec.vtrans[odometry + 1]);
            ++odometry;
        }
    }
    EXPECT_EQ(images, 12u);
    EXPECT_EQ(odometry, 11u);  // one per frame interval
}

TEST(Convert, RoundTripKeepsTheMap) {
    TempDir t;
    write_text(t / "config.ini", tiny_config());
    write_bag(t / "a.bag", make_recording(50), BagStyle{});
    ASSERT_EQ(ratslam(t, {"convert", (t / "a.bag").string(), "--out", (t / "ds").string()}).code, 0);
    ASSERT_EQ(ratslam(t, {"convert", (t / "ds").string(), "--out", (t / "b.bag").string(), "--image-topic",
                          "/irat_red/camera/image", "--odom-topic", "/irat_red/odom"})
                  .code,
              0);
    const std::string config = (t / "config.ini").string();
    ASSERT_EQ(ratslam(t, {"replay", (t / "a.bag").string(), "--config", config, "--out", (t / "ma").string()}).code, 0);
    ASSERT_EQ(ratslam(t, {"replay", (t / "b.bag").string(), "--config", config, "--out", (t / "mb").string(),
                          "--image-topic", "/irat_red/camera/image", "--odom-topic", "/irat_red/odom"})
                  .code,
              0);
    EXPECT_EQ(read_text(t / "ma" / "map.rsm"), read_text(t / "mb" / "map.rsm"));
    EXPECT_EQ(read_text(t / "ma" / "trajectory.tum"), read_text(t / "mb" / "trajectory.tum"));
}

TEST(Convert, TimeOffsetShiftsADatasetThatStartsAtZero) {
    TempDir t;
    Recording rec = make_recording(4);
    for (ros::Time& s : rec.stamps) s -= ros::Duration(100.0);  // 0.0, 0.1, ...
    write_dataset(t / "ds", rec);
    const RunResult r =
        ratslam(t, {"convert", (t / "ds").string(), "--out", (t / "out.bag").string(), "--time-offset", "1000"});
    ASSERT_EQ(r.code, 0) << r.err;
    ASSERT_EQ(ratslam(t, {"convert", (t / "out.bag").string(), "--out", (t / "back").string()}).code, 0);
    EXPECT_THAT(read_text(t / "back" / "odometry.csv"), HasSubstr("\n1000,0,0\n1000.1,0."));
}

TEST(Convert, RefusesToOverwriteADirectory) {
    TempDir t;
    write_bag(t / "a.bag", make_recording(3), BagStyle{});
    fs::create_directories(t / "ds");
    write_text(t / "ds" / "keep.txt", "mine");
    const RunResult r = ratslam(t, {"convert", (t / "a.bag").string(), "--out", (t / "ds").string()});
    EXPECT_NE(r.code, 0);
    EXPECT_THAT(r.err, HasSubstr((t / "ds").string() + ": exists and is not an empty directory"));
    EXPECT_EQ(read_text(t / "ds" / "keep.txt"), "mine");
}

TEST(Convert, NeedsABagOnOneSide) {
    TempDir t;
    write_dataset(t / "ds", make_recording(2));
    const RunResult r = ratslam(t, {"convert", (t / "ds").string(), "--out", (t / "other").string()});
    EXPECT_EQ(r.code, 2);
    EXPECT_THAT(r.err, HasSubstr("one side must be a ROS bag"));
}

}  // namespace
}  // namespace ratslam::bag_test
