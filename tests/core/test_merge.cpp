#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <map>
#include <memory>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "loop_world.hpp"
#include "ratslam/engine.hpp"
#include "ratslam/local_view.hpp"
#include "ratslam/map_file.hpp"
#include "ratslam/merge.hpp"

namespace ratslam {
namespace {

using testing::Image;
using testing::LoopWorld;
using testing::random_image;

constexpr double kPi = 3.14159265358979323846;
constexpr int kDimXy = 30, kDimTh = 36;  // LoopWorld::params()

// Frames [first, first + count) of the world, exact wheel odometry.
void drive(Engine& engine, const LoopWorld& world, int first, int count) {
    for (int i = first; i < first + count; ++i) {
        const Image img = world.frame(i);
        const Odometry odo = world.odometry();
        engine.process(img.view(), i * world.dt, &odo);
    }
}

std::uint64_t key(GlobalId id) { return (static_cast<std::uint64_t>(id.robot) << 32) | id.seq; }

double cell_gap(double a, double b, int n) {
    double d = std::fmod(std::fabs(a - b), static_cast<double>(n));
    return std::min(d, n - d);
}

double cell_distance(CellPose a, CellPose b) {
    return std::max({cell_gap(a.x, b.x, kDimXy), cell_gap(a.y, b.y, kDimXy), cell_gap(a.th, b.th, kDimTh)});
}

// Every experience is on exactly one template list, its own template's.
void expect_lists_consistent(const SharedMap& m) {
    const ExperienceMap& em = m.experiences();
    std::vector<int> seen(em.size(), 0);
    for (std::uint32_t i = 0; i < m.templates().size(); ++i)
        for (std::uint32_t e = m.templates().info(i).first_experience; e != kNone; e = em.experience(e).next_same_template) {
            ASSERT_LT(e, em.size());
            EXPECT_EQ(em.experience(e).template_index, i);
            ASSERT_EQ(++seen[e], 1) << "experience " << e << " listed twice";
        }
    for (std::uint32_t e = 0; e < em.size(); ++e) EXPECT_EQ(seen[e], 1) << "experience " << e << " on no list";
}

template <class Get>
bool ids_unique(std::uint32_t n, Get get) {
    std::set<std::uint64_t> ids;
    for (std::uint32_t i = 0; i < n; ++i)
        if (!ids.insert(key(get(i))).second) return false;
    return true;
}

CellPose argmax_cell(const std::vector<float>& v) {
    std::size_t best = 0;
    for (std::size_t i = 1; i < v.size(); ++i)
        if (v[i] > v[best]) best = i;
    const std::size_t n = static_cast<std::size_t>(kDimXy);
    return CellPose{static_cast<float>(best % n), static_cast<float>((best / n) % n), static_cast<float>(best / (n * n))};
}

std::vector<float> activity(const Robot& r) {
    return std::vector<float>(r.pose_cells().activity(), r.pose_cells().activity() + r.pose_cells().cell_count());
}

float wrapped(double v, int n) {
    double r = std::fmod(v, static_cast<double>(n));
    if (r < 0) r += n;
    return static_cast<float>(r);
}

// Robot A drives places 0..29, robot B (its own origin, its own pose cells)
// places 20..49; they share places 20..29. Template index = place - start.
struct TwoRobots {
    LoopWorld world;
    Params params = LoopWorld::params();
    std::unique_ptr<Engine> a, b;
    static constexpr int kAStart = 0, kBStart = 20, kFrames = 30;

