// Counts heap allocations made while the engine processes frames: once the
// engine is constructed, the per-frame path must not allocate.
#include <gtest/gtest.h>

#include <memory>

#include "counting_allocator.hpp"
#include "loop_world.hpp"
#include "ratslam/engine.hpp"

namespace ratslam {
namespace {

using testing::Image;
using testing::LoopWorld;
using testing::allocations_in;

void drive_without_allocating(bool visual_odometry, int match_threads = 1, int settle_frames = 0,
                              int gap_every = 0) {
    LoopWorld world;
    world.odo_scale = 1.05;
    world.vrot_bias = 0.04;
    Params params = LoopWorld::params();
    params.lv.vt_match_threads = match_threads;
    params.em.exp_settle_frames = settle_frames;
    auto engine = std::make_unique<Engine>(params, 0, world.width, world.height);
    ASSERT_EQ(engine->robot().local_view().match_threads(), static_cast<unsigned>(match_threads));
    std::vector<Image> frames;
    for (int i = 0; i < 3 * world.places; ++i) frames.push_back(world.frame(i));
    const Odometry odo = world.odometry();
    long during = 0;
    for (int i = 0; i < 3 * world.places; ++i) {
        during += allocations_in([&] {
            if (gap_every > 0 && i % gap_every == gap_every - 1) engine->robot().mark_odometry_gap();
            engine->process(frames[static_cast<std::size_t>(i)].view(), i * world.dt, visual_odometry ? nullptr : &odo);
        });
    }
    EXPECT_EQ(during, 0) << "allocations in the frame loop";
    // It did real work: templates, experiences and closures were made.
    EXPECT_EQ(engine->map().templates().size(), static_cast<std::uint32_t>(world.places));
    EXPECT_GT(engine->map().experiences().size(), 10u);
}

TEST(NoAllocation, FrameLoopWithWheelOdometry) { drive_without_allocating(false); }
TEST(NoAllocation, FrameLoopWithVisualOdometry) { drive_without_allocating(true); }
// Matching on three threads: the workers, started with the engine, do not
// allocate per frame either (the counter sees every thread's allocations).
TEST(NoAllocation, FrameLoopMatchingOnThreeThreads) { drive_without_allocating(false, 3); }

// With exp_settle_frames on, every switch is first held as a pending switch
// and made a frame later (this loop's views change too much between frames
// for a longer wait): neither step allocates.
TEST(NoAllocation, FrameLoopWithSettlingSwitchesOn) { drive_without_allocating(false, 1, 10); }

// Odometry gaps: losing track, islands, relocalising (every 7th frame, with
// its motion ignored) allocate nothing either.
TEST(NoAllocation, FrameLoopWithOdometryGaps) { drive_without_allocating(false, 1, 0, 7); }

TEST(NoAllocation, CounterSeesAllocations) {
    // The counter itself works (so a zero above means something).
    std::unique_ptr<int> p;
    EXPECT_EQ(allocations_in([&] { p = std::make_unique<int>(3); }), 1);
    EXPECT_EQ(*p, 3);
}

}  // namespace
}  // namespace ratslam
