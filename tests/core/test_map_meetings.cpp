// MapMeetings: joins between merged maps found after the merge, where the
// robot meets a peer's places again. Each rule on a hand-made map: robot 0
// stands at its own experience of view i; robot 1 (the peer) made an
// experience of the same view at a place `offset` metres from where the map
// has robot 0.
#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <vector>

#include "ratslam/map_meetings.hpp"
#include "test_helpers.hpp"

namespace ratslam {
namespace {

constexpr int kImageW = 16, kImageH = 8;
constexpr std::uint16_t kOwn = 0, kPeer = 1;

Params meeting_params() {
    Params p;
    p.lv.template_x_size = kImageW;
    p.lv.template_y_size = kImageH;
    p.lv.vt_shift_match = 0;
    p.lv.vt_match_threshold = 0.03;
    p.lv.vt_max_templates = 128;
    p.em.exp_max_experiences = 256;
    p.em.exp_max_links = 256;
    // The rules at the first frame that finds a meeting; its wait for the
    // frame its view matches best is tested on its own (MeetingsThatWait).
    p.em.exp_settle_frames = 0;
    return p;
}

class Meetings : public ::testing::Test {
protected:
    explicit Meetings(const Params& p = meeting_params()) : map_(p), robot_(p, kOwn, map_, kImageW, kImageH) {}

    // A template learned by `robot` from image `seed`, `brighter` grey levels
    // brighter (the robot's local view then holds that image as its current
    // view).
    std::uint32_t add_template(std::uint16_t robot, std::uint32_t seq, std::uint64_t seed, float compass = NAN,
                               int brighter = 0) {
        const testing::Image img = testing::brighter(testing::random_image(kImageW, kImageH, seed), brighter);
        robot_.local_view().make_template(img.view());
        TemplateStore::Info info;
        info.mean = robot_.local_view().current_mean();
        info.compass = compass;
        return map_.templates().add(GlobalId{robot, seq}, robot_.local_view().current(), info);
    }
    std::uint32_t add_experience(std::uint16_t robot, std::uint32_t seq, std::uint32_t templ, double x, double y,
                                 double th = 0.0) {
        Experience e;
        e.id = GlobalId{robot, seq};
        e.template_index = templ;
        e.x = x;
        e.y = y;
        e.th = th;
        return map_.add_experience(e);
    }
    // Robot 0 at its experience `own` of view `templ` (`ahead` metres on
    // from it), the view matching at `error`: the frame's result.
    FrameResult frame_at(std::uint32_t own, std::uint32_t templ, double compass = NAN, double ahead = 0.0,
                         float error = 0.01f) {
        Robot::State s = robot_.state();
        s.pose = RelativePose{own, ahead, 0.0, 0.0};
        robot_.restore(s);
        FrameResult r;
        r.view.index = templ;
        r.view.error = error;
        r.experience = own;
        r.odometry.compass = compass;
        return r;
    }
    // View i of the peer's route along x, at x = 0.5 i; robot 0's own
    // experience of it (sequence own_seq) `offset` metres off in y.
    struct Place {
        std::uint32_t templ, own, peer;
    };
    Place place(std::uint32_t i, double offset, std::uint32_t own_seq, float compass = NAN) {
        Place p;
        p.templ = add_template(kPeer, i, 100 + i, compass);
        p.peer = add_experience(kPeer, i, p.templ, 0.5 * i, 0.0);
        p.own = add_experience(kOwn, own_seq, p.templ, 0.5 * i, offset);
        return p;
    }
    std::uint32_t observe(const Place& p, double compass = NAN) {
        return meetings_->observe(robot_, frame_at(p.own, p.templ, compass));
    }
    bool joined(const Place& p) const { return map_.experiences().linked(p.own, p.peer); }

