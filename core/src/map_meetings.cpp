#include "ratslam/map_meetings.hpp"

#include <algorithm>
#include <cmath>

namespace ratslam {

namespace {

bool within(const MergeEvidenceParams& p, const Experience& e, const MapPose& seen) {
    return std::hypot(e.x - seen.x, e.y - seen.y) <= p.max_translation &&
           std::fabs(wrap_angle(e.th - seen.th)) <= p.max_rotation;
}

}  // namespace

MapMeetings::MapMeetings(const MergeEvidenceParams& params) : run_(params) {}

// The experience where a peer learned template `templ` (kNone: this robot
// learned it, its learner has no experience of it, or the view is ambiguous:
// a view that either side, this robot or its peers together, saw at two
// places is no evidence of where). Only there is the view's place: any
// other experience of a template (another robot's, or its learner's on a
// later visit) was made at the first frame its view matched, and a forward
// camera sees a place's view from well short of it (lab: B's experience of
// A's start made 0.7 to 0.9 m short of it). Walks the template's experience
// list.
std::uint32_t MapMeetings::learned_at(const SharedMap& map, std::uint32_t templ, std::uint16_t robot) const {
    const ExperienceMap& em = map.experiences();
    const std::uint16_t learner = map.templates().info(templ).id.robot;
    if (learner == robot) return kNone;
    const double spread = run_.params().ambiguous_spread;
    const Experience* own_first = nullptr;
    const Experience* peer_first = nullptr;
    std::uint32_t learned = kNone;
    for (std::uint32_t e = map.templates().info(templ).first_experience; e != kNone;
         e = em.experience(e).next_same_template) {
        const Experience& x = em.experience(e);
        const bool own = x.id.robot == robot;
        const Experience*& first = own ? own_first : peer_first;
        if (first == nullptr) first = &x;
        else if (spread > 0.0 && std::hypot(x.x - first->x, x.y - first->y) > spread) return kNone;
        if (learned == kNone && x.id.robot == learner) learned = e;
    }
    return learned;
}

MapMeetings::Found MapMeetings::find(const Robot& robot, const FrameResult& r, Meeting& m) const {
    const SharedMap& map = robot.map();
    const ExperienceMap& em = map.experiences();
    if (r.view.index == kNone || r.experience == kNone || robot.relative_pose().experience != r.experience)
        return Found::None;
    const Experience& ours = em.experience(r.experience);
    if (ours.template_index != r.view.index || ours.id.robot != robot.id()) return Found::None;
    const MergeEvidenceParams& p = run_.params();
    // The frame's view, when a peer saw it too; else the peer's view this
    // one matches best: under another robot's lighting the robot's own fresh
    // template matches its view better than a peer's of the same place does.
    ViewMatch view = r.view;
    std::uint32_t learned = learned_at(map, view.index, robot.id());
    bool peers_view = false;
    if (learned == kNone) {
        peers_view = true;
        view = robot.local_view().match_others(map.templates(), robot.id());
        if (!peer_view_matches(view, robot.params().lv)) return Found::None;
        learned = learned_at(map, view.index, robot.id());
    }
    if (learned == kNone) return Found::None;
    if (em.linked(r.experience, learned)) return Found::Known;
    // Seen facing another way than the view's learner: a scene that only looks alike.
    const float learner_compass = map.templates().info(view.index).compass;
    if (!compass_agrees(learner_compass, r.odometry.compass, view.relative_heading, p.compass_tolerance))
        return Found::None;

    const Experience& theirs = em.experience(learned);
    const MapPose seen = matched_view_pose(robot.map_pose(), view.relative_heading);
    m.peer_experience = learned;
    MergeCandidate& c = m.match;
    c = MergeCandidate{};
    c.frame = ours.id.seq;
    c.peer_template = view.index;
    c.own_template = ours.template_index;
    c.own_experience = r.experience;
    c.error = view.error;
    c.relative_heading = view.relative_heading;
    // g takes the peer's experience onto where the robot sees its view.
    c.transform = identity_transform(robot.params().pc.pc_dim_xy, robot.params().pc.pc_dim_th);
    map_transform(pose_of(theirs), seen, c.transform);
    c.seen = c.transform;
    m.agrees_with_map = within(p, theirs, seen);
    // A peer's view that matches less well than our own template is evidence
    // enough for a run, but too loose a match to join on by itself where the
    // map agrees (lab over 24 seeds: A's part corrected on 3 seeds, not 16).
    if (peers_view && m.agrees_with_map) return Found::Known;
    // The join says the same: from our experience, the robot's motion since
    // it, turned back by the view's heading (a panoramic match's relative
    // heading, a forward camera's turn), is the peer's experience.
    const RelativePose here = robot.relative_pose();
    double turn = view.relative_heading;
    if (robot.params().em.exp_join_view_turn != 0)
        turn += robot.local_view().forward_turn(robot.local_view().current(), map.templates().pixels(view.index), view,
                                                robot.params().vo.camera_fov_deg);
    m.link = LinkGeometry{std::hypot(here.dx, here.dy), std::atan2(here.dy, here.dx), wrap_angle(here.dth - turn)};
    return Found::Meeting;
}

bool MapMeetings::join(Robot& robot, const Meeting& m, bool closing) {
    if (robot.map().experiences().linked(m.match.own_experience, m.peer_experience)) return false;
    if (!robot.add_join(m.match.own_experience, m.peer_experience, m.link)) {
        ++counters_.refused;
        return false;
    }
    ++counters_.joins;
    if (closing) ++counters_.closing_joins;
    return true;
}

bool MapMeetings::explained(const MergeTransform& g) const {
    for (std::size_t i = 0; i < closures_.count; ++i)
        if (run_.agree(closures_.items[i], g)) return true;
    return false;
}

std::uint32_t MapMeetings::consider(Robot& robot, const Meeting& m) {
    // The maps agree here, or a closure found before explains the meeting.
    if (m.agrees_with_map) return join(robot, m, false) ? 1 : 0;
    if (explained(m.match.seen)) return join(robot, m, true) ? 1 : 0;
    recent_.push(m);
    if (!run_.add(m.match)) return 0;
    // A run of meetings that agree among themselves: a loop closure between
    // the maps. Join it, and what else agrees with it.
    const MergeTransform g = run_.latest().seen;
    run_.reset();
    closures_.push(g);
    std::uint32_t added = 0;
    for (std::size_t i = 0; i < recent_.count; ++i)
        if (run_.agree(g, recent_.items[i].match.seen) && join(robot, recent_.items[i], true)) ++added;
    // A run of meetings the merge had joined already is the merge's own
    // closure, found again: kept to explain later meetings, not counted.
    if (added > 0) ++counters_.closures;
    return added;
}

bool MapMeetings::same_pair(const Meeting& a, const Meeting& b) {
    return a.match.own_experience == b.match.own_experience && a.peer_experience == b.peer_experience;
}

std::uint32_t MapMeetings::settle(Robot& robot) {
    if (!waiting_.active) return 0;
    waiting_.active = false;
    settled_ = waiting_.best;
    return consider(robot, waiting_.best);
}

std::uint32_t MapMeetings::wait_or_settle(Robot& robot, Found found, const Meeting& m) {
    const ExperienceMapParams& em = robot.params().em;
    const bool meeting = found == Found::Meeting;
    if (waiting_.active && meeting && same_pair(m, waiting_.best)) {
        ++waiting_.frames;
        if (m.match.error < waiting_.best.match.error) {
            waiting_.best = m;
            waiting_.frames_since_best = 0;
        } else {
            ++waiting_.frames_since_best;
        }
        const bool done = waiting_.frames >= static_cast<std::uint32_t>(em.exp_settle_frames) ||
                          waiting_.frames_since_best >= static_cast<std::uint32_t>(em.exp_settle_patience_frames);
        return done ? settle(robot) : 0;
    }
    // The robot has left the waiting meeting's place or view: its best frame
    // so far is the one.
    const std::uint32_t added = settle(robot);
    if (!meeting) {
        settled_ = Meeting{};
        return added;
    }
    if (same_pair(m, settled_)) return added;  // the settled meeting's later frames
    settled_ = Meeting{};
    if (em.exp_settle_frames <= 0) return added + consider(robot, m);
    waiting_ = Waiting{m, 0, 0, true};
    return added;
}

std::uint32_t MapMeetings::observe(Robot& robot, const FrameResult& r) {
    Meeting m;
    const Found found = find(robot, r, m);
    const std::uint32_t added = wait_or_settle(robot, found, m);
    if (found == Found::None && r.experience != kNone)
        run_.miss(robot.map().experiences().experience(r.experience).id.seq);
    return added;
}

std::uint32_t MapMeetings::add_merge_match(Robot& robot, std::uint32_t own_experience, std::uint32_t peer_experience) {
    const std::uint32_t settled = settle(robot);
    const ExperienceMap& em = robot.map().experiences();
    if (own_experience >= em.size() || peer_experience >= em.size() || own_experience == peer_experience)
        return settled;
    const Experience& ours = em.experience(own_experience);
    if (ours.id.robot != robot.id()) return settled;
    Meeting m;
    m.peer_experience = peer_experience;
    MergeCandidate& c = m.match;
    c.frame = ours.id.seq;
    c.peer_template = em.experience(peer_experience).template_index;
    c.own_template = ours.template_index;
    c.own_experience = own_experience;
    // The merge's joins are zero-length (eq. 3.23): its match says the two
    // experiences are one place.
    c.transform = identity_transform(robot.params().pc.pc_dim_xy, robot.params().pc.pc_dim_th);
    map_transform(em.experience(peer_experience), ours, c.transform);
    c.seen = c.transform;
    m.link = LinkGeometry{0.0, 0.0, 0.0};
    m.agrees_with_map = within(run_.params(), em.experience(peer_experience), pose_of(ours));
    run_.miss(c.frame);
    return settled + consider(robot, m);
}

std::uint32_t MapMeetings::add_merge_matches(Robot& robot, std::vector<MergeMatch>& matches) {
    std::sort(matches.begin(), matches.end());
    std::uint32_t added = 0;
    for (const MergeMatch& m : matches)
        if (m.first != kNone && m.second != kNone) added += add_merge_match(robot, m.first, m.second);
    return added;
}

}  // namespace ratslam
