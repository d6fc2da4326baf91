#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "ratslam/experience_map.hpp"
#include "ratslam/merge.hpp"
#include "ratslam/pose_graph.hpp"
#include "test_helpers.hpp"

namespace ratslam {
namespace {

constexpr double kPi = 3.14159265358979323846;

ExperienceMapParams params() { return testing::small_map_params(); }

struct Pose {
    double x, y, th;
};

std::uint32_t add(ExperienceMap& em, std::uint16_t robot, std::uint32_t seq, Pose p) {
    Experience e;
    e.id = GlobalId{robot, seq};
    e.x = p.x;
    e.y = p.y;
    e.th = p.th;
    e.template_index = 0;
    return em.add_experience(e);
}

void link(ExperienceMap& em, std::uint32_t seq, std::uint32_t from, std::uint32_t to, Pose a, Pose b) {
    em.add_link(GlobalId{0, seq}, from, to, ExperienceMap::geometry(a.x, a.y, a.th, b.x, b.y, b.th), 1.0);
}

PoseGraphSigmas sigmas() { return pose_graph_sigmas(ExperienceMapParams{}); }

// A robot's square loop of eight places, each link its exact odometry, the
// last closing onto the first: every link agrees with the true poses.
struct SquareLoop {
    ExperienceMap em{params()};
    std::vector<Pose> truth;
    SquareLoop() {
        for (int i = 0; i < 8; ++i) {
            const int side = i / 2;
            const double along = (i % 2) * 1.0;
            const double th = side * kPi / 2;
            const double corners[4][2] = {{0, 0}, {2, 0}, {2, 2}, {0, 2}};
            truth.push_back({corners[side][0] + along * std::cos(th), corners[side][1] + along * std::sin(th), th});
        }
        for (std::uint32_t i = 0; i < 8; ++i) add(em, 0, i, truth[i]);
        for (std::uint32_t i = 0; i < 8; ++i) link(em, i, i, (i + 1) % 8, truth[i], truth[(i + 1) % 8]);
    }
};

TEST(PoseGraph, RecoversTheTruePosesFromADisturbedMapWhoseLinksAgree) {
    SquareLoop loop;
    // Every pose but the anchor's pushed off (up to 0.3 m and 0.25 rad).
    for (std::uint32_t i = 1; i < 8; ++i) {
        Experience& e = loop.em.experience(i);
        e.x += 0.3 * std::sin(1.7 * i);
        e.y -= 0.3 * std::cos(2.3 * i);
        e.th = wrap_angle(e.th + 0.25 * std::sin(0.9 * i + 1.0));
    }
    const PoseGraphResult r = solve_pose_graph(loop.em, sigmas());
    ASSERT_TRUE(r.solved);
    EXPECT_GT(r.cost_before, 1000.0);
    EXPECT_LT(r.cost_after, 1e-12);
    EXPECT_LE(r.iterations, 6) << "Gauss-Newton converges in a few steps";
    for (std::uint32_t i = 0; i < 8; ++i) {
        const Experience& e = loop.em.experience(i);
        EXPECT_NEAR(e.x, loop.truth[i].x, 1e-9) << i;
        EXPECT_NEAR(e.y, loop.truth[i].y, 1e-9) << i;
        EXPECT_NEAR(wrap_angle(e.th - loop.truth[i].th), 0.0, 1e-9) << i;
    }
}

TEST(PoseGraph, TheAnchorStaysWhereItIs) {
    SquareLoop loop;
    loop.em.link(7).d += 0.5;  // a closure that disagrees: the loop must give
    const Experience before = loop.em.experience(3);
    ASSERT_TRUE(solve_pose_graph(loop.em, sigmas(), kPoseGraphMaxIterations, 3).solved);
    EXPECT_EQ(loop.em.experience(3).x, before.x);
    EXPECT_EQ(loop.em.experience(3).y, before.y);
    EXPECT_EQ(loop.em.experience(3).th, before.th);
    EXPECT_GT(std::abs(loop.em.experience(7).x - loop.truth[7].x) + std::abs(loop.em.experience(7).y - loop.truth[7].y),
              0.01);
}

// Two robots drove one stretch side by side: A measured 1.0 m, B 1.2 m, and
// both ends were joined (two views matched). The loop A0 -> A1 -> B1 -> B0
// -> A0 disagrees by 0.2 m, which least squares shares out in proportion to
// each link's variance: a robot's own link takes sigma_own² / (2 sigma_own² +
// 2 sigma_peer²) of it, a join the rest. Relaxation's equal shares, or the
// own sigma used for the joins, would give each link 0.05 m.
TEST(PoseGraph, ALoopsDisagreementIsSharedByTheLinksVariances) {
    ExperienceMap em(params());
    const std::uint32_t a0 = add(em, 0, 0, {0, 0, 0}), a1 = add(em, 0, 1, {1, 0, 0});
    const std::uint32_t b0 = add(em, 1, 0, {0, 0, 0}), b1 = add(em, 1, 1, {1.2, 0, 0});
    em.add_link(GlobalId{0, 0}, a0, a1, LinkGeometry{1.0, 0.0, 0.0}, 1.0);
    em.add_link(GlobalId{1, 0}, b0, b1, LinkGeometry{1.2, 0.0, 0.0}, 1.0);
    em.add_link(GlobalId{kMergeRobot, 0}, b0, a0, LinkGeometry{0.0, 0.0, 0.0}, 0.0);
    em.add_link(GlobalId{kMergeRobot, 1}, b1, a1, LinkGeometry{0.0, 0.0, 0.0}, 0.0);
    const PoseGraphSigmas s = sigmas();
    ASSERT_LT(s.own_m, s.peer_m);
    ASSERT_TRUE(solve_pose_graph(em, s).solved);
    const double own_share = 0.2 * s.own_m * s.own_m / (2 * s.own_m * s.own_m + 2 * s.peer_m * s.peer_m);
    EXPECT_NEAR(em.experience(a1).x - em.experience(a0).x, 1.0 + own_share, 1e-9);
    EXPECT_NEAR(em.experience(b1).x - em.experience(b0).x, 1.2 - own_share, 1e-9);
    EXPECT_NEAR(em.experience(b0).x - em.experience(a0).x, -(0.1 - own_share), 1e-9);
    EXPECT_NEAR(em.experience(b1).x - em.experience(a1).x, 0.1 - own_share, 1e-9);
    for (std::uint32_t e : {a0, a1, b0, b1}) {
        EXPECT_NEAR(em.experience(e).y, 0.0, 1e-9);
        EXPECT_NEAR(em.experience(e).th, 0.0, 1e-9);
    }
}

// A turn measured wrong shows in where the places stand, not only in the
// facings: e1's facing is 0.3 rad by its links' facings (which agree among
// themselves), but e2 stands straight ahead of e1 by one of its links and 2 m
// straight ahead of e0 by another, so e1 faced 0. Relaxation corrects facings
// by facings alone and would keep 0.3; the solve turns e1 by the positions,
// all the way where the facings are not trusted.
TEST(PoseGraph, PositionsCorrectFacings) {
    for (const double facing_sigma : {sigmas().own_rad, 10.0}) {
        ExperienceMap em(params());
        const Pose p0{0, 0, 0}, p1{1, 0, 0.3}, p2{2, 0, 0};
        const std::uint32_t e0 = add(em, 0, 0, p0), e1 = add(em, 0, 1, p1), e2 = add(em, 0, 2, p2);
        em.add_link(GlobalId{0, 0}, e0, e1, LinkGeometry{1.0, 0.0, 0.3}, 1.0);
        em.add_link(GlobalId{0, 1}, e1, e2, LinkGeometry{1.0, 0.0, -0.3}, 1.0);
        em.add_link(GlobalId{0, 2}, e0, e2, LinkGeometry{2.0, 0.0, 0.0}, 1.0);
        PoseGraphSigmas s = sigmas();
        s.own_rad = facing_sigma;
        ASSERT_TRUE(solve_pose_graph(em, s).solved);
        const double th1 = em.experience(e1).th;
        if (facing_sigma < 1.0) {
            EXPECT_LT(th1, 0.28) << "turned by the positions";
            EXPECT_GT(th1, 0.1) << "but the facings still count";
        } else {
            EXPECT_NEAR(th1, 0.0, 1e-3);
            EXPECT_NEAR(em.experience(e2).x, 2.0, 1e-3);
            EXPECT_NEAR(em.experience(e2).y, 0.0, 1e-3);
        }
    }
}

TEST(PoseGraph, AnUnlinkedExperienceStaysPut) {
    SquareLoop loop;
    const std::uint32_t alone = add(loop.em, 2, 0, {5, 5, 1});
    loop.em.link(7).d += 0.5;
    ASSERT_TRUE(solve_pose_graph(loop.em, sigmas()).solved);
    EXPECT_NEAR(loop.em.experience(alone).x, 5.0, 1e-9);
    EXPECT_NEAR(loop.em.experience(alone).y, 5.0, 1e-9);
    EXPECT_NEAR(loop.em.experience(alone).th, 1.0, 1e-9);
}

TEST(PoseGraph, NothingToSolveIsNoSolve) {
    ExperienceMap em(params());
    EXPECT_FALSE(solve_pose_graph(em, sigmas()).solved);
    add(em, 0, 0, {1, 2, 3});
    EXPECT_FALSE(solve_pose_graph(em, sigmas()).solved);  // no link
    EXPECT_EQ(em.experience(0).x, 1.0);
}

TEST(PoseGraph, AtRestOnlyWhenTheKeySaysSo) {
    ExperienceMapParams p;
    SquareLoop off, on;
    off.em.link(7).d += 0.5;
    on.em.link(7).d += 0.5;
    p.exp_solve_at_rest = 0;
    EXPECT_FALSE(solve_at_rest(off.em, p).solved);
    for (std::uint32_t i = 0; i < 8; ++i) EXPECT_EQ(off.em.experience(i).x, off.truth[i].x);
    p.exp_solve_at_rest = 1;
    EXPECT_TRUE(solve_at_rest(on.em, p).solved);
    EXPECT_NE(on.em.experience(4).x, on.truth[4].x);
}

// A solved map is at its least-squares optimum: a frame's relaxation leaves
// it as it is, until something is added (or relaxation proper runs) again.
TEST(PoseGraph, ASolvedMapIsLeftAsItIsByFramesUntilSomethingChangesIt) {
    SquareLoop loop;
    loop.em.link(7).d += 0.5;  // the closure disagrees: relaxation would move the map
    EXPECT_FALSE(loop.em.solved());
    ASSERT_TRUE(solve_pose_graph(loop.em, sigmas()).solved);
    EXPECT_TRUE(loop.em.solved());
    std::vector<Pose> solved;
    for (std::uint32_t i = 0; i < 8; ++i) solved.push_back({loop.em.experience(i).x, loop.em.experience(i).y, loop.em.experience(i).th});
    EXPECT_EQ(loop.em.relax_bounded(20), 0u);
    for (std::uint32_t i = 0; i < 8; ++i) {
        EXPECT_EQ(loop.em.experience(i).x, solved[i].x) << i;
        EXPECT_EQ(loop.em.experience(i).th, solved[i].th) << i;
    }
    // A new experience (and its link) changes the map: frames relax it again.
    const std::uint32_t e = add(loop.em, 0, 8, {3, 0, 0});
    EXPECT_FALSE(loop.em.solved());
    link(loop.em, 8, 1, e, {2, 0, 0}, {3.2, 0, 0});
    EXPECT_EQ(loop.em.relax_bounded(20), 20u * loop.em.link_count());
    EXPECT_NE(loop.em.experience(4).x, solved[4].x);
    // Relaxation at rest, or a whole relaxation, unsolves it too.
    ASSERT_TRUE(solve_pose_graph(loop.em, sigmas()).solved);
    loop.em.relax_at_rest(3);
    EXPECT_FALSE(loop.em.solved());
    ASSERT_TRUE(solve_pose_graph(loop.em, sigmas()).solved);
    loop.em.relax(1);
    EXPECT_FALSE(loop.em.solved());
    // A solve that does not happen marks nothing.
    ExperienceMap lone(params());
    add(lone, 0, 0, {0, 0, 0});
    EXPECT_FALSE(solve_pose_graph(lone, sigmas()).solved);
    EXPECT_FALSE(lone.solved());
}

TEST(PoseGraph, SigmasComeFromTheKeysInDegrees) {
    ExperienceMapParams p;
    p.exp_solve_sigma_m = 0.1;
    p.exp_solve_sigma_deg = 180.0;
    p.exp_solve_peer_sigma_m = 0.3;
    p.exp_solve_peer_sigma_deg = 90.0;
    const PoseGraphSigmas s = pose_graph_sigmas(p);
    EXPECT_DOUBLE_EQ(s.own_m, 0.1);
    EXPECT_DOUBLE_EQ(s.own_rad, kPi);
    EXPECT_DOUBLE_EQ(s.peer_m, 0.3);
    EXPECT_DOUBLE_EQ(s.peer_rad, kPi / 2);
}

}  // namespace
}  // namespace ratslam
