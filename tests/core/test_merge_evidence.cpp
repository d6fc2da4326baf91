#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "ratslam/merge_evidence.hpp"
#include "test_helpers.hpp"

namespace ratslam {
namespace {

MergeCandidate candidate(std::uint64_t frame, std::uint32_t peer_template, double tx, double rot = 0.3) {
    MergeCandidate c;
    c.frame = frame;
    c.peer_template = peer_template;
    c.transform.tx = tx;
    c.transform.ty = -2.0;
    c.transform.rot = rot;
    c.seen = c.transform;  // as an experience seen as a view (offline)
    return c;
}

// Parameters of a small map of 4x2-pixel templates.
Params small_map(std::uint32_t templates, std::uint32_t experiences) {
    Params p;
    p.lv.template_x_size = 4;
    p.lv.template_y_size = 2;
    p.lv.vt_max_templates = templates;
    p.em.exp_max_experiences = experiences;
    p.em.exp_max_links = experiences;
    return p;
}

// A map with template 0 seen at the given x positions (y = 0) and template 1 once.
SharedMap map_with_template_seen_at(const std::vector<double>& xs) {
    SharedMap m(small_map(4, 16));
    const std::vector<std::uint8_t> pixels(8, 100);
    m.templates().add(GlobalId{0, 0}, pixels.data(), TemplateStore::Info{});
    m.templates().add(GlobalId{0, 1}, pixels.data(), TemplateStore::Info{});
    std::uint32_t seq = 0;
    for (double x : xs) {
        Experience e;
        e.id = GlobalId{0, seq++};
        e.x = x;
        e.template_index = 0;
        m.add_experience(e);
    }
    Experience once;
    once.id = GlobalId{0, seq};
    once.template_index = 1;
    m.add_experience(once);
    return m;
}

TEST(MergeEvidence, ATemplateSeenAtPlacesFarApartIsAmbiguous) {
    const SharedMap near = map_with_template_seen_at({0.0, 0.5, 1.2});
    const SharedMap far = map_with_template_seen_at({0.0, 0.5, 3.0});
    EXPECT_FALSE(template_is_ambiguous(near, 0, 2.0));
    EXPECT_TRUE(template_is_ambiguous(far, 0, 2.0));
    EXPECT_FALSE(template_is_ambiguous(far, 0, 5.0));
    EXPECT_FALSE(template_is_ambiguous(far, 0, 0.0));  // 0 turns the check off
    EXPECT_FALSE(template_is_ambiguous(far, 1, 2.0));  // seen once
    EXPECT_FALSE(template_is_ambiguous(far, 9, 2.0));  // no such template
}

TEST(MergeEvidence, CompassesAgreeWithinTheToleranceTheViewsRelativeHeadingTakenOff) {
    const double tol = 0.785;  // 45 degrees
    const float none = kNoTemplateCompass;
    EXPECT_TRUE(compass_agrees(1.0f, 1.5, 0.0f, tol));
    EXPECT_FALSE(compass_agrees(1.0f, 2.0, 0.0f, tol));
    EXPECT_FALSE(compass_agrees(1.0f, 1.0 - 0.8, 0.0f, tol));
    // Across the wrap: 3.0 and -3.0 rad are 0.28 rad apart.
    EXPECT_TRUE(compass_agrees(3.0f, -3.0, 0.0f, tol));
    // A panoramic view seen 1.5 rad further round than the template: the
    // robot faced 1.5 rad further round than the template's learner.
    EXPECT_TRUE(compass_agrees(1.0f, 2.5, 1.5f, tol));
    EXPECT_FALSE(compass_agrees(1.0f, 2.5, -1.5f, tol));
    // Without a heading on either side, or with the check off, it agrees.
    EXPECT_TRUE(compass_agrees(none, 2.0, 0.0f, tol));
    EXPECT_TRUE(compass_agrees(1.0f, kNoCompass, 0.0f, tol));
    EXPECT_TRUE(compass_agrees(1.0f, 3.0, 0.0f, 0.0));

    // A view must face the way both the peer's template and our own were
    // learned: our own template learned facing elsewhere is an alias of ours.
    CompassCheck c = check_view_compass(1.0, 1.2f, 0.0f, 0.9f, 0.0f, tol);
    EXPECT_TRUE(c.agrees);
    EXPECT_TRUE(c.checked);
    c = check_view_compass(1.0, 1.2f, 0.0f, -2.0f, 0.0f, tol);
    EXPECT_FALSE(c.agrees) << "own template learned facing the other way";
    c = check_view_compass(1.0, -2.0f, 0.0f, 0.9f, 0.0f, tol);
    EXPECT_FALSE(c.agrees) << "peer's template learned facing the other way";
    c = check_view_compass(1.0, none, 0.0f, 0.9f, 0.0f, tol);
    EXPECT_TRUE(c.agrees);
    EXPECT_FALSE(c.checked) << "the peer had no compass";
    c = check_view_compass(1.0, 1.2f, 0.0f, 0.9f, 0.0f, 0.0);
    EXPECT_TRUE(c.agrees);
    EXPECT_FALSE(c.checked) << "the check is off";
}

TEST(MergeEvidence, OneMatchNeverMerges) {
    MergeEvidence e(MergeEvidenceParams{});
    EXPECT_FALSE(e.add(candidate(10, 3, 5.0)));
    EXPECT_FALSE(e.ready());
}

TEST(MergeEvidence, ARunOfConsistentDistinctMatchesMerges) {
    MergeEvidence e(MergeEvidenceParams{});
    for (std::uint32_t k = 0; k < 4; ++k) EXPECT_FALSE(e.add(candidate(10 + k, k, 5.0 + 0.1 * k)));
    EXPECT_TRUE(e.add(candidate(14, 4, 5.3)));
    EXPECT_EQ(e.count(), 5u);
    EXPECT_EQ(e.latest().peer_template, 4u);
}

TEST(MergeEvidence, TheSamePeerViewAgainIsNoNewEvidence) {
    MergeEvidence e(MergeEvidenceParams{});
    for (std::uint64_t f = 0; f < 20; ++f) EXPECT_FALSE(e.add(candidate(f, 7, 5.0)));
    EXPECT_EQ(e.count(), 1u);
}

TEST(MergeEvidence, AnInconsistentMatchRestartsTheRun) {
    // Four consistent matches, then an aliased one 3 m off: no merge, and the
    // run restarts from the aliased match.
    MergeEvidence e(MergeEvidenceParams{});
    for (std::uint32_t k = 0; k < 4; ++k) e.add(candidate(k, k, 5.0));
    EXPECT_FALSE(e.add(candidate(4, 9, 8.0)));
    EXPECT_EQ(e.inconsistent(), 1u);
    EXPECT_EQ(e.count(), 1u);
    // A rotation that disagrees by 30 degrees breaks it too.
    EXPECT_FALSE(e.add(candidate(5, 10, 8.0, 0.3 + 0.52)));
    EXPECT_EQ(e.inconsistent(), 2u);
}

TEST(MergeEvidence, TheRunComparesWhereEachViewWasSeenNotTheMergesTransform) {
    // On a bend the robot's template may have been learned 20 degrees before
    // the view that matched: the merge's transform (between the matched
    // experiences) then swings while where the views were seen agrees.
    MergeEvidence e(MergeEvidenceParams{});
    for (std::uint32_t k = 0; k < 5; ++k) {
        MergeCandidate c = candidate(k, k, 5.0);
        c.transform.rot += (k % 2 == 0 ? 0.35 : 0.0);
        EXPECT_EQ(e.add(c), k == 4);
    }
    EXPECT_EQ(e.inconsistent(), 0u);
    // The other way round: the matched experiences agree, the views do not.
    MergeEvidence f(MergeEvidenceParams{});
    for (std::uint32_t k = 0; k < 5; ++k) {
        MergeCandidate c = candidate(k, k, 5.0);
        c.seen.rot += (k % 2 == 0 ? 0.35 : 0.0);
        EXPECT_FALSE(f.add(c));
    }
    EXPECT_EQ(f.inconsistent(), 4u);
}

TEST(MergeEvidence, AViewMatchedFurtherRoundPlacesItsTemplateThatMuchBack) {
    // A panoramic view that is the template seen 0.5 rad further round: the
    // template was learned facing 0.5 rad less (wrapped).
    const MapPose p = matched_view_pose(MapPose{1.0, 2.0, 0.2}, 0.5f);
    EXPECT_DOUBLE_EQ(p.x, 1.0);
    EXPECT_DOUBLE_EQ(p.y, 2.0);
    EXPECT_NEAR(p.th, -0.3, 1e-6);
    EXPECT_NEAR(matched_view_pose(MapPose{0.0, 0.0, -3.0}, 0.5f).th, 2.0 * 3.14159265358979323846 - 3.5, 1e-6);
}

TEST(MergeEvidence, ALongGapEndsTheRun) {
    MergeEvidenceParams p;
    p.max_gap_frames = 10;
    MergeEvidence e(p);
    for (std::uint32_t k = 0; k < 4; ++k) e.add(candidate(k, k, 5.0));
    e.miss(30);
    EXPECT_EQ(e.count(), 0u);
    for (std::uint32_t k = 0; k < 4; ++k) e.add(candidate(40 + k, k, 5.0));
    EXPECT_TRUE(e.add(candidate(52, 4, 5.0)));  // a gap of 9 frames still continues
}

TEST(MergeEvidence, RunLengthIsConfigurable) {
    MergeEvidenceParams p;
    p.min_matches = 2;
    MergeEvidence e(p);
    EXPECT_FALSE(e.add(candidate(0, 0, 1.0)));
    EXPECT_TRUE(e.add(candidate(1, 1, 1.0)));
}

// A merged map: A's experience k (robot 0) of template k for k < 40, and
// B's experience j (robot 1) at index 40 + j, all of template 40.
struct MergedForJoins {
    SharedMap map;
    MergeResult remap;
    MergedForJoins() : map(small_map(64, 128)) {
        const std::vector<std::uint8_t> pixels(8, 100);
        for (std::uint32_t k = 0; k <= 40; ++k) map.templates().add(GlobalId{0, k}, pixels.data(), TemplateStore::Info{});
        for (std::uint32_t k = 0; k < 80; ++k) {
            Experience e;
            e.id = GlobalId{static_cast<std::uint16_t>(k < 40 ? 0 : 1), k % 40};
            e.template_index = k < 40 ? k : 40;
            map.add_experience(e);
        }
        for (std::uint32_t j = 0; j < 40; ++j) remap.experience_map.push_back(40 + j);
    }
};

// B's experience j matched A's template k with a transform of tx (m) and rot.
MergeCandidate b_match(std::uint32_t j, std::uint32_t k, double tx, double rot) {
    MergeCandidate c = candidate(j, k, tx, rot);
    c.own_experience = j;
    c.own_template = 40;
    return c;
}

TEST(MapClosures, ARunThatDisagreesWithTheMergeButAgreesWithinItselfIsJoinedAsAClosure) {
    MergedForJoins m;
    std::vector<MergeCandidate> c;
    for (std::uint32_t j = 0; j < 5; ++j) c.push_back(b_match(j, j, 5.0, 0.3));  // the merge's run
    // B back on A's places after drifting: 3.6 m and 51 degrees off the
    // merge's transform, five distinct views that agree with each other.
    for (std::uint32_t j = 10; j < 15; ++j) c.push_back(b_match(j, j, 8.6 + 0.05 * (j - 10), 0.3 - 0.89));
    c.push_back(b_match(20, 20, -4.0, 0.3));          // a lone stray match
    c.push_back(b_match(30, 30, 20.0, 0.3));          // a run too short to count
    c.push_back(b_match(31, 31, 20.0, 0.3));
    c.push_back(b_match(35, 35, 8.7, 0.3 - 0.89));    // the closure's place again, later
    const MergeCandidate& used = c[4];
    std::vector<MapClosure> closures;
    EXPECT_EQ(add_closing_joins(m.map, c, MergeEvidenceParams{}, used, m.remap, closures), 6u);
    ASSERT_EQ(closures.size(), 1u);
    EXPECT_EQ(closures[0].own_experience, 14u);  // where the run became enough
    EXPECT_EQ(closures[0].peer_experience, 14u);
    EXPECT_EQ(closures[0].joins, 6u);
    EXPECT_NEAR(closures[0].transform.rot, 0.3 - 0.89, 1e-12);
    const ExperienceMap& em = m.map.experiences();
    for (std::uint32_t j : {10u, 11u, 12u, 13u, 14u, 35u}) EXPECT_TRUE(em.linked(40 + j, j)) << "B's " << j;
    for (std::uint32_t j : {0u, 4u, 20u, 30u, 31u}) EXPECT_FALSE(em.linked(40 + j, j)) << "B's " << j;
    for (std::uint32_t i = 0; i < em.link_count(); ++i) {
        EXPECT_EQ(em.link(i).id.robot, kMergeRobot);
        EXPECT_EQ(em.link(i).d, 0.0);
        EXPECT_EQ(em.link(i).dt, 0.0);
    }
    // Found again, the closure adds nothing and is not reported twice.
    EXPECT_EQ(add_closing_joins(m.map, c, MergeEvidenceParams{}, used, m.remap, closures), 0u);
    EXPECT_EQ(closures.size(), 1u);
}

TEST(MapClosures, MatchesThatTheMergesTransformExplainsAreNoClosure) {
    MergedForJoins m;
    std::vector<MergeCandidate> c;
    // Every match within the merge's tolerance (1 m, 15 degrees) of its
    // transform: the merge's own overlap, however long.
    for (std::uint32_t j = 0; j < 30; ++j) c.push_back(b_match(j, j, 5.0 + 0.03 * j, 0.3 + 0.008 * j));
    std::vector<MapClosure> closures;
    EXPECT_EQ(add_closing_joins(m.map, c, MergeEvidenceParams{}, c[4], m.remap, closures), 0u);
    EXPECT_TRUE(closures.empty());
    EXPECT_EQ(m.map.experiences().link_count(), 0u);
}

// A forward camera's view of a place B saw turned: with exp_join_view_turn
// the candidate carries the turn between the two robots' views (80 degrees over 40 columns of two
// pixels: 2 degrees a column), and the merge's joins face back by it.
TEST(MergeJoins, AJoinFacesBackByTheTurnBetweenTheTwoRobotsViews) {
    Params p = small_map(8, 8);
    p.lv.template_x_size = 40;
    p.lv.template_y_size = 6;
    p.lv.vt_shift_match = 4;
    p.lv.vt_step_match = 1;
    p.lv.vt_match_threshold = 0.05;
    p.vo.camera_fov_deg = 80.0;
    p.em.exp_join_view_turn = 1;
    LocalView lv(p.lv, 80, 12);
    const auto learn = [&](SharedMap& m, std::uint16_t robot, double turned_px) {
        lv.make_template(testing::smooth_scene(80, 12, turned_px).view());
        TemplateStore::Info info;
        info.mean = lv.current_mean();
        Experience e;
        e.id = GlobalId{robot, 0};
        e.template_index = m.templates().add(GlobalId{robot, 0}, lv.current(), info);
        m.add_experience(e);
    };
    SharedMap a(p), b(p);
    learn(a, 0, 0.0);
    learn(b, 1, 6.0);  // three columns further right: B faced 6 degrees further left
    MergeCandidate c;
    ASSERT_TRUE(experience_candidate(lv, a, b, 0, p, MergeEvidenceParams{}, c));
    constexpr double kDeg = 3.14159265358979323846 / 180.0;
    EXPECT_NEAR(c.forward_turn, 6.0 * kDeg, 0.5 * kDeg);
    // Off (the default), the join faces 0 as the thesis's does.
    Params off = p;
    off.em.exp_join_view_turn = 0;
    MergeCandidate c0;
    ASSERT_TRUE(experience_candidate(lv, a, b, 0, off, MergeEvidenceParams{}, c0));
    EXPECT_EQ(c0.forward_turn, 0.0);

    MergedForJoins m;
    std::vector<MergeCandidate> joins{b_match(0, 0, 5.0, 0.3), b_match(1, 1, 5.0, 0.3)};
    joins[1].forward_turn = 0.1;
    EXPECT_EQ(add_consistent_joins(m.map, joins, MergeEvidence(MergeEvidenceParams{}), joins[0], m.remap), 1u);
    const ExperienceMap& em = m.map.experiences();
    ASSERT_EQ(em.link_count(), 1u);
    EXPECT_EQ(em.link(0).from, 41u);  // B's experience 1
    EXPECT_EQ(em.link(0).to, 1u);     // A's experience of the view
    EXPECT_EQ(em.link(0).d, 0.0);
    EXPECT_NEAR(em.link(0).facing, -0.1, 1e-12);  // A's heading is B's, turned back
}

// View errors along a track that fall and rise as a V, e = 0.02 + 0.1 |x - x0|,
// sampled behind, at and ahead of the matched experience.
double v_error(double x, double x0) { return 0.02 + 0.1 * std::fabs(x - x0); }

TEST(MergeJoins, TheLeastOfAVThroughThreeViewErrorsIsWhereTheViewWasSeen) {
    double at = 99.0;
    for (double x0 : {0.13, -0.1, 0.0, 0.2}) {
        ASSERT_TRUE(view_error_minimum(-0.4, v_error(-0.4, x0), v_error(0.0, x0), 0.5, v_error(0.5, x0), at)) << x0;
        EXPECT_NEAR(at, x0, 1e-12);
    }
    // Past half the spacing the neighbour's view would have matched better:
    // kept at half the spacing.
    ASSERT_TRUE(view_error_minimum(-0.4, v_error(-0.4, 0.4), v_error(0.0, 0.4), 0.5, v_error(0.5, 0.4), at));
    EXPECT_NEAR(at, 0.25, 1e-12);
    ASSERT_TRUE(view_error_minimum(-0.4, v_error(-0.4, -0.3), v_error(0.0, -0.3), 0.5, v_error(0.5, -0.3), at));
    EXPECT_NEAR(at, -0.2, 1e-12);
    // No V: errors that do not fall towards the match, or a missing side.
    EXPECT_FALSE(view_error_minimum(-0.4, 0.03, 0.05, 0.5, 0.04, at));
    EXPECT_FALSE(view_error_minimum(-0.4, 0.05, 0.05, 0.5, 0.05, at));
    EXPECT_FALSE(view_error_minimum(0.0, 0.07, 0.03, 0.5, 0.06, at));
    EXPECT_FALSE(view_error_minimum(-0.4, 0.07, 0.03, 0.0, 0.06, at));
}

// One straight street both robots drove, its view a uniform grey that
// brightens along it (50 levels a metre): a view's error against a track's
// templates is then a V about where it was seen. Each robot's experiences
// stand at the street positions `s` (m), linked in order by its odometry, in
// its own map frame (the street at `origin`, heading `th`).
struct Street {
    Params p;
    LocalView lv;
    Street() : p(street_params()), lv(p.lv, 80, 12) {}
    static Params street_params() {
        Params p = small_map(8, 8);
        p.lv.template_x_size = 40;
        p.lv.template_y_size = 6;
        p.lv.vt_shift_match = 4;
        p.lv.vt_step_match = 1;
        return p;
    }
    SharedMap track(std::uint16_t robot, const std::vector<double>& s, double ox, double oy, double th) const {
        SharedMap m(p);
        for (std::uint32_t k = 0; k < s.size(); ++k) {
            const std::vector<std::uint8_t> pixels(240, static_cast<std::uint8_t>(40.0 + 50.0 * s[k]));
            Experience e;
            e.id = GlobalId{robot, k};
            e.x = ox + s[k] * std::cos(th);
            e.y = oy + s[k] * std::sin(th);
            e.th = th;
            e.template_index = m.templates().add(GlobalId{robot, k}, pixels.data(), TemplateStore::Info{});
            m.add_experience(e);
            if (k > 0) m.experiences().add_link(GlobalId{robot, k}, k - 1, k, LinkGeometry{s[k] - s[k - 1], 0.0, 0.0}, 1.0);
        }
        return m;
    }
};

TEST(MergeJoins, TheTwoRobotsViewsPlaceTheirExperiencesAlongTheTrack) {
    const Street street;
    // A learned the street's views at 0, 0.8 and 1.9 m; B, in a frame turned
    // and shifted from A's, at -0.6, 0.3, 1.2 and 2.1 m.
    const SharedMap a = street.track(0, {0.0, 0.8, 1.9}, 1.0, 2.0, 0.5);
    const SharedMap b = street.track(1, {-0.6, 0.3, 1.2, 2.1}, -3.0, 0.4, -1.0);
    // B's 1.2 m is 0.4 m ahead of A's 0.8 m: both tracks have a neighbour
    // either side, and both robots' estimates say so.
    EXPECT_NEAR(along_track_offset(street.lv, a, 1, b, 2), 0.4, 1e-6);
    // B's 0.3 m is 0.5 m behind A's 0.8 m, further than half of either
    // track's spacing there: A's estimate is kept at -0.4 m (its neighbour
    // behind is 0.8 m off), B's at -0.45 m (0.9 m).
    EXPECT_NEAR(along_track_offset(street.lv, a, 1, b, 1), -0.425, 1e-6);
    // A's 0 m is the start of its track: B's track alone places B's 0.3 m.
    EXPECT_NEAR(along_track_offset(street.lv, a, 0, b, 1), 0.3, 1e-6);
    // Neither robot has a neighbour either side: nothing to go by.
    EXPECT_EQ(along_track_offset(street.lv, a, 0, b, 0), 0.0);
    EXPECT_EQ(along_track_offset(street.lv, a, 2, b, 3), 0.0);

    // A merged map's joins are no track: a third robot's experience joined
    // to A's 0.8 m, 0.1 m ahead of it (as B's 1.2 m view would place it), is
    // not A's neighbour, and A's estimate stays its own track's.
    SharedMap joined = street.track(0, {0.0, 0.8, 1.9}, 1.0, 2.0, 0.5);
    const std::vector<std::uint8_t> pixels(240, static_cast<std::uint8_t>(40.0 + 50.0 * 1.2));
    Experience c;
    c.id = GlobalId{2, 0};
    c.x = 1.0 + 0.9 * std::cos(0.5);
    c.y = 2.0 + 0.9 * std::sin(0.5);
    c.th = 0.5;
    c.template_index = joined.templates().add(GlobalId{2, 0}, pixels.data(), TemplateStore::Info{});
    const std::uint32_t ci = joined.add_experience(c);
    joined.experiences().add_link(GlobalId{2, 0}, 1, ci, LinkGeometry{0.1, 0.0, 0.0}, 0.0);
    EXPECT_NEAR(along_track_offset(street.lv, joined, 1, b, 2), 0.4, 1e-6);
}

TEST(MergeJoins, AJoinSpansTheViewsOffsetAlongTheTrackWhereOnAndOnlyThen) {
    const Street street;
    const SharedMap a = street.track(0, {0.0, 0.8, 1.9}, 1.0, 2.0, 0.5);
    const SharedMap b = street.track(1, {-0.6, 0.3, 1.2, 2.1}, -3.0, 0.4, -1.0);
    Params p = street.p;
    p.lv.vt_match_threshold = 0.5;  // every view of the street matches
    MergeCandidate c;
    ASSERT_TRUE(experience_candidate(street.lv, a, b, 2, p, MergeEvidenceParams{}, c));
    ASSERT_EQ(c.peer_template, 1u);  // B's 1.2 m looks most like A's 0.8 m
    EXPECT_NEAR(c.along, 0.4, 1e-6);
    p.em.exp_join_along_track = 0;
    MergeCandidate c0;
    ASSERT_TRUE(experience_candidate(street.lv, a, b, 2, p, MergeEvidenceParams{}, c0));
    EXPECT_EQ(c0.along, 0.0);

    // The join: A's experience (pose a, facing 0.7) lies `along` behind B's
    // along A's heading, B facing forward_turn further round. Its geometry is
    // the true relative pose of the two, for either sign of `along`.
    for (double along : {0.4, -0.25}) {
        MergedForJoins m;
        std::vector<MergeCandidate> joins{b_match(0, 0, 5.0, 0.3), b_match(1, 1, 5.0, 0.3)};
        joins[1].along = along;
        joins[1].forward_turn = 0.1;
        ASSERT_EQ(add_consistent_joins(m.map, joins, MergeEvidence(MergeEvidenceParams{}), joins[0], m.remap), 1u);
        const Link& l = m.map.experiences().link(0);
        const double ax = 2.0, ay = -1.0, ath = 0.7;
        const LinkGeometry truth = ExperienceMap::geometry(ax + along * std::cos(ath), ay + along * std::sin(ath),
                                                           ath + 0.1, ax, ay, ath);
        EXPECT_NEAR(l.d, std::fabs(along), 1e-12) << along;
        EXPECT_NEAR(l.d, truth.d, 1e-12) << along;
        EXPECT_NEAR(std::cos(l.heading - truth.heading), 1.0, 1e-12) << along;
        EXPECT_NEAR(l.facing, truth.facing, 1e-12) << along;
        EXPECT_EQ(l.dt, 0.0);
        EXPECT_TRUE(is_join(m.map.experiences(), l));  // still a join: it takes no time
    }
}

}  // namespace
}  // namespace ratslam
