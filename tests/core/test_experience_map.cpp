#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "ratslam/experience_map.hpp"
#include "ratslam/merge.hpp"
#include "test_helpers.hpp"

namespace ratslam {
namespace {

constexpr double kPi = 3.14159265358979323846;

ExperienceMapParams params() { return testing::small_map_params(); }

std::uint32_t add(ExperienceMap& em, double x, double y, double th) {
    Experience e;
    e.x = x;
    e.y = y;
    e.th = th;
    e.template_index = 0;
    return em.add_experience(e);
}

// Robot `robot`'s experience at (x, y, th), numbered `seq`.
std::uint32_t add_of(ExperienceMap& em, std::uint16_t robot, std::uint32_t seq, double x, double y, double th) {
    Experience e;
    e.id = GlobalId{robot, seq};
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
    const std::uint32_t a = add(em, 0, 0, 0), b = add_of(em, 0, 1, 0, 2, 0.2), c = add_of(em, 1, 0, 2, 0, 0.2);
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

// A join: the zero-length, zero-time link of a merge (eq. 3.23).
std::uint32_t join(ExperienceMap& em, std::uint32_t a, std::uint32_t b) {
    return em.add_link(GlobalId{0xFFFF, a * 1000 + b}, a, b, LinkGeometry{}, 0.0);
}

// Robots 0 and 1 both drove from one place to the next: a0 -> a1 and
// b0 -> b1, each 1 m, while the map holds them 2 m apart. A merge joined
// a0 to b0 and a1 to b1. Links in order: a0->a1, a0-b0, b1-a1, b0->b1.
struct TwoParallelSteps {
    std::uint32_t a0, a1, b0, b1, la, j0, j1, lb;
    explicit TwoParallelSteps(ExperienceMap& em) {
        a0 = add_of(em, 0, 0, 0, 0, 0);
        a1 = add_of(em, 0, 1, 2, 0, 0);
        b0 = add_of(em, 1, 0, 0, 0, 0);
        b1 = add_of(em, 1, 1, 2, 0, 0);
        la = em.add_link(GlobalId{0, 0}, a0, a1, LinkGeometry{1.0, 0.0, 0.0}, 1.0);
        j0 = join(em, a0, b0);
        j1 = join(em, b1, a1);
        lb = em.add_link(GlobalId{1, 0}, b0, b1, LinkGeometry{1.0, 0.0, 0.0}, 1.0);
    }
};

ExperienceMapParams half_rates() {
    ExperienceMapParams p = params();
    p.exp_correction = 0.5;
    p.exp_peer_correction = 0.5;
    return p;
}

TEST(ParallelLinks, TwoRobotsLinksBetweenTheSamePlacesAreCountedAsParallel) {
    ExperienceMap em(half_rates());
    const TwoParallelSteps s(em);
    const std::vector<std::uint32_t> n = parallel_link_counts(em);
    ASSERT_EQ(n.size(), 4u);
    EXPECT_EQ(n[s.la], 2u);
    EXPECT_EQ(n[s.lb], 2u);
    EXPECT_EQ(n[s.j0], 1u);  // joins are not counted, nor divided
    EXPECT_EQ(n[s.j1], 1u);
    EXPECT_TRUE(is_join(em, em.link(s.j0)));
    EXPECT_FALSE(is_join(em, em.link(s.la)));
}

TEST(ParallelLinks, SharedRelaxationDividesAParallelLinksCorrectionAndEachDoesNot) {
    // One pass, link by link (every rate 0.5; a parallel step's 0.25 shared).
    ExperienceMap shared(half_rates());
    const TwoParallelSteps s(shared);
    EXPECT_EQ(shared.relax_shared(1, parallel_link_counts(shared)), 4u);
    // a0->a1: 1 m off, a quarter each: a0 0.25, a1 1.75. Join a0-b0, 0.25
    // apart, undivided: both 0.125. Join b1-a1: 0.25 apart: both 1.875.
    // b0->b1: 0.75 m off, a quarter each: b0 0.3125, b1 1.6875.
    EXPECT_NEAR(shared.experience(s.a0).x, 0.125, 1e-12);
    EXPECT_NEAR(shared.experience(s.a1).x, 1.875, 1e-12);
    EXPECT_NEAR(shared.experience(s.b0).x, 0.3125, 1e-12);
    EXPECT_NEAR(shared.experience(s.b1).x, 1.6875, 1e-12);
    // The same pass at each link's own rate (OpenRatSLAM's): a0 0.5, a1
    // 1.5; both 0.25; both 1.75; b0->b1 0.5 m off, half each: 0.5 and 1.5.
    ExperienceMap each(half_rates());
    const TwoParallelSteps e(each);
    each.relax(1);
    EXPECT_NEAR(each.experience(e.a0).x, 0.25, 1e-12);
    EXPECT_NEAR(each.experience(e.a1).x, 1.75, 1e-12);
    EXPECT_NEAR(each.experience(e.b0).x, 0.5, 1e-12);
    EXPECT_NEAR(each.experience(e.b1).x, 1.5, 1e-12);
}

TEST(ParallelLinks, ALinkWithoutACountOrWithZeroRelaxesAtItsOwnRate) {
    ExperienceMap each(half_rates()), none(half_rates()), zeros(half_rates()), shared(half_rates());
    const TwoParallelSteps e(each), n(none), z(zeros), s(shared);
    each.relax(1);
    EXPECT_EQ(none.relax_shared(1, {}), 4u);
    EXPECT_EQ(zeros.relax_shared(1, {0, 0, 0, 0}), 4u);
    shared.relax_shared(1, {2});  // only the first link has a count
    for (std::uint32_t i : {e.a0, e.a1, e.b0, e.b1}) {
        EXPECT_EQ(none.experience(i).x, each.experience(i).x) << "experience " << i;
        EXPECT_EQ(zeros.experience(i).x, each.experience(i).x) << "experience " << i;
    }
    // a0->a1 at a quarter (0.25, 1.75); the joins then pull b0 and b1 as
    // in the shared pass; b0->b1 at its own half rate.
    EXPECT_NEAR(shared.experience(s.a0).x, 0.125, 1e-12);
    EXPECT_NEAR(shared.experience(s.a1).x, 1.875, 1e-12);
    EXPECT_NEAR(shared.experience(s.b0).x, 0.5, 1e-12);
    EXPECT_NEAR(shared.experience(s.b1).x, 1.5, 1e-12);
    EXPECT_TRUE(parallel_link_counts(ExperienceMap(params())).empty());
}

// A ring of 80 experiences dead-reckoned 0.1 m a step, turning 5% too little
// each step, and closed by a link from the last to the first that says where
// the first truly is: the closure's disagreement reaches round the ring only
// after many passes (the offline merge's long loops, roads).
void biased_ring(ExperienceMap& em) {
    constexpr int kSteps = 80;
    const double turn = 2.0 * kPi / kSteps;
    double x = 0.0, y = 0.0, th = 0.0;
    std::uint32_t previous = add(em, x, y, th), first = previous;
    for (int i = 1; i < kSteps; ++i) {
        x += 0.1 * std::cos(th);
        y += 0.1 * std::sin(th);
        th += 0.95 * turn;
        const std::uint32_t e = add(em, x, y, th);
        em.add_link(GlobalId{0, static_cast<std::uint32_t>(i)}, previous, e, LinkGeometry{0.1, 0.0, 0.95 * turn}, 1.0);
        previous = e;
    }
    em.add_link(GlobalId{0, kSteps}, previous, first, LinkGeometry{0.1, 0.0, turn}, 1.0);
}

// The largest distance between the same experience in two maps.
double largest_move(const ExperienceMap& a, const ExperienceMap& b) {
    double most = 0.0;
    for (std::uint32_t i = 0; i < a.size(); ++i)
        most = std::max(most, std::hypot(a.experience(i).x - b.experience(i).x, a.experience(i).y - b.experience(i).y));
    return most;
}

TEST(ParallelLinks, RelaxingUntilSettledGoesOnPastItsMinimumUntilTheMapStopsChanging) {
    ExperienceMap settled(params()), ten(params()), further(params());
    biased_ring(settled);
    biased_ring(ten);
    biased_ring(further);
    const int passes = settled.relax_shared_until_settled(10, 100000, {});
    RecordProperty("passes", std::to_string(passes));
    EXPECT_GT(passes, 10);
    EXPECT_LT(passes, 100000);
    EXPECT_TRUE(settled.settled());
    ten.relax_shared(10, {});
    further.relax_shared(passes + 10000, {});
    // Settled, the map is where far more passes leave it; ten passes were
    // far from it.
    const double settled_off = largest_move(settled, further), ten_off = largest_move(ten, further);
    RecordProperty("settled_off_m", std::to_string(settled_off));
    RecordProperty("ten_passes_off_m", std::to_string(ten_off));
    EXPECT_LT(settled_off, 0.01);
    EXPECT_GT(ten_off, 10.0 * settled_off);
    EXPECT_GT(ten_off, 0.05);
}

TEST(ParallelLinks, RelaxingUntilSettledMakesAtLeastTheMinimumAndAtMostTheMaximum) {
    ExperienceMap agreeing(params()), ring(params());
    const std::uint32_t a = add(agreeing, 0, 0, 0), b = add(agreeing, 1, 0, 0);
    agreeing.add_link(GlobalId{0, 0}, a, b, LinkGeometry{1.0, 0.0, 0.0}, 1.0);
    EXPECT_EQ(agreeing.relax_shared_until_settled(50, 100000, {}), 50);  // settled after 3, the minimum counts
    biased_ring(ring);
    EXPECT_EQ(ring.relax_shared_until_settled(1, 5, {}), 5);
    EXPECT_FALSE(ring.settled());
}

TEST(ParallelLinks, AreCountedAcrossEveryJoinedRobotAndNeverInOneRobotsMap) {
    ExperienceMap em(params());
    // One robot: a triangle and a closure back onto the start; each pair of
    // experiences is linked once, so every link counts 1.
    const std::uint32_t s0 = add_of(em, 0, 0, 0, 0, 0), s1 = add_of(em, 0, 1, 1, 0, 0), s2 = add_of(em, 0, 2, 1, 1, 0);
    em.add_link(GlobalId{0, 0}, s0, s1, LinkGeometry{1.0, 0.0, 0.0}, 1.0);
    em.add_link(GlobalId{0, 1}, s1, s2, LinkGeometry{1.0, 1.5, 0.0}, 1.0);
    em.add_link(GlobalId{0, 2}, s2, s0, LinkGeometry{1.4, -2.3, 0.0}, 1.0);
    // A zero-length link of one robot's own is a closure, not a join: s3
    // stays a place of its own, so s1 -> s3 is not parallel to s1 -> s0.
    const std::uint32_t s3 = add_of(em, 0, 3, 0, 0, 0);
    em.add_link(GlobalId{0, 3}, s3, s0, LinkGeometry{}, 0.0);
    em.add_link(GlobalId{0, 4}, s1, s3, LinkGeometry{1.0, 3.14, 0.0}, 1.0);
    EXPECT_FALSE(is_join(em, em.link(3)));
    std::vector<std::uint32_t> n = parallel_link_counts(em);
    for (std::uint32_t i = 0; i < em.link_count(); ++i) EXPECT_EQ(n[i], 1u) << "link " << i;
    // Three robots 1..3 each drive from place P to place Q; P's three
    // experiences are joined in a chain, Q's two of them at first.
    std::uint32_t p[3], q[3], l[3];
    for (std::uint16_t r = 0; r < 3; ++r) {
        p[r] = add_of(em, static_cast<std::uint16_t>(r + 1), 0, 5, 0, 0);
        q[r] = add_of(em, static_cast<std::uint16_t>(r + 1), 1, 6, 0, 0);
        l[r] = em.add_link(GlobalId{static_cast<std::uint16_t>(r + 1), 0}, p[r], q[r], LinkGeometry{1.0, 0.0, 0.0}, 1.0);
    }
    join(em, p[0], p[1]);
    join(em, p[2], p[1]);
    join(em, q[0], q[1]);
    n = parallel_link_counts(em);
    EXPECT_EQ(n[l[0]], 2u);
    EXPECT_EQ(n[l[1]], 2u);
    EXPECT_EQ(n[l[2]], 1u);  // robot 3's Q is not joined yet
    join(em, q[1], q[2]);
    n = parallel_link_counts(em);
    for (std::uint32_t r = 0; r < 3; ++r) EXPECT_EQ(n[l[r]], 3u) << "robot " << r + 1;
    // A link back from Q to P (robot 1 turning round) runs between the same
    // two places: it counts too, whichever way it points.
    const std::uint32_t back = em.add_link(GlobalId{1, 1}, q[0], p[0], LinkGeometry{1.0, 3.14, 3.14}, 1.0);
    n = parallel_link_counts(em);
    EXPECT_EQ(n[back], 4u);
    EXPECT_EQ(n[l[2]], 4u);
    // The single robot's links are untouched by the others' joins.
    for (std::uint32_t i = 0; i < 5; ++i) EXPECT_EQ(n[i], 1u) << "link " << i;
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
