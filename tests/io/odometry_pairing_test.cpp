// The pairing rule of docs/formats.md ("ROS 1 bags"): odometry speeds hold
// from their stamp to the next one, a frame takes their mean over its interval.
#include <gtest/gtest.h>

#include "ratslam_io/frame_source.hpp"
#include "ratslam_io/odometry_pairing.hpp"
#include "test_util.hpp"

namespace ratslam::io {
namespace {

TEST(OdometryTrack, OneSampleCoveringTheIntervalIsExact) {
    const OdometryTrack track({{1.0, 0.1, 0.3}});
    // (0.3 * 0.7) / 0.7 is not 0.3 in floating point: the speeds must come through untouched.
    const MeanSpeeds m = track.mean(1.1, 1.8);
    EXPECT_EQ(m.vtrans, 0.1);
    EXPECT_EQ(m.vrot, 0.3);
}

TEST(OdometryTrack, SamplesInsideTheIntervalAreTimeWeighted) {
    const OdometryTrack track({{0.0, 1.0, 0.0}, {1.5, 3.0, 1.0}, {1.75, 5.0, -1.0}});
    const MeanSpeeds m = track.mean(1.0, 2.0);  // 1.0 for 0.5 s, 3.0 for 0.25 s, 5.0 for 0.25 s
    EXPECT_DOUBLE_EQ(m.vtrans, 0.5 * 1.0 + 0.25 * 3.0 + 0.25 * 5.0);
    EXPECT_DOUBLE_EQ(m.vrot, 0.25 * 1.0 - 0.25 * 1.0);
}

TEST(OdometryTrack, BeforeTheFirstSampleTheRobotStandsStill) {
    const OdometryTrack track({{2.0, 4.0, 2.0}});
    EXPECT_EQ(track.mean(0.0, 1.0).vtrans, 0.0);
    EXPECT_DOUBLE_EQ(track.mean(1.0, 3.0).vtrans, 2.0);  // still for 1 s, then 4 m/s for 1 s
}

TEST(OdometryTrack, SampleAtTheFramesStampCountsForTheNextInterval) {
    // A message stamped exactly at the frame describes what comes after it.
    const OdometryTrack track({{0.0, 1.0, 0.0}, {1.0, 9.0, 0.0}});
    EXPECT_EQ(track.mean(0.0, 1.0).vtrans, 1.0);
    EXPECT_EQ(track.mean(1.0, 2.0).vtrans, 9.0);
}

TEST(OdometryTrack, SortsByStampAndTheLastOfEqualStampsWins) {
    const OdometryTrack track({{3.0, 7.0, 0.0}, {1.0, 1.0, 0.0}, {1.0, 2.0, 0.5}});
    EXPECT_EQ(track.size(), 2u);
    EXPECT_EQ(track.mean(1.0, 2.0).vtrans, 2.0);
    EXPECT_EQ(track.mean(1.0, 2.0).vrot, 0.5);
    EXPECT_EQ(track.mean(3.5, 4.0).vtrans, 7.0);
}

TEST(FrameSource, DirectoriesAndOtherFilesAreNotBags) {
    test::TempDir t;
    test::write_text(t / "video.avi", "RIFF....AVI ");
    EXPECT_FALSE(is_rosbag(t.path()));
    EXPECT_FALSE(is_rosbag(t / "video.avi"));
    EXPECT_TRUE(is_rosbag(t / "missing.bag"));  // by its name: the error will be about the bag
}

TEST(FrameSource, BagsNeedBagSupportOrSaySo) {
    test::TempDir t;
    test::write_text(t / "a.bag", "#ROSBAG V2.0\n");
    std::string error;
    const std::unique_ptr<FrameSource> source = open_frame_source(t / "a.bag", BagTopics{}, error);
    EXPECT_FALSE(source);
    if (have_rosbag_support())
        EXPECT_NE(error.find("not a readable ROS bag"), std::string::npos) << error;
    else
        EXPECT_EQ(error, no_rosbag_support_error(t / "a.bag"));
}

}  // namespace
}  // namespace ratslam::io