    explicit TwoRobots(const Params& pa = LoopWorld::params()) {
        a = std::make_unique<Engine>(pa, 0, world.width, world.height);
        b = std::make_unique<Engine>(params, 1, world.width, world.height);
        drive(*a, world, kAStart, kFrames);
        drive(*b, world, kBStart, kFrames);
    }
    // The match: B's first template (place 20) is A's template 20.
    std::uint32_t a_template() const { return 20; }
    std::uint32_t b_template() const { return 0; }
    std::uint32_t a_experience() const { return a->map().templates().info(a_template()).first_experience; }
    std::uint32_t b_experience() const { return b->map().templates().info(b_template()).first_experience; }
    // Merges B's map into `ab` (a copy of A's) at the match, with the
    // transform the match gives (returned in `t`).
    bool merge_b_into(SharedMap& ab, MergeTransform& t, MergeResult& res, std::string& error) const {
        t = compute_transform(ab, a_template(), b->map(), b_template(), b_experience(), kDimXy, kDimTh, 0.0f);
        return merge_into(ab, b->map(), a_template(), b_template(), b_experience(), a_experience(), t, res, error);
    }
};

TEST(Merge, TwoRobotsSetUpAsExpected) {
    TwoRobots r;
    ASSERT_EQ(r.a->map().templates().size(), 30u);
    ASSERT_EQ(r.b->map().templates().size(), 30u);
    ASSERT_EQ(r.a->map().experiences().size(), 30u);
    ASSERT_EQ(r.b->map().experiences().size(), 30u);
    // The matched pair really is the same view.
    LocalView lv(r.params.lv, r.world.width, r.world.height);
    EXPECT_LT(lv.difference(r.b->map().templates().pixels(r.b_template()), r.a->map().templates().pixels(r.a_template()),
                            r.params.lv.vt_shift_match),
              static_cast<float>(r.params.lv.vt_match_threshold));
    // B's frames are not A's: a different origin, heading and pose-cell place.
    const Experience& ea = r.a->map().experiences().experience(r.a_experience());
    const Experience& eb = r.b->map().experiences().experience(r.b_experience());
    EXPECT_GT(std::hypot(ea.x - eb.x, ea.y - eb.y), 1.0);
    EXPECT_GT(std::fabs(wrap_angle(ea.th - eb.th)), 0.5);
    EXPECT_GT(cell_distance(ea.pc, eb.pc), 3.0);
}

TEST(Merge, RecoversAKnownTransformExactly) {
    // B is A's map re-expressed in another frame: poses p_b = R(phi) p_a + t0,
    // pose cells shifted by -f0 and turned by -f0th cells of heading about
    // the matched template's cell (what f undoes), GlobalIds of robot 1.
    LoopWorld world;
    const Params p = LoopWorld::params();
    Engine ea(p, 0, world.width, world.height);
    drive(ea, world, 0, 30);
    const SharedMap& a = ea.map();
    const double phi = 0.7, t0x = 3.0, t0y = -2.0;
    const int f0x = 7, f0y = -4, f0th = 5;
    const std::uint32_t k = 10;
    const TemplateStore::Info& pivot = a.templates().info(k);
    auto to_b_cells = [&](CellPose c) {
        const double half = 0.5 * kDimXy, turn = -2.0 * kPi * f0th / kDimTh;
        const double ox = wrapped(c.x - pivot.pc_x + half, kDimXy) - half;
        const double oy = wrapped(c.y - pivot.pc_y + half, kDimXy) - half;
        const double rx = std::cos(turn) * ox - std::sin(turn) * oy, ry = std::sin(turn) * ox + std::cos(turn) * oy;
        return CellPose{wrapped(pivot.pc_x - f0x + rx, kDimXy), wrapped(pivot.pc_y - f0y + ry, kDimXy),
                        wrapped(c.th - f0th, kDimTh)};
    };
    SharedMap b(p);
    for (std::uint32_t i = 0; i < a.templates().size(); ++i) {
        TemplateStore::Info info = a.templates().info(i);
        const CellPose c = to_b_cells(CellPose{info.pc_x, info.pc_y, info.pc_th});
        info.pc_x = c.x;
        info.pc_y = c.y;
        info.pc_th = c.th;
        info.first_experience = kNone;
        ASSERT_EQ(b.templates().add(GlobalId{1, info.id.seq}, a.templates().pixels(i), info), i);
    }
    for (std::uint32_t i = 0; i < a.experiences().size(); ++i) {
        Experience e = a.experiences().experience(i);
        e.id = GlobalId{1, e.id.seq};
        const double x = e.x, y = e.y;
        e.x = std::cos(phi) * x - std::sin(phi) * y + t0x;
        e.y = std::sin(phi) * x + std::cos(phi) * y + t0y;
        e.th = wrap_angle(e.th + phi);
        e.pc = to_b_cells(e.pc);
        ASSERT_EQ(b.add_experience(e), i);
    }
    for (std::uint32_t i = 0; i < a.experiences().link_count(); ++i) {
        const Link& l = a.experiences().link(i);
        b.experiences().add_link(GlobalId{1, l.id.seq}, l.from, l.to, LinkGeometry{l.d, l.heading, l.facing}, l.dt);
    }

    const std::uint32_t e_q = b.templates().info(k).first_experience, e_r = a.templates().info(k).first_experience;
    const MergeTransform t = compute_transform(a, k, b, k, e_q, kDimXy, kDimTh, 0.0f);
    EXPECT_EQ(t.dx, f0x);
    EXPECT_EQ(t.dy, f0y + kDimXy);  // f is kept in [0, dim)
    EXPECT_EQ(t.dth, f0th);
    // g is the inverse of B's frame change: rotation -phi, translation -R(-phi) t0.
    EXPECT_NEAR(t.rot, -phi, 1e-9);
    EXPECT_NEAR(t.tx, -(std::cos(-phi) * t0x - std::sin(-phi) * t0y), 1e-9);
    EXPECT_NEAR(t.ty, -(std::sin(-phi) * t0x + std::cos(-phi) * t0y), 1e-9);
    for (std::uint32_t i = 0; i < b.experiences().size(); ++i) {
        const Experience& eb = b.experiences().experience(i);
        const Experience& twin = a.experiences().experience(i);
        const MapPose g = apply_g(t, MapPose{eb.x, eb.y, eb.th});
        EXPECT_NEAR(g.x, twin.x, 1e-9);
        EXPECT_NEAR(g.y, twin.y, 1e-9);
        EXPECT_NEAR(wrap_angle(g.th - twin.th), 0.0, 1e-9);
    }

    SharedMap merged = a;
    MergeResult res;
    std::string error;
    ASSERT_TRUE(merge_into(merged, b, k, k, e_q, e_r, t, res, error)) << error;
    EXPECT_EQ(merged.templates().size(), 2 * a.templates().size() - 1);
    EXPECT_EQ(merged.experiences().size(), 2 * a.experiences().size());
    EXPECT_EQ(merged.experiences().link_count(), 2 * a.experiences().link_count() + 1);
    EXPECT_EQ(res.template_map[k], k);
    for (std::uint32_t j = 0; j < b.templates().size(); ++j) {
        const std::uint32_t m = res.template_map[j];
        if (j != k) {
            EXPECT_GE(m, a.templates().size());
        }
        const TemplateStore::Info& mi = merged.templates().info(m);
        const TemplateStore::Info& ai = a.templates().info(j);
        EXPECT_LT(cell_distance(CellPose{mi.pc_x, mi.pc_y, mi.pc_th}, CellPose{ai.pc_x, ai.pc_y, ai.pc_th}), 1e-4);
        EXPECT_EQ(0, std::memcmp(merged.templates().pixels(m), a.templates().pixels(j),
                                 static_cast<std::size_t>(a.templates().cells())));
    }
    for (std::uint32_t j = 0; j < b.experiences().size(); ++j) {
        const std::uint32_t m = res.experience_map[j];
        ASSERT_GE(m, a.experiences().size());
        const Experience& e = merged.experiences().experience(m);
        const Experience& twin = a.experiences().experience(j);
        EXPECT_NEAR(e.x, twin.x, 1e-6);
        EXPECT_NEAR(e.y, twin.y, 1e-6);
        EXPECT_NEAR(wrap_angle(e.th - twin.th), 0.0, 1e-6);
        EXPECT_LT(cell_distance(e.pc, twin.pc), 1e-4);
        EXPECT_EQ(e.template_index, res.template_map[b.experiences().experience(j).template_index]);
        EXPECT_EQ(e.id, (GlobalId{1, twin.id.seq}));
    }
    // B's links, endpoints remapped, geometry kept.
    for (std::uint32_t j = 0; j < b.experiences().link_count(); ++j) {
        const Link& lb = b.experiences().link(j);
        const Link& lm = merged.experiences().link(res.link_map[j]);
        EXPECT_EQ(lm.from, res.experience_map[lb.from]);
        EXPECT_EQ(lm.to, res.experience_map[lb.to]);
        EXPECT_EQ(lm.d, lb.d);
        EXPECT_EQ(lm.heading, lb.heading);
        EXPECT_EQ(lm.facing, lb.facing);
        EXPECT_EQ(lm.dt, lb.dt);
        EXPECT_EQ(lm.id, lb.id);
    }
    // The join (eq. 3.23): e_q' to e_r, zero length and time.
    ASSERT_NE(res.join_link, kNone);
    const Link& join = merged.experiences().link(res.join_link);
    EXPECT_EQ(join.from, res.experience_map[e_q]);
    EXPECT_EQ(join.to, e_r);
    EXPECT_EQ(join.d, 0.0);
    EXPECT_EQ(join.dt, 0.0);
    EXPECT_EQ(join.id.robot, kMergeRobot);
    expect_lists_consistent(merged);
    // A's part is untouched (eq. 3.12, 3.14, 3.15).
    for (std::uint32_t i = 0; i < a.experiences().size(); ++i) {
        EXPECT_EQ(merged.experiences().experience(i).x, a.experiences().experience(i).x);
        EXPECT_EQ(merged.experiences().experience(i).id, a.experiences().experience(i).id);
    }
    // Relaxation has nothing to correct: the two halves agree exactly.
    const double x0 = merged.experiences().experience(5).x;
    merged.experiences().relax(10);
    EXPECT_NEAR(merged.experiences().experience(5).x, x0, 1e-9);
}

TEST(Merge, ComputeTransformCorrectsTheHeadingByTheRelativeHeadingOfPanoramicViews) {
    const Params p = LoopWorld::params();
    SharedMap a(p), b(p);
    const Image img = random_image(32, 8, 3);
    TemplateStore::Info ia, ib;
    ia.pc_x = 4.2f, ia.pc_y = 29.0f, ia.pc_th = 1.0f;
    ib.pc_x = 10.0f, ib.pc_y = 1.4f, ib.pc_th = 30.0f;
    a.templates().add(GlobalId{0, 0}, img.pixels.data(), ia);
    b.templates().add(GlobalId{1, 0}, img.pixels.data(), ib);
    MergeTransform t = compute_transform(a, 0, b, 0, kNone, kDimXy, kDimTh, 0.0f);
    EXPECT_EQ(t.dx, 24);  // round(4.2 - 10) = -6
    EXPECT_EQ(t.dy, 28);  // round(27.6) = 28
    EXPECT_EQ(t.dth, 7);  // round(1 - 30) = -29 = 7
    EXPECT_EQ(t.rot, 0.0);  // no experience: g is the identity
    // B's view seen 3 cells further round than A's template.
    t = compute_transform(a, 0, b, 0, kNone, kDimXy, kDimTh, static_cast<float>(3 * 2 * kPi / kDimTh));
    EXPECT_EQ(t.dth, 10);
    EXPECT_EQ(t.dx, 24);
    // f takes B's link of the matched view onto A's (to the whole cells f is
    // rounded to) ...
    const CellPose pivot = apply_f(t, CellPose{ib.pc_x, ib.pc_y, ib.pc_th});
    EXPECT_NEAR(pivot.x, 4.0, 1e-5);
    EXPECT_NEAR(pivot.y, 29.4, 1e-5);
    EXPECT_NEAR(pivot.th, 4.0, 1e-5);  // 30 + 10 = 40 = 4
    // ... and turns an offset from it with the headings: 10 cells = 100 degrees.
    const CellPose c = apply_f(t, CellPose{ib.pc_x + 2.0f, ib.pc_y, 35.0f});
    const double turn = 100.0 * kPi / 180.0;
    EXPECT_NEAR(c.x, 4.0 + 2.0 * std::cos(turn), 1e-4);
    EXPECT_NEAR(c.y, 29.4 + 2.0 * std::sin(turn) - kDimXy, 1e-4);
    EXPECT_NEAR(c.th, 9.0, 1e-5);
}

TEST(Merge, RealRobotsMergeOntoTheirTwinsAndBothWaysGiveTheSameMap) {
    TwoRobots r;
    const SharedMap& a = r.a->map();
    const SharedMap& b = r.b->map();
    SharedMap ab = a, ba = b;
    std::string error;
    const MergeTransform t_ab =
        compute_transform(ab, r.a_template(), b, r.b_template(), r.b_experience(), kDimXy, kDimTh, 0.0f);
    MergeResult res_ab;
    ASSERT_TRUE(merge_into(ab, b, r.a_template(), r.b_template(), r.b_experience(), r.a_experience(), t_ab, res_ab, error))
        << error;
    const MergeTransform t_ba =
        compute_transform(ba, r.b_template(), a, r.a_template(), r.a_experience(), kDimXy, kDimTh, 0.0f);
    MergeResult res_ba;
    ASSERT_TRUE(merge_into(ba, a, r.b_template(), r.a_template(), r.a_experience(), r.b_experience(), t_ba, res_ba, error))
        << error;

    // f both ways are inverse shifts; g both ways inverse rotations.
    EXPECT_EQ((t_ab.dx + t_ba.dx) % kDimXy, 0);
    EXPECT_EQ((t_ab.dy + t_ba.dy) % kDimXy, 0);
    EXPECT_EQ((t_ab.dth + t_ba.dth) % kDimTh, 0);
    EXPECT_NEAR(wrap_angle(t_ab.rot + t_ba.rot), 0.0, 1e-9);

    // B's experiences of places 20..29 land on A's (same true place, exact
    // odometry in both robots).
    for (std::uint32_t j = 0; j < 10; ++j) {
        const Experience& e = ab.experiences().experience(res_ab.experience_map[j]);
        const Experience& twin = a.experiences().experience(20 + j);
        EXPECT_NEAR(e.x, twin.x, 1e-6) << j;
        EXPECT_NEAR(e.y, twin.y, 1e-6) << j;
        EXPECT_NEAR(wrap_angle(e.th - twin.th), 0.0, 1e-6) << j;
    }
    // In pose-cell space f (a whole-cell shift, eq. 3.8) is exact only at the
    // matched templates' links, to the rounding of half a cell: B's pose cells integrate motion
    // in their own theta frame, which a shift of x and y cannot rotate, so
    // the twins' cells drift apart with distance from the match.
    const TemplateStore::Info& lb = b.templates().info(r.b_template());
    const TemplateStore::Info& la = a.templates().info(r.a_template());
    EXPECT_LE(cell_distance(apply_f(t_ab, CellPose{lb.pc_x, lb.pc_y, lb.pc_th}), CellPose{la.pc_x, la.pc_y, la.pc_th}),
              0.5 + 1e-5);
    // And the rest closes the circle: B's place 49 is one step (a side of
    // the dead-reckoned regular 50-gon) from A's place 0.
    const Experience& last = ab.experiences().experience(res_ab.experience_map[29]);
    const Experience& first = a.experiences().experience(0);
    EXPECT_NEAR(std::hypot(last.x - first.x, last.y - first.y), r.world.step_length(), 1e-6);

    // Same set of experiences, same shape: pairwise distances agree.
    ASSERT_EQ(ab.experiences().size(), 60u);
    ASSERT_EQ(ba.experiences().size(), 60u);
    std::map<std::uint64_t, std::uint32_t> in_ba;
    for (std::uint32_t i = 0; i < ba.experiences().size(); ++i) in_ba[key(ba.experiences().experience(i).id)] = i;
    std::vector<std::uint32_t> pair(ab.experiences().size());
    for (std::uint32_t i = 0; i < ab.experiences().size(); ++i) {
        const auto it = in_ba.find(key(ab.experiences().experience(i).id));
        ASSERT_NE(it, in_ba.end());
        pair[i] = it->second;
    }
    double worst = 0.0, worst_heading = 0.0;
    for (std::uint32_t i = 0; i < pair.size(); ++i)
        for (std::uint32_t j = 0; j < pair.size(); ++j) {
            const Experience &ai = ab.experiences().experience(i), &aj = ab.experiences().experience(j);
            const Experience &bi = ba.experiences().experience(pair[i]), &bj = ba.experiences().experience(pair[j]);
            worst = std::max(worst, std::fabs(std::hypot(ai.x - aj.x, ai.y - aj.y) - std::hypot(bi.x - bj.x, bi.y - bj.y)));
            worst_heading = std::max(worst_heading, std::fabs(wrap_angle((ai.th - aj.th) - (bi.th - bj.th))));
        }
    EXPECT_LT(worst, 1e-9);
    EXPECT_LT(worst_heading, 1e-9);
    // One rigid transform takes ab onto ba: g_ba itself (A's frame into B's).
    for (std::uint32_t i = 0; i < pair.size(); ++i) {
        const Experience& e = ab.experiences().experience(i);
        const Experience& o = ba.experiences().experience(pair[i]);
        const MapPose m = apply_g(t_ba, MapPose{e.x, e.y, e.th});
        EXPECT_NEAR(m.x, o.x, 1e-9);
        EXPECT_NEAR(m.y, o.y, 1e-9);
    }
    expect_lists_consistent(ab);
    expect_lists_consistent(ba);
}

TEST(Merge, TwinsJoinedAlongTheOverlapMakeParallelLinksAndAMapFileKeepsTheirCounts) {
    TwoRobots r;
    SharedMap ab = r.a->map();
    std::string error;
    const MergeTransform t =
        compute_transform(ab, r.a_template(), r.b->map(), r.b_template(), r.b_experience(), kDimXy, kDimTh, 0.0f);
    MergeResult res;
    ASSERT_TRUE(merge_into(ab, r.b->map(), r.a_template(), r.b_template(), r.b_experience(), r.a_experience(), t, res,
                           error))
        << error;
    // The merge joins the match only (place 20): no two links share places.
    ExperienceMap& em = ab.experiences();
    std::vector<std::uint32_t> counts = parallel_link_counts(em);
    ASSERT_EQ(counts.size(), em.link_count());
    for (std::uint32_t i = 0; i < em.link_count(); ++i) EXPECT_EQ(counts[i], 1u) << "link " << i;
    // Joining the other shared places too (as add_consistent_joins does) makes
    // each step of places 20..29 two links, A's and B's.
    for (std::uint32_t j = 1; j < 10; ++j)
        ASSERT_NE(em.add_link(GlobalId{kMergeRobot, 100 + j}, res.experience_map[j], 20 + j, LinkGeometry{}, 0.0), kNone);
    counts = parallel_link_counts(em);
    std::uint32_t doubled = 0;
    for (std::uint32_t i = 0; i < em.link_count(); ++i) doubled += counts[i] == 2 ? 1u : 0u;
    EXPECT_EQ(doubled, 18u);  // A's 20->21 .. 28->29 and B's 0->1 .. 8->9
    // The counts are derived, not stored: a robot that loads the map has them.
    Engine robot(r.params, 0, r.world.width, r.world.height);
    robot.map() = ab;
    const std::vector<std::uint8_t> file = encode_map(robot.robot(), r.world.width, r.world.height);
    Engine loaded(r.params, 0, r.world.width, r.world.height);
    ASSERT_TRUE(decode_map(file.data(), file.size(), loaded.robot(), r.world.width, r.world.height, error)) << error;
    const ExperienceMap& back = loaded.map().experiences();
    ASSERT_EQ(back.link_count(), em.link_count());
    EXPECT_EQ(parallel_link_counts(back), counts);
    EXPECT_EQ(encode_map(loaded.robot(), r.world.width, r.world.height), file);
}

TEST(Merge, NeverDuplicatesATemplateAndRemergingAddsNothing) {
    TwoRobots r;
    const SharedMap& a = r.a->map();
    const SharedMap& b = r.b->map();
    SharedMap ab = a, ba = b;
    std::string error;
    MergeTransform t;
    MergeResult res;
    ASSERT_TRUE(r.merge_b_into(ab, t, res, error)) << error;
    EXPECT_EQ(ab.templates().size(), a.templates().size() + b.templates().size() - 1);
    EXPECT_EQ(res.templates_added, b.templates().size() - 1);
    EXPECT_TRUE(ids_unique(ab.templates().size(), [&](std::uint32_t i) { return ab.templates().info(i).id; }));
    EXPECT_TRUE(ids_unique(ab.experiences().size(), [&](std::uint32_t i) { return ab.experiences().experience(i).id; }));
    EXPECT_TRUE(ids_unique(ab.experiences().link_count(), [&](std::uint32_t i) { return ab.experiences().link(i).id; }));
    // The matched B template is gone: its GlobalId is nowhere in the merged map.
    EXPECT_EQ(ab.templates().find(b.templates().info(r.b_template()).id), kNone);

    // Merging B again: everything is there already.
    const std::vector<std::uint8_t> before = encode_map(r.a->robot(), r.world.width, r.world.height);
    const std::uint32_t nt = ab.templates().size(), ne = ab.experiences().size(), nl = ab.experiences().link_count();
    MergeResult again;
    ASSERT_TRUE(merge_into(ab, b, r.a_template(), r.b_template(), r.b_experience(), r.a_experience(), t, again, error));
    EXPECT_EQ(again.templates_added, 0u);
    EXPECT_EQ(again.experiences_added, 0u);
    EXPECT_EQ(again.links_added, 0u);
    EXPECT_EQ(again.join_link, kNone);
    EXPECT_EQ(ab.templates().size(), nt);
    EXPECT_EQ(ab.experiences().size(), ne);
    EXPECT_EQ(ab.experiences().link_count(), nl);
    EXPECT_EQ(again.template_map, res.template_map);
    EXPECT_EQ(again.experience_map, res.experience_map);

    // Merging B-into-A's twin (A into B) into it: the same union, nothing new.
    const MergeTransform t_ba =
        compute_transform(ba, r.b_template(), a, r.a_template(), r.a_experience(), kDimXy, kDimTh, 0.0f);
    MergeResult res_ba;
    ASSERT_TRUE(merge_into(ba, a, r.b_template(), r.a_template(), r.a_experience(), r.b_experience(), t_ba, res_ba, error));
    const std::uint32_t a_in_ba = res_ba.template_map[r.a_template()];
    const std::uint32_t e_in_ba = res_ba.experience_map[r.a_experience()];
    const MergeTransform t2 = compute_transform(ab, r.a_template(), ba, a_in_ba, e_in_ba, kDimXy, kDimTh, 0.0f);
    MergeResult both;
    ASSERT_TRUE(merge_into(ab, ba, r.a_template(), a_in_ba, e_in_ba, r.a_experience(), t2, both, error)) << error;
    EXPECT_EQ(both.templates_added, 0u);
    EXPECT_EQ(both.experiences_added, 0u);
    EXPECT_EQ(both.links_added, 0u);  // the other join links the same two experiences
    EXPECT_EQ(ab.templates().size(), nt);
    EXPECT_TRUE(ids_unique(ab.templates().size(), [&](std::uint32_t i) { return ab.templates().info(i).id; }));
    expect_lists_consistent(ab);
    // A's own robot and map were never touched by all this.
    EXPECT_EQ(before, encode_map(r.a->robot(), r.world.width, r.world.height));
}

TEST(Merge, ATemplateLearnedByBInjectsIntoAAtItsShiftedPlace) {
    TwoRobots r;
    SharedMap ab = r.a->map();
    const SharedMap& b = r.b->map();
    std::string error;
    MergeTransform t;
    MergeResult res;
    ASSERT_TRUE(r.merge_b_into(ab, t, res, error)) << error;

    // Place 45: only B has been there.
    const std::uint32_t only_b = 25;
    const std::uint32_t m = res.template_map[only_b];
    ASSERT_GE(m, r.a->map().templates().size());
    const TemplateStore::Info& ib = b.templates().info(only_b);
    const CellPose raw{ib.pc_x, ib.pc_y, ib.pc_th};
    const CellPose expected = apply_f(t, raw);
    const TemplateStore::Info& im = ab.templates().info(m);
    EXPECT_LT(cell_distance(CellPose{im.pc_x, im.pc_y, im.pc_th}, expected), 1e-4);
    ASSERT_GT(cell_distance(raw, expected), 3.0) << "f too small for the test to tell";
    const CellPose centre{kDimXy / 2.0f, kDimXy / 2.0f, kDimTh / 2.0f};
    ASSERT_GT(cell_distance(centre, expected), 3.0) << "injection too close to the start packet";

    // Two A robots on copies of the merged map, same start: one sees place
    // 45 (injects), the other a view nobody knows (no injection).
    Params p = r.params;
    p.pc.pc_vt_no_inject_newest = 0;
    SharedMap m1 = ab, m2 = ab;
    Robot seeing(p, 7, m1, r.world.width, r.world.height), control(p, 7, m2, r.world.width, r.world.height);
    const Odometry still{0.0, 0.0};
    const Image view = r.world.frame(45 + 2 * r.world.places);  // place 45, other noise
    const FrameResult fr = seeing.process(view.view(), 0.0, &still);
    EXPECT_FALSE(fr.new_template);
    EXPECT_EQ(fr.view.index, m);
    const FrameResult fc = control.process(random_image(32, 8, 424242).view(), 0.0, &still);
    EXPECT_TRUE(fc.new_template);

    const std::vector<float> x = activity(seeing), y = activity(control);
    std::vector<float> diff(x.size());
    for (std::size_t i = 0; i < x.size(); ++i) diff[i] = x[i] - y[i];
    const CellPose peak = argmax_cell(diff);
    EXPECT_LE(cell_distance(peak, expected), 1.0) << "peak " << peak.x << "," << peak.y << "," << peak.th << " expected "
                                                  << expected.x << "," << expected.y << "," << expected.th;
    EXPECT_GT(cell_distance(peak, raw), 2.0);
}

TEST(Merge, RobotBMovedByTheTransformContinuesOnTheMergedMap) {
    TwoRobots r;
    SharedMap ab = r.a->map();
    const SharedMap& b = r.b->map();
    std::string error;
    MergeTransform t;
    MergeResult res;
    ASSERT_TRUE(r.merge_b_into(ab, t, res, error)) << error;

    const Robot& old_b = r.b->robot();
    SharedMap m1 = ab;
    Robot moved(r.params, 1, m1, r.world.width, r.world.height);
    ASSERT_TRUE(move_robot(old_b, moved, t, res, error)) << error;
    EXPECT_EQ(moved.relative_pose().experience, res.experience_map[old_b.relative_pose().experience]);
    EXPECT_EQ(moved.relative_pose().dx, old_b.relative_pose().dx);
    EXPECT_EQ(moved.previous_template(), res.template_map[old_b.previous_template()]);
    EXPECT_LT(cell_distance(moved.best_cell(), apply_f(t, old_b.best_cell())), 1e-4);
    // The activity moved with the estimate by whole cells: its peak lands
    // where f takes it, up to that rounding on each axis (and f's turn of the
    // peak's offset from the estimate).
    const CellPose old_peak = argmax_cell(activity(old_b));
    EXPECT_LE(cell_distance(argmax_cell(activity(moved)), apply_f(t, old_peak)), 1.5);
    // View-cell activity follows the templates.
    const std::uint32_t last = old_b.previous_template();
    EXPECT_EQ(moved.template_decay()[res.template_map[last]], old_b.template_decay()[last]);
    EXPECT_EQ(moved.template_decay_frame()[res.template_map[last]], old_b.template_decay_frame()[last]);
    EXPECT_EQ(moved.state().next_template_seq, old_b.state().next_template_seq);

    // In place, on B's own map object replaced by the merged map: the same.
    SharedMap m2 = b;
    Robot in_place(r.params, 1, m2, r.world.width, r.world.height);
    std::copy(old_b.pose_cells().activity(), old_b.pose_cells().activity() + old_b.pose_cells().cell_count(),
              in_place.pose_cells().activity());
    in_place.restore(old_b.state());
    in_place.template_decay() = old_b.template_decay();
    in_place.template_decay_frame() = old_b.template_decay_frame();
    m2 = ab;
    ASSERT_TRUE(shift_robot(in_place, t, res, error)) << error;
    EXPECT_EQ(activity(in_place), activity(moved));
    EXPECT_EQ(in_place.relative_pose().experience, moved.relative_pose().experience);
    EXPECT_EQ(in_place.template_decay(), moved.template_decay());

    // Seeing its current place again without moving, B recognises it on the
    // merged map: no new experience.
    const std::uint32_t experiences = m1.experiences().size();
    const Odometry still{0.0, 0.0};
    const Image view = r.world.frame(49 + 2 * r.world.places);
    const FrameResult fr = moved.process(view.view(), 100.0, &still);
    EXPECT_FALSE(fr.new_template);
    EXPECT_EQ(fr.view.index, res.template_map[last]);
    EXPECT_EQ(fr.action, Action::None);
    EXPECT_EQ(fr.experience, res.experience_map[old_b.relative_pose().experience]);
    EXPECT_EQ(m1.experiences().size(), experiences);

    // Control: the same state without the pose-cell shift is lost (its pose
    // cells disagree with the moved experiences) and, under OpenRatSLAM's
    // rule, creates an experience (ours would keep it on its current
    // experience, whose view it still sees).
    Params openratslam = r.params;
    openratslam.em.exp_stay_on_same_view = 0;
    SharedMap m3 = ab;
    Robot unshifted(openratslam, 1, m3, r.world.width, r.world.height);
    MergeTransform no_f = t;
    no_f.dx = no_f.dy = no_f.dth = 0;
    ASSERT_TRUE(move_robot(old_b, unshifted, no_f, res, error)) << error;
    const FrameResult fu = unshifted.process(view.view(), 100.0, &still);
    EXPECT_EQ(fu.action, Action::CreateExperience);

    // A robot whose template capacity cannot hold the merged indices is refused.
    Params small = r.params;
    small.lv.vt_max_templates = 40;
    SharedMap m4(small);
    Robot tiny(small, 1, m4, r.world.width, r.world.height);
    EXPECT_FALSE(move_robot(old_b, tiny, t, res, error));
    EXPECT_NE(error.find("template"), std::string::npos) << error;
}

TEST(Merge, ASwitchBWaitsOnMovesWithItIntoTheMergedMap) {
    // B waits to switch onto one of its own experiences (exp_settle_frames)
    // when it merges: the switch waits on, onto that experience's merged
    // index, its best pose still relative to B's (remapped) current one.
    TwoRobots r;
    SharedMap ab = r.a->map();
    const SharedMap& b = r.b->map();
    std::string error;
    MergeTransform t;
    MergeResult res;
    ASSERT_TRUE(r.merge_b_into(ab, t, res, error)) << error;

    SharedMap b_copy = b;
    Robot waiting(r.params, 1, b_copy, r.world.width, r.world.height);
    Robot::State s = r.b->robot().state();
    const std::uint32_t target = 3;
    ASSERT_NE(target, s.pose.experience);
    s.pending.target = target;
    s.pending.templ = b.experiences().experience(target).template_index;
    s.pending.error = 0.02f;
    s.pending.at_best = RelativePose{s.pose.experience, 0.25, -0.5, 0.1};
    s.pending.time_at_best = 0.4;
    s.pending.frames = 2;
    waiting.restore(s);

    SharedMap merged = ab;
    Robot moved(r.params, 1, merged, r.world.width, r.world.height);
    ASSERT_TRUE(move_robot(waiting, moved, t, res, error)) << error;
    const Robot::State m = moved.state();
    EXPECT_EQ(m.pending.target, res.experience_map[target]);
    EXPECT_EQ(m.pending.templ, res.template_map[s.pending.templ]);
    EXPECT_EQ(merged.experiences().experience(m.pending.target).template_index, m.pending.templ);
    EXPECT_EQ(m.pending.at_best.experience, m.pose.experience);
    EXPECT_EQ(m.pending.at_best.dx, 0.25);
    EXPECT_EQ(m.pending.at_best.dy, -0.5);
    EXPECT_EQ(m.pending.error, 0.02f);
    EXPECT_EQ(m.pending.frames, 2u);
}

TEST(Merge, RefusesWhenAnArenaWouldOverflowAndLeavesAUnchanged) {
    struct Case {
        const char* word;
        void (*shrink)(Params&, bool fits);
    };
    // Merged sizes: 59 templates, 60 experiences, 29 + 29 + 1 links.
    const Case cases[] = {
        {"template", [](Params& p, bool fits) { p.lv.vt_max_templates = fits ? 59 : 58; }},
        {"experience", [](Params& p, bool fits) { p.em.exp_max_experiences = fits ? 60 : 59; }},
        {"link", [](Params& p, bool fits) { p.em.exp_max_links = fits ? 59 : 58; }},
    };
    for (const Case& c : cases) {
        for (bool fits : {false, true}) {
            Params pa = LoopWorld::params();
            c.shrink(pa, fits);
            TwoRobots r(pa);
            ASSERT_EQ(r.a->map().experiences().link_count(), 29u);
            ASSERT_EQ(r.b->map().experiences().link_count(), 29u);
            SharedMap& a = r.a->map();
            const MergeTransform t = compute_transform(a, r.a_template(), r.b->map(), r.b_template(), r.b_experience(),
                                                       kDimXy, kDimTh, 0.0f);
            const std::vector<std::uint8_t> before = encode_map(r.a->robot(), r.world.width, r.world.height);
            MergeResult res;
            std::string error;
            const bool ok =
                merge_into(a, r.b->map(), r.a_template(), r.b_template(), r.b_experience(), r.a_experience(), t, res, error);
            EXPECT_EQ(ok, fits) << c.word << ": " << error;
            if (fits) {
                EXPECT_TRUE(error.empty());
                continue;
            }
            EXPECT_NE(error.find(c.word), std::string::npos) << error;
            EXPECT_EQ(before, encode_map(r.a->robot(), r.world.width, r.world.height)) << c.word;
            EXPECT_TRUE(res.template_map.empty());
        }
    }
}

TEST(Merge, RefusesBadArguments) {
    TwoRobots r;
    SharedMap a = r.a->map();
    const MergeTransform t =
        compute_transform(a, r.a_template(), r.b->map(), r.b_template(), r.b_experience(), kDimXy, kDimTh, 0.0f);
    MergeResult res;
    std::string error;
    EXPECT_FALSE(merge_into(a, r.b->map(), 999, r.b_template(), r.b_experience(), r.a_experience(), t, res, error));
    EXPECT_NE(error.find("a_template"), std::string::npos);
    EXPECT_FALSE(merge_into(a, r.b->map(), r.a_template(), r.b_template(), 999, r.a_experience(), t, res, error));
    EXPECT_NE(error.find("b_experience"), std::string::npos);
    EXPECT_FALSE(merge_into(a, a, r.a_template(), r.a_template(), r.a_experience(), r.a_experience(), t, res, error));
    MergeTransform no_dims = t;
    no_dims.dim_xy = 0;
    EXPECT_FALSE(merge_into(a, r.b->map(), r.a_template(), r.b_template(), r.b_experience(), r.a_experience(), no_dims,
                            res, error));
    EXPECT_EQ(a.templates().size(), 30u);
}

}  // namespace
}  // namespace ratslam
