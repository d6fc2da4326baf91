// Playback sources: a recorded dataset (recorded by the recorder, so this is
// also the round trip through the replay format) and the simulator.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>

#include "fake_sys.hpp"
#include "ratslam_drivers/playback.hpp"
#include "ratslam_drivers/recorder.hpp"
#include "ratslam_sim/scenarios.hpp"

namespace ratslam::drivers {
namespace {

namespace fs = std::filesystem;

class DatasetPlaybackTest : public ::testing::Test {
protected:
    void SetUp() override {
        dir = fs::temp_directory_path() / ("ratslam-playback-" + std::to_string(::getpid()) + "-" +
                                           ::testing::UnitTest::GetInstance()->current_test_info()->name());
        fs::remove_all(dir);
        DatasetRecorder rec;
        std::string error;
        ASSERT_TRUE(rec.open(dir.string(), 4, 3, 10, error)) << error;
        GreyFrame f;
        f.allocate(4, 3);
        for (int i = 0; i < 3; ++i) {
            f.t = 2.0 + 0.5 * i;
            for (auto& p : f.pixels) p = static_cast<std::uint8_t>(50 * i + 7);
            ASSERT_EQ(rec.add(f, {0.1 * i, 0.2 * i}), RecordResult::kOk);
        }
        ASSERT_TRUE(rec.finish(error)) << error;
    }
    void TearDown() override { fs::remove_all(dir); }
    fs::path dir;
};

TEST_F(DatasetPlaybackTest, ReplaysARecordingFrameByFrameWithItsOdometry) {
    testing::FakeSys sys;
    DatasetPlayback play(sys, 0.0);
    std::string error;
    ASSERT_TRUE(play.open(dir.string(), error)) << error;
    EXPECT_EQ(play.poll_fd(), -1);  // unpaced
    GreyFrame f;
    f.allocate(play.width(), play.height());
    for (int i = 0; i < 3; ++i) {
        ASSERT_EQ(play.read(f), ReadResult::kFrame) << play.last_error();
        EXPECT_DOUBLE_EQ(f.t, 2.0 + 0.5 * i);
        EXPECT_EQ(f.pixels[5], 50 * i + 7);
        EXPECT_DOUBLE_EQ(play.odometry().motion_until(f.t).vrot, 0.2 * i);
    }
    EXPECT_EQ(play.read(f), ReadResult::kEnd);
}

TEST_F(DatasetPlaybackTest, PacedPlaybackWaitsOnItsTimerForEachFrameInterval) {
    testing::FakeSys sys;
    DatasetPlayback play(sys, 2.0);  // twice as fast as recorded
    std::string error;
    ASSERT_TRUE(play.open(dir.string(), error)) << error;
    EXPECT_EQ(play.poll_fd(), sys.timer_fd);
    GreyFrame f;
    f.allocate(play.width(), play.height());
    EXPECT_EQ(play.read(f), ReadResult::kNone);  // the timer has not fired
    sys.fire_timer();
    ASSERT_EQ(play.read(f), ReadResult::kFrame);
    sys.fire_timer();
    ASSERT_EQ(play.read(f), ReadResult::kFrame);
    // Armed at open (0), after frame 0 (0: no interval yet), after frame 1 (0.5 s / 2).
    EXPECT_EQ(sys.armed_ns, (std::vector<std::int64_t>{0, 0, 250000000}));
}

// A restarted daemon skips the frames its map has seen: unpaced (no timer
// waits), and the next read is the frame after them, paced from its own interval.
TEST_F(DatasetPlaybackTest, SkipStepsOverFramesWithoutWaitingAndPacingGoesOnFromThem) {
    testing::FakeSys sys;
    DatasetPlayback play(sys, 2.0);
    std::string error;
    ASSERT_TRUE(play.open(dir.string(), error)) << error;
    GreyFrame f;
    f.allocate(play.width(), play.height());
    ASSERT_EQ(play.skip(2, f), ReadResult::kFrame);
    EXPECT_EQ(play.position(), 2u);
    EXPECT_EQ(sys.armed_ns, (std::vector<std::int64_t>{0}));  // only the open's: the next frame is due at once
    sys.fire_timer();
    ASSERT_EQ(play.read(f), ReadResult::kFrame);
    EXPECT_EQ(f.sequence, 2u);
    EXPECT_DOUBLE_EQ(f.t, 3.0);
    EXPECT_EQ(f.pixels[5], 107);
    EXPECT_DOUBLE_EQ(play.odometry().motion_until(f.t).vrot, 0.4);
    EXPECT_EQ(sys.armed_ns.back(), 250000000);  // 0.5 s after the skipped frame 1, at rate 2
    sys.fire_timer();
    EXPECT_EQ(play.read(f), ReadResult::kEnd);
}

TEST_F(DatasetPlaybackTest, SkippingPastTheEndSaysSo) {
    testing::FakeSys sys;
    DatasetPlayback play(sys, 0.0);
    std::string error;
    ASSERT_TRUE(play.open(dir.string(), error)) << error;
    GreyFrame f;
    f.allocate(play.width(), play.height());
    EXPECT_EQ(play.skip(4, f), ReadResult::kEnd);
}

TEST_F(DatasetPlaybackTest, ANegativeOrNonFiniteRateIsRefused) {
    for (double rate : {-1.0, std::nan("")}) {
        testing::FakeSys sys;
        DatasetPlayback play(sys, rate);
        std::string error;
        EXPECT_FALSE(play.open(dir.string(), error));
        EXPECT_NE(error.find("rate"), std::string::npos) << error;
    }
}

TEST(DatasetPlayback, AMissingDatasetIsRefusedNamingIt) {
    testing::FakeSys sys;
    DatasetPlayback play(sys, 0.0);
    std::string error;
    EXPECT_FALSE(play.open("/nonexistent/dataset", error));
    EXPECT_NE(error.find("/nonexistent/dataset"), std::string::npos) << error;
}

TEST(SimPlayback, PlaysTheSimulatedRunFrameForFrameThroughTheSameInterface) {
    testing::FakeSys sys;
    SimPlayback play(sys, 0.0);
    std::string error;
    ASSERT_TRUE(play.open("loop", "A", 3, error)) << error;
    // What the simulator makes of the same scenario, run and seed.
    sim::Scenario scenario;
    ASSERT_TRUE(sim::build_scenario("loop", 3, scenario));
    const sim::Dataset expected = sim::simulate_run(scenario, scenario.runs.front());
    ASSERT_EQ(scenario.runs.front().name, "A");
    FrameSource& source = play;
    GreyFrame f;
    f.allocate(source.width(), source.height());
    std::size_t i = 0;
    ReadResult r;
    while ((r = source.read(f)) == ReadResult::kFrame) {
        ASSERT_LT(i, expected.frames.size());
        EXPECT_EQ(f.pixels, expected.frames[i].pixels) << i;
        EXPECT_EQ(f.t, expected.samples[i].t);
        const Motion m = play.odometry().motion_until(f.t);
        EXPECT_EQ(m.vtrans, expected.samples[i].vtrans);
        EXPECT_EQ(m.vrot, expected.samples[i].vrot);
        ++i;
    }
    EXPECT_EQ(r, ReadResult::kEnd);
    EXPECT_EQ(i, expected.frames.size());
}

TEST(SimPlayback, AnUnknownScenarioOrRunIsRefusedNamingIt) {
    testing::FakeSys sys;
    SimPlayback play(sys, 0.0);
    std::string error;
    EXPECT_FALSE(play.open("no-such-world", "", 1, error));
    EXPECT_NE(error.find("no-such-world"), std::string::npos);
    EXPECT_FALSE(play.open("loop", "Z", 1, error));
    EXPECT_NE(error.find("'Z'"), std::string::npos);
}

}  // namespace
}  // namespace ratslam::drivers