    SharedMap map_;
    Robot robot_;
    std::unique_ptr<MapMeetings> meetings_ = std::make_unique<MapMeetings>(MergeEvidenceParams{});
};

TEST_F(Meetings, WhereTheMapAgreesTheExperiencesAreJoinedAtOnceAsTheRobotsOwnLink) {
    const Place p = place(0, 0.3, 0);  // within max_translation (1 m)
    const std::uint32_t links = map_.experiences().link_count();
    EXPECT_EQ(observe(p), 1u);
    ASSERT_TRUE(joined(p));
    const Link& l = map_.experiences().link(links);
    EXPECT_EQ(l.id.robot, kOwn);  // numbered as robot 0's: it travels to the peers
    EXPECT_EQ(l.from, p.own);
    EXPECT_EQ(l.to, p.peer);
    EXPECT_DOUBLE_EQ(l.d, 0.0);  // the robot stands at its experience: one place
    EXPECT_EQ(meetings_->counters().joins, 1u);
    EXPECT_EQ(meetings_->counters().closing_joins, 0u);
    // Met again: joined already, nothing more.
    EXPECT_EQ(observe(p), 0u);
    EXPECT_EQ(map_.experiences().link_count(), links + 1);
}

TEST_F(Meetings, OffTheMapARunOfDistinctViewsThatAgreeIsAClosureAndEveryOneIsJoined) {
    std::vector<Place> places;
    for (std::uint32_t i = 0; i < 4; ++i) {
        places.push_back(place(i, 3.0, i));
        EXPECT_EQ(observe(places.back()), 0u) << "one meeting off the map is no evidence (view " << i << ")";
    }
    places.push_back(place(4, 3.0, 4));
    EXPECT_EQ(observe(places.back()), 5u);  // min_matches (5) distinct views
    for (const Place& p : places) EXPECT_TRUE(joined(p));
    EXPECT_EQ(meetings_->counters().closures, 1u);
    EXPECT_EQ(meetings_->counters().closing_joins, 5u);
    // A later meeting the closure explains is joined by itself.
    const Place later = place(5, 3.0, 5);
    EXPECT_EQ(observe(later), 1u);
    EXPECT_TRUE(joined(later));
}

TEST_F(Meetings, TheSameViewMetAgainIsNoNewEvidence) {
    const Place p = place(0, 3.0, 0);
    for (int k = 0; k < 8; ++k) EXPECT_EQ(observe(p), 0u);
    EXPECT_EQ(meetings_->counters().closures, 0u);
}

TEST_F(Meetings, MeetingsThatDisagreeAmongThemselvesJoinNothing) {
    // An aliased world: each meeting places the peer's part elsewhere.
    for (std::uint32_t i = 0; i < 12; ++i) EXPECT_EQ(observe(place(i, i % 2 == 0 ? 3.0 : -3.0, i)), 0u);
    EXPECT_EQ(meetings_->counters().joins, 0u);
}

TEST_F(Meetings, AGapOfMoreThanMaxGapFramesOfTheRobotsExperiencesBreaksTheRun) {
    // Own experiences 11 apart: each meeting starts a run of its own.
    for (std::uint32_t i = 0; i < 8; ++i) EXPECT_EQ(observe(place(i, 3.0, 11 * i)), 0u);
    // 10 apart (max_gap_frames): one run.
    meetings_ = std::make_unique<MapMeetings>(MergeEvidenceParams{});
    std::uint32_t added = 0;
    for (std::uint32_t i = 8; i < 13; ++i) added += observe(place(i, 3.0, 100 + 10 * (i - 8)));
    EXPECT_EQ(added, 5u);
}

TEST_F(Meetings, AViewThePeerSawAtTwoPlacesIsNoEvidence) {
    std::uint32_t added = 0;
    for (std::uint32_t i = 0; i < 6; ++i) {
        const Place p = place(i, 0.3, i);
        add_experience(kPeer, 100 + i, p.templ, 0.5 * i + 2.5, 0.0);  // ambiguous_spread is 2 m
        added += observe(p);
    }
    EXPECT_EQ(added, 0u);
}

TEST_F(Meetings, AViewSeenFacingAnotherWayThanItsLearnerIsNoEvidence) {
    const Place facing_away = place(0, 0.3, 0, 0.0f);
    EXPECT_EQ(observe(facing_away, 1.2), 0u);  // 69 degrees: beyond compass_tolerance (45)
    const Place facing_alike = place(1, 0.3, 1, 0.0f);
    EXPECT_EQ(observe(facing_alike, 0.5), 1u);
    EXPECT_EQ(observe(facing_away, NAN), 1u);  // no compass: no check
}

TEST_F(Meetings, TheMergesUnjoinedMatchesStartARunTheNextFramesComplete) {
    std::vector<Place> places;
    for (std::uint32_t i = 0; i < 5; ++i) places.push_back(place(i, 3.0, i));
    // Without them, two meetings are no closure.
    EXPECT_EQ(observe(places[3]) + observe(places[4]), 0u);
    meetings_ = std::make_unique<MapMeetings>(MergeEvidenceParams{});
    for (std::uint32_t i = 0; i < 3; ++i) EXPECT_EQ(meetings_->add_merge_match(robot_, places[i].own, places[i].peer), 0u);
    EXPECT_EQ(observe(places[3]), 0u);
    EXPECT_EQ(observe(places[4]), 5u);
    for (const Place& p : places) EXPECT_TRUE(joined(p));
    // A match the merge's own transform placed (agreeing with the map) is joined at once.
    const Place near = place(5, 0.2, 5);
    EXPECT_EQ(meetings_->add_merge_match(robot_, near.own, near.peer), 1u);
    EXPECT_TRUE(joined(near));
}

TEST_F(Meetings, APeersViewThatOurOwnTemplateBeatsCountsOnlyTowardsARun) {
    // Robot 0's view of each place is its own template (learned under its
    // own lighting); the peer's template of the place matches the view too.
    auto meet = [&](std::uint32_t i, double offset) {
        const std::uint32_t peer_templ = add_template(kPeer, 200 + i, 300 + i);
        const std::uint32_t peer = add_experience(kPeer, 200 + i, peer_templ, 0.5 * i, 0.0);
        const std::uint32_t own_templ = add_template(kOwn, 200 + i, 300 + i);  // the view is now image 300+i
        const std::uint32_t own = add_experience(kOwn, 200 + i, own_templ, 0.5 * i, offset);
        const std::uint32_t added = meetings_->observe(robot_, frame_at(own, own_templ));
        return std::make_pair(added, map_.experiences().linked(own, peer));
    };
    // Where the map agrees: too loose a match to join on by itself.
    for (std::uint32_t i = 0; i < 6; ++i) EXPECT_EQ(meet(i, 0.3).first, 0u);
    // Off the map, a run of them is a closure.
    std::uint32_t added = 0;
    for (std::uint32_t i = 10; i < 15; ++i) added += meet(i, 3.0).first;
    EXPECT_EQ(added, 5u);
}

// Robot 0's camera reads 12 grey levels brighter than the peer's: the peer's
// templates match its views at about 0.045, above vt_match_threshold (0.03).
class MeetingsUnderAnotherLight : public Meetings, public ::testing::WithParamInterface<double> {
protected:
    MeetingsUnderAnotherLight() : Meetings(with_peer_threshold(GetParam())) {}
    static Params with_peer_threshold(double t) {
        Params p = meeting_params();
        p.lv.vt_peer_match_threshold = t;
        return p;
    }
};

TEST_P(MeetingsUnderAnotherLight, APeersViewsMeetOursWithinThePeerMatchThresholdOnly) {
    std::uint32_t added = 0;
    for (std::uint32_t i = 0; i < 5; ++i) {
        const std::uint32_t peer_templ = add_template(kPeer, 200 + i, 300 + i);
        add_experience(kPeer, 200 + i, peer_templ, 0.5 * i, 0.0);
        const std::uint32_t own_templ = add_template(kOwn, 200 + i, 300 + i, NAN, 12);  // the view, brighter
        const std::uint32_t own = add_experience(kOwn, 200 + i, own_templ, 0.5 * i, 3.0);
        added += meetings_->observe(robot_, frame_at(own, own_templ));
    }
    EXPECT_EQ(added, GetParam() > 0.0 ? 5u : 0u);  // a closure off the map, or no meeting at all
}

INSTANTIATE_TEST_SUITE_P(Meetings, MeetingsUnderAnotherLight, ::testing::Values(0.0, 0.06),
                         [](const ::testing::TestParamInfo<double>& i) { return i.param > 0.0 ? "Within" : "Off"; });

TEST_F(Meetings, ANewRobotMapHasNoMeetings) {
    const std::uint32_t t = add_template(kOwn, 0, 1);
    const std::uint32_t e = add_experience(kOwn, 0, t, 0.0, 0.0);
    EXPECT_EQ(meetings_->observe(robot_, frame_at(e, t)), 0u);
    EXPECT_EQ(map_.experiences().link_count(), 0u);
}

// A forward camera matching 4 columns either way, 48 degrees across the 16
// columns: 3 degrees a column.
// exp_join_view_turn as the test says.
class MeetingsOfATurnedView : public Meetings, public ::testing::WithParamInterface<int> {
protected:
    MeetingsOfATurnedView() : Meetings(turned_params(GetParam())) {}
    static Params turned_params(int join_view_turn) {
        Params p = meeting_params();
        p.lv.vt_shift_match = 4;
        p.lv.vt_step_match = 1;
        p.vo.camera_fov_deg = 48.0;
        p.em.exp_join_view_turn = join_view_turn;
        return p;
    }
};

TEST_P(MeetingsOfATurnedView, TheJoinFacesBackByTheTurnBetweenTheViewsWithExpJoinViewTurn) {
    const Place p = place(0, 0.0, 0);
    // Robot 0 sees the peer's view two columns further right: it faces 6
    // degrees further left than the peer did.
    robot_.local_view().make_template(
        testing::shift_columns(testing::random_image(kImageW, kImageH, 100), 2).view());
    FrameResult r = frame_at(p.own, p.templ);
    r.view = robot_.local_view().match(map_.templates());
    ASSERT_EQ(r.view.index, p.templ);
    ASSERT_EQ(r.view.shift, 2);
    EXPECT_EQ(meetings_->observe(robot_, r), 1u);
    const ExperienceMap& em = map_.experiences();
    const std::uint32_t l = em.experience(p.own).first_out;
    ASSERT_NE(l, kNone);
    EXPECT_EQ(em.link(l).to, p.peer);
    EXPECT_NEAR(em.link(l).d, 0.0, 1e-12);
    if (GetParam() == 0) {
        EXPECT_EQ(em.link(l).facing, 0.0);  // off: a forward camera's join faces 0
        return;
    }
    // Between columns by half a column at most on a random view.
    constexpr double kDeg = 3.14159265358979323846 / 180.0;
    EXPECT_NEAR(em.link(l).facing, -6.0 * kDeg, 1.5 * kDeg);
}

INSTANTIATE_TEST_SUITE_P(OffAndOn, MeetingsOfATurnedView, ::testing::Values(0, 1));

TEST_F(Meetings, AFullLinkArenaRefusesTheJoinAndCountsIt) {
    Params p = meeting_params();
    p.em.exp_max_links = 1;
    SharedMap small(p);
    Robot robot(p, kOwn, small, kImageW, kImageH);
    robot.local_view().make_template(testing::random_image(kImageW, kImageH, 7).view());
    TemplateStore::Info info;
    info.mean = robot.local_view().current_mean();
    const std::uint32_t t = small.templates().add(GlobalId{kPeer, 0}, robot.local_view().current(), info);
    Experience e;
    e.template_index = t;
    e.id = GlobalId{kPeer, 0};
    const std::uint32_t peer_a = small.add_experience(e);
    e.id = GlobalId{kPeer, 1};
    e.x = 0.5;
    const std::uint32_t peer_b = small.add_experience(e);
    e.id = GlobalId{kOwn, 0};
    e.x = 0.1;
    const std::uint32_t own = small.add_experience(e);
    ASSERT_NE(small.experiences().add_link(GlobalId{kPeer, 0}, peer_a, peer_b, LinkGeometry{0.5, 0.0, 0.0}, 0.0), kNone);
    Robot::State s = robot.state();
    s.pose = RelativePose{own, 0.0, 0.0, 0.0};
    robot.restore(s);
    FrameResult r;
    r.view.index = t;
    r.experience = own;
    MapMeetings m{MergeEvidenceParams{}};
    EXPECT_EQ(m.observe(robot, r), 0u);
    EXPECT_EQ(m.counters().refused, 1u);
    EXPECT_EQ(robot.counters().links_refused, 1u);
}

// A meeting waits for the frame its view matches best, as a switch onto a
// known experience does (exp_settle_frames 10, exp_settle_patience_frames 5):
// a forward camera sees the peer's view from short of its place, and the
// robot made its experience of the view at the first frame that matched.
class MeetingsThatWait : public Meetings {
protected:
    MeetingsThatWait() : Meetings(waiting_params()) {}
    static Params waiting_params() {
        Params p = meeting_params();
        p.em.exp_settle_frames = 10;
        p.em.exp_settle_patience_frames = 5;
        return p;
    }
    // The peer learned view 0 at x = 1; robot 0 made its experience of it at
    // x = 0.2, 0.8 m short.
    void SetUp() override {
        templ_ = add_template(kPeer, 0, 100);
        peer_ = add_experience(kPeer, 0, templ_, 1.0, 0.0);
        own_ = add_experience(kOwn, 0, templ_, 0.2, 0.0);
    }
    // A frame `ahead` metres on from robot 0's experience, the view at `error`.
    std::uint32_t see(double ahead, float error) {
        return meetings_->observe(robot_, frame_at(own_, templ_, NAN, ahead, error));
    }
    // The link robot 0 joined its experience to the peer's with.
    const Link* join() const {
        const ExperienceMap& em = map_.experiences();
        for (std::uint32_t l = em.experience(own_).first_out; l != kNone; l = em.link(l).next_out)
            if (em.link(l).to == peer_) return &em.link(l);
        return nullptr;
    }
    std::uint32_t templ_ = kNone, peer_ = kNone, own_ = kNone;
};

TEST_F(MeetingsThatWait, TheJoinIsMadeFromWhereTheViewMatchedBest) {
    // Closer and closer to the peer's place, then past it.
    const double ahead[] = {0.0, 0.2, 0.4, 0.6, 0.8, 1.0, 1.2, 1.4, 1.6, 1.8};
    const float error[] = {0.029f, 0.024f, 0.018f, 0.012f, 0.006f, 0.009f, 0.013f, 0.017f, 0.021f, 0.025f};
    for (int k = 0; k < 9; ++k) {
        EXPECT_EQ(see(ahead[k], error[k]), 0u) << "frame " << k << ": still waiting for a better one";
        EXPECT_EQ(join(), nullptr);
    }
    // The fifth frame in a row no better than the best (0.8 m on) settles it.
    EXPECT_EQ(see(ahead[9], error[9]), 1u);
    const Link* l = join();
    ASSERT_NE(l, nullptr);
    EXPECT_NEAR(l->d, 0.8, 1e-9);  // where the view matched best: the peer's place
    EXPECT_NEAR(l->heading, 0.0, 1e-9);
    EXPECT_EQ(meetings_->counters().joins, 1u);
    // Its later frames are no new meeting.
    EXPECT_EQ(see(2.0, 0.027f), 0u);
    EXPECT_EQ(meetings_->counters().joins, 1u);
}

TEST_F(MeetingsThatWait, AtMostExpSettleFramesAfterItsFirst) {
    // The view keeps matching better: the wait ends 10 frames on.
    for (int k = 0; k < 10; ++k) EXPECT_EQ(see(0.05 * k, 0.029f - 0.002f * static_cast<float>(k)), 0u) << k;
    EXPECT_EQ(see(0.5, 0.005f), 1u);
    ASSERT_NE(join(), nullptr);
    EXPECT_NEAR(join()->d, 0.5, 1e-9);
}

TEST_F(MeetingsThatWait, LeavingTheViewOrTheRecordingsEndSettlesIt) {
    EXPECT_EQ(see(0.0, 0.029f), 0u);
    EXPECT_EQ(see(0.3, 0.015f), 0u);
    // The robot moves on to a view of its own: no meeting this frame, so the
    // waiting one is joined where its view matched best.
    const std::uint32_t next_templ = add_template(kOwn, 1, 7);
    const std::uint32_t next = add_experience(kOwn, 1, next_templ, 0.6, 0.0);
    EXPECT_EQ(meetings_->observe(robot_, frame_at(next, next_templ)), 1u);
    ASSERT_NE(join(), nullptr);
    EXPECT_NEAR(join()->d, 0.3, 1e-9);

    // The same wait when the recording ends instead: finish() joins it.
    const std::uint32_t t2 = add_template(kPeer, 2, 200);
    const std::uint32_t peer2 = add_experience(kPeer, 2, t2, 5.0, 0.0);
    const std::uint32_t own2 = add_experience(kOwn, 2, t2, 4.5, 0.0);
    EXPECT_EQ(meetings_->observe(robot_, frame_at(own2, t2, NAN, 0.0, 0.02f)), 0u);
    EXPECT_EQ(meetings_->observe(robot_, frame_at(own2, t2, NAN, 0.4, 0.01f)), 0u);
    EXPECT_FALSE(map_.experiences().linked(own2, peer2));
    EXPECT_EQ(meetings_->finish(robot_), 1u);
    EXPECT_TRUE(map_.experiences().linked(own2, peer2));
    EXPECT_EQ(meetings_->finish(robot_), 0u);  // nothing waits any more
}

// Only where a peer learned a view is that view's place: every other
// experience of a template was made where its view first matched.
TEST_F(Meetings, OnlyWhereAPeerLearnedAViewIsItsPlace) {
    // The peer learned view 0 at x = 0 and made a second experience of it at
    // x = 0.5 (a later visit, its pose cells elsewhere); robot 0 stands at
    // its experience of it at x = 0.5: it meets the peer's first.
    const Place p = place(0, 0.0, 0);
    const std::uint32_t revisit = add_experience(kPeer, 50, p.templ, 0.5, 0.0);
    const std::uint32_t own = add_experience(kOwn, 50, p.templ, 0.5, 0.0);
    EXPECT_EQ(meetings_->observe(robot_, frame_at(own, p.templ)), 1u);
    EXPECT_TRUE(map_.experiences().linked(own, p.peer));
    EXPECT_FALSE(map_.experiences().linked(own, revisit));

    // A view robot 0 learned itself, which the peer met later (its
    // experience made where the view first matched): no meeting of robot 0's.
    // The peer meets robot 0's place from its side.
    const std::uint32_t mine = add_template(kOwn, 60, 400);
    const std::uint32_t learned = add_experience(kOwn, 60, mine, 3.0, 0.0);
    const std::uint32_t theirs = add_experience(kPeer, 60, mine, 2.6, 0.0);
    EXPECT_EQ(meetings_->observe(robot_, frame_at(learned, mine)), 0u);
    EXPECT_FALSE(map_.experiences().linked(learned, theirs));
}

}  // namespace
}  // namespace ratslam
