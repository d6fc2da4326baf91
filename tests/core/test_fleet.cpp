// Simultaneous robots (core/fleet.hpp): the delta exchange, the transform
// algebra a fleet needs (inverse, composition, f fitted to g), and two robots
// mapping at the same time in the loop world, merging on the fly.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "loop_world.hpp"
#include "ratslam/delta.hpp"
#include "ratslam/engine.hpp"
#include "ratslam/fleet.hpp"
#include "ratslam/map_file.hpp"
#include "ratslam/merge.hpp"
#include "ratslam/pose_graph.hpp"

namespace ratslam {
namespace {

using testing::Image;
using testing::LoopWorld;
using testing::Rng;

constexpr double kPi = 3.14159265358979323846;
constexpr int kDimXy = 30, kDimTh = 36;

double cell_gap(double a, double b, int n) {
    double d = std::fmod(std::fabs(a - b), static_cast<double>(n));
    return std::min(d, n - d);
}

MergeTransform random_transform(Rng& rng) {
    MergeTransform t = identity_transform(kDimXy, kDimTh);
    t.dx = rng.below(kDimXy);
    t.dy = rng.below(kDimXy);
    t.dth = rng.below(kDimTh);
    t.fine_x = static_cast<float>(rng.uniform() - 0.5);
    t.fine_y = static_cast<float>(rng.uniform() - 0.5);
    t.fine_th = static_cast<float>(rng.uniform() - 0.5);
    t.pivot_x = static_cast<float>(rng.uniform() * kDimXy);
    t.pivot_y = static_cast<float>(rng.uniform() * kDimXy);
    t.rot = (rng.uniform() * 2.0 - 1.0) * kPi;
    t.tx = rng.uniform() * 20.0 - 10.0;
    t.ty = rng.uniform() * 20.0 - 10.0;
    return t;
}

// A cell within `r` cells of (x, y): offsets small enough that no wrap of the
// torus makes "the short way round" ambiguous.
CellPose near(Rng& rng, float x, float y, double r) {
    return CellPose{static_cast<float>(std::fmod(x + (rng.uniform() * 2 - 1) * r + kDimXy, kDimXy)),
                    static_cast<float>(std::fmod(y + (rng.uniform() * 2 - 1) * r + kDimXy, kDimXy)),
                    static_cast<float>(rng.uniform() * kDimTh)};
}

void expect_same_cell(CellPose a, CellPose b, double tol) {
    EXPECT_LT(cell_gap(a.x, b.x, kDimXy), tol) << a.x << " vs " << b.x;
    EXPECT_LT(cell_gap(a.y, b.y, kDimXy), tol) << a.y << " vs " << b.y;
    EXPECT_LT(cell_gap(a.th, b.th, kDimTh), tol) << a.th << " vs " << b.th;
}

void expect_same_pose(const MapPose& a, const MapPose& b, double tol) {
    EXPECT_NEAR(a.x, b.x, tol);
    EXPECT_NEAR(a.y, b.y, tol);
    EXPECT_NEAR(wrap_angle(a.th - b.th), 0.0, tol);
}

TEST(MergeTransformAlgebra, InverseUndoesTheTransform) {
    Rng rng(11);
    for (int trial = 0; trial < 200; ++trial) {
        const MergeTransform t = random_transform(rng);
        const MergeTransform inv = inverse(t);
        const CellPose c = near(rng, t.pivot_x, t.pivot_y, 6.0);
        expect_same_cell(apply_f(inv, apply_f(t, c)), c, 1e-3);
        const MapPose p{rng.uniform() * 10, rng.uniform() * 10, rng.uniform() * 6 - 3};
        expect_same_pose(apply_g(inv, apply_g(t, p)), p, 1e-9);
    }
}

TEST(MergeTransformAlgebra, ComposeIsTheSecondAfterTheFirst) {
    Rng rng(12);
    for (int trial = 0; trial < 200; ++trial) {
        const MergeTransform first = random_transform(rng), second = random_transform(rng);
        const MergeTransform both = compose(second, first);
        // Near the first's pivot, and whose image is near the second's pivot
        // (the composition is about the first's pivot; far points would wrap).
        MergeTransform s2 = second;
        const CellPose image = apply_f(first, CellPose{first.pivot_x, first.pivot_y, 0.0f});
        s2.pivot_x = image.x;
        s2.pivot_y = image.y;
        const MergeTransform both2 = compose(s2, first);
        const CellPose c = near(rng, first.pivot_x, first.pivot_y, 4.0);
        expect_same_cell(apply_f(both2, c), apply_f(s2, apply_f(first, c)), 1e-3);
        const MapPose p{rng.uniform() * 10, rng.uniform() * 10, rng.uniform() * 6 - 3};
        expect_same_pose(apply_g(both, p), apply_g(second, apply_g(first, p)), 1e-9);
    }
}

TEST(MergeTransformAlgebra, FittedFTurnsByExactlyGsRotation) {
    MergeTransform t = identity_transform(kDimXy, kDimTh);
    t.rot = 0.61;  // 34.95 degrees: 9.7 heading cells, not a whole number
    t.pivot_x = 10.0f;
    t.pivot_y = 12.0f;
    fit_f_to_g(t, 3.4, -2.2, 0.0);
    const double cells = 0.61 * kDimTh / (2 * kPi);
    EXPECT_NEAR(t.dth + t.fine_th, cells, 1e-5);
    // The pivot goes by the unrounded shift; an offset from it turns by rot.
    const CellPose p = apply_f(t, CellPose{10.0f, 12.0f, 5.0f});
    EXPECT_NEAR(p.x, 13.4, 1e-4);
    EXPECT_NEAR(p.y, 9.8, 1e-4);
    EXPECT_NEAR(p.th, 5.0 + cells, 1e-4);
    const CellPose q = apply_f(t, CellPose{12.0f, 12.0f, 0.0f});
    EXPECT_NEAR(q.x - p.x, 2.0 * std::cos(0.61), 1e-4);
    EXPECT_NEAR(q.y - p.y, 2.0 * std::sin(0.61), 1e-4);
    // A whole-cell f (compute_transform's) would be off by 0.3 cells of turn.
    EXPECT_GT(std::fabs(cells - std::round(cells)), 0.25);
}

TEST(MergeTransformAlgebra, FittedFLeavesOutHowMuchFurtherAsMapIsTurnedFromItsCells) {
    MergeTransform t = identity_transform(kDimXy, kDimTh);
    t.rot = 0.61 + kPi / 2;  // B's map started a quarter turn short of A's
    fit_f_to_g(t, 0.0, 0.0, kPi / 2);
    EXPECT_NEAR(t.dth + t.fine_th, 0.61 * kDimTh / (2 * kPi), 1e-5);
    MergeTransform u = identity_transform(kDimXy, kDimTh);
    u.rot = -3.0;  // wraps: -3 - 0.5 is -3.5, i.e. 2 pi - 3.5
    fit_f_to_g(u, 0.0, 0.0, 0.5);
    EXPECT_NEAR(u.dth + u.fine_th, (2 * kPi - 3.5) * kDimTh / (2 * kPi), 1e-4);
}

void drive(Engine& e, const LoopWorld& world, int first, int count) {
    for (int i = first; i < first + count; ++i) {
        const Image img = world.frame(i);
        const Odometry odo = world.odometry();
        e.process(img.view(), i * world.dt, &odo);
    }
}

TEST(Deltas, ReplayedInAnyOrderAndTwiceTheyBuildTheSameStructure) {
    const LoopWorld world;
    const Params p = LoopWorld::params();
    Engine a(p, 3, world.width, world.height);
    drive(a, world, 0, 60);  // more than one lap: loop closures too
    ASSERT_GT(a.robot().counters().loop_closures, 0u);
    std::vector<Delta> deltas;
    DeltaCursor cursor;
    collect_deltas(a.map(), 3, cursor, deltas);
    EXPECT_EQ(deltas.size(), a.map().templates().size() + a.map().experiences().size() +
                                 a.map().experiences().link_count());
    // Nothing new: a second collection adds nothing.
    const std::size_t n = deltas.size();
    collect_deltas(a.map(), 3, cursor, deltas);
    EXPECT_EQ(deltas.size(), n);

    const MergeTransform id = identity_transform(kDimXy, kDimTh);
    // Backwards: links first (missing their experiences), then experiences
    // (missing their templates), then templates; retry until all are in.
    SharedMap b(p);
    std::vector<Delta> waiting(deltas.rbegin(), deltas.rend());
    int missing = 0;
    for (int round = 0; round < 4 && !waiting.empty(); ++round) {
        std::vector<Delta> still;
        for (const Delta& d : waiting) {
            const ApplyStatus s = apply_delta(b, d, id);
            if (s == ApplyStatus::Missing) {
                ++missing;
                still.push_back(d);
            } else {
                EXPECT_EQ(s, ApplyStatus::Applied);
            }
        }
        waiting = still;
    }
    EXPECT_TRUE(waiting.empty());
    EXPECT_GT(missing, 0) << "the reversed order must have tested dependencies";
    EXPECT_EQ(structure_digest(b), structure_digest(a.map()));
    EXPECT_EQ(b.templates().size(), a.map().templates().size());
    EXPECT_EQ(b.experiences().link_count(), a.map().experiences().link_count());
    // Everything again: all duplicates, nothing changes.
    for (const Delta& d : deltas) EXPECT_EQ(apply_delta(b, d, id), ApplyStatus::Duplicate);
    EXPECT_EQ(structure_digest(b), structure_digest(a.map()));

    // In order, the experiences land where the links place them: the same
    // poses as the origin's map before relaxation moved them.
    SharedMap c(p);
    for (const Delta& d : deltas) ASSERT_EQ(apply_delta(c, d, id), ApplyStatus::Applied);
    EXPECT_EQ(structure_digest(c), structure_digest(a.map()));
}

TEST(Deltas, TheDigestSeesAMissingLinkOrExperience) {
    const LoopWorld world;
    const Params p = LoopWorld::params();
    Engine a(p, 0, world.width, world.height);
    drive(a, world, 0, 20);
    std::vector<Delta> deltas;
    DeltaCursor cursor;
    collect_deltas(a.map(), 0, cursor, deltas);
    const MergeTransform id = identity_transform(kDimXy, kDimTh);
    SharedMap without_link(p), without_experience(p);
    bool skipped_link = false, skipped_experience = false;
    for (const Delta& d : deltas) {
        if (d.kind == DeltaKind::Link && !skipped_link) {
            skipped_link = true;
        } else {
            apply_delta(without_link, d, id);
        }
        if (d.kind == DeltaKind::Experience && d.experience.id.seq == 19 && !skipped_experience) {
            skipped_experience = true;
        } else {
            apply_delta(without_experience, d, id);
        }
    }
    ASSERT_TRUE(skipped_link && skipped_experience);
    EXPECT_NE(structure_digest(without_link), structure_digest(a.map()));
    EXPECT_NE(structure_digest(without_experience), structure_digest(a.map()));
}

// Robots that share one structure must agree on its six geometry keys and
// only on those: each changes the tag the exchange carries, others do not.
TEST(StructureTag, EachGeometryKeyChangesItAndNoOtherKeyDoes) {
    const Params base = LoopWorld::params();
    const std::uint16_t tag = structure_tag(base);
    std::vector<Params> changed(kStructureKeys, base);
    changed[0].lv.template_x_size += 1;
    changed[1].lv.template_y_size += 1;
    changed[2].lv.vt_panoramic = 1 - base.lv.vt_panoramic;
    changed[3].pc.pc_dim_xy += 2;
    changed[4].pc.pc_dim_th += 2;
    changed[5].pc.pc_cell_x_size *= 1.5;
    for (std::size_t k = 0; k < kStructureKeys; ++k) {
        const auto keys = structure_keys(changed[k]), base_keys = structure_keys(base);
        for (std::size_t j = 0; j < kStructureKeys; ++j)
            EXPECT_EQ(keys[j].value != base_keys[j].value, j == k) << keys[j].name;
        EXPECT_NE(structure_tag(changed[k]), tag) << structure_keys(base)[k].name;
        const StructureDifference d = structure_difference(changed[k], base);
        ASSERT_NE(d.name, nullptr) << base_keys[k].name;
        EXPECT_STREQ(d.name, base_keys[k].name);
        EXPECT_EQ(d.a, keys[k].value);
        EXPECT_EQ(d.b, base_keys[k].value);
    }
    Params other = base;
    other.em.exp_initial_em_deg += 90.0;
    other.lv.vt_match_threshold *= 2.0;
    other.pc.pc_vt_inject_energy *= 2.0;
    other.em.exp_loops += 5;
    EXPECT_EQ(structure_tag(other), tag);
    EXPECT_EQ(structure_difference(other, base).name, nullptr);
}

TEST(Deltas, AWrongTemplateSizeIsInvalidAndAFullArenaSaysSo) {
    Params p = LoopWorld::params();
    p.lv.vt_max_templates = 1;
    SharedMap m(p);
    const std::vector<std::uint8_t> pixels(32 * 8, 7);
    Delta d;
    d.kind = DeltaKind::Template;
    d.templ.id = GlobalId{1, 0};
    d.templ.pixels = pixels.data();
    d.templ.cells = 31;
    const MergeTransform id = identity_transform(kDimXy, kDimTh);
    EXPECT_EQ(apply_delta(m, d, id), ApplyStatus::Invalid);
    d.templ.cells = 32 * 8;
    EXPECT_EQ(apply_delta(m, d, id), ApplyStatus::Applied);
    d.templ.id = GlobalId{1, 1};
    EXPECT_EQ(apply_delta(m, d, id), ApplyStatus::Full);
    EXPECT_EQ(m.templates().size(), 1u);
}

// Robot A drives places 0..(n-1) of the loop, robot B places 20.. at the same
// time, each in its own frame; they exchange deltas after every frame. A
// reaches B's start at its frame 20 and sees the places B learned.
struct Fleet {
    LoopWorld world;
    Params params = LoopWorld::params();
    FleetParams fleet;
    std::unique_ptr<FleetMember> a, b;
    std::unique_ptr<Engine> solo_a;  // A without peers, in lockstep
    int merge_frame_a = -1;
    bool solo_matched_at_merge = false;
    static constexpr int kBStart = 20;
    double b_vrot_bias = 0.0;  // rad/s B's wheel odometry turns too far (its map drifts)
    bool b_hears_a = true;     // false: only A hears the other, so only A's own evidence merges
    int b_light = 0;           // grey levels B's camera reads brighter than A's (another light)

