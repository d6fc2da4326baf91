#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <memory>
#include <vector>

#include "loop_world.hpp"
#include "ratslam/engine.hpp"
#include "ratslam/map_file.hpp"

namespace ratslam {
namespace {

using testing::Image;
using testing::LoopWorld;
using testing::random_image;

constexpr double kPi = 3.14159265358979323846;

// Root-mean-square distance between two point sets after the best rigid 2-D
// alignment of `a` onto `b` (closed form: centroids, then the rotation from
// the cross-covariance).
double aligned_rmse(const std::vector<std::pair<double, double>>& a, const std::vector<std::pair<double, double>>& b) {
    const std::size_t n = a.size();
    double ax = 0, ay = 0, bx = 0, by = 0;
    for (std::size_t i = 0; i < n; ++i) ax += a[i].first, ay += a[i].second, bx += b[i].first, by += b[i].second;
    ax /= n, ay /= n, bx /= n, by /= n;
    double sxx = 0, sxy = 0;
    for (std::size_t i = 0; i < n; ++i) {
        const double px = a[i].first - ax, py = a[i].second - ay, qx = b[i].first - bx, qy = b[i].second - by;
        sxx += px * qx + py * qy;
        sxy += px * qy - py * qx;
    }
    const double rot = std::atan2(sxy, sxx), c = std::cos(rot), s = std::sin(rot);
    double err = 0;
    for (std::size_t i = 0; i < n; ++i) {
        const double px = a[i].first - ax, py = a[i].second - ay;
        const double ex = c * px - s * py + bx - b[i].first, ey = s * px + c * py + by - b[i].second;
        err += ex * ex + ey * ey;
    }
    return std::sqrt(err / n);
}

struct LoopRun {
    std::vector<std::pair<double, double>> map, odometry, truth;
    RobotCounters counters;
    std::uint32_t experiences_after_first_lap = 0, experiences = 0;
};

LoopRun drive(const LoopWorld& world, int laps, const Params& params) {
    auto engine = std::make_unique<Engine>(params, 0, world.width, world.height);
    LoopRun run;
    std::vector<RelativePose> poses;
    double ox = 0, oy = 0, oth = 0;
    const int frames = laps * world.places + 1;
    for (int i = 0; i < frames; ++i) {
        const Image img = world.frame(i);
        const Odometry odo = world.odometry();
        engine->process(img.view(), i * world.dt, &odo);
        poses.push_back(engine->robot().relative_pose());
        if (i > 0) {
            oth += odo.vrot * world.dt;
            ox += odo.vtrans * world.dt * std::cos(oth);
            oy += odo.vtrans * world.dt * std::sin(oth);
        }
        run.odometry.emplace_back(ox, oy);
        double tx, ty;
        world.truth(i, tx, ty);
        run.truth.emplace_back(tx, ty);
        if (i == world.places) run.experiences_after_first_lap = engine->map().experiences().size();
    }
    for (const RelativePose& r : poses) {
        const MapPose m = compose(engine->map().experiences().experience(r.experience), r);
        run.map.emplace_back(m.x, m.y);
    }
    run.counters = engine->robot().counters();
    run.experiences = engine->map().experiences().size();
    return run;
}

TEST(Engine, UnseenInputCreatesATemplateAndSeenInputMatchesIt) {
    Params p = LoopWorld::params();
    Engine engine(p, 3, 32, 8);
    const Image a = random_image(32, 8, 1), b = random_image(32, 8, 2);
    const Odometry still{0, 0};
    FrameResult r = engine.process(a.view(), 0.0, &still);
    EXPECT_TRUE(r.new_template);
    EXPECT_EQ(r.view.index, 0u);
    EXPECT_EQ(engine.map().templates().info(0).id, (GlobalId{3, 0}));
    r = engine.process(b.view(), 0.1, &still);
    EXPECT_TRUE(r.new_template);
    EXPECT_EQ(r.view.index, 1u);
    r = engine.process(testing::add_noise(a, 5, 2).view(), 0.2, &still);
    EXPECT_FALSE(r.new_template);
    EXPECT_EQ(r.view.index, 0u);
    EXPECT_LT(r.view.error, 0.01f);
    EXPECT_EQ(engine.map().templates().size(), 2u);
    EXPECT_EQ(engine.robot().counters().templates_created, 2u);
}

TEST(Engine, FirstFrameCreatesAnExperienceAtTheOriginWithTheInitialHeading) {
    Params p = LoopWorld::params();
    p.em.exp_initial_em_deg = 90.0;
    p.pc.pc_cell_x_size = 10.0;  // the packet stays within the threshold
    Engine engine(p, 0, 32, 8);
    const Odometry odo{1.0, 0.0};
    FrameResult r = engine.process(random_image(32, 8, 1).view(), 5.0, &odo);
    EXPECT_EQ(r.action, Action::CreateExperience);
    EXPECT_EQ(r.dt, 0.0);  // the first frame's motion is ignored
    const Experience& e = engine.map().experiences().experience(0);
    EXPECT_EQ(e.x, 0.0);
    EXPECT_NEAR(e.th, kPi / 2, 1e-12);
    // Moving 3 m "up" (heading 90 degrees) then seeing a new place: the new
    // experience is there, linked from the first with dt = 3 s.
    for (int i = 1; i <= 30; ++i) engine.process(random_image(32, 8, 1).view(), 5.0 + 0.1 * i, &odo);
    r = engine.process(random_image(32, 8, 2).view(), 8.1, &odo);
    EXPECT_EQ(r.action, Action::CreateExperience);
    const Experience& e1 = engine.map().experiences().experience(r.experience);
    EXPECT_NEAR(e1.x, 0.0, 1e-9);
    EXPECT_NEAR(e1.y, 3.1, 1e-9);
    const Link& l = engine.map().experiences().link(0);
    EXPECT_EQ(l.from, 0u);
    EXPECT_NEAR(l.d, 3.1, 1e-9);
    // Link time is the travel time between the two experiences only.
    EXPECT_NEAR(l.dt, 3.1, 1e-9);
}

TEST(Engine, NewExperienceWhenThePoseCellsMovedAway) {
    // The same view seen again after the packet has moved further than
    // exp_delta_pc_threshold is a new place for RatSLAM (no match nearby).
    Params p = LoopWorld::params();
    p.pc.pc_vt_inject_energy = 0.0;  // no relocalisation in this test
    Engine engine(p, 0, 32, 8);
    const Image a = random_image(32, 8, 1);
    const Odometry stop{0, 0}, go{10.0, 0};  // 1 cell per frame
    engine.process(a.view(), 0.0, &stop);
    engine.process(random_image(32, 8, 2).view(), 0.1, &go);
    engine.process(random_image(32, 8, 2).view(), 0.2, &go);
    engine.process(random_image(32, 8, 2).view(), 0.3, &go);
    const FrameResult r = engine.process(a.view(), 0.4, &go);
    EXPECT_EQ(r.action, Action::CreateExperience);
    EXPECT_EQ(engine.map().experiences().size(), 3u);
    EXPECT_EQ(engine.map().templates().size(), 2u);
}

TEST(Engine, StaysOnItsExperienceWhileItsViewIsUnchanged) {
    // exp_stay_on_same_view: driving on while the view still matches the
    // current experience's template is not a new place; the robot keeps dead
    // reckoning from that experience, and the next new view's experience is
    // placed by the whole motion. OpenRatSLAM's rule (0) instead makes a
    // second experience of the same view once the packet has moved beyond
    // exp_delta_pc_threshold.
    for (int stay : {1, 0}) {
        Params p = LoopWorld::params();
        p.pc.pc_vt_inject_energy = 0.0;  // no relocalisation in this test
        p.em.exp_stay_on_same_view = stay;
        Engine engine(p, 0, 32, 8);
        const Image a = random_image(32, 8, 1);
        const Odometry stop{0, 0}, go{10.0, 0};  // 1 m and 1 cell per frame
        engine.process(a.view(), 0.0, &stop);
        for (int i = 1; i <= 6; ++i) engine.process(testing::add_noise(a, 10 + i, 1).view(), 0.1 * i, &go);
        const ExperienceMap& em = engine.map().experiences();
        ASSERT_EQ(engine.map().templates().size(), 1u);
        if (stay == 0) {
            EXPECT_GT(em.size(), 1u);
            for (std::uint32_t e = 0; e < em.size(); ++e) EXPECT_EQ(em.experience(e).template_index, 0u);
            continue;
        }
        EXPECT_EQ(em.size(), 1u);
        EXPECT_EQ(engine.robot().relative_pose().experience, 0u);
        EXPECT_NEAR(engine.robot().relative_pose().dx, 6.0, 1e-9);
        const FrameResult r = engine.process(random_image(32, 8, 2).view(), 0.7, &go);
        EXPECT_EQ(r.action, Action::CreateExperience);
        EXPECT_NEAR(em.experience(r.experience).x, 7.0, 1e-9);
        EXPECT_NEAR(em.link(0).d, 7.0, 1e-9);
    }
}

// An odometry gap (mark_odometry_gap: a robot carried, a `sequence` joint
// between recordings that do not meet): the frame after it moves nothing,
// and with a new view the robot leaves its experience, so the next one is
// not linked to it. It lies where the robot was before the gap (the map
// pose is kept, also with the map turned by exp_initial_em_deg), and the
// island of experiences after it is linked on as usual.
TEST(Engine, AnOdometryGapWithANewViewStartsAnUnlinkedExperience) {
    Params p = LoopWorld::params();
    p.pc.pc_vt_inject_energy = 0.0;
    p.em.exp_initial_em_deg = 90.0;  // the map's x axis is the robot's left
    Engine engine(p, 0, 32, 8);
    const Odometry stop{0, 0}, go{10.0, 0}, far{500.0, 3.0};  // 1 m per frame; `far` must be ignored
    engine.process(random_image(32, 8, 1).view(), 0.0, &stop);
    engine.process(random_image(32, 8, 2).view(), 0.1, &go);
    const ExperienceMap& em = engine.map().experiences();
    ASSERT_EQ(em.size(), 2u);
    ASSERT_EQ(em.link_count(), 1u);
    EXPECT_NEAR(em.experience(1).y, 1.0, 1e-9);
    engine.robot().mark_odometry_gap();
    FrameResult r = engine.process(random_image(32, 8, 3).view(), 0.2, &far);
    EXPECT_TRUE(r.lost_track);
    EXPECT_EQ(r.action, Action::CreateExperience);
    EXPECT_EQ(em.link_count(), 1u) << "a link across the gap";
    EXPECT_NEAR(em.experience(r.experience).x, 0.0, 1e-9);
    EXPECT_NEAR(em.experience(r.experience).y, 1.0, 1e-9);
    EXPECT_NEAR(em.experience(r.experience).th, kPi / 2, 1e-9);
    // Only the one frame: the next moves and links as usual.
    r = engine.process(random_image(32, 8, 4).view(), 0.3, &go);
    EXPECT_FALSE(r.lost_track);
    ASSERT_EQ(em.link_count(), 2u);
    EXPECT_EQ(em.link(1).from, 2u);
    EXPECT_EQ(em.link(1).to, 3u);
    EXPECT_NEAR(em.link(1).d, 1.0, 1e-9);
    EXPECT_NEAR(em.experience(3).y, 2.0, 1e-9);
}

TEST(Engine, AnOdometryGapWithTheSameViewOnBothSidesKeepsTheExperience) {
    // A recording replayed from where it ended: the view goes on, the robot
    // has not left its experience's place.
    Params p = LoopWorld::params();
    p.pc.pc_vt_inject_energy = 0.0;
    Engine engine(p, 0, 32, 8);
    const Image a = random_image(32, 8, 1);
    const Odometry stop{0, 0}, go{10.0, 0}, far{500.0, 3.0};
    engine.process(a.view(), 0.0, &stop);
    engine.process(testing::add_noise(a, 2, 1).view(), 0.1, &go);
    engine.robot().mark_odometry_gap();
    const FrameResult r = engine.process(testing::add_noise(a, 3, 1).view(), 0.2, &far);
    EXPECT_FALSE(r.lost_track);
    EXPECT_EQ(r.experience, 0u);
    EXPECT_NEAR(engine.robot().relative_pose().dx, 1.0, 1e-9) << "the gap's odometry was used";
    EXPECT_NEAR(engine.robot().relative_pose().dth, 0.0, 1e-9);
}

TEST(Engine, AfterAnOdometryGapAKnownViewRelocalisesWithoutALink) {
    // Lost, the robot sees a view it knows, at a place its pose cells agree
    // with: it is at that experience, with no link and no loop closure, as
    // no motion is known to lead there.
    Params p = LoopWorld::params();
    Engine engine(p, 0, 32, 8);
    const Image a = random_image(32, 8, 1);
    const Odometry stop{0, 0}, go{5.0, 0};  // half a cell per frame
    engine.process(a.view(), 0.0, &stop);
    engine.process(random_image(32, 8, 2).view(), 0.1, &go);
    engine.process(random_image(32, 8, 3).view(), 0.2, &go);  // 1 cell on: within exp_delta_pc_threshold
    engine.robot().mark_odometry_gap();
    const FrameResult r = engine.process(a.view(), 0.3, &go);
    EXPECT_TRUE(r.lost_track);
    EXPECT_EQ(r.action, Action::SetExperience);
    EXPECT_FALSE(r.loop_closure) << "a link from where the robot was before the gap";
    EXPECT_EQ(r.experience, 0u);
    EXPECT_EQ(engine.map().experiences().link_count(), 2u);
    EXPECT_EQ(engine.map().experiences().size(), 3u);
    const MapPose m = engine.robot().map_pose();
    EXPECT_NEAR(m.x, 0.0, 1e-9);
    EXPECT_NEAR(m.y, 0.0, 1e-9);
}

TEST(Engine, AfterAnOdometryGapTheClosureGateLetsTheIslandJoin) {
    // The island's place in the map is only where dead reckoning left the
    // robot: the first closure onto the map may correct any amount. Without
    // the gap the same closure is refused (1 m against 0.5 + per_m * 1 m).
    for (const auto& [gap, per_m] : {std::pair{true, 0.1}, {true, 0.0}, {false, 0.1}, {false, 0.0}}) {
        Params p = LoopWorld::params();
        p.em.exp_closure_gate_m = 0.5;
        p.em.exp_closure_gate_per_m = per_m;
        p.em.exp_settle_frames = 0;  // the closure is made on the frame that matches
        Engine engine(p, 0, 32, 8);
        const Image a = random_image(32, 8, 1);
        const Odometry stop{0, 0}, go{10.0, 0};
        engine.process(a.view(), 0.0, &stop);
        engine.process(random_image(32, 8, 2).view(), 0.1, &go);
        if (gap) engine.robot().mark_odometry_gap();
        engine.process(random_image(32, 8, 3).view(), 0.2, &stop);  // the island's first experience, at 1 m
        const FrameResult r = engine.process(a.view(), 0.3, &stop);
        EXPECT_EQ(r.loop_closure, gap) << (gap ? "after" : "without") << " the gap, per_m " << per_m;
        EXPECT_EQ(r.closure_gated, !gap);
        if (gap) {
            EXPECT_EQ(r.closure_from, 2u);
            EXPECT_EQ(r.closure_to, 0u);
        }
    }
}

TEST(Engine, ReturningToAKnownPlaceLinksInsteadOfCreating) {
    // Exact odometry round a loop: on the second lap every view is known and
    // the pose cells agree, so the robot links into lap 1's experiences.
    LoopWorld world;
    const LoopRun run = drive(world, 2, LoopWorld::params());
    EXPECT_GE(run.counters.loop_closures, 1u);
    EXPECT_EQ(run.counters.templates_created, static_cast<std::uint32_t>(world.places));
    EXPECT_LE(run.experiences - run.experiences_after_first_lap, 3u);
}

TEST(Engine, ClosesANoisyLoopFarBelowTheOdometryError) {
    LoopWorld world;
    world.odo_scale = 1.08;
    world.vrot_bias = 0.06;  // 0.006 rad per frame: 17 degrees per lap
    const LoopRun run = drive(world, 3, LoopWorld::params());
    const double map_err = aligned_rmse(run.map, run.truth);
    const double odo_err = aligned_rmse(run.odometry, run.truth);
    RecordProperty("map_rmse", std::to_string(map_err));
    RecordProperty("odometry_rmse", std::to_string(odo_err));
    EXPECT_GE(run.counters.loop_closures, 1u);
    EXPECT_LT(map_err, 0.35 * odo_err) << "map " << map_err << " odometry " << odo_err;
}

// A loop whose view changes smoothly along it: `substeps` frames per place,
// each frame's view a blend of the two places it lies between. With a wide
// match threshold a template is learned only every few frames and matches the
// frames around it too, so a robot coming back along the loop first matches
// the next template before it is where that template was learned, and the
// template's error falls until it is there.
struct SmoothLoop {
    LoopWorld world;
    int substeps = 4;
    int frames_per_lap() const { return world.places * substeps; }
    Image frame(int i) const {
        const int k = (i / substeps) % world.places;
        const double f = static_cast<double>(i % substeps) / substeps;
        const Image& a = world.views[static_cast<std::size_t>(k)];
        const Image& b = world.views[static_cast<std::size_t>((k + 1) % world.places)];
        Image out = a;
        for (std::size_t p = 0; p < out.pixels.size(); ++p)
            out.pixels[p] = static_cast<std::uint8_t>(std::lround((1.0 - f) * a.pixels[p] + f * b.pixels[p]));
        return testing::add_noise(out, 91 + static_cast<std::uint64_t>(i), 1);
    }
    Odometry odometry() const {
        return Odometry{world.vtrans() / substeps, world.vrot() / substeps};
    }
    void truth(int i, double& x, double& y) const {
        const double a = 2.0 * kPi * i / frames_per_lap();
        x = world.radius * std::sin(a);
        y = world.radius * (1.0 - std::cos(a));
    }
    static Params params(int settle_frames) {
        Params p = LoopWorld::params();
        p.lv.vt_match_threshold = 0.16;
        p.em.exp_settle_frames = settle_frames;
        return p;
    }
};

struct SmoothRun {
    double lap2_error = 0.0;  // RMS distance of the robot's map pose from the truth on lap 2, aligned
    std::uint32_t loop_closures = 0, experiences = 0, experiences_after_first_lap = 0;
};

SmoothRun drive_smooth(const SmoothLoop& loop, const Params& params) {
    Engine engine(params, 0, loop.world.width, loop.world.height);
    const Odometry odo = loop.odometry();
    SmoothRun run;
    std::vector<std::pair<double, double>> map, truth;
    const int lap = loop.frames_per_lap();
    for (int i = 0; i <= 2 * lap; ++i) {
        engine.process(loop.frame(i).view(), i * loop.world.dt, &odo);
        if (i == lap) run.experiences_after_first_lap = engine.map().experiences().size();
        if (i <= lap) continue;
        const RelativePose r = engine.robot().relative_pose();
        const MapPose m = compose(engine.map().experiences().experience(r.experience), r);
        double tx = 0, ty = 0;
        loop.truth(i, tx, ty);
        map.emplace_back(m.x, m.y);
        truth.emplace_back(tx, ty);
    }
    run.lap2_error = aligned_rmse(map, truth);
    run.loop_closures = engine.robot().counters().loop_closures;
    run.experiences = engine.map().experiences().size();
    return run;
}

// exp_settle_frames: a switch onto a known experience is made where its view
// matches best, not at the first frame it matches.
TEST(SettleSwitch, TheRobotSwitchesWhereTheViewMatchesBestNotOnApproach) {
    const SmoothLoop loop;
    const SmoothRun first = drive_smooth(loop, SmoothLoop::params(0));
    const SmoothRun settled = drive_smooth(loop, SmoothLoop::params(10));
    RecordProperty("lap2_error_first_match", std::to_string(first.lap2_error));
    RecordProperty("lap2_error_settled", std::to_string(settled.lap2_error));
    // Both close the loop and then follow lap 1's experiences (the new ones
    // are made before the pose cells come round to the start) ...
    EXPECT_GE(first.loop_closures, 1u);
    EXPECT_EQ(settled.loop_closures, first.loop_closures);
    EXPECT_EQ(settled.experiences, first.experiences);
    EXPECT_LT(first.experiences - first.experiences_after_first_lap, first.experiences_after_first_lap / 4);
    // ... but switching at the first match puts the robot ahead of itself
    // (a frame is 0.125 m here); waiting for the best match does not.
    EXPECT_GT(first.lap2_error, 0.03) << "settled " << settled.lap2_error;
    EXPECT_LT(settled.lap2_error, 0.1 * first.lap2_error) << "first match " << first.lap2_error;
}

// Drives the smooth loop until, on lap 2 after the loop has closed, a switch
// from one of lap 1's experiences to another is pending; returns that frame
// (the engine has processed it), or -1. `learned_at[t]` is the frame that
// created template t.
int drive_until_pending(const SmoothLoop& loop, Engine& engine, std::vector<int>& learned_at) {
    const Odometry odo = loop.odometry();
    std::uint32_t lap1_experiences = 0;
    for (int i = 0; i <= 2 * loop.frames_per_lap(); ++i) {
        const FrameResult r = engine.process(loop.frame(i).view(), i * loop.world.dt, &odo);
        if (r.new_template) {
            learned_at.resize(r.view.index + 1, -1);
            learned_at[r.view.index] = i;
        }
        if (i == loop.frames_per_lap()) lap1_experiences = engine.map().experiences().size();
        const PendingSwitch& pending = engine.robot().state().pending;
        if (i > loop.frames_per_lap() && engine.robot().counters().loop_closures > 0 && pending.target != kNone &&
            pending.target < lap1_experiences && engine.robot().relative_pose().experience < lap1_experiences)
            return i;
    }
    return -1;
}

// An engine of parameters `p` driven through the smooth loop to its first
// waiting switch of lap 2 (drive_until_pending); `k` gets that frame.
std::unique_ptr<Engine> engine_waiting_to_switch(const SmoothLoop& loop, const Params& p, int& k) {
    auto engine = std::make_unique<Engine>(p, 0, loop.world.width, loop.world.height);
    std::vector<int> learned_at;
    k = drive_until_pending(loop, *engine, learned_at);
    return engine;
}

TEST(SettleSwitch, AViewOfThePlaceTheRobotIsLeavingCancelsTheSwitch) {
    // The view flickers back to the current experience's own template while a
    // switch waits: the robot is not at the next place yet, so it stays where
    // it is (switching would put it ahead, and the next frame back again).
    const SmoothLoop loop;
    Engine engine(SmoothLoop::params(10), 0, loop.world.width, loop.world.height);
    std::vector<int> learned_at;
    const int k = drive_until_pending(loop, engine, learned_at);
    ASSERT_GT(k, 0);
    const std::uint32_t here = engine.robot().relative_pose().experience;
    const std::uint32_t target = engine.robot().state().pending.target;
    ASSERT_NE(here, target);
    const std::uint32_t here_template = engine.map().experiences().experience(here).template_index;
    ASSERT_LT(here_template, learned_at.size());
    const Odometry odo = loop.odometry();
    engine.process(loop.frame(learned_at[here_template]).view(), (k + 1) * loop.world.dt, &odo);
    EXPECT_EQ(engine.robot().relative_pose().experience, here);
    EXPECT_EQ(engine.robot().state().pending.target, kNone);
    // Back on the loop, the robot then switches on as before.
    for (int i = k + 2; i < k + 8; ++i) engine.process(loop.frame(i).view(), i * loop.world.dt, &odo);
    EXPECT_NE(engine.robot().relative_pose().experience, here);
}

TEST(MapFile, AMapSavedWhileASwitchWaitsResumesExactly) {
    const SmoothLoop loop;
    const Params p = SmoothLoop::params(10);
    int k = 0;
    const std::unique_ptr<Engine> waiting = engine_waiting_to_switch(loop, p, k);
    ASSERT_GT(k, 0);
    Engine& engine = *waiting;
    const std::vector<std::uint8_t> snapshot = encode_map(engine.robot(), loop.world.width, loop.world.height);
    Engine resumed(p, 0, loop.world.width, loop.world.height);
    std::string error;
    ASSERT_TRUE(decode_map(snapshot.data(), snapshot.size(), resumed.robot(), loop.world.width, loop.world.height,
                           error))
        << error;
    EXPECT_EQ(resumed.robot().state().pending.target, engine.robot().state().pending.target);
    const Odometry odo = loop.odometry();
    for (int i = k + 1; i < k + 40; ++i) {
        engine.process(loop.frame(i).view(), i * loop.world.dt, &odo);
        resumed.process(loop.frame(i).view(), i * loop.world.dt, &odo);
    }
    EXPECT_EQ(encode_map(resumed.robot(), loop.world.width, loop.world.height),
              encode_map(engine.robot(), loop.world.width, loop.world.height));
}

// `view` seen from further off: `far` of it is another scene (random, of
// `seed`).
Image blend(const Image& view, double far, std::uint64_t seed) {
    const Image other = random_image(view.width, view.height, 5000 + seed);
    Image out = view;
    for (std::size_t i = 0; i < out.pixels.size(); ++i)
        out.pixels[i] = static_cast<std::uint8_t>(std::lround((1.0 - far) * view.pixels[i] + far * other.pixels[i]));
    return out;
}

// exp_doubtful_match: a loop of distinct places (LoopWorld) whose robot comes
// back to place 0 in short steps, seeing it first from short of it: place 0's
// view blended with a scene of its own, a poor match of template 0.
struct DoubtfulReturn {
    LoopWorld world;
    static constexpr double kDoubt = 0.03;  // of the world's vt_match_threshold 0.05
    static Params params(double doubt = kDoubt) {
        Params p = LoopWorld::params();
        p.em.exp_doubtful_match = doubt;
        return p;
    }
    // Place 0 seen from short of it: `far` of the view is another scene (its
    // error against template 0 about 0.3 * far: 0.14 gives 0.041).
    Image short_of_place0(double far, std::uint64_t seed) const { return blend(world.views[0], far, seed); }
    Image novel(std::uint64_t seed) const { return random_image(world.width, world.height, 9000 + seed); }
    Image place(int k) const { return world.frame(k); }
};

// Robot 0 drives the first lap (places 0 to 49, experiences 0 to 49) and
// then the frames of `lap2`, a quarter step each; returns each lap-2 frame's
// result.
struct DoubtRun {
    std::unique_ptr<Engine> engine;
    std::vector<FrameResult> lap2;
};
// Drives `engine` through `frames`, a quarter step each, after lap 1.
std::vector<FrameResult> quarter_steps(const DoubtfulReturn& w, Engine& engine, const std::vector<Image>& frames) {
    const Odometry step{w.world.vtrans() / 4, w.world.vrot() / 4};
    std::vector<FrameResult> out;
    int i = w.world.places;
    for (const Image& frame : frames) out.push_back(engine.process(frame.view(), i++ * w.world.dt, &step));
    return out;
}
DoubtRun drive_return(const DoubtfulReturn& w, const Params& p, const std::vector<Image>& lap2) {
    DoubtRun run{std::make_unique<Engine>(p, 0, w.world.width, w.world.height), {}};
    const Odometry lap = w.world.odometry();
    for (int i = 0; i < w.world.places; ++i) run.engine->process(w.place(i).view(), i * w.world.dt, &lap);
    run.lap2 = quarter_steps(w, *run.engine, lap2);
    return run;
}
// Robot 1 holding robot 0's first lap, standing where robot 0 ended it (place 49).
std::unique_ptr<Engine> peer_on_lap1(const DoubtfulReturn& w, const Params& p) {
    const DoubtRun lap1 = drive_return(w, p, {});
    const std::vector<std::uint8_t> file = encode_map(lap1.engine->robot(), w.world.width, w.world.height);
    auto peer = std::make_unique<Engine>(p, 1, w.world.width, w.world.height);
    std::string error;
    EXPECT_TRUE(decode_map(file.data(), file.size(), peer->robot(), w.world.width, w.world.height, error)) << error;
    return peer;
}

// The link from `from` to `to` (that direction), or nullptr.
const Link* find_link(const ExperienceMap& em, std::uint32_t from, std::uint32_t to) {
    for (std::uint32_t l = 0; l < em.link_count(); ++l)
        if (em.link(l).from == from && em.link(l).to == to) return &em.link(l);
    return nullptr;
}
bool has_link(const ExperienceMap& em, std::uint32_t from, std::uint32_t to) {
    return find_link(em, from, to) != nullptr;
}

constexpr std::uint32_t kLastOfLap1 = 49;

TEST(DoubtfulMatch, APoorMatchOfItsOwnViewThatTurnsNovelMakesNoSwitch) {
    const DoubtfulReturn w;
    // Place 0 from short of it, then a view never seen (the way there was not
    // mapped), then place 0 itself and place 1.
    const std::vector<Image> lap2{w.short_of_place0(0.14, 1), w.novel(1), w.place(0), w.place(1)};
    const DoubtRun doubted = drive_return(w, DoubtfulReturn::params(), lap2);
    const DoubtRun plain = drive_return(w, DoubtfulReturn::params(0.0), lap2);
    // The poor match waits in both (it is under the threshold, above the
    // doubt) ...
    ASSERT_EQ(doubted.lap2[0].view.index, 0u);
    ASSERT_GE(doubted.lap2[0].view.error, DoubtfulReturn::kDoubt);
    ASSERT_EQ(doubted.lap2[0].action, Action::None);
    ASSERT_EQ(plain.lap2[0].action, Action::None);
    ASSERT_TRUE(doubted.lap2[1].new_template);
    // ... and the novel view drops it only where it is doubtful: the robot
    // makes the new place's experience from where it was, and closes onto
    // place 0 when it is there.
    EXPECT_TRUE(doubted.lap2[1].switch_doubted);
    EXPECT_EQ(doubted.engine->robot().counters().switches_doubted, 1u);
    const ExperienceMap& d = doubted.engine->map().experiences();
    const std::uint32_t novel_place = doubted.lap2[1].experience;
    EXPECT_NE(novel_place, 0u);
    EXPECT_FALSE(has_link(d, kLastOfLap1, 0));
    EXPECT_TRUE(has_link(d, kLastOfLap1, novel_place));
    EXPECT_TRUE(has_link(d, novel_place, 0));
    EXPECT_EQ(doubted.engine->robot().counters().loop_closures, 1u);
    // Without it the robot switches onto place 0 at the poor match.
    EXPECT_FALSE(plain.lap2[1].switch_doubted);
    EXPECT_EQ(plain.engine->robot().counters().switches_doubted, 0u);
    EXPECT_TRUE(has_link(plain.engine->map().experiences(), kLastOfLap1, 0));
}

TEST(DoubtfulMatch, APoorMatchWaitsPastThePatienceAndTheFramesWhileItsViewStillMatchesBest) {
    const DoubtfulReturn w;
    // Place 0 from ever further short of it for 12 frames (more than the
    // patience of 5 frames that match no better, and than exp_settle_frames'
    // 10), then from right there.
    constexpr int kShort = 12;
    std::vector<Image> lap2;
    for (int k = 0; k < kShort; ++k) lap2.push_back(w.short_of_place0(0.125 + 0.003 * k, 1));
    lap2.push_back(w.place(0));
    lap2.push_back(w.place(1));
    const DoubtRun doubted = drive_return(w, DoubtfulReturn::params(), lap2);
    const DoubtRun plain = drive_return(w, DoubtfulReturn::params(0.0), lap2);
    for (std::size_t k = 0; k < kShort; ++k) {
        ASSERT_EQ(doubted.lap2[k].view.index, 0u) << "frame " << k;
        ASSERT_GE(doubted.lap2[k].view.error, DoubtfulReturn::kDoubt) << "frame " << k;
    }
    // Doubtful, the switch is still waiting on the last frame short of the
    // place and is made at place 0 itself: the closure's link carries the
    // whole approach.
    for (std::size_t k = 0; k < kShort; ++k) EXPECT_EQ(doubted.lap2[k].experience, kLastOfLap1) << "frame " << k;
    const Link* doubted_closure = find_link(doubted.engine->map().experiences(), kLastOfLap1, 0);
    const Link* plain_closure = find_link(plain.engine->map().experiences(), kLastOfLap1, 0);
    ASSERT_NE(doubted_closure, nullptr);
    ASSERT_NE(plain_closure, nullptr);
    const double step = w.world.step_length() / 4;
    EXPECT_NEAR(doubted_closure->d, (kShort + 1) * step, 0.5 * step);
    // Not doubtful, the patience ends the wait at its first frame's match.
    EXPECT_NEAR(plain_closure->d, step, 0.5 * step);
    EXPECT_EQ(plain.lap2[kShort - 1].experience, 0u);
}

TEST(DoubtfulMatch, APoorMatchIsDroppedWhenTheViewMovesOnElsewhereAndMadeWhenItMovesOnAlongTheMap) {
    const DoubtfulReturn w;
    // From the poor match of place 0 the view moves on to place 1, where the
    // map goes on from place 0 (its link 0 -> 1): the switch is made ...
    const DoubtRun along = drive_return(w, DoubtfulReturn::params(), {w.short_of_place0(0.14, 1), w.place(1)});
    EXPECT_FALSE(along.lap2[1].switch_doubted);
    EXPECT_TRUE(has_link(along.engine->map().experiences(), kLastOfLap1, 0));
    // ... but to place 47, where it does not: the poor match was not place 0.
    const DoubtRun elsewhere = drive_return(w, DoubtfulReturn::params(), {w.short_of_place0(0.14, 1), w.place(47)});
    ASSERT_EQ(elsewhere.lap2[1].view.index, 47u);
    EXPECT_TRUE(elsewhere.lap2[1].switch_doubted);
    EXPECT_FALSE(has_link(elsewhere.engine->map().experiences(), kLastOfLap1, 0));
    // Not doubtful, it is made either way.
    const DoubtRun plain = drive_return(w, DoubtfulReturn::params(0.0), {w.short_of_place0(0.14, 1), w.place(47)});
    EXPECT_TRUE(has_link(plain.engine->map().experiences(), kLastOfLap1, 0));
}

TEST(DoubtfulMatch, AnOdometryGapDropsADoubtfulWaitAndMakesAnOrdinaryOne) {
    // A wait still open at a gap is made at its best match before it, unless
    // it is doubtful: then the robot never got to the place.
    const DoubtfulReturn w;
    for (const double far : {0.14, 0.05}) {  // error 0.041 (doubtful), about 0.015 (not)
        const DoubtRun run = drive_return(w, DoubtfulReturn::params(), {w.short_of_place0(far, 1)});
        ASSERT_NE(run.engine->robot().state().pending.target, kNone) << far;
        run.engine->robot().mark_odometry_gap();
        const Odometry none{};
        const FrameResult after = run.engine->process(w.short_of_place0(far, 1).view(), 60 * w.world.dt, &none);
        const bool doubtful = far > 0.1;
        EXPECT_EQ(after.switch_doubted, doubtful) << far;
        EXPECT_EQ(has_link(run.engine->map().experiences(), kLastOfLap1, 0), !doubtful) << far;
    }
}

TEST(DoubtfulMatch, APeersViewIsNeverDoubtful) {
    // Robot 1 goes on from robot 0's map: place 0's template is robot 0's,
    // whose camera sees the place under other light, so its poor match is no
    // sign of being short of the place.
    const DoubtfulReturn w;
    const std::unique_ptr<Engine> peer = peer_on_lap1(w, DoubtfulReturn::params());
    const std::vector<FrameResult> r = quarter_steps(w, *peer, {w.short_of_place0(0.14, 1), w.novel(1)});
    ASSERT_EQ(r[0].view.index, 0u);
    ASSERT_GE(r[0].view.error, DoubtfulReturn::kDoubt);
    EXPECT_FALSE(r[1].switch_doubted);
    EXPECT_TRUE(has_link(peer->map().experiences(), kLastOfLap1, 0));
}

// exp_doubtful_peer_m: robot 1 goes on from robot 0's first lap
// (peer_on_lap1). Robot 0's map has its place 1 two steps (1.0 m) on from
// place 49.
Params peer_params(double peer_m) {
    Params p = DoubtfulReturn::params(0.0);
    p.em.exp_doubtful_peer_m = peer_m;
    return p;
}

TEST(DoubtfulPeerSwitch, APeersPlaceMatchedFarShortOfWherePeersMapHasItIsNotSwitchedTo) {
    // A quarter step on from place 49, the view matches place 1 (0.88 m
    // further on in robot 0's map), then turns novel: the wait ends there.
    const DoubtfulReturn w;
    for (const double peer_m : {0.6, 0.0}) {
        const std::unique_ptr<Engine> peer = peer_on_lap1(w, peer_params(peer_m));
        ASSERT_EQ(peer->robot().relative_pose().experience, kLastOfLap1);
        const std::vector<FrameResult> r = quarter_steps(w, *peer, {w.place(1), w.novel(1)});
        ASSERT_EQ(r[0].view.index, 1u);
        ASSERT_EQ(r[0].action, Action::None) << "the switch waits";
        const bool on = peer_m > 0.0;
        EXPECT_EQ(r[1].switch_doubted, on) << peer_m;
        EXPECT_EQ(peer->robot().counters().switches_doubted, on ? 1u : 0u) << peer_m;
        EXPECT_EQ(has_link(peer->map().experiences(), kLastOfLap1, 1), !on) << peer_m;
    }
}

TEST(DoubtfulPeerSwitch, ItIsMadeNearThePlaceAndFromTheRobotsOwnPlaceOrOntoItsOwn) {
    const DoubtfulReturn w;
    // Place 49's view for four quarter steps, then place 1's at the fifth
    // (0.63 m on): robot 1 is 0.38 m short of where robot 0's map has it.
    std::vector<Image> near(4, w.place(kLastOfLap1));
    near.push_back(w.place(1));
    near.push_back(w.place(2));
    const std::unique_ptr<Engine> arrived = peer_on_lap1(w, peer_params(0.6));
    const std::vector<FrameResult> a = quarter_steps(w, *arrived, near);
    ASSERT_EQ(a[4].view.index, 1u);
    EXPECT_FALSE(a[5].switch_doubted);
    const Link* arrival = find_link(arrived->map().experiences(), kLastOfLap1, 1);
    ASSERT_NE(arrival, nullptr);
    EXPECT_NEAR(arrival->d, 5 * w.world.step_length() / 4, 0.02);
    // A novel view first: robot 1 stands on a place of its own, so robot 0's
    // map says nothing of how far place 1 is from it.
    const std::unique_ptr<Engine> own = peer_on_lap1(w, peer_params(0.6));
    const std::vector<FrameResult> o = quarter_steps(w, *own, {w.novel(1), w.place(1), w.novel(2)});
    ASSERT_NE(o[0].experience, kLastOfLap1);
    EXPECT_FALSE(o[2].switch_doubted);
    EXPECT_TRUE(has_link(own->map().experiences(), o[0].experience, 1));
    // Robot 0 itself, on its own places: its views' errors say (exp_doubtful_match).
    const DoubtRun itself = drive_return(w, peer_params(0.6), {w.place(1), w.novel(1)});
    EXPECT_FALSE(itself.lap2[1].switch_doubted);
    EXPECT_TRUE(has_link(itself.engine->map().experiences(), kLastOfLap1, 1));
}

TEST(DoubtfulPeerSwitch, AnOdometryGapDropsSuchAWaitAndMakesAnOrdinaryOne) {
    const DoubtfulReturn w;
    for (const double peer_m : {0.6, 0.0}) {
        const std::unique_ptr<Engine> peer = peer_on_lap1(w, peer_params(peer_m));
        quarter_steps(w, *peer, {w.place(1)});
        ASSERT_NE(peer->robot().state().pending.target, kNone) << peer_m;
        peer->robot().mark_odometry_gap();
        const Odometry none{};
        const FrameResult after = peer->process(w.place(1).view(), 60 * w.world.dt, &none);
        const bool on = peer_m > 0.0;
        EXPECT_EQ(after.switch_doubted, on) << peer_m;
        EXPECT_EQ(has_link(peer->map().experiences(), kLastOfLap1, 1), !on) << peer_m;
    }
}

// The loop-closure gate (exp_closure_gate_m, exp_closure_gate_per_m): a
// closure whose map correction exceeds base + per_m * travel is refused.
LoopWorld drifting_loop() {
    LoopWorld world;
    world.odo_scale = 1.08;
    world.vrot_bias = 0.06;  // after a 25 m lap the robot dead-reckons itself metres away
    return world;
}

TEST(ClosureGate, OffByDefaultAndAWideGateChangesNothing) {
    const LoopWorld world = drifting_loop();
    Params wide = LoopWorld::params();
    EXPECT_EQ(wide.em.exp_closure_gate_m, 0.0);
    const LoopRun ungated = drive(world, 3, wide);
    wide.em.exp_closure_gate_m = 100.0;
    const LoopRun gated = drive(world, 3, wide);
    EXPECT_GE(ungated.counters.loop_closures, 1u);
    EXPECT_EQ(gated.counters.loop_closures, ungated.counters.loop_closures);
    EXPECT_EQ(gated.counters.closures_gated, 0u);
    EXPECT_EQ(gated.map, ungated.map);
}

TEST(ClosureGate, RefusesACorrectionBeyondTheBoundAndMakesAnExperienceInstead) {
    const LoopWorld world = drifting_loop();
    Params tight = LoopWorld::params();
    tight.em.exp_closure_gate_m = 0.05;
    tight.em.exp_closure_gate_per_m = 0.0;
    const LoopRun ungated = drive(world, 3, LoopWorld::params());
    const LoopRun gated = drive(world, 3, tight);
    EXPECT_EQ(gated.counters.loop_closures, 0u);
    EXPECT_GE(gated.counters.closures_gated, 1u);
    // Each refused closure became a new experience: the map keeps growing.
    EXPECT_GT(gated.experiences, ungated.experiences);
}

TEST(ClosureGate, TheBoundGrowsWithTheDistanceTravelled) {
    const LoopWorld world = drifting_loop();
    // The same tight base, but 0.5 m allowed per metre travelled since known
    // ground: after a 25 m lap the first closure is let through.
    Params by_travel = LoopWorld::params();
    by_travel.em.exp_closure_gate_m = 0.05;
    by_travel.em.exp_closure_gate_per_m = 0.5;
    const LoopRun run = drive(world, 3, by_travel);
    EXPECT_GE(run.counters.loop_closures, 1u);
    const double map_err = aligned_rmse(run.map, run.truth);
    const double odo_err = aligned_rmse(run.odometry, run.truth);
    EXPECT_LT(map_err, 0.5 * odo_err) << "map " << map_err << " odometry " << odo_err;
}

// exp_step_keeps_travel. Robot 0 drives a lap of LoopWorld whose place 20
// shows place 5's view, poorly (as a forward camera sees a view from short
// of its place): a second experience of template 5, made where its view was
// first seen. On lap 2 it follows lap 1's experiences to place `place`,
// sees place `view`'s view there poorly, then better and better over four
// quarter steps (best a whole step past the place), then a novel view a
// quarter step on. Returns the novel view's experience's link from the
// experience the robot switched to on `view`'s view, and that experience.
struct StepPast {
    std::uint32_t target = kNone;  // the switch waiting on `view`'s first frame
    const Link* onward = nullptr;  // target -> the novel view's experience
    double kept = 0.0;             // the frame's travel_kept (the switch settles on the novel view)
    std::unique_ptr<Engine> engine;
};
StepPast step_past(const Params& p, int place, int view) {
    const LoopWorld w;
    StepPast run;
    run.engine = std::make_unique<Engine>(p, 0, w.width, w.height);
    Engine& engine = *run.engine;
    const Odometry lap = w.odometry(), quarter{w.vtrans() / 4, w.vrot() / 4};
    int frame = 0;
    for (; frame < w.places; ++frame)
        engine.process((frame == 20 ? blend(w.views[5], 0.1, 1) : w.frame(frame)).view(), frame * w.dt, &lap);
    for (; frame < w.places + place; ++frame) engine.process(w.frame(frame).view(), frame * w.dt, &lap);
    engine.process(blend(w.views[static_cast<std::size_t>(view)], 0.1, 2).view(), frame * w.dt, &lap);
    run.target = engine.robot().state().pending.target;
    for (int q = 1; q <= 4; ++q)
        engine.process(blend(w.views[static_cast<std::size_t>(view)], 0.1 - 0.025 * q, 2 + q).view(), ++frame * w.dt,
                       &quarter);
    const FrameResult novel = engine.process(random_image(w.width, w.height, 7777).view(), ++frame * w.dt, &quarter);
    run.kept = novel.travel_kept;
    if (run.target != kNone && novel.action == Action::CreateExperience)
        run.onward = find_link(engine.map().experiences(), run.target, novel.experience);
    return run;
}

TEST(StepKeepsTravel, PastAnExperienceMadeWhereItsViewWasFirstSeenTheRobotKeepsItsTravel) {
    const double step = LoopWorld().step_length();
    for (const int keep : {1, 0}) {
        Params p = LoopWorld::params();
        p.em.exp_step_keeps_travel = keep;
        const StepPast run = step_past(p, 20, 5);
        const ExperienceMap& em = run.engine->map().experiences();
        ASSERT_EQ(em.experience(20).template_index, em.experience(5).template_index) << "a second experience of view 5";
        ASSERT_EQ(run.target, 20u) << "a step along lap 1's link 19 -> 20";
        ASSERT_TRUE(em.linked(19, 20));
        ASSERT_NE(run.onward, nullptr);
        // The best match was a whole step past place 20, the novel view a
        // quarter further: kept, the link spans both; put on experience 20
        // at its best match, the robot lost the whole step.
        EXPECT_NEAR(run.onward->d, (keep != 0 ? 1.25 : 0.25) * step, 0.05 * step) << keep;
        EXPECT_NEAR(run.kept, keep != 0 ? step : 0.0, 0.05 * step) << keep;
    }
}

TEST(StepKeepsTravel, AnExperienceMadeWithItsViewOrAPanoramicViewPutsTheRobotOnIt) {
    const double step = LoopWorld().step_length();
    // Place 19's experience was made with its template: its view is seen
    // from there (the robot's best match past it is the view's noise).
    const StepPast learned = step_past(LoopWorld::params(), 19, 19);
    ASSERT_EQ(learned.target, 19u);
    ASSERT_NE(learned.onward, nullptr);
    EXPECT_NEAR(learned.onward->d, 0.25 * step, 0.05 * step);
    EXPECT_EQ(learned.kept, 0.0);
    // A panoramic view is matched at its place only.
    Params panoramic = LoopWorld::params();
    panoramic.lv.vt_panoramic = 1;
    const StepPast around = step_past(panoramic, 20, 5);
    ASSERT_EQ(around.target, 20u);
    ASSERT_NE(around.onward, nullptr);
    EXPECT_NEAR(around.onward->d, 0.25 * step, 0.05 * step);
    EXPECT_EQ(around.kept, 0.0);
}

TEST(Engine, NewestOwnTemplatesDoNotInject) {
    // Views X, Y, X: the second X is a known template, but one of the robot's
    // own ten newest, so it must not inject: the pose cells end exactly as
    // if the third view had been new. With the window at 0 it injects.
    const Image x = random_image(32, 8, 1), y = random_image(32, 8, 2), z = random_image(32, 8, 3);
    const Odometry odo{2.0, 0.3};
    auto run = [&](int window, const Image& third) {
        Params p = LoopWorld::params();
        p.pc.pc_vt_no_inject_newest = window;
        auto e = std::make_unique<Engine>(p, 0, 32, 8);
        e->process(x.view(), 0.0, &odo);
        e->process(y.view(), 0.1, &odo);
        e->process(third.view(), 0.2, &odo);
        return std::vector<float>(e->robot().pose_cells().activity(),
                                  e->robot().pose_cells().activity() + e->robot().pose_cells().cell_count());
    };
    EXPECT_EQ(run(10, x), run(10, z));
    EXPECT_NE(run(0, x), run(0, z));
}

TEST(Engine, ViewCellDecayGrowsWhileActiveAndRestoresOverTime) {
    Params p = LoopWorld::params();
    p.pc.pc_vt_no_inject_newest = 0;
    p.pc.vt_active_decay = 1.0;
    p.pc.pc_vt_restore = 0.25;
    Engine engine(p, 0, 32, 8);
    const Image a = random_image(32, 8, 1), b = random_image(32, 8, 2);
    const Odometry still{0, 0};
    engine.process(a.view(), 0.0, &still);  // created: decay = vt_active_decay
    EXPECT_FLOAT_EQ(engine.robot().template_decay()[0], 1.0f);
    engine.process(a.view(), 0.1, &still);  // active: 1 restored to >= 1, + 1
    EXPECT_FLOAT_EQ(engine.robot().template_decay()[0], 2.0f);
    engine.process(a.view(), 0.2, &still);  // 2 - 0.25 + 1
    EXPECT_FLOAT_EQ(engine.robot().template_decay()[0], 2.75f);
    for (int i = 0; i < 4; ++i) engine.process(b.view(), 0.3 + 0.1 * i, &still);  // 4 frames away
    engine.process(a.view(), 0.7, &still);  // 2.75 - 5*0.25 = 1.5, + 1
    EXPECT_FLOAT_EQ(engine.robot().template_decay()[0], 2.5f);
}

TEST(Engine, AKnownTemplateInjectsWhileItsDecayLeavesEnergy) {
    // pc_vt_inject_energy * (30 - exp(1.2 * decay)) / 30, the decay growing by
    // vt_active_decay a frame it matches (less pc_vt_restore 0.05): at 1.0 a
    // template matched frame after frame injects on its first frame only
    // (decay 2, then 2.95, past ln(30) / 1.2 = 2.83); at 0.5 on five (1.0,
    // 1.45, 1.9, 2.35, 2.8, then 3.25). A frame injects if its pose cells
    // differ from a twin's whose view that frame is new (a new template never
    // injects).
    const Image x = random_image(32, 8, 1), y = random_image(32, 8, 2), z = random_image(32, 8, 3);
    const Odometry still{0.0, 0.0};
    auto activity = [&](double active, int matches, bool last_new) {
        Params p = LoopWorld::params();
        p.pc.pc_vt_no_inject_newest = 0;
        p.pc.vt_active_decay = active;
        p.pc.pc_vt_restore = 0.05;
        auto e = std::make_unique<Engine>(p, 0, 32, 8);
        e->process(x.view(), 0.0, &still);
        e->process(y.view(), 0.1, &still);
        for (int i = 0; i < matches; ++i)
            e->process((last_new && i == matches - 1 ? z : x).view(), 0.2 + 0.1 * i, &still);
        const PoseCells& pc = e->robot().pose_cells();
        return std::vector<float>(pc.activity(), pc.activity() + pc.cell_count());
    };
    auto injects = [&](double active, int nth_match) {
        return activity(active, nth_match, false) != activity(active, nth_match, true);
    };
    EXPECT_TRUE(injects(1.0, 1));
    EXPECT_FALSE(injects(1.0, 2));
    EXPECT_FALSE(injects(1.0, 3));
    for (int k = 1; k <= 5; ++k) EXPECT_TRUE(injects(0.5, k)) << "match " << k;
    EXPECT_FALSE(injects(0.5, 6));
}

std::vector<std::uint8_t> run_and_encode(const LoopWorld& world, int frames, int save_at,
                                         std::vector<std::uint8_t>* snapshot,
                                         const Params& p = LoopWorld::params()) {
    auto engine = std::make_unique<Engine>(p, 1, world.width, world.height);
    for (int i = 0; i < frames; ++i) {
        if (i == save_at && snapshot != nullptr) *snapshot = encode_map(engine->robot(), world.width, world.height);
        const Image img = world.frame(i);
        const Odometry odo = world.odometry();
        engine->process(img.view(), i * world.dt, &odo);
    }
    return encode_map(engine->robot(), world.width, world.height);
}

// A robot driven twice round a loop with biased odometry (its closures
// disagree, so a solve moves the map), then standing at the place it stopped.
struct StandingRobot {
    LoopWorld world;
    std::unique_ptr<Engine> engine;
    int frame = 0;
    int stop = 0;  // the frame it stopped at
    explicit StandingRobot(const Params& params = LoopWorld::params()) {
        world.odo_scale = 1.08;
        world.vrot_bias = 0.06;
        engine = std::make_unique<Engine>(params, 0, world.width, world.height);
        stop = 2 * world.places;
        while (frame <= stop) drive();
    }
    FrameResult drive() {
        const Odometry odo = world.odometry();
        const Image img = world.frame(frame);
        return engine->process(img.view(), frame++ * world.dt, &odo);
    }
    // The stopping place's view (fresh noise each frame), no motion.
    FrameResult stand() {
        const Odometry still{0.0, 0.0};
        const Image img = world.frame(stop + world.places * (frame - stop));
        return engine->process(img.view(), frame++ * world.dt, &still);
    }
    Robot& robot() { return engine->robot(); }
    ExperienceMap& map() { return engine->map().experiences(); }
    std::vector<MapPose> poses() {
        std::vector<MapPose> out;
        for (std::uint32_t i = 0; i < map().size(); ++i) out.push_back(pose_of(map().experience(i)));
        return out;
    }
};

void expect_same_poses(const std::vector<MapPose>& a, const std::vector<MapPose>& b) {
    ASSERT_EQ(a.size(), b.size());
    for (std::size_t i = 0; i < a.size(); ++i) {
        EXPECT_EQ(a[i].x, b[i].x) << i;
        EXPECT_EQ(a[i].y, b[i].y) << i;
        EXPECT_EQ(a[i].th, b[i].th) << i;
    }
}

// Stands until the robot's map is due a solve; returns the frames stood.
int stand_until_due(StandingRobot& r) {
    int frames = 0;
    while (!r.robot().solve_due() && frames < 100) {
        r.stand();
        ++frames;
    }
    return frames;
}

TEST(AtRest, ARobotStandingStillASecondHasItsMapSolvedOnceThenLeftAsItIs) {
    StandingRobot r;
    EXPECT_FALSE(r.robot().at_rest());
    EXPECT_FALSE(r.map().solved());
    const std::uint32_t experiences = r.map().size(), links = r.map().link_count();
    const int stood = stand_until_due(r);
    ASSERT_LT(stood, 100) << "never due";
    // Due at the first frame of a second's standing, not before.
    EXPECT_TRUE(r.robot().at_rest());
    EXPECT_GE(r.robot().still_s(), kAtRestAfterS);
    EXPECT_LT(r.robot().still_s() - r.world.dt, kAtRestAfterS);
    EXPECT_EQ(r.map().size(), experiences) << "standing made no experience";
    EXPECT_EQ(r.map().link_count(), links);
    // The solve is solve_at_rest's: a twin, driven and stood alike, solved so.
    StandingRobot twin;
    for (int k = 0; k < stood; ++k) twin.stand();
    expect_same_poses(twin.poses(), r.poses());
    ASSERT_TRUE(solve_at_rest(twin.map(), LoopWorld::params().em).solved);
    const PoseGraphResult solve = r.robot().solve_if_at_rest();
    ASSERT_TRUE(solve.solved);
    EXPECT_LT(solve.cost_after, solve.cost_before);
    EXPECT_TRUE(r.map().solved());
    expect_same_poses(twin.poses(), r.poses());
    // Standing on, its frames leave the solved map as it is (no relaxation
    // pulls it off its optimum), and nothing is due again.
    const std::vector<MapPose> solved = r.poses();
    for (int k = 0; k < 30; ++k) {
        EXPECT_EQ(r.stand().link_updates, 0u) << k;
        EXPECT_FALSE(r.robot().solve_due()) << k;
        EXPECT_FALSE(r.robot().solve_if_at_rest().solved) << k;
    }
    expect_same_poses(solved, r.poses());
    // Driving on, a new experience changes the map and frames relax it again.
    std::uint64_t updates = 0;
    for (int k = 0; k < 5; ++k) updates += r.drive().link_updates;
    EXPECT_FALSE(r.robot().at_rest());
    EXPECT_FALSE(r.map().solved());
    EXPECT_GT(updates, 0u);
}

// A peer's join while the robot stands (here one of its own, as MapMeetings
// adds them) changes the map: it is solved again, but no sooner than a
// second of standing after the first solve, two after the second, four
// after the third.
TEST(AtRest, AMapThatChangesWhileTheRobotStandsIsSolvedAgainEachTimeTwiceAsLongAfter) {
    StandingRobot r;
    stand_until_due(r);
    ASSERT_TRUE(r.robot().solve_if_at_rest().solved);
    double gap = kAtRestAfterS;
    for (int k = 0; k < 3; ++k, gap *= 2.0) {
        const double solved_at = r.robot().still_s();
        r.stand();
        ASSERT_TRUE(r.robot().add_join(k, r.map().size() / 2, LinkGeometry{0.3, 0.0, 0.0}));
        EXPECT_FALSE(r.map().solved());
        EXPECT_GT(r.stand().link_updates, 0u) << "a changed map relaxes with the frames";
        const int stood = stand_until_due(r);
        ASSERT_LT(stood, 100);
        EXPECT_GE(r.robot().still_s(), solved_at + gap) << k;
        EXPECT_LT(r.robot().still_s() - r.world.dt, solved_at + gap) << k;
        EXPECT_TRUE(r.robot().solve_if_at_rest().solved);
        EXPECT_TRUE(r.map().solved());
    }
    // Driving on and stopping again, the first solve is due after a second.
    r.drive();
    r.drive();
    stand_until_due(r);
    EXPECT_GE(r.robot().still_s(), kAtRestAfterS);
    EXPECT_LT(r.robot().still_s() - r.world.dt, kAtRestAfterS);
}

TEST(AtRest, MovingOrAnOdometryGapEndsTheStandAndTheKeyTurnsTheSolveOff) {
    StandingRobot r;
    for (int k = 0; k < 5; ++k) r.stand();
    EXPECT_GT(r.robot().still_s(), 0.0);
    r.drive();
    EXPECT_EQ(r.robot().still_s(), 0.0);
    stand_until_due(r);
    EXPECT_TRUE(r.robot().at_rest());
    // Across a gap the robot may have been carried: it stands anew.
    r.robot().mark_odometry_gap();
    r.stand();
    EXPECT_EQ(r.robot().still_s(), 0.0);
    EXPECT_FALSE(r.robot().solve_due());

    Params off = LoopWorld::params();
    off.em.exp_solve_at_rest = 0;
    StandingRobot o(off);
    std::uint64_t updates = 0;
    for (int k = 0; k < 30; ++k) {
        updates += o.stand().link_updates;
        EXPECT_FALSE(o.robot().solve_due());
        EXPECT_FALSE(o.robot().solve_if_at_rest().solved);
    }
    EXPECT_TRUE(o.robot().at_rest());
    EXPECT_EQ(updates, 30u * LoopWorld::params().em.exp_loops * o.map().link_count()) << "it relaxes as it stands";
}

TEST(Engine, IsDeterministic) {
    LoopWorld world;
    world.odo_scale = 1.05;
    EXPECT_EQ(run_and_encode(world, 120, -1, nullptr), run_and_encode(world, 120, -1, nullptr));
}

TEST(MapFile, SavedAndReloadedMapReplaysIdenticallyToAnUninterruptedRun) {
    LoopWorld world;
    world.odo_scale = 1.05;
    world.vrot_bias = 0.03;
    std::vector<std::uint8_t> snapshot;
    const std::vector<std::uint8_t> uninterrupted = run_and_encode(world, 130, 70, &snapshot);

    const Params p = LoopWorld::params();
    auto resumed = std::make_unique<Engine>(p, 1, world.width, world.height);
    std::string error;
    ASSERT_TRUE(decode_map(snapshot.data(), snapshot.size(), resumed->robot(), world.width, world.height, error))
        << error;
    // The snapshot re-encodes to the same bytes (nothing lost in decoding).
    EXPECT_EQ(encode_map(resumed->robot(), world.width, world.height), snapshot);
    for (int i = 70; i < 130; ++i) {
        const Image img = world.frame(i);
        const Odometry odo = world.odometry();
        resumed->process(img.view(), i * world.dt, &odo);
    }
    EXPECT_EQ(encode_map(resumed->robot(), world.width, world.height), uninterrupted);
}

TEST(MapFile, ResumingOverTheRelaxationBudgetContinuesTheSweepExactly) {
    // A budget of 7 link updates per frame: at the snapshot the sweep stands
    // part-way through the links; the map file carries where.
    LoopWorld world;
    world.odo_scale = 1.05;
    world.vrot_bias = 0.03;
    Params p = LoopWorld::params();
    p.em.exp_relax_max_updates = 7;
    std::vector<std::uint8_t> snapshot;
    const std::vector<std::uint8_t> uninterrupted = run_and_encode(world, 130, 70, &snapshot, p);
    auto resumed = std::make_unique<Engine>(p, 1, world.width, world.height);
    std::string error;
    ASSERT_TRUE(decode_map(snapshot.data(), snapshot.size(), resumed->robot(), world.width, world.height, error))
        << error;
    EXPECT_GT(resumed->map().experiences().relax_cursor(), 0u);
    for (int i = 70; i < 130; ++i) {
        const Image img = world.frame(i);
        const Odometry odo = world.odometry();
        resumed->process(img.view(), i * world.dt, &odo);
    }
    EXPECT_EQ(encode_map(resumed->robot(), world.width, world.height), uninterrupted);
}

TEST(MapFile, RefusesLinkAndTemplateListsThatLoopOrMissAnEntry) {
    LoopWorld world;
    const Params p = LoopWorld::params();
    Engine source(p, 1, world.width, world.height);
    for (int i = 0; i < 60; ++i) {
        const Image img = world.frame(i);
        const Odometry odo = world.odometry();
        source.process(img.view(), i * world.dt, &odo);
    }
    ASSERT_GE(source.map().experiences().link_count(), 3u);
    Engine target(p, 1, world.width, world.height);
    const std::vector<std::uint8_t> before = encode_map(target.robot(), world.width, world.height);
    std::string error;
    // Each corruption is written with a valid checksum (the encoder writes
    // the lists as they are), so only the list check can refuse it.
    auto refused = [&](auto corrupt, const char* what) {
        Engine copy(p, 1, world.width, world.height);
        copy.map() = source.map();
        corrupt(copy.map().experiences());
        const std::vector<std::uint8_t> bad = encode_map(copy.robot(), world.width, world.height);
        EXPECT_FALSE(decode_map(bad.data(), bad.size(), target.robot(), world.width, world.height, error)) << what;
        EXPECT_NE(error.find(what), std::string::npos) << error;
        EXPECT_EQ(encode_map(target.robot(), world.width, world.height), before) << "changed by a refused file";
    };
    refused([](ExperienceMap& em) { em.link(1).next_out = 1; }, "outgoing links");  // a loop
    refused([](ExperienceMap& em) { em.experience(em.link(0).to).first_in = kNone; }, "is on no list");
    refused([](ExperienceMap& em) { em.link(0).next_in = 0; }, "incoming links");
    refused([](ExperienceMap& em) { em.experience(2).next_same_template = 2; }, "experiences");
    // The untouched map still loads.
    const std::vector<std::uint8_t> good = encode_map(source.robot(), world.width, world.height);
    EXPECT_TRUE(decode_map(good.data(), good.size(), target.robot(), world.width, world.height, error)) << error;
}

TEST(MapFile, RefusesTruncatedCorruptedAndMismatchedFiles) {
    LoopWorld world;
    const std::vector<std::uint8_t> good = run_and_encode(world, 60, -1, nullptr);
    const Params p = LoopWorld::params();
    auto target = std::make_unique<Engine>(p, 1, world.width, world.height);
    const std::vector<std::uint8_t> before = encode_map(target->robot(), world.width, world.height);
    std::string error;

    for (std::size_t cut : {std::size_t{0}, std::size_t{5}, std::size_t{30}, good.size() / 2, good.size() - 1}) {
        EXPECT_FALSE(decode_map(good.data(), cut, target->robot(), world.width, world.height, error)) << cut;
        EXPECT_FALSE(error.empty());
    }
    EXPECT_NE(error.find("truncated"), std::string::npos) << error;

    std::vector<std::uint8_t> flipped = good;
    flipped[flipped.size() / 3] ^= 0x10;
    EXPECT_FALSE(decode_map(flipped.data(), flipped.size(), target->robot(), world.width, world.height, error));
    EXPECT_NE(error.find("checksum"), std::string::npos) << error;

    std::vector<std::uint8_t> junk = good;
    junk[0] = 'X';
    EXPECT_FALSE(decode_map(junk.data(), junk.size(), target->robot(), world.width, world.height, error));
    EXPECT_NE(error.find("magic"), std::string::npos) << error;

    Params other = p;
    other.pc.pc_dim_xy = 21;
    auto mismatched = std::make_unique<Engine>(other, 1, world.width, world.height);
    EXPECT_FALSE(decode_map(good.data(), good.size(), mismatched->robot(), world.width, world.height, error));
    EXPECT_NE(error.find("pc_dim_xy"), std::string::npos) << error;

    // Nothing was changed by any failed load.
    EXPECT_EQ(encode_map(target->robot(), world.width, world.height), before);

    MapInfo info;
    ASSERT_TRUE(read_map_info(good.data(), good.size(), info, error)) << error;
    EXPECT_EQ(info.robot, 1);
    EXPECT_EQ(info.frames, 60u);
    EXPECT_EQ(info.templates, 50u);
}

// A file edited in place made sound again: its payload size and checksum redone.
void reseal(std::vector<std::uint8_t>& file) {
    constexpr std::size_t kHeader = 24, kCrc = 4;
    file.resize(file.size() - kCrc);
    const std::uint64_t payload = file.size() - kHeader;
    for (int i = 0; i < 8; ++i) file[16 + static_cast<std::size_t>(i)] = static_cast<std::uint8_t>(payload >> (8 * i));
    const std::uint32_t crc = crc32(file.data(), file.size());
    for (int i = 0; i < 4; ++i) file.push_back(static_cast<std::uint8_t>(crc >> (8 * i)));
}

// An older file made from a current one by cutting `bytes` off before the
// checksum, its version byte set to `version`.
std::vector<std::uint8_t> without_tail(const std::vector<std::uint8_t>& file, std::ptrdiff_t bytes,
                                       std::uint8_t version) {
    constexpr std::ptrdiff_t kCrc = 4;
    std::vector<std::uint8_t> old(file.begin(), file.end() - bytes - kCrc);
    old.insert(old.end(), file.end() - kCrc, file.end());
    old[8] = version;
    reseal(old);
    return old;
}

// A version-10 file made from a version-11 one: without the count of
// doubtful switches dropped (4 bytes, the last before the checksum).
std::vector<std::uint8_t> without_doubts(const std::vector<std::uint8_t>& v11) { return without_tail(v11, 4, 10); }

// A version-9 file made from a version-11 one: without that and the waiting
// switch's frames since its best match (4 bytes before it).
std::vector<std::uint8_t> without_settle_patience(const std::vector<std::uint8_t>& v11) {
    return without_tail(v11, 4 + 4, 9);
}

// A version-8 file made from a version-11 one: without those and visual
// odometry's compass heading (1 + 8 bytes before them).
std::vector<std::uint8_t> without_compass_heading(const std::vector<std::uint8_t>& v11) {
    return without_tail(v11, 4 + 4 + 1 + 8, 8);
}

// A version-6 file made from a version-7 one: without each template's
// compass heading (4 bytes after its pose-cell link; the templates follow the
// 24-byte envelope and the 58-byte header, each 6 + 4 + 12 + 4 + 4 bytes and
// its pixels), the version byte set to `version`.
std::vector<std::uint8_t> without_template_compass(const std::vector<std::uint8_t>& v7, const Robot& robot,
                                                   std::uint8_t version = 6) {
    constexpr std::size_t kTemplatesAt = 24 + 58, kCompassAt = 6 + 4 + 12;
    const std::size_t record = 6 + 4 + 12 + 4 + 4 + static_cast<std::size_t>(robot.map().templates().cells());
    std::vector<std::uint8_t> v6 = v7;
    for (std::size_t i = robot.map().templates().size(); i-- > 0;) {
        const auto at = v6.begin() + static_cast<std::ptrdiff_t>(kTemplatesAt + i * record + kCompassAt);
        v6.erase(at, at + 4);
    }
    v6[8] = version;
    reseal(v6);
    return v6;
}

// An older file made from a version-6 one without a fleet state (whose bytes
// are then a version-5 file's): version 4 without the header's
// pc_cell_x_size (8 bytes after the 50 of the version-4 header, which follows
// the 24-byte envelope), version 3 also without the fleet state's flag (its
// last byte before the checksum), version 2 also without the 48 bytes of the
// pending switch, written after the robot's sequence numbers.
std::vector<std::uint8_t> as_version(const std::vector<std::uint8_t>& v6, std::uint8_t version, const Robot& robot,
                                     int width) {
    constexpr std::size_t kCellSizeAt = 24 + 50, kCellSize = 8;
    std::vector<std::uint8_t> v4 = v6;
    v4.erase(v4.begin() + kCellSizeAt, v4.begin() + kCellSizeAt + kCellSize);
    if (version == 4) {
        v4[8] = version;
        reseal(v4);
        return v4;
    }
    constexpr std::size_t kPending = 48, kFleetFlag = 1, kCrc = 4;
    const std::size_t tail = robot.pose_cells().cell_count() * 4 + robot.map().templates().size() * (4 + 8) + 1 +
                             2 * (4 + static_cast<std::size_t>(width) * 4);
    const auto end_of_tail = v4.end() - static_cast<std::ptrdiff_t>(kFleetFlag + kCrc);
    const std::size_t cut = version == 2 ? kPending : 0;
    std::vector<std::uint8_t> old(v4.begin(), end_of_tail - static_cast<std::ptrdiff_t>(tail + cut));
    old.insert(old.end(), end_of_tail - static_cast<std::ptrdiff_t>(tail), end_of_tail);
    old.insert(old.end(), v4.end() - static_cast<std::ptrdiff_t>(kCrc), v4.end());
    old[8] = version;
    reseal(old);
    return old;
}

// An engine of the loop world's parameters (or `p`) driven through its first `frames` frames.
std::unique_ptr<Engine> driven_engine(const LoopWorld& world, int frames, const Params& p = LoopWorld::params()) {
    auto engine = std::make_unique<Engine>(p, 1, world.width, world.height);
    const Odometry odo = world.odometry();
    for (int i = 0; i < frames; ++i) engine->process(world.frame(i).view(), i * world.dt, &odo);
    return engine;
}

TEST(MapFile, Version2To4FilesStillLoadWithNoSwitchWaitingNoFleetStateAndNoCellSize) {
    LoopWorld world;
    // Files before version 3 hold no waiting switch: the source has none
    // (switching at the first match, it never waits).
    Params p = LoopWorld::params();
    p.em.exp_settle_frames = 0;
    const std::unique_ptr<Engine> driven = driven_engine(world, 60, p);
    const Engine& source = *driven;
    ASSERT_EQ(source.robot().state().pending.target, kNone);
    const std::vector<std::uint8_t> current = encode_map(source.robot(), world.width, world.height);
    const std::vector<std::uint8_t> v6 = without_template_compass(without_compass_heading(current), source.robot());
    Params other_cells = p;
    other_cells.pc.pc_cell_x_size *= 2.0;
    for (std::uint8_t version : {std::uint8_t{2}, std::uint8_t{3}, std::uint8_t{4}}) {
        const std::vector<std::uint8_t> old = as_version(v6, version, source.robot(), world.width);
        ASSERT_EQ(old.size(), v6.size() - 8 - (version <= 3 ? 1 : 0) - (version == 2 ? 48 : 0));
        MapInfo info;
        std::string error;
        ASSERT_TRUE(read_map_info(old.data(), old.size(), info, error)) << error;
        EXPECT_EQ(info.version, version);
        EXPECT_EQ(info.pc_cell_x_size, 0.0) << "not recorded before version 5";
        Engine target(p, 1, world.width, world.height);
        FleetState fleet;
        fleet.next_merge_seq = 7;
        ASSERT_TRUE(decode_map(old.data(), old.size(), target.robot(), world.width, world.height, error, &fleet))
            << "version " << int{version} << ": " << error;
        EXPECT_EQ(fleet.next_merge_seq, 0u) << "no fleet state in an old file";
        // Everything an older file holds came back: re-encoded, it is the
        // current file (these templates were learned without a compass).
        EXPECT_EQ(encode_map(target.robot(), world.width, world.height), current) << "version " << int{version};
        // With no cell size recorded there is nothing to check it against.
        Engine other(other_cells, 1, world.width, world.height);
        EXPECT_TRUE(decode_map(old.data(), old.size(), other.robot(), world.width, world.height, error)) << error;
    }
    // Versions outside 2..kMapFormatVersion are refused by name.
    Engine target(p, 1, world.width, world.height);
    std::string error;
    for (std::uint8_t version : {std::uint8_t{1}, static_cast<std::uint8_t>(kMapFormatVersion + 1)}) {
        std::vector<std::uint8_t> other = current;
        other[8] = version;
        EXPECT_FALSE(decode_map(other.data(), other.size(), target.robot(), world.width, world.height, error));
        EXPECT_NE(error.find("unsupported map file version " + std::to_string(version)), std::string::npos) << error;
    }
}

TEST(MapFile, ATemplateKeepsTheCompassHeadingItWasLearnedAtAndAMapFileKeepsIt) {
    Params p = LoopWorld::params();
    Engine engine(p, 3, 32, 8);
    const Image a = random_image(32, 8, 1), b = random_image(32, 8, 2), c = random_image(32, 8, 3);
    const Odometry facing{0, 0, 1.25};
    FrameResult r = engine.process(a.view(), 0.0, &facing);
    EXPECT_EQ(r.odometry.compass, 1.25);
    // Seen again facing elsewhere: the template keeps where it was learned.
    const Odometry turned{0, 0, -2.0};
    engine.process(b.view(), 0.1, &turned);
    r = engine.process(a.view(), 0.2, &turned);
    ASSERT_FALSE(r.new_template);
    const Odometry blind{0, 0};  // no compass
    engine.process(c.view(), 0.3, &blind);
    const TemplateStore& v = engine.map().templates();
    ASSERT_EQ(v.size(), 3u);
    EXPECT_EQ(v.info(0).compass, 1.25f);
    EXPECT_EQ(v.info(1).compass, -2.0f);
    EXPECT_TRUE(std::isnan(v.info(2).compass));
    const std::vector<std::uint8_t> file = encode_map(engine.robot(), 32, 8);
    Engine back(p, 3, 32, 8);
    std::string error;
    ASSERT_TRUE(decode_map(file.data(), file.size(), back.robot(), 32, 8, error)) << error;
    EXPECT_EQ(back.map().templates().info(1).compass, -2.0f);
    EXPECT_TRUE(std::isnan(back.map().templates().info(2).compass));
    // A compass that is not a heading is refused by template.
    std::vector<std::uint8_t> bad = file;
    const float wild = 9.0f;
    const std::size_t second_compass = 24 + 58 + (6 + 4 + 12 + 4 + 4 + static_cast<std::size_t>(v.cells())) + 22;
    std::memcpy(bad.data() + second_compass, &wild, 4);
    reseal(bad);
    Engine untouched(p, 3, 32, 8);
    EXPECT_FALSE(decode_map(bad.data(), bad.size(), untouched.robot(), 32, 8, error));
    EXPECT_NE(error.find("template 1's compass heading is 9"), std::string::npos) << error;
    EXPECT_EQ(untouched.map().templates().size(), 0u);
}

// A robot with a compass and no wheel encoders: its camera measures the
// speeds (visual odometry, as with no odometry at all: the speeds given are
// not used), and its templates keep the compass heading, so that a merge can
// check which way two robots faced.
TEST(Engine, VisualOdometryWithACompassUnfusedMovesAsWithoutOneAndItsTemplatesKeepTheHeading) {
    const LoopWorld world;
    Params p = LoopWorld::params();
    p.vo.compass_gain_per_s = 0.0;  // the compass heads the templates only
    Engine plain(p, 1, world.width, world.height), with_compass(p, 1, world.width, world.height);
    std::vector<float> learned_facing;
    int moved = 0;
    for (int i = 0; i < 80; ++i) {
        const Image img = world.frame(i);
        const double facing = wrap_angle(0.05 * i - 1.0);
        Odometry camera{9.0, -3.0, facing, true};
        const FrameResult a = plain.process(img.view(), i * world.dt, nullptr);
        const FrameResult b = with_compass.process(img.view(), i * world.dt, &camera);
        ASSERT_EQ(a.odometry.vtrans, b.odometry.vtrans) << "frame " << i;
        ASSERT_EQ(a.odometry.vrot, b.odometry.vrot) << "frame " << i;
        EXPECT_TRUE(a.odometry.visual && b.odometry.visual) << "frame " << i;
        EXPECT_NE(b.odometry.vtrans, 9.0) << "frame " << i << ": the given speed was used";
        EXPECT_TRUE(std::isnan(a.odometry.compass));
        EXPECT_EQ(b.odometry.compass, facing);
        moved += b.odometry.vtrans != 0.0 || b.odometry.vrot != 0.0 ? 1 : 0;
        if (b.new_template) learned_facing.push_back(static_cast<float>(facing));
    }
    EXPECT_GT(moved, 40) << "visual odometry should measure motion on most frames";
    const ExperienceMap& ea = plain.map().experiences();
    const ExperienceMap& eb = with_compass.map().experiences();
    ASSERT_EQ(ea.size(), eb.size());
    ASSERT_GT(ea.size(), 5u);
    for (std::uint32_t e = 0; e < ea.size(); ++e) {
        EXPECT_EQ(ea.experience(e).x, eb.experience(e).x) << "experience " << e;
        EXPECT_EQ(ea.experience(e).y, eb.experience(e).y) << "experience " << e;
    }
    const TemplateStore& ta = plain.map().templates();
    const TemplateStore& tb = with_compass.map().templates();
    ASSERT_EQ(tb.size(), learned_facing.size());
    ASSERT_EQ(ta.size(), tb.size());
    for (std::uint32_t k = 0; k < tb.size(); ++k) {
        EXPECT_EQ(tb.info(k).compass, learned_facing[k]) << "template " << k;
        EXPECT_TRUE(std::isnan(ta.info(k).compass)) << "template " << k;
    }
    // Wheel odometry is still the wheels' own.
    Engine wheeled(p, 1, world.width, world.height);
    const Odometry wheels{0.5, 0.1, 0.3};
    const FrameResult w = wheeled.process(world.frame(0).view(), 0.0, &wheels);
    EXPECT_FALSE(w.odometry.visual);
    EXPECT_EQ(w.odometry.vtrans, 0.5);
}

TEST(CompassHeading, EachFrameTheHeadingMovesItsShareOfTheDisagreementTowardsTheCompass) {
    CompassHeading h;
    const double dt = 0.1, gain = 1.0, share = 1.0 - std::exp(-gain * dt);
    // The first reading sets the heading and turns nothing.
    EXPECT_EQ(h.fuse(0.2, 0.5, dt, gain), 0.2);
    EXPECT_TRUE(h.started());
    EXPECT_EQ(h.heading(), 0.5);
    // Then: the camera turned 0.02 rad to 0.52; the compass says 0.6.
    const double fused = h.fuse(0.2, 0.6, dt, gain);
    EXPECT_NEAR(fused, 0.2 + share * 0.08 / dt, 1e-12);
    EXPECT_NEAR(h.heading(), 0.52 + share * 0.08, 1e-12);
    // Across +-pi the short way round: at 3.1 the compass reads -3.1, 0.083 rad on.
    CompassHeading across;
    across.fuse(0.0, 3.1, dt, gain);
    const double short_way = wrap_angle(-3.1 - 3.1);
    EXPECT_GT(short_way, 0.0);
    EXPECT_NEAR(across.fuse(0.0, -3.1, dt, gain), share * short_way / dt, 1e-12);
    // No reading: the camera's turn alone, integrated.
    const double before = h.heading();
    EXPECT_EQ(h.fuse(-0.3, kNoCompass, dt, gain), -0.3);
    EXPECT_NEAR(h.heading(), before - 0.03, 1e-12);
    // Off (gain 0), or no time passed: unchanged, nothing moves.
    EXPECT_EQ(h.fuse(0.7, 2.0, dt, 0.0), 0.7);
    EXPECT_EQ(h.fuse(0.7, 2.0, 0.0, gain), 0.7);
    EXPECT_NEAR(h.heading(), before - 0.03, 1e-12);
    // After a gap the next reading sets the heading again.
    h.restart();
    EXPECT_EQ(h.fuse(0.1, -1.0, dt, gain), 0.1);
    EXPECT_EQ(h.heading(), -1.0);
}

TEST(Engine, VisualOdometryTurnsAreHeadedByTheCompass) {
    // Two robots on the same frames and compass (the true heading), visual
    // odometry fused with it or not. Visual odometry measures the same
    // turn in both; the fused robot turns by CompassHeading's rule.
    const LoopWorld world;
    Params off = LoopWorld::params(), on = off;
    off.vo.compass_gain_per_s = 0.0;
    on.vo.compass_gain_per_s = 1.0;
    Engine raw(off, 1, world.width, world.height), fused(on, 1, world.width, world.height);
    CompassHeading expected;
    constexpr int kGapAt = 50;
    double raw_heading = 0.0, fused_heading = 0.0, truth = 0.0;
    for (int i = 0; i < 100; ++i) {
        truth = wrap_angle(world.vrot() * world.dt * i);
        const Odometry camera{0.0, 0.0, truth, true};
        if (i == kGapAt) {
            raw.robot().mark_odometry_gap();
            fused.robot().mark_odometry_gap();
            expected.restart();
        }
        const FrameResult a = raw.process(world.frame(i).view(), i * world.dt, &camera);
        const FrameResult b = fused.process(world.frame(i).view(), i * world.dt, &camera);
        if (i == kGapAt) {
            EXPECT_EQ(b.odometry.vrot, 0.0) << "across the gap nothing is known to have moved";
            continue;
        }
        ASSERT_EQ(b.odometry.vrot, expected.fuse(a.odometry.vrot, truth, a.dt, on.vo.compass_gain_per_s)) << "frame " << i;
        EXPECT_EQ(a.odometry.vtrans, b.odometry.vtrans) << "frame " << i;
        if (i > kGapAt + 1) {
            raw_heading += a.odometry.vrot * a.dt;
            fused_heading += b.odometry.vrot * b.dt;
        }
    }
    // Since the gap, the fused heading kept to the compass's; the camera's alone did not.
    const double turned = wrap_angle(truth - world.vrot() * world.dt * (kGapAt + 1));
    EXPECT_LT(std::fabs(wrap_angle(fused_heading - turned)), 0.5 * std::fabs(wrap_angle(raw_heading - turned)))
        << "fused " << fused_heading << ", camera " << raw_heading << ", compass " << turned;
}

TEST(MapFile, VisualOdometrysCompassHeadingIsSavedSoAResumedRunTurnsAsAnUnbrokenOne) {
    const LoopWorld world;
    const Params p = LoopWorld::params();
    Engine unbroken(p, 1, world.width, world.height);
    auto frame = [&](Engine& e, int i) {
        const Odometry camera{0.0, 0.0, wrap_angle(world.vrot() * world.dt * i), true};
        return e.process(world.frame(i).view(), i * world.dt, &camera);
    };
    for (int i = 0; i < 40; ++i) frame(unbroken, i);
    ASSERT_TRUE(unbroken.robot().compass_heading().started());
    const std::vector<std::uint8_t> file = encode_map(unbroken.robot(), world.width, world.height);
    Engine resumed(p, 1, world.width, world.height);
    std::string error;
    ASSERT_TRUE(decode_map(file.data(), file.size(), resumed.robot(), world.width, world.height, error)) << error;
    EXPECT_EQ(resumed.robot().compass_heading().heading(), unbroken.robot().compass_heading().heading());
    for (int i = 40; i < 60; ++i) {
        const FrameResult a = frame(unbroken, i), b = frame(resumed, i);
        ASSERT_EQ(a.odometry.vrot, b.odometry.vrot) << "frame " << i;
    }
    // A version-8 file has none: the next reading sets it.
    const std::vector<std::uint8_t> v8 = without_compass_heading(file);
    Engine older(p, 1, world.width, world.height);
    ASSERT_TRUE(decode_map(v8.data(), v8.size(), older.robot(), world.width, world.height, error)) << error;
    EXPECT_FALSE(older.robot().compass_heading().started());
    // A heading off the circle is refused by name.
    std::vector<std::uint8_t> bad = file;
    const double wrong = 4.0;
    std::memcpy(bad.data() + bad.size() - 4 - 4 - 4 - 8, &wrong, sizeof wrong);
    reseal(bad);
    EXPECT_FALSE(decode_map(bad.data(), bad.size(), older.robot(), world.width, world.height, error));
    EXPECT_NE(error.find("visual odometry's compass heading is 4"), std::string::npos) << error;
}

TEST(MapFile, AWaitingSwitchsFramesSinceItsBestMatchAreSavedSoAResumedRunWaitsAsAnUnbrokenOne) {
    // The camera repeats a frame while a switch waits: the wait goes on, one
    // frame that matched no better counted against its patience.
    const SmoothLoop loop;
    const Params p = SmoothLoop::params(10);
    int k = 0;
    const std::unique_ptr<Engine> driven = engine_waiting_to_switch(loop, p, k);
    ASSERT_GT(k, 0);
    Engine& engine = *driven;
    const Odometry odo = loop.odometry();
    engine.process(loop.frame(k).view(), (k + 1) * loop.world.dt, &odo);
    const PendingSwitch waiting = engine.robot().state().pending;
    ASSERT_NE(waiting.target, kNone);
    ASSERT_EQ(waiting.frames_since_best, 1u);
    const std::vector<std::uint8_t> file = encode_map(engine.robot(), loop.world.width, loop.world.height);
    Engine resumed(p, 0, loop.world.width, loop.world.height);
    std::string error;
    ASSERT_TRUE(decode_map(file.data(), file.size(), resumed.robot(), loop.world.width, loop.world.height, error))
        << error;
    EXPECT_EQ(resumed.robot().state().pending.frames_since_best, 1u);
    for (int i = k + 2; i < k + 40; ++i) {
        engine.process(loop.frame(i - 1).view(), i * loop.world.dt, &odo);
        resumed.process(loop.frame(i - 1).view(), i * loop.world.dt, &odo);
    }
    EXPECT_EQ(encode_map(resumed.robot(), loop.world.width, loop.world.height),
              encode_map(engine.robot(), loop.world.width, loop.world.height));
    // A version-9 file has none: the patience starts afresh.
    const std::vector<std::uint8_t> v9 = without_settle_patience(file);
    Engine older(p, 0, loop.world.width, loop.world.height);
    ASSERT_TRUE(decode_map(v9.data(), v9.size(), older.robot(), loop.world.width, loop.world.height, error)) << error;
    EXPECT_EQ(older.robot().state().pending.target, waiting.target);
    EXPECT_EQ(older.robot().state().pending.frames_since_best, 0u);
    // More frames since the best match than the switch waited is refused.
    std::vector<std::uint8_t> bad = file;
    const std::uint32_t wrong = waiting.frames + 1;
    std::memcpy(bad.data() + bad.size() - 4 - 4 - 4, &wrong, sizeof wrong);
    reseal(bad);
    EXPECT_FALSE(decode_map(bad.data(), bad.size(), older.robot(), loop.world.width, loop.world.height, error));
    EXPECT_NE(error.find("frames since its best match but waited"), std::string::npos) << error;
}

TEST(MapFile, TheDoubtfulSwitchesDroppedAreSavedAndAVersion10FileHasNone) {
    const DoubtfulReturn w;
    const DoubtRun run = drive_return(w, DoubtfulReturn::params(), {w.short_of_place0(0.14, 1), w.novel(1)});
    ASSERT_EQ(run.engine->robot().counters().switches_doubted, 1u);
    const std::vector<std::uint8_t> file = encode_map(run.engine->robot(), w.world.width, w.world.height);
    Engine back(DoubtfulReturn::params(), 0, w.world.width, w.world.height);
    std::string error;
    ASSERT_TRUE(decode_map(file.data(), file.size(), back.robot(), w.world.width, w.world.height, error)) << error;
    EXPECT_EQ(back.robot().counters().switches_doubted, 1u);
    const std::vector<std::uint8_t> v10 = without_doubts(file);
    Engine older(DoubtfulReturn::params(), 0, w.world.width, w.world.height);
    ASSERT_TRUE(decode_map(v10.data(), v10.size(), older.robot(), w.world.width, w.world.height, error)) << error;
    EXPECT_EQ(older.robot().counters().switches_doubted, 0u);
    EXPECT_EQ(older.robot().counters().loop_closures, run.engine->robot().counters().loop_closures);
}

// A map file records the shared structure's geometry (structure_keys; the
// pose cells' size in metres since version 5): a configuration of other
// templates or cells would misread every template or place, so each key is
// refused by name with both values, and the robot is left as it was.
TEST(MapFile, AMapOfOtherTemplateOrPoseCellGeometryIsRefusedByKeyChangingNothing) {
    LoopWorld world;
    const Params p = LoopWorld::params();
    const std::unique_ptr<Engine> driven = driven_engine(world, 60);
    const std::vector<std::uint8_t> file = encode_map(driven->robot(), world.width, world.height);
    MapInfo info;
    std::string error;
    ASSERT_TRUE(read_map_info(file.data(), file.size(), info, error)) << error;
    EXPECT_EQ(info.pc_cell_x_size, p.pc.pc_cell_x_size);
    std::vector<Params> changed(kStructureKeys, p);
    changed[0].lv.template_x_size -= 4;
    changed[1].lv.template_y_size -= 2;
    changed[2].lv.vt_panoramic = 1 - p.lv.vt_panoramic;
    changed[3].pc.pc_dim_xy += 2;
    changed[4].pc.pc_dim_th += 2;
    changed[5].pc.pc_cell_x_size += 0.25;
    for (std::size_t k = 0; k < kStructureKeys; ++k) {
        const StructureKey made = structure_keys(p)[k], ours = structure_keys(changed[k])[k];
        ASSERT_NE(made.value, ours.value) << made.name;
        Engine target(changed[k], 1, world.width, world.height);
        const std::vector<std::uint8_t> before = encode_map(target.robot(), world.width, world.height);
        EXPECT_FALSE(decode_map(file.data(), file.size(), target.robot(), world.width, world.height, error));
        char expected[160];
        std::snprintf(expected, sizeof expected, "map file was made with %s = %g, the configuration has %g", made.name,
                      made.value, ours.value);
        EXPECT_EQ(error, expected);
        EXPECT_EQ(encode_map(target.robot(), world.width, world.height), before) << made.name;
    }
}

MergeTransform distinct_transform(int k) {
    MergeTransform t;
    t.dx = k;
    t.dy = k + 1;
    t.dth = k + 2;
    t.rot = 0.1 * k;
    t.tx = 1.5 * k;
    t.ty = -2.5 * k;
    t.dim_xy = 30;
    t.dim_th = 36;
    t.pivot_x = 3.25f * static_cast<float>(k);
    t.pivot_y = 4.5f;
    t.fine_x = 0.125f;
    t.fine_y = -0.25f;
    t.fine_th = 0.375f * static_cast<float>(k);
    return t;
}

TEST(MapFile, TheFleetStateComesBackWhole) {
    LoopWorld world;
    const Params p = LoopWorld::params();
    const std::unique_ptr<Engine> driven = driven_engine(world, 30);
    const Engine& source = *driven;
    FleetState fleet;
    fleet.next_merge_seq = 3;
    fleet.merged = {{0, distinct_transform(1)}, {4, distinct_transform(2)}};
    fleet.twins = {{GlobalId{0, 5}, GlobalId{1, 2}}};
    FleetMerge m;
    m.peer = 4;
    m.via = 0;
    m.frame = 123;
    m.t = 12.3;
    m.evidence = 5;
    m.joins = 7;
    m.overlap_agreeing = 22;
    m.overlap_disagreeing = 1;
    m.transform = distinct_transform(3);
    m.x = 1.25;
    m.y = -3.5;
    m.own_experience = GlobalId{1, 9};
    m.peer_experience = GlobalId{4, 11};
    m.own_experience_t = 0.9;
    m.peer_experience_t = 1.1;
    m.closing_joins = 3;
    m.at_rest = true;
    fleet.merges = {m, m};
    fleet.merges[1].peer = 0;
    fleet.merges[1].at_rest = false;
    MergeDelta e;
    e.id = GlobalId{1, 2};
    e.merged = 0;
    e.transform = distinct_transform(4);
    e.merger_template = GlobalId{1, 3};
    e.merged_template = GlobalId{0, 4};
    e.merger_experience = GlobalId{1, 5};
    e.merged_experience = GlobalId{0, 6};
    fleet.own_events = {e};
    const std::vector<std::uint8_t> bytes = encode_map(source.robot(), world.width, world.height, &fleet);
    ASSERT_EQ(bytes.size(), encode_map(source.robot(), world.width, world.height).size() + 4 + 4 + 2 * 66 + 4 + 12 +
                                4 + 2 * 149 + 4 + 96);

    Engine target(p, 1, world.width, world.height);
    std::string error;
    FleetState back;
    ASSERT_TRUE(decode_map(bytes.data(), bytes.size(), target.robot(), world.width, world.height, error, &back)) << error;
    // Every field: written again, the state gives the same bytes.
    EXPECT_EQ(encode_map(target.robot(), world.width, world.height, &back), bytes);
    EXPECT_EQ(back.merged.size(), 2u);
    EXPECT_EQ(back.merged[1].robot, 4u);
    EXPECT_EQ(back.merged[1].to_own.fine_th, 0.75f);
    EXPECT_EQ(back.merges[1].peer, 0u);
    EXPECT_EQ(back.merges[1].closing_joins, 3u);
    EXPECT_TRUE(back.merges[0].at_rest);
    EXPECT_FALSE(back.merges[1].at_rest);
    EXPECT_EQ(back.own_events[0].merged_experience, (GlobalId{0, 6}));
    // A reader that does not ask for it loads the map all the same.
    Engine plain(p, 1, world.width, world.height);
    EXPECT_TRUE(decode_map(bytes.data(), bytes.size(), plain.robot(), world.width, world.height, error)) << error;

    // A count past the end of the file is refused by name, changing nothing.
    std::vector<std::uint8_t> bad = encode_map(source.robot(), world.width, world.height, &back);
    const std::size_t merged_count = bytes.size() - 4 - 4 - 4 - 9 - (4 + 2 * 66 + 4 + 12 + 4 + 2 * 149 + 4 + 96);
    bad[merged_count] = 0xFF;
    reseal(bad);
    Engine untouched(p, 2, world.width, world.height);
    const std::vector<std::uint8_t> before = encode_map(untouched.robot(), world.width, world.height);
    EXPECT_FALSE(decode_map(bad.data(), bad.size(), untouched.robot(), world.width, world.height, error, &back));
    EXPECT_NE(error.find("fleet state"), std::string::npos) << error;
    EXPECT_EQ(encode_map(untouched.robot(), world.width, world.height), before);

    // A version-7 file's merge records end before the at-rest flag (each
    // merge record is the last byte shorter): it loads, no merge made at rest.
    std::vector<std::uint8_t> v7 = without_compass_heading(bytes);
    const std::size_t records_at = v7.size() - 4 - (4 + 96) - 2 * 149;
    for (std::size_t k = 2; k-- > 0;)
        v7.erase(v7.begin() + static_cast<std::ptrdiff_t>(records_at + 149 * (k + 1) - 1));
    v7[8] = 7;
    reseal(v7);
    FleetState seven;
    ASSERT_TRUE(decode_map(v7.data(), v7.size(), target.robot(), world.width, world.height, error, &seven)) << error;
    ASSERT_EQ(seven.merges.size(), 2u);
    EXPECT_FALSE(seven.merges[0].at_rest);
    EXPECT_EQ(seven.merges[0].closing_joins, 3u);
    EXPECT_EQ(seven.own_events.size(), 1u);

    // A version-5 file's merge records end before the closing joins (each
    // merge record is the last 4 + 1 bytes shorter: no closing joins, no
    // at-rest flag) and its templates have no compass: it loads, with no
    // closing joins and no merge made at rest.
    std::vector<std::uint8_t> v5 = without_template_compass(without_compass_heading(bytes), source.robot(), 5);
    const std::size_t merges_at = v5.size() - 4 - (4 + 96) - 2 * 149;
    for (std::size_t k = 2; k-- > 0;) {
        const auto end = v5.begin() + static_cast<std::ptrdiff_t>(merges_at + 149 * (k + 1));
        v5.erase(end - 5, end);
    }
    v5[8] = 5;
    reseal(v5);
    FleetState old;
    ASSERT_TRUE(decode_map(v5.data(), v5.size(), target.robot(), world.width, world.height, error, &old)) << error;
    ASSERT_EQ(old.merges.size(), 2u);
    EXPECT_EQ(old.merges[1].closing_joins, 0u);
    FleetState expected = back;
    EXPECT_FALSE(old.merges[0].at_rest);
    for (FleetMerge& x : expected.merges) {
        x.closing_joins = 0;
        x.at_rest = false;
    }
    EXPECT_EQ(encode_map(target.robot(), world.width, world.height, &old),
              encode_map(target.robot(), world.width, world.height, &expected));
}

TEST(Engine, TemplateArenaFullAssignsTheBestMatch) {
    Params p = LoopWorld::params();
    p.lv.vt_max_templates = 3;
    Engine engine(p, 0, 32, 8);
    const Odometry still{0, 0};
    for (int i = 0; i < 6; ++i) {
        const FrameResult r = engine.process(random_image(32, 8, 10 + static_cast<std::uint64_t>(i)).view(), 0.1 * i, &still);
        if (i >= 3) {
            EXPECT_FALSE(r.new_template);
            EXPECT_LT(r.view.index, 3u);
        }
    }
    EXPECT_EQ(engine.map().templates().size(), 3u);
    EXPECT_EQ(engine.robot().counters().templates_refused, 3u);
}

}  // namespace
}  // namespace ratslam
