// Counts heap allocations made while the engine processes frames: once the
// engine is constructed, the per-frame path must not allocate.
#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <memory>
#include <new>

#include "loop_world.hpp"
#include "ratslam/engine.hpp"

namespace {
std::atomic<long> g_allocations{0};
std::atomic<bool> g_counting{false};
}  // namespace

void* operator new(std::size_t size) {
    if (g_counting.load(std::memory_order_relaxed)) g_allocations.fetch_add(1, std::memory_order_relaxed);
    if (void* p = std::malloc(size == 0 ? 1 : size)) return p;
    throw std::bad_alloc();
}
void* operator new[](std::size_t size) { return operator new(size); }
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }

namespace ratslam {
namespace {

using testing::Image;
using testing::LoopWorld;

void drive_without_allocating(bool visual_odometry, int match_threads = 1) {
    LoopWorld world;
    world.odo_scale = 1.05;
    world.vrot_bias = 0.04;
    Params params = LoopWorld::params();
    params.lv.vt_match_threads = match_threads;
    auto engine = std::make_unique<Engine>(params, 0, world.width, world.height);
    ASSERT_EQ(engine->robot().local_view().match_threads(), static_cast<unsigned>(match_threads));
    std::vector<Image> frames;
    for (int i = 0; i < 3 * world.places; ++i) frames.push_back(world.frame(i));
    const Odometry odo = world.odometry();
    long during = 0;
    for (int i = 0; i < 3 * world.places; ++i) {
        g_allocations = 0;
        g_counting = true;
        engine->process(frames[static_cast<std::size_t>(i)].view(), i * world.dt, visual_odometry ? nullptr : &odo);
        g_counting = false;
        during += g_allocations;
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

TEST(NoAllocation, CounterSeesAllocations) {
    // The counter itself works (so a zero above means something).
    g_allocations = 0;
    g_counting = true;
    auto p = std::make_unique<int>(3);
    g_counting = false;
    EXPECT_EQ(g_allocations.load(), 1);
    EXPECT_EQ(*p, 3);
}

}  // namespace
}  // namespace ratslam