    // b_map_turn_deg: B's map starts turned this much further than A's
    // (exp_initial_em_deg), as robots with their own configurations may.
    explicit Fleet(double b_map_turn_deg = 0.0, double confirm_m = 2.0, const FleetParams& tuned = FleetParams{},
                   const Params& both = LoopWorld::params())
        : params(both), fleet(tuned) {
        fleet.confirm_m = confirm_m;
        Params params_b = params;
        params_b.em.exp_initial_em_deg += b_map_turn_deg;
        a = std::make_unique<FleetMember>(params, 0, world.width, world.height, fleet);
        b = std::make_unique<FleetMember>(params_b, 1, world.width, world.height, fleet);
        solo_a = std::make_unique<Engine>(params, 0, world.width, world.height);
    }
    static void exchange(FleetMember& from, FleetMember& to) {
        std::vector<Delta> out;
        from.publish(out);
        for (const Delta& d : out) to.receive(d);
    }
    void run(int frames) {
        for (int i = 0; i < frames; ++i) {
            const Odometry odo = world.odometry();
            const Image fa = world.frame(i), fb = testing::brighter(world.frame(kBStart + i), b_light);
            a->process(fa.view(), i * world.dt, &odo);
            solo_a->process(fa.view(), i * world.dt, &odo);
            if (merge_frame_a < 0 && !a->merges().empty()) {
                merge_frame_a = i;
                solo_matched_at_merge = same_own_state();
            }
            if (b_hears_a) exchange(*a, *b);
            const Odometry odo_b{odo.vtrans, odo.vrot + b_vrot_bias};
            b->process(fb.view(), i * world.dt, &odo_b);
            exchange(*b, *a);
        }
        // Both stand still a moment so the last deltas settle.
        for (int k = 0; k < 20; ++k) {
            a->idle();
            b->idle();
        }
    }
    // A's pose cells and its own experiences are exactly the solo robot's.
    bool same_own_state() const {
        const PoseCells& x = a->robot().pose_cells();
        const PoseCells& y = solo_a->robot().pose_cells();
        for (std::size_t c = 0; c < x.cell_count(); ++c)
            if (x.activity()[c] != y.activity()[c]) return false;
        const ExperienceMap& ea = a->map().experiences();
        const ExperienceMap& es = solo_a->map().experiences();
        for (std::uint32_t e = 0; e < es.size(); ++e)
            if (!(ea.experience(e).id == es.experience(e).id) || ea.experience(e).x != es.experience(e).x ||
                ea.experience(e).y != es.experience(e).y)
                return false;
        return true;
    }
};

TEST(Fleet, TwoRobotsMappingAtOnceMergeOnTheFlyIntoOneStructure) {
    Fleet f;
    f.run(45);
    ASSERT_TRUE(f.a->merged_with(1));
    ASSERT_TRUE(f.b->merged_with(0));
    ASSERT_EQ(f.a->merges().size(), 1u);
    ASSERT_EQ(f.b->merges().size(), 1u);
    // A saw B's places: its own evidence; B was placed by A's merge event.
    EXPECT_EQ(f.a->merges()[0].via, 0u);
    EXPECT_GE(f.a->merges()[0].evidence, 5u);
    EXPECT_EQ(f.b->merges()[0].via, 0u);
    EXPECT_GE(f.merge_frame_a, 20 + 4);
    // Where the paths meet: the matched experiences are of the same place.
    const FleetMerge& m = f.a->merges()[0];
    EXPECT_EQ(m.own_experience.robot, 0u);
    EXPECT_EQ(m.peer_experience.robot, 1u);
    const int own_place = static_cast<int>(std::lround(m.own_experience_t / f.world.dt));
    const int peer_place = Fleet::kBStart + static_cast<int>(std::lround(m.peer_experience_t / f.world.dt));
    EXPECT_EQ(own_place, peer_place);
    // The same structure on both robots, each in its own frame.
    EXPECT_EQ(structure_digest(f.a->map()), structure_digest(f.b->map()));
    EXPECT_EQ(f.a->map().experiences().size(), f.b->map().experiences().size());
    // Every experience B made is in A's map and every one A made in B's; on
    // B's places A relocalised on B's experiences instead of making twins.
    std::uint32_t a_own = 0, b_in_a = 0;
    const ExperienceMap& em = f.a->map().experiences();
    for (std::uint32_t e = 0; e < em.size(); ++e) (em.experience(e).id.robot == 0 ? a_own : b_in_a)++;
    EXPECT_EQ(b_in_a, f.b->robot().counters().experiences_created);
    EXPECT_EQ(a_own, f.a->robot().counters().experiences_created);
    EXPECT_LT(a_own, 45u) << "A made experiences of places B had already learned";
}

// B's camera reads 15 grey levels brighter: its views of the places A sees
// match A's templates at about 0.06, above the robots' vt_match_threshold
// (0.05) but within a vt_peer_match_threshold of 0.09. Each robot's own
// views match its own templates as before. Live evidence (the look back at
// rest off), then the look back at rest alone (no live run ever stands).
class PeerMatchThreshold : public ::testing::TestWithParam<bool> {};

TEST_P(PeerMatchThreshold, APeersViewsUnderAnotherLightMergeWithinItOnly) {
    const bool at_rest = GetParam();
    FleetParams tuned;
    tuned.look_back_per_tick = at_rest ? 1000 : 0;
    const double confirm_m = at_rest ? 1e6 : 2.0;  // at rest: no live run ever stands
    tuned.confirm_compass_m = confirm_m;
    std::uint32_t templates_a = 0, templates_b = 0;  // each robot's own, without the peer threshold
    for (const double peer_threshold : {0.0, 0.09}) {
        Params p = LoopWorld::params();
        p.lv.vt_peer_match_threshold = peer_threshold;
        Fleet f(0.0, confirm_m, tuned, p);
        f.b_light = 15;
        f.run(45);
        if (peer_threshold == 0.0) {
            templates_a = f.a->robot().counters().templates_created;
            templates_b = f.b->robot().counters().templates_created;
            EXPECT_FALSE(f.a->merged_with(1));
            EXPECT_FALSE(f.b->merged_with(0));
            continue;
        }
        ASSERT_TRUE(f.a->merged_with(1));
        ASSERT_TRUE(f.b->merged_with(0));
        const FleetMerge& m = f.a->merges()[0];
        const int own_place = static_cast<int>(std::lround(m.own_experience_t / f.world.dt));
        const int peer_place = Fleet::kBStart + static_cast<int>(std::lround(m.peer_experience_t / f.world.dt));
        EXPECT_EQ(own_place, peer_place);
        // Matching its own views is the robot's own threshold still: neither
        // relocalised on the other's templates, each learned what it did alone.
        EXPECT_EQ(f.a->robot().counters().templates_created, templates_a);
        EXPECT_EQ(f.b->robot().counters().templates_created, templates_b);
    }
}

INSTANTIATE_TEST_SUITE_P(Fleet, PeerMatchThreshold, ::testing::Values(false, true),
                         [](const ::testing::TestParamInfo<bool>& i) { return i.param ? "AtRest" : "Live"; });

// A robot mapping a loop of views nobody else sees, heard whole by `to`.
void hear_robot_elsewhere(FleetMember& to, std::uint16_t robot, int frames) {
    LoopWorld elsewhere;
    for (int k = 0; k < elsewhere.places; ++k)
        elsewhere.views[static_cast<std::size_t>(k)] =
            testing::random_image(elsewhere.width, elsewhere.height, 9000 + 100 * robot + static_cast<std::uint64_t>(k));
    Engine e(LoopWorld::params(), robot, elsewhere.width, elsewhere.height);
    const Odometry odo = elsewhere.odometry();
    for (int i = 0; i < frames; ++i) e.process(elsewhere.frame(i).view(), i * elsewhere.dt, &odo);
    DeltaCursor cursor;
    std::vector<Delta> out;
    collect_deltas(e.map(), robot, cursor, out);
    for (const Delta& d : out) to.receive(d);
}

TEST(Fleet, UnmergedPeersTakeTurnsWithinTheEvidenceBudgetAndStillMerge) {
    // A hears three robots mapping elsewhere (30 templates each) before B,
    // the one it meets, so B comes last in the turn. B does not hear A: A's
    // own evidence must merge. A run may miss only 2 of its peer's frames:
    // waiting a turn of four must not count.
    constexpr std::uint32_t kElsewhereTemplates = 30;
    auto run_with = [](std::uint32_t evidence_per_frame) {
        FleetParams tuned;
        tuned.evidence_templates_per_frame = evidence_per_frame;
        tuned.evidence.max_gap_frames = 2;
        auto f = std::make_unique<Fleet>(0.0, 2.0, tuned);
        f->b_hears_a = false;
        for (std::uint16_t robot = 2; robot <= 4; ++robot) hear_robot_elsewhere(*f->a, robot, kElsewhereTemplates);
        f->run(60);
        return f;
    };
    auto expect_merged_b_where_the_paths_meet = [](const Fleet& f) {
        ASSERT_TRUE(f.a->merged_with(1));
        ASSERT_EQ(f.a->merges().size(), 1u);
        const FleetMerge& m = f.a->merges()[0];
        EXPECT_EQ(m.via, 0u);
        EXPECT_GE(m.evidence, 5u);
        const int own_place = static_cast<int>(std::lround(m.own_experience_t / f.world.dt));
        const int peer_place = Fleet::kBStart + static_cast<int>(std::lround(m.peer_experience_t / f.world.dt));
        EXPECT_EQ(own_place, peer_place);
        for (std::uint16_t robot = 2; robot <= 4; ++robot) EXPECT_FALSE(f.a->merged_with(robot));
    };
    const auto all = run_with(0);  // no limit: every peer every frame
    expect_merged_b_where_the_paths_meet(*all);
    EXPECT_EQ(all->a->counters().evidence_deferred, 0u);

    // Room for one robot elsewhere a frame: one peer a frame, in turn.
    const auto in_turn = run_with(kElsewhereTemplates);
    expect_merged_b_where_the_paths_meet(*in_turn);
    ASSERT_FALSE(in_turn->a->merges().empty());
    // Three of the four waited every frame until the merge and two after it
    // (B is first heard after A's first frame, when two of three waited).
    const std::uint64_t merge_frame = in_turn->a->merges()[0].frame, frames = in_turn->a->robot().counters().frames;
    RecordProperty("merge_frame_no_limit", std::to_string(all->a->merges()[0].frame));
    RecordProperty("merge_frame_in_turn", std::to_string(merge_frame));
    EXPECT_EQ(in_turn->a->counters().evidence_deferred, 2 + 3 * (merge_frame - 1) + 2 * (frames - merge_frame));
    // A meets B's places from frame kBStart on. Its run takes five of B's
    // turns (every fourth frame), then stands 2 m of the robot's travel,
    // turns or not: 4 frames here (counted on B's turns alone, 16). Measured:
    // frame 44, against 29 with no limit; a turn's slack on top.
    EXPECT_GT(merge_frame, all->a->merges()[0].frame);
    EXPECT_LE(merge_frame, static_cast<std::uint64_t>(Fleet::kBStart + 4 * 5 + 4 + 4));
}

TEST(Fleet, MergingLeavesTheRobotsOwnPoseCellsAndFrameAlone) {
    Fleet f;
    f.run(45);
    ASSERT_GE(f.merge_frame_a, 0);
    EXPECT_TRUE(f.solo_matched_at_merge) << "A's pose cells or its own experiences moved in the merge";
}

TEST(Fleet, TheMergeRecoversTheTrueTransformBetweenTheRobotsFrames) {
    Fleet f;
    f.run(45);
    ASSERT_TRUE(f.a->merged_with(1));
    // B's frame is its start pose: place 20, heading 2 pi 20/50, at truth(20).
    double x0 = 0.0, y0 = 0.0;
    f.world.truth(Fleet::kBStart, x0, y0);
    const double rot = 2.0 * kPi * Fleet::kBStart / f.world.places;
    const MergeTransform& ab = f.a->merges()[0].transform;  // B -> A
    // Within a place (0.5 m apart here) and a few degrees: the maps place
    // experiences only as well as the pose cells and relaxation do.
    EXPECT_NEAR(wrap_angle(ab.rot - rot), 0.0, 0.1);
    EXPECT_NEAR(ab.tx, x0, 0.6);
    EXPECT_NEAR(ab.ty, y0, 0.6);
    const MergeTransform& ba = f.b->merges()[0].transform;  // A -> B: the inverse
    const MapPose back = apply_g(ba, apply_g(ab, MapPose{1.0, 2.0, 0.3}));
    EXPECT_NEAR(back.x, 1.0, 1e-9);
    EXPECT_NEAR(back.y, 2.0, 1e-9);
    // A's map, B's part included, against the truth in A's frame: no
    // experience of either robot further off than the worst of A's own map
    // made alone over the same frames, plus half a place.
    auto worst_error = [&](const ExperienceMap& em) {
        double worst = 0.0;
        for (std::uint32_t e = 0; e < em.size(); ++e) {
            const Experience& x = em.experience(e);
            const int place =
                (x.id.robot == 0 ? 0 : Fleet::kBStart) + static_cast<int>(std::lround(x.t_created / f.world.dt));
            double tx = 0.0, ty = 0.0;
            f.world.truth(place, tx, ty);
            worst = std::max(worst, std::hypot(x.x - tx, x.y - ty));
        }
        return worst;
    };
    const double merged = worst_error(f.a->map().experiences()), alone = worst_error(f.solo_a->map().experiences());
    RecordProperty("worst_merged_m", std::to_string(merged));
    RecordProperty("worst_alone_m", std::to_string(alone));
    EXPECT_LT(merged, alone + 0.25) << "merged " << merged << " m, A alone " << alone << " m";
}

// g turns B's map onto A's, f B's pose cells onto A's cells: with B's map
// started facing elsewhere g turns that much more, f not at all, and A's
// merged map is the same (B's template links land on the same cells of A's).
TEST(Fleet, APeerWhoseMapStartsFacingElsewhereMergesIntoTheSameMap) {
    Fleet same, turned(90.0);
    same.run(45);
    turned.run(45);
    ASSERT_TRUE(same.a->merged_with(1));
    ASSERT_TRUE(turned.a->merged_with(1));
    const MergeTransform& fs = same.a->merges()[0].transform;
    const MergeTransform& ft = turned.a->merges()[0].transform;
    EXPECT_NEAR(wrap_angle(ft.rot - (fs.rot - kPi / 2)), 0.0, 1e-6);
    EXPECT_NEAR(ft.dth + ft.fine_th, fs.dth + fs.fine_th, 1e-4);
    const SharedMap& ms = same.a->map();
    const SharedMap& mt = turned.a->map();
    ASSERT_EQ(mt.templates().size(), ms.templates().size());
    for (std::uint32_t j = 0; j < ms.templates().size(); ++j) {
        const TemplateStore::Info& s = ms.templates().info(j);
        const TemplateStore::Info& t = mt.templates().info(j);
        ASSERT_TRUE(s.id == t.id);
        EXPECT_NEAR(cell_gap(t.pc_x, s.pc_x, same.params.pc.pc_dim_xy), 0.0, 1e-3) << "template " << j;
        EXPECT_NEAR(cell_gap(t.pc_y, s.pc_y, same.params.pc.pc_dim_xy), 0.0, 1e-3) << "template " << j;
        EXPECT_NEAR(cell_gap(t.pc_th, s.pc_th, same.params.pc.pc_dim_th), 0.0, 1e-3) << "template " << j;
    }
    ASSERT_EQ(mt.experiences().size(), ms.experiences().size());
    for (std::uint32_t e = 0; e < ms.experiences().size(); ++e)
        expect_same_pose(pose_of(mt.experiences().experience(e)), pose_of(ms.experiences().experience(e)), 1e-6);
}

// B drives on round the loop onto A's first places before A has confirmed
// its merge; B's odometry turns too far, so there B's map has drifted off
// the transform of the merge. Those matches agree among themselves: the
// merge joins them as a closure (merge_evidence.hpp), and relaxation draws
// B's experiences of A's places onto A's.
TEST(Fleet, WhereThePeersMapMeetsOursAgainAfterDriftingTheMergeClosesTheLoop) {
    Fleet f(0.0, 6.0);    // A merges at about its frame 37, after B has met A's places 0 to 7
    f.b_vrot_bias = 0.1;  // 0.01 rad a frame: B's map of place 50 is 0.3 rad off its place 20
    f.run(45);
    ASSERT_TRUE(f.a->merged_with(1));
    const FleetMerge& m = f.a->merges()[0];
    ASSERT_EQ(m.via, 0u);
    auto place = [&](const Experience& x) {
        return ((x.id.robot == 0 ? 0 : Fleet::kBStart) + static_cast<int>(std::lround(x.t_created / f.world.dt))) %
               f.world.places;
    };
    // B's matches of A's places 0 to 5 disagree with the merge's transform.
    EXPECT_GE(m.overlap_disagreeing, 5u);
    // Each is joined (a link of no time: a join) to A's experience of the
    // same place, and the relaxed map holds them there.
    const ExperienceMap& em = f.a->map().experiences();
    int closing = 0;
    for (std::uint32_t i = 0; i < em.link_count(); ++i) {
        const Link& l = em.link(i);
        const Experience& from = em.experience(l.from);
        const Experience& to = em.experience(l.to);
        const Experience& bs = from.id.robot == 1 ? from : to;
        if (!is_join(em, l) || std::lround(bs.t_created / f.world.dt) < 30) continue;
        ++closing;
        EXPECT_EQ(place(from), place(to)) << "link " << i;
        EXPECT_LT(std::hypot(from.x - to.x, from.y - to.y), 0.05) << "link " << i;
    }
    EXPECT_GE(closing, 5);
    // The merge's closing joins, and those either robot found after it where
    // it stood at its experience (MapMeetings).
    EXPECT_GE(static_cast<std::uint32_t>(closing), m.closing_joins);
    EXPECT_LE(static_cast<std::uint32_t>(closing), m.closing_joins + f.a->meetings().joins + f.b->meetings().joins);
    EXPECT_EQ(structure_digest(f.a->map()), structure_digest(f.b->map()));
}

TEST(MergeTransformAlgebra, MapTurnFromCellsIsTheMapHeadingLessThePoseCellHeading) {
    Experience e;
    e.th = 0.5;
    e.pc.th = 9.0f;  // a quarter turn of 36 cells
    EXPECT_NEAR(map_turn_from_cells(e, kDimTh), 0.5 - kPi / 2, 1e-6);
    e.th = -3.0;
    EXPECT_NEAR(map_turn_from_cells(e, kDimTh), wrap_angle(-3.0 - kPi / 2), 1e-6);
}

TEST(Fleet, DeltasDeliveredAgainOrLateChangeNothing) {
    Fleet f;
    f.run(45);
    ASSERT_TRUE(f.a->merged_with(1));
    const std::uint64_t digest = structure_digest(f.a->map());
    // Everything B ever made, again, from a fresh cursor over B's map.
    std::vector<Delta> all;
    DeltaCursor from_start;
    collect_deltas(f.b->map(), 1, from_start, all);
    ASSERT_GT(all.size(), 40u);
    const std::uint64_t duplicates = f.a->counters().duplicates;
    for (const Delta& d : all) f.a->receive(d);
    f.a->idle();
    EXPECT_EQ(structure_digest(f.a->map()), digest);
    EXPECT_EQ(f.a->counters().duplicates, duplicates + all.size());
}

TEST(Fleet, AtRestTheMapSettlesThenIdleCostsNothingUntilAPeerSendsMore) {
    Fleet f;
    f.run(45);
    ASSERT_TRUE(f.a->merged_with(1));
    int ticks = 0;
    for (; !f.a->settled() && ticks < 10000; ++ticks) EXPECT_GT(f.a->idle(), 0u);
    ASSERT_TRUE(f.a->settled()) << "after " << ticks << " ticks";
    const ExperienceMap& em = f.a->map().experiences();
    std::vector<double> before;
    for (std::uint32_t e = 0; e < em.size(); ++e) before.insert(before.end(), {em.experience(e).x, em.experience(e).y});
    EXPECT_EQ(f.a->idle(), 0u);
    std::vector<double> after;
    for (std::uint32_t e = 0; e < em.size(); ++e) after.insert(after.end(), {em.experience(e).x, em.experience(e).y});
    EXPECT_EQ(before, after);
    // B drives on; what it sends unsettles A, which relaxes again.
    const std::uint32_t links = em.link_count();
    for (int i = 45; i < 60; ++i) {
        const Odometry odo = f.world.odometry();
        f.b->process(f.world.frame(Fleet::kBStart + i).view(), i * f.world.dt, &odo);
        Fleet::exchange(*f.b, *f.a);
    }
    ASSERT_GT(em.link_count(), links);
    EXPECT_FALSE(f.a->settled());
    EXPECT_GT(f.a->idle(), 0u);
}

// Once relaxation has settled, idle() solves the map by least squares, once:
// the map is then at the solve's optimum (solving again moves nothing), which
// relaxation alone does not reach, and settled() waits for it.
TEST(Fleet, AtRestASettledMapIsSolvedOnce) {
    auto settle = [](Fleet& f) {
        for (int t = 0; !f.a->settled() && t < 10000; ++t) f.a->idle();
        return f.a->settled();
    };
    auto moved_by_solving = [](const FleetMember& m, const ExperienceMapParams& p) {
        ExperienceMap copy = m.map().experiences();
        solve_pose_graph(copy, pose_graph_sigmas(p));
        double most = 0.0;
        for (std::uint32_t e = 0; e < copy.size(); ++e)
            most = std::max({most, std::abs(copy.experience(e).x - m.map().experiences().experience(e).x),
                             std::abs(copy.experience(e).y - m.map().experiences().experience(e).y)});
        return most;
    };
    // B's odometry turns too far, so its map and A's disagree.
    Fleet on;
    on.b_vrot_bias = 0.1;
    on.run(45);
    ASSERT_TRUE(on.a->merged_with(1));
    ASSERT_TRUE(settle(on));
    EXPECT_EQ(on.a->counters().solves_at_rest, 1u);
    EXPECT_LT(moved_by_solving(*on.a, on.params.em), 1e-6);
    EXPECT_EQ(on.a->idle(), 0u);
    EXPECT_EQ(on.a->counters().solves_at_rest, 1u) << "solved once until something changes";

    Params relax_only = LoopWorld::params();
    relax_only.em.exp_solve_at_rest = 0;
    Fleet off(0.0, 2.0, FleetParams{}, relax_only);
    off.b_vrot_bias = 0.1;
    off.run(45);
    ASSERT_TRUE(off.a->merged_with(1));
    ASSERT_TRUE(settle(off));
    EXPECT_EQ(off.a->counters().solves_at_rest, 0u);
    EXPECT_GT(moved_by_solving(*off.a, on.params.em), 1e-4) << "relaxation alone stops short of the optimum";
}

// A robot standing still, its camera running, has its map solved between
// frames (solve_if_at_rest, counted) while a merged peer's deltas go on
// changing it: after 1 s of standing, then 1 s and 2 s later; once solved it
// is settled though its frames kept relaxation from settling, and idle()
// leaves it so.
TEST(Fleet, StandingStillAMergedMapIsSolvedBetweenFramesAsPeersChangeIt) {
    Fleet f;
    f.b_vrot_bias = 0.1;
    f.run(45);
    ASSERT_TRUE(f.a->merged_with(1));
    const std::uint64_t before = f.a->counters().solves_at_rest;
    const Odometry still{0.0, 0.0}, odo = f.world.odometry();
    std::uint64_t solves = 0;
    int frame = 45;
    auto stand_a = [&](int k) {
        const Image view = f.world.frame(44 + f.world.places * k);
        f.a->process(view.view(), frame * f.world.dt, &still);
        if (f.a->solve_if_at_rest().solved) ++solves;
    };
    const std::uint32_t links = f.a->map().experiences().link_count();
    for (int k = 1; k <= 30; ++k, ++frame) {  // 3 s: B drives on
        stand_a(k);
        const Odometry odo_b{odo.vtrans, odo.vrot + f.b_vrot_bias};
        const Image fb = f.world.frame(Fleet::kBStart + frame);
        Fleet::exchange(*f.a, *f.b);
        f.b->process(fb.view(), frame * f.world.dt, &odo_b);
        Fleet::exchange(*f.b, *f.a);
    }
    EXPECT_GT(f.a->map().experiences().link_count(), links) << "B's deltas changed A's map";
    EXPECT_EQ(solves, 2u) << "at 1 s and 2 s of standing; the next no sooner than 4 s";
    EXPECT_EQ(f.a->counters().solves_at_rest, before + solves);
    for (int k = 31; k <= 45; ++k, ++frame) stand_a(k);  // B is quiet now
    EXPECT_LE(solves, 3u);
    EXPECT_TRUE(f.a->map().experiences().solved());
    EXPECT_FALSE(f.a->map().experiences().settled()) << "frames relaxed it until the solve";
    EXPECT_TRUE(f.a->settled());
    EXPECT_EQ(f.a->idle(), 0u);
    EXPECT_TRUE(f.a->map().experiences().solved());
}

// A robot restarted from its map file (a daemon's snapshot) keeps its merges:
// its fleet state comes back with the map, so a merged peer's deltas go
// straight into its map again, as if it had never stopped; and it publishes
// its merge event again, since the exchange does not keep it.
TEST(Fleet, ARestartedRobotKeepsItsMergesAndTakesAPeersDeltasStraightIntoItsMap) {
    Fleet f;
    f.run(30);
    ASSERT_TRUE(f.a->merged_with(1));
    auto restart = [&](bool with_fleet_state) {
        auto member = std::make_unique<FleetMember>(f.params, 0, f.world.width, f.world.height, f.fleet);
        const FleetState state = f.a->saved_state();
        const std::vector<std::uint8_t> file = encode_map(f.a->robot(), f.world.width, f.world.height, &state);
        FleetState back;
        std::string error;
        EXPECT_TRUE(decode_map(file.data(), file.size(), member->robot(), f.world.width, f.world.height, error, &back))
            << error;
        if (with_fleet_state) {
            EXPECT_TRUE(member->restore_state(back, error)) << error;
        }
        return member;
    };
    const std::unique_ptr<FleetMember> restarted = restart(true), forgetful = restart(false);
    // All of it came back: saved again, the restarted robot's file is the same.
    const FleetState saved = f.a->saved_state(), again = restarted->saved_state();
    EXPECT_EQ(encode_map(restarted->robot(), f.world.width, f.world.height, &again),
              encode_map(f.a->robot(), f.world.width, f.world.height, &saved));
    EXPECT_TRUE(restarted->merged_with(1));
    EXPECT_FALSE(forgetful->merged_with(1));
    ASSERT_EQ(restarted->merges().size(), 1u);
    EXPECT_EQ(restarted->merges()[0].peer_experience, f.a->merges()[0].peer_experience);
    std::vector<Delta> out;
    restarted->publish(out);
    std::size_t events = 0;
    for (const Delta& d : out)
        if (d.kind == DeltaKind::Merge) {
            ++events;
            EXPECT_EQ(d.merge.id, (GlobalId{0, 0}));
            EXPECT_EQ(d.merge.merged, 1u);
        }
    EXPECT_EQ(events, 1u);

    // Both drive on; the three A's see the same frames and take the same deltas.
    // B comes round onto A's first places: its links onto them are new.
    const std::uint64_t applied_before = f.a->counters().applied;
    std::size_t b_deltas = 0;
    for (int i = 30; i < 45; ++i) {
        const Odometry odo = f.world.odometry();
        for (FleetMember* a : {f.a.get(), restarted.get(), forgetful.get()})
            a->process(f.world.frame(i).view(), i * f.world.dt, &odo);
        Fleet::exchange(*f.a, *f.b);
        f.b->process(f.world.frame(Fleet::kBStart + i).view(), i * f.world.dt, &odo);
        std::vector<Delta> from_b;
        f.b->publish(from_b);
        b_deltas += from_b.size();
        for (FleetMember* a : {f.a.get(), restarted.get(), forgetful.get()})
            for (const Delta& d : from_b) a->receive(d);
    }
    ASSERT_GT(f.a->counters().applied, applied_before) << b_deltas << " deltas from B, none new to A";
    EXPECT_EQ(restarted->counters().applied, f.a->counters().applied - applied_before);
    EXPECT_EQ(structure_digest(restarted->map()), structure_digest(f.a->map()));
    const ExperienceMap& ea = f.a->map().experiences();
    const ExperienceMap& er = restarted->map().experiences();
    ASSERT_EQ(er.size(), ea.size());
    for (std::uint32_t e = 0; e < ea.size(); ++e) {
        EXPECT_EQ(er.experience(e).x, ea.experience(e).x) << e;
        EXPECT_EQ(er.experience(e).y, ea.experience(e).y) << e;
    }
    // Without its fleet state the robot takes B for a stranger: what B sent
    // since waits for B's older items in a replica, and B must be merged again.
    EXPECT_FALSE(forgetful->merged_with(1));
    EXPECT_NE(structure_digest(forgetful->map()), structure_digest(f.a->map()));
    EXPECT_EQ(forgetful->counters().applied, 0u);
    EXPECT_GT(forgetful->counters().pending, 0u);
}

TEST(Fleet, AFleetStateThatDoesNotFitTheRobotIsRefusedByNameChangingNothing) {
    Fleet f;
    f.run(45);
    ASSERT_TRUE(f.a->merged_with(1));
    const FleetState good = f.a->saved_state();
    ASSERT_EQ(good.merged.size(), 1u);
    auto fresh = [&] {
        auto member = std::make_unique<FleetMember>(f.params, 0, f.world.width, f.world.height, f.fleet);
        const std::vector<std::uint8_t> file = encode_map(f.a->robot(), f.world.width, f.world.height);
        std::string error;
        EXPECT_TRUE(decode_map(file.data(), file.size(), member->robot(), f.world.width, f.world.height, error));
        return member;
    };
    struct Case {
        const char* expect;
        FleetState state;
    };
    std::vector<Case> cases;
    cases.push_back({"is this robot", good});
    cases.back().state.merged[0].robot = 0;
    cases.push_back({"listed twice", good});
    cases.back().state.merged.push_back(good.merged[0]);
    cases.push_back({"pc_dim_xy", good});
    cases.back().state.merged[0].to_own.dim_xy = 21;
    cases.push_back({"more than max_peers", good});
    for (std::uint16_t r = 2; r < 2 + f.fleet.max_peers; ++r) cases.back().state.merged.push_back({r, good.merged[0].to_own});
    cases.push_back({"not in the map", good});
    cases.back().state.twins.push_back({GlobalId{1, 0}, GlobalId{7, 7}});
    cases.push_back({"not this robot's", good});
    cases.back().state.own_events[0].id.robot = 1;
    cases.push_back({"past next_merge_seq", good});
    cases.back().state.next_merge_seq = 0;
    for (const Case& c : cases) {
        const std::unique_ptr<FleetMember> member = fresh();
        std::string error;
        EXPECT_FALSE(member->restore_state(c.state, error)) << c.expect;
        EXPECT_NE(error.find(c.expect), std::string::npos) << error;
        EXPECT_FALSE(member->merged_with(1)) << c.expect;
        EXPECT_TRUE(member->merges().empty()) << c.expect;
    }
    // A member that has heard peers already takes no state.
    std::string error;
    EXPECT_FALSE(f.a->restore_state(good, error));
    EXPECT_NE(error.find("heard peers already"), std::string::npos) << error;
}

TEST(Fleet, ASingleMatchNeverMerges) {
    // B learns one of A's places among views of its own: one match, no run.
    LoopWorld world;
    const Params params = LoopWorld::params();
    FleetParams fleet;
    fleet.confirm_m = 0.0;
    FleetMember a(params, 0, world.width, world.height, fleet), b(params, 1, world.width, world.height, fleet);
    LoopWorld other;
    for (int k = 0; k < other.places; ++k) other.views[static_cast<std::size_t>(k)] = testing::random_image(32, 8, 5000 + k);
    const Odometry odo = world.odometry();
    for (int i = 0; i < 40; ++i) {
        const Image fa = world.frame(i);
        a.process(fa.view(), i * world.dt, &odo);
        std::vector<Delta> out;
        a.publish(out);
        for (const Delta& d : out) b.receive(d);
        // B sees A's place 5 once, at its frame 30; elsewhere its own world.
        const Image fb = i == 30 ? world.frame(5) : other.frame(i);
        b.process(fb.view(), i * world.dt, &odo);
    }
    EXPECT_FALSE(b.merged_with(0));
    EXPECT_TRUE(b.merges().empty());
    // At rest B looks through A's whole map: still one match, no run.
    int ticks = 0;
    for (; !b.settled() && ticks < 1000; ++ticks) b.idle();
    EXPECT_TRUE(b.settled()) << "after " << ticks << " ticks";
    EXPECT_GE(ticks, 40 / 4) << "A's experiences, 4 a tick";
    EXPECT_TRUE(b.merges().empty());
}

// B drives places 20 to 44 and stops; only then does A drive places 0 to 44.
// A's live views meet B's places, but no run of evidence stands long enough
// (confirm_m: never), so neither merges on the move, as on `roads` where the
// shared stretch is B's first and A's last. At rest each looks through the
// other's map (FleetParams::look_back_per_tick).
struct DriveThenRest {
    LoopWorld world;
    Params params = LoopWorld::params();
    FleetParams fleet;
    std::unique_ptr<FleetMember> a, b;
    static constexpr int kBFirst = 20, kBFrames = 25, kAFrames = 45;

