#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "ratslam/experience_map.hpp"

namespace ratslam {
namespace {

constexpr double kPi = 3.14159265358979323846;

ExperienceMapParams params() {
    ExperienceMapParams p;
    p.exp_max_experiences = 100;
    p.exp_max_links = 200;
    return p;
}

std::uint32_t add(ExperienceMap& em, double x, double y, double th) {
    Experience e;
    e.x = x;
    e.y = y;
    e.th = th;
    e.template_index = 0;
    return em.add_experience(e);
}

TEST(ExperienceMap, LinkGeometryIsRelativeToTheSource) {
    const LinkGeometry g = ExperienceMap::geometry(1, 1, kPi / 2, 1, 3, kPi);
    EXPECT_NEAR(g.d, 2.0, 1e-12);
    EXPECT_NEAR(g.heading, 0.0, 1e-12);  // straight ahead of a robot facing +y
    EXPECT_NEAR(g.facing, kPi / 2, 1e-12);
}

TEST(ExperienceMap, RelaxationMovesBothEndsTowardsTheLink) {
    ExperienceMap em(params());
    const std::uint32_t a = add(em, 0, 0, 0), b = add(em, 2, 0, 0);
    em.add_link(GlobalId{0, 0}, a, b, LinkGeometry{1.0, 0.0, 0.0}, 1.0);
    em.relax(1);
    // Disagreement of 1 m, corrected by half: each end moves a quarter metre.
    EXPECT_NEAR(em.experience(a).x, 0.5, 1e-12);
    EXPECT_NEAR(em.experience(b).x, 1.5, 1e-12);
    em.relax(50);
    EXPECT_NEAR(em.experience(b).x - em.experience(a).x, 1.0, 1e-9);
    // The midpoint is kept: relaxation does not drift the map.
    EXPECT_NEAR(em.experience(a).x + em.experience(b).x, 2.0, 1e-9);
}

TEST(ExperienceMap, ALinkBetweenTwoRobotsExperiencesCorrectsAtThePeerRate) {
    ExperienceMapParams p = params();
    p.exp_correction = 0.5;
    p.exp_peer_correction = 0.1;
    ExperienceMap em(p);
    // Robot 0's a -> b (its own link) and a -> c, c learned by robot 1: each
    // 1 m and 0.2 rad too far apart.
    const std::uint32_t a = add(em, 0, 0, 0), b = add(em, 0, 2, 0.2), c = add(em, 2, 0, 0.2);
    em.experience(b).id = GlobalId{0, 1};
    em.experience(c).id = GlobalId{1, 0};
    em.add_link(GlobalId{0, 0}, a, b, LinkGeometry{1.0, kPi / 2, 0.0}, 1.0);
    em.add_link(GlobalId{0, 1}, a, c, LinkGeometry{1.0, 0.0, 0.0}, 1.0);
    em.relax(1);
    // The own link first: a and b each move half the disagreement towards each other.
    EXPECT_NEAR(em.experience(b).y, 1.5, 1e-12);
    EXPECT_NEAR(em.experience(b).th, 0.1, 1e-12);
    // Then the peer's, from a as the own link left it, (0, 0.5, 0.1): where
    // it puts c is off by (2 - cos 0.1, -0.5 - sin 0.1) and 0.1 rad, and
    // each end moves a tenth of that, not a half.
    const double ex = 0.1 * (2.0 - std::cos(0.1)), ey = 0.1 * (-0.5 - std::sin(0.1));
    EXPECT_NEAR(em.experience(c).x, 2.0 - ex, 1e-12);
    EXPECT_NEAR(em.experience(c).y, 0.0 - ey, 1e-12);
    EXPECT_NEAR(em.experience(c).th, 0.2 - 0.01, 1e-12);
    EXPECT_NEAR(em.experience(a).x, ex, 1e-12);
    EXPECT_NEAR(em.experience(a).y, 0.5 + ey, 1e-12);
    EXPECT_NEAR(em.experience(a).th, 0.1 + 0.01, 1e-12);
}

TEST(ExperienceMap, RelaxationClosesASquareLoopDrivenWithDrift) {
    // A 10 m square, 40 experiences, each 1 m apart; the odometry reads
    // 1.05 m per metre and turns 95 degrees at each corner, so dead
    // reckoning does not close. The last experience is linked back onto the
    // first (a loop closure with zero motion).
    ExperienceMap em(params());
    const double scale = 1.05, corner = 95.0 * kPi / 180.0;
    std::vector<std::uint32_t> ids;
    std::vector<std::pair<double, double>> truth;
    double x = 0, y = 0, th = 0, tx = 0, ty = 0, tth = 0;
    for (int i = 0; i < 40; ++i) {
        ids.push_back(add(em, x, y, th));
        truth.emplace_back(tx, ty);
        const bool turn = (i % 10) == 9;
        const double nth = th + (turn ? corner : 0.0);
        const double nx = x + scale * std::cos(nth), ny = y + scale * std::sin(nth);
        if (i + 1 < 40)
            em.add_link(GlobalId{0, static_cast<std::uint32_t>(i)}, ids.back(), static_cast<std::uint32_t>(i + 1),
                        ExperienceMap::geometry(x, y, th, nx, ny, nth), 1.0);
        x = nx, y = ny, th = nth;
        tth += turn ? kPi / 2 : 0.0;
        tx += std::cos(tth);
        ty += std::sin(tth);
    }
    // Closure: from the last experience, one more metre of motion reaches the first.
    // The last leg: turn at the corner, then one (mis-scaled) metre.
    em.add_link(GlobalId{0, 99}, ids.back(), ids.front(), LinkGeometry{scale, corner, corner}, 1.0);
    auto gap = [&] {
        const Experience& a = em.experience(ids.back());
        const Experience& b = em.experience(ids.front());
        const double ex = a.x + scale * std::cos(a.th + corner) - b.x, ey = a.y + scale * std::sin(a.th + corner) - b.y;
        return std::hypot(ex, ey);
    };
    const double before = gap();
    EXPECT_GT(before, 1.5);
    em.relax(2000);
    EXPECT_LT(gap(), 0.05 * before);
    // The relaxed map is a closed loop: the shape error of the corners relative
    // to each other shrinks well below the dead-reckoned one.
    const Experience& c0 = em.experience(ids[0]);
    const Experience& c2 = em.experience(ids[20]);
    const double true_diagonal = std::hypot(truth[20].first - truth[0].first, truth[20].second - truth[0].second);
    EXPECT_NEAR(std::hypot(c2.x - c0.x, c2.y - c0.y), scale * true_diagonal, 1.0);
}

TEST(ExperienceMap, DijkstraFindsTheShortestPathByLinkTime) {
    ExperienceMap em(params());
    for (int i = 0; i < 6; ++i) add(em, i, 0, 0);
    // 0-1-2-3 costs 1+1+1 = 3; 0-4-3 costs 1+5 = 6; 0-5 is a dead end; links
    // are usable both ways (2 -> 1 stored backwards).
    em.add_link(GlobalId{0, 0}, 0, 1, {}, 1.0);
    em.add_link(GlobalId{0, 1}, 2, 1, {}, 1.0);
    em.add_link(GlobalId{0, 2}, 2, 3, {}, 1.0);
    em.add_link(GlobalId{0, 3}, 0, 4, {}, 1.0);
    em.add_link(GlobalId{0, 4}, 4, 3, {}, 5.0);
    em.add_link(GlobalId{0, 5}, 0, 5, {}, 0.5);
    std::vector<std::uint32_t> path;
    EXPECT_DOUBLE_EQ(em.shortest_path(0, 3, path), 3.0);
    EXPECT_EQ(path, (std::vector<std::uint32_t>{0, 1, 2, 3}));
    // A shortcut changes the answer.
    em.add_link(GlobalId{0, 6}, 4, 3, {}, 0.5);
    EXPECT_DOUBLE_EQ(em.shortest_path(0, 3, path), 1.5);
    EXPECT_EQ(path, (std::vector<std::uint32_t>{0, 4, 3}));
    // Unreachable.
    const std::uint32_t lonely = add(em, 9, 9, 0);
    EXPECT_LT(em.shortest_path(0, lonely, path), 0.0);
    EXPECT_TRUE(path.empty());
}

TEST(ExperienceMap, ArenasRefuseWhenFull) {
    ExperienceMapParams p;
    p.exp_max_experiences = 2;
    p.exp_max_links = 1;
    ExperienceMap em(p);
    EXPECT_EQ(add(em, 0, 0, 0), 0u);
    EXPECT_EQ(add(em, 1, 0, 0), 1u);
    EXPECT_EQ(add(em, 2, 0, 0), kNone);
    EXPECT_EQ(em.add_link(GlobalId{}, 0, 1, {}, 1), 0u);
    EXPECT_EQ(em.add_link(GlobalId{}, 1, 0, {}, 1), kNone);
    EXPECT_TRUE(em.linked(1, 0));
}

TEST(ExperienceMap, WrapAngle) {
    EXPECT_NEAR(wrap_angle(3 * kPi), kPi, 1e-12);
    EXPECT_NEAR(wrap_angle(-kPi), kPi, 1e-12);
    EXPECT_NEAR(wrap_angle(-3.5 * kPi), 0.5 * kPi, 1e-12);
}

}  // namespace
}  // namespace ratslam
