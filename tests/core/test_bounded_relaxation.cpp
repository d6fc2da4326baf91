// Relaxation with a per-frame budget of link updates (exp_relax_max_updates):
// exactly today's relaxation while the map is small, a bounded number of link
// updates per frame when it is large, and the same map in the end.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <memory>
#include <vector>

#include "loop_world.hpp"
#include "ratslam/engine.hpp"
#include "ratslam/experience_map.hpp"
#include "test_helpers.hpp"

namespace ratslam {
namespace {

using testing::LoopWorld;
using testing::Rng;

// A drifted chain of `count` experiences round a circle with noisy links, and
// a closure from every 10th of the second half back to the first half.
std::unique_ptr<ExperienceMap> drifted_loop(std::uint32_t count, std::uint32_t budget) {
    ExperienceMapParams p;
    p.exp_max_experiences = count;
    p.exp_max_links = 2 * count;
    p.exp_relax_max_updates = budget;
    auto map = std::make_unique<ExperienceMap>(p);
    Rng rng(count);
    const double step = 6.28318530717958647692 / count;
    for (std::uint32_t i = 0; i < count; ++i) {
        Experience e;
        const double a = step * i * (1.0 + 0.05 * rng.uniform());
        e.x = 10.0 * std::sin(a);
        e.y = 10.0 * (1.0 - std::cos(a));
        e.th = wrap_angle(a);
        map->add_experience(e);
    }
    auto link = [&](std::uint32_t from, std::uint32_t to) {
        const double a = step * from, b = step * to;
        LinkGeometry g = ExperienceMap::geometry(10.0 * std::sin(a), 10.0 * (1.0 - std::cos(a)), wrap_angle(a),
                                                 10.0 * std::sin(b), 10.0 * (1.0 - std::cos(b)), wrap_angle(b));
        g.d *= 1.0 + 0.02 * (rng.uniform() - 0.5);
        map->add_link(GlobalId{0, map->link_count()}, from, to, g, 1.0);
    };
    for (std::uint32_t i = 0; i + 1 < count; ++i) link(i, i + 1);
    for (std::uint32_t i = count / 2; i < count; i += 10) link(i, i - count / 2);
    return map;
}

bool same_poses(const ExperienceMap& a, const ExperienceMap& b) {
    if (a.size() != b.size()) return false;
    for (std::uint32_t i = 0; i < a.size(); ++i) {
        const Experience &ea = a.experience(i), &eb = b.experience(i);
        if (std::memcmp(&ea.x, &eb.x, sizeof(double)) != 0 || std::memcmp(&ea.y, &eb.y, sizeof(double)) != 0 ||
            std::memcmp(&ea.th, &eb.th, sizeof(double)) != 0)
            return false;
    }
    return true;
}

// While exp_loops x links fits the budget, a frame is exactly relax(exp_loops).
TEST(BoundedRelaxation, WithinTheBudgetIsTheFullRelaxation) {
    auto bounded = drifted_loop(100, 20 * 104);  // 99 chain links + 5 closures = 104
    auto full = drifted_loop(100, 0);
    ASSERT_EQ(bounded->link_count(), 104u);
    for (int frame = 0; frame < 5; ++frame) {
        EXPECT_EQ(bounded->relax_bounded(20), 20u * 104u);
        EXPECT_EQ(full->relax(20), 20u * 104u);
    }
    EXPECT_TRUE(same_poses(*bounded, *full));
}

// 0 means no limit.
TEST(BoundedRelaxation, ZeroBudgetMeansNoLimit) {
    auto unlimited = drifted_loop(300, 0);
    auto full = drifted_loop(300, 0);
    EXPECT_EQ(unlimited->relax_bounded(20), 20u * unlimited->link_count());
    full->relax(20);
    EXPECT_TRUE(same_poses(*unlimited, *full));
}

// Over the budget a frame makes exactly `budget` link updates, continuing
// the link-order sweep where the last frame stopped: after frames x budget =
// sweeps x links updates the map is bit for bit relax(sweeps).
TEST(BoundedRelaxation, OverTheBudgetFramesContinueTheSameSweeps) {
    auto bounded = drifted_loop(100, 78);  // 104 links: 4 frames of 78 = 3 sweeps
    auto full = drifted_loop(100, 0);
    for (int frame = 0; frame < 4 * 25; ++frame) EXPECT_EQ(bounded->relax_bounded(20), 78u);
    full->relax(3 * 25);
    EXPECT_TRUE(same_poses(*bounded, *full));
}

// The cost of a frame does not grow with the map once the budget is reached.
TEST(BoundedRelaxation, LinkUpdatesPerFrameStayAtTheBudgetAsTheMapGrows) {
    for (std::uint32_t count : {100u, 1000u, 20000u}) {
        auto map = drifted_loop(count, 5000);
        const std::uint64_t wanted = 20ull * map->link_count();
        EXPECT_EQ(map->relax_bounded(20), std::min<std::uint64_t>(wanted, 5000)) << count;
    }
}

// The engine on a loop driven three times with scaled and biased odometry: with a budget
// far below exp_loops x links, every frame stays within it, the graph is the
// same (relaxation does not steer what the robot links), and after the robot
// has stood still for a while (frames with no new links) the map matches the
// unbounded engine's to within 1e-9 m on a 4 m radius loop.
TEST(BoundedRelaxation, EngineMapConvergesToTheFullRelaxationsMap) {
    LoopWorld world;
    world.odo_scale = 1.1;
    world.vrot_bias = 0.1;  // dead reckoning does not close the loop
    Params full_params = LoopWorld::params();
    full_params.em.exp_relax_max_updates = 0;
    Params bounded_params = full_params;
    constexpr std::uint32_t kBudget = 60;
    bounded_params.em.exp_relax_max_updates = kBudget;
    Engine full(full_params, 0, world.width, world.height), bounded(bounded_params, 0, world.width, world.height);
    std::uint64_t over_budget_frames = 0;
    for (int i = 0; i < 3 * world.places + 1; ++i) {
        const testing::Image img = world.frame(i);
        const Odometry odo = world.odometry();
        const FrameResult rf = full.process(img.view(), i * world.dt, &odo);
        const FrameResult rb = bounded.process(img.view(), i * world.dt, &odo);
        const std::uint64_t wanted = 20ull * bounded.map().experiences().link_count();
        EXPECT_EQ(rf.link_updates, 20ull * full.map().experiences().link_count());
        EXPECT_EQ(rb.link_updates, std::min<std::uint64_t>(wanted, kBudget)) << "frame " << i;
        if (wanted > kBudget) ++over_budget_frames;
    }
    EXPECT_GT(over_budget_frames, 100u);  // the budget really did bind
    ExperienceMap& mf = full.map().experiences();
    ExperienceMap& mb = bounded.map().experiences();
    ASSERT_EQ(mb.size(), mf.size());
    ASSERT_EQ(mb.link_count(), mf.link_count());
    for (std::uint32_t l = 0; l < mf.link_count(); ++l) {
        ASSERT_EQ(mb.link(l).from, mf.link(l).from);
        ASSERT_EQ(mb.link(l).to, mf.link(l).to);
    }
    EXPECT_GT(full.robot().counters().loop_closures, 0u);
    auto largest_distance = [&] {
        double worst = 0.0;
        for (std::uint32_t i = 0; i < mf.size(); ++i)
            worst = std::max(worst, std::hypot(mb.experience(i).x - mf.experience(i).x,
                                               mb.experience(i).y - mf.experience(i).y));
        return worst;
    };
    // Straight after the drive the bounded map lags behind (it has had far
    // fewer updates), so the comparison below is not trivially true.
    const double lagging = largest_distance();
    EXPECT_GT(lagging, 1e-3);
    // Standing still: relaxation goes on frame by frame.
    for (int frame = 0; frame < 3000; ++frame) {
        mf.relax_bounded(20);
        mb.relax_bounded(20);
    }
    const double settled = largest_distance();
    EXPECT_LT(settled, 1e-9);
    std::printf("largest distance bounded vs full: %.3g m after the drive, %.3g m after settling\n", lagging, settled);
}


// The largest distance between the same experience in two maps (m).
double largest_move(const ExperienceMap& a, const ExperienceMap& b) {
    double worst = 0.0;
    for (std::uint32_t i = 0; i < a.size(); ++i)
        worst = std::max(worst, std::hypot(a.experience(i).x - b.experience(i).x, a.experience(i).y - b.experience(i).y));
    return worst;
}

// Whole passes at rest until settled (at most `cap`).
int passes_to_settle(ExperienceMap& map, int cap) {
    int n = 0;
    for (; !map.settled() && n < cap; ++n) map.relax_at_rest(map.link_count());
    return n;
}

TEST(SettledRelaxation, SettlesOnlyAtTheFixedPointOfTheSweep) {
    auto map = drifted_loop(200, 0);
    EXPECT_FALSE(map->settled()) << "never relaxed";
    map->relax_at_rest(map->link_count());
    EXPECT_FALSE(map->settled()) << "one pass is no evidence";
    const int passes = passes_to_settle(*map, 1000000);
    ASSERT_TRUE(map->settled());
    EXPECT_GT(passes, 10) << "a drifted loop with disagreeing closures takes many passes";
    // Settled means relaxing on changes nothing that matters: far less than
    // what the settling passes moved.
    auto before = drifted_loop(200, 0);
    const double settling = largest_move(*before, *map);
    auto further = drifted_loop(200, 0);
    further->relax_at_rest(static_cast<std::uint64_t>(11 * passes + 1) * further->link_count());
    const double after = largest_move(*map, *further);
    std::printf("%d passes to settle, moving up to %.3g m; %d passes more move it %.3g m\n", passes, settling,
                10 * passes, after);
    EXPECT_LT(after, 2e-3);
    EXPECT_LT(after, 1e-3 * settling);
}

TEST(SettledRelaxation, AnAddedLinkOrExperienceUnsettles) {
    auto map = drifted_loop(100, 0);
    passes_to_settle(*map, 1000000);
    ASSERT_TRUE(map->settled());
    // A link that agrees with the map: it changes no residual, yet the map
    // is not called settled until passes with it have shown that.
    const Experience &a = map->experience(10), &b = map->experience(60);
    map->add_link(GlobalId{0, map->link_count()}, 10, 60, ExperienceMap::geometry(a.x, a.y, a.th, b.x, b.y, b.th), 1.0);
    EXPECT_FALSE(map->settled());
    map->relax_at_rest(map->link_count());
    EXPECT_FALSE(map->settled());
    passes_to_settle(*map, 1000000);
    ASSERT_TRUE(map->settled());
    // A frame's relaxation is not measured: settled no longer holds.
    map->relax_bounded(20);
    EXPECT_FALSE(map->settled());
    ExperienceMapParams p;
    p.exp_max_experiences = 200;
    p.exp_max_links = 400;
    ExperienceMap grown(p);
    grown.add_experience(Experience{});
    grown.add_experience(Experience{});
    grown.add_link(GlobalId{0, 0}, 0, 1, ExperienceMap::geometry(0, 0, 0, 1, 0, 0), 1.0);
    passes_to_settle(grown, 1000);
    ASSERT_TRUE(grown.settled()) << "two experiences and one link settle at once";
    grown.add_experience(Experience{});
    EXPECT_FALSE(grown.settled());
    grown.clear();
    EXPECT_FALSE(grown.settled());
}

TEST(SettledRelaxation, PassesSpanningCallsSettleAtTheSameMap) {
    // Half a pass per call against a whole one: the same updates in the same
    // order, so the same map at the same pass.
    auto whole = drifted_loop(300, 0);
    auto halves = drifted_loop(300, 0);
    const std::uint32_t links = whole->link_count();
    ASSERT_EQ(links % 2, 0u);
    const int passes = passes_to_settle(*whole, 1000000);
    int calls = 0;
    for (; !halves->settled() && calls < 10000000; ++calls) halves->relax_at_rest(links / 2);
    ASSERT_TRUE(halves->settled());
    EXPECT_EQ(calls, 2 * passes);
    EXPECT_TRUE(same_poses(*whole, *halves));
}

TEST(SettledRelaxation, AMapWithoutLinksIsSettledAtOnce) {
    ExperienceMapParams p;
    p.exp_max_experiences = 4;
    p.exp_max_links = 4;
    ExperienceMap map(p);
    map.add_experience(Experience{});
    EXPECT_EQ(map.relax_at_rest(1000), 0u);
    EXPECT_TRUE(map.settled());
}

}  // namespace
}  // namespace ratslam