    explicit DriveThenRest(std::uint32_t look_back_per_tick) {
        fleet.confirm_m = fleet.confirm_compass_m = 1e6;
        fleet.look_back_per_tick = look_back_per_tick;
        a = std::make_unique<FleetMember>(params, 0, world.width, world.height, fleet);
        b = std::make_unique<FleetMember>(params, 1, world.width, world.height, fleet);
        const Odometry odo = world.odometry();
        for (int i = 0; i < kBFrames; ++i) {
            b->process(world.frame(kBFirst + i).view(), i * world.dt, &odo);
            Fleet::exchange(*b, *a);
        }
        for (int i = 0; i < kAFrames; ++i) {
            a->process(world.frame(i).view(), (kBFrames + i) * world.dt, &odo);
            Fleet::exchange(*a, *b);
        }
    }
    // Both at rest, exchanging, until both have merged: the ticks it took (-1: not within max_ticks).
    int rest(int max_ticks) {
        for (int t = 0; t < max_ticks; ++t) {
            a->idle();
            b->idle();
            Fleet::exchange(*a, *b);
            Fleet::exchange(*b, *a);
            if (a->merged_with(1) && b->merged_with(0)) return t + 1;
        }
        return -1;
    }
    // The world's place of an experience, from when it was made.
    int place(GlobalId e, double t_created) const {
        const int frame = static_cast<int>(std::lround(t_created / world.dt));
        return e.robot == 1 ? kBFirst + frame : frame - kBFrames;
    }
};

TEST(Fleet, AtRestARobotFindsInThePeersMapThePlacesItsLiveViewsNeverMergedOn) {
    DriveThenRest f(4);
    ASSERT_TRUE(f.a->merges().empty());
    ASSERT_TRUE(f.b->merges().empty());
    EXPECT_FALSE(f.a->settled()) << "B's map is still to be looked through";
    ASSERT_GT(f.rest(1000), 0);
    // A looked first (idle() before B's): its own evidence, at rest; B followed A's merge event.
    ASSERT_EQ(f.a->merges().size(), 1u);
    ASSERT_EQ(f.b->merges().size(), 1u);
    const FleetMerge& m = f.a->merges()[0];
    EXPECT_EQ(m.via, 0u);
    EXPECT_TRUE(m.at_rest);
    EXPECT_GE(m.evidence, 5u);
    EXPECT_EQ(f.b->merges()[0].via, 0u);
    EXPECT_FALSE(f.b->merges()[0].at_rest);
    // On one place of the world, and every other place both saw joined too.
    EXPECT_EQ(f.place(m.own_experience, m.own_experience_t), f.place(m.peer_experience, m.peer_experience_t));
    EXPECT_GE(m.joins, 10u);
    EXPECT_EQ(m.overlap_disagreeing, 0u);
    for (int t = 0; t < 2000 && !(f.a->settled() && f.b->settled()); ++t) {
        f.a->idle();
        f.b->idle();
    }
    EXPECT_EQ(structure_digest(f.a->map()), structure_digest(f.b->map()));
}

TEST(Fleet, ARobotStandingStillWithItsCameraOnLooksBackToo) {
    // A stops at its last place; its camera goes on sending that view, its odometry says no motion.
    DriveThenRest f(4);
    ASSERT_TRUE(f.a->merges().empty()) << "driving, it never looks back";
    const Odometry still{0.0, 0.0};
    const Image view = f.world.frame(DriveThenRest::kAFrames - 1);
    int frames = 0;
    for (; frames < 60 && f.a->merges().empty(); ++frames) {
        f.a->process(view.view(), (DriveThenRest::kBFrames + DriveThenRest::kAFrames + frames) * f.world.dt, &still);
        if (frames < 9) {
            EXPECT_TRUE(f.a->merges().empty()) << "still for " << frames + 1 << " frames: not a second yet";
        }
    }
    ASSERT_EQ(f.a->merges().size(), 1u) << "after " << frames << " frames standing still";
    EXPECT_TRUE(f.a->merges()[0].at_rest);
    EXPECT_EQ(f.place(f.a->merges()[0].own_experience, f.a->merges()[0].own_experience_t),
              f.place(f.a->merges()[0].peer_experience, f.a->merges()[0].peer_experience_t));
}

TEST(Fleet, LookingBackAtRestIsBoundedPerTickAndCanBeTurnedOff) {
    // One experience of B's a tick: the run of 5 takes at least 5 ticks; all of them at once, one tick.
    DriveThenRest slow(1), fast(1000), off(0);
    const int slow_ticks = slow.rest(1000), fast_ticks = fast.rest(1000);
    EXPECT_GE(slow_ticks, 5);
    EXPECT_EQ(fast_ticks, 1);
    EXPECT_EQ(off.rest(1000), -1);
    EXPECT_TRUE(off.a->merges().empty());
    EXPECT_TRUE(off.a->settled()) << "nothing to look through when it is off";
}

// Robot A maps the loop; robot B, at the same time, sees at its frame i the
// view of A's place b_place(i), or a view of a world of its own where that is
// negative. B hears A's deltas; A hears nothing of B.
struct Follower {
    LoopWorld world, other;
    Params params = LoopWorld::params();
    std::unique_ptr<FleetMember> a, b;
    int merge_frame = -1;

    explicit Follower(const FleetParams& fleet) {
        for (int k = 0; k < other.places; ++k)
            other.views[static_cast<std::size_t>(k)] = testing::random_image(32, 8, 5000 + static_cast<std::uint64_t>(k));
        a = std::make_unique<FleetMember>(params, 0, world.width, world.height, fleet);
        b = std::make_unique<FleetMember>(params, 1, world.width, world.height, fleet);
    }
    template <typename Place>
    void run(int frames, Place b_place) {
        const Odometry odo = world.odometry();
        for (int i = 0; i < frames; ++i) {
            const Image fa = world.frame(i);
            a->process(fa.view(), i * world.dt, &odo);
            std::vector<Delta> out;
            a->publish(out);
            for (const Delta& d : out) b->receive(d);
            const int place = b_place(i);
            const Image fb = place >= 0 ? world.frame(place) : other.frame(i);
            b->process(fb.view(), i * world.dt, &odo);
            if (merge_frame < 0 && b->merged_with(0)) merge_frame = i;
        }
    }
};

TEST(Fleet, ARunThatGoesUnseenIsCancelledNotMerged) {
    // B sees A's places 5..11 (7 views, half a metre apart: the run is enough
    // at the fifth, frame 14), then only its own world. Merging needs 8 m of
    // travel (frame 30); after 1 m and 10 frames (max_gap_frames) without a
    // match that agrees (frame 27), the run is over.
    FleetParams fleet;
    fleet.confirm_m = 8.0;
    auto b_place = [](int i) { return i >= 10 && i < 17 ? i - 5 : -1; };
    Follower f(fleet);
    f.run(40, b_place);
    EXPECT_FALSE(f.b->merged_with(0));
    EXPECT_GE(f.b->counters().cancelled_unseen, 1u);
    EXPECT_EQ(f.b->counters().merges_cancelled(), f.b->counters().cancelled_unseen);

    // Without the rule, silence stands for confirmation: B merges.
    fleet.confirm_gap_m = 1e9;
    Follower unruled(fleet);
    unruled.run(40, b_place);
    EXPECT_TRUE(unruled.b->merged_with(0));
    EXPECT_EQ(unruled.b->counters().merges_cancelled(), 0u);
}

TEST(Fleet, TwoViewsThatAgreeOnAnotherPlaceCancelTheRun) {
    // B follows A five places behind (A's places 5..30), sees two views of
    // A's places 0 and 1 in a row (a second place its views could be, 31
    // places round the loop), then follows A again. 21 agreeing matches
    // against 2 is within the allowed share of strays, and 3 frames without
    // an agreeing match within max_gap_frames; the two agree with each
    // other, and that is what cancels the run.
    FleetParams fleet;
    fleet.confirm_m = 15.0;
    auto b_place = [](int i) {
        if (i < 10) return -1;                  // its own world
        if (i == 36 || i == 37) return i - 36;  // A's places 0 and 1
        return i - 5;                           // five places behind A
    };
    Follower f(fleet);
    f.run(50, b_place);
    EXPECT_FALSE(f.b->merged_with(0)) << "merged at frame " << f.merge_frame;
    EXPECT_GE(f.b->counters().cancelled_rival, 1u);
    EXPECT_EQ(f.b->counters().cancelled_disagreeing, 0u);
    EXPECT_EQ(f.b->counters().cancelled_unseen, 0u);

    fleet.confirm_rival_views = 0;
    Follower unruled(fleet);
    unruled.run(50, b_place);
    ASSERT_TRUE(unruled.b->merged_with(0));
    // The first run merged: 15 m after it was enough (frame 14).
    EXPECT_GE(unruled.merge_frame, 14 + 29);
    EXPECT_EQ(unruled.b->counters().merges_cancelled(), 0u);
}

}  // namespace
}  // namespace ratslam
