// After a merge the robot goes on meeting places its peers learned. Where its
// pose cells agree with the peer's experience there, RatSLAM closes the loop
// itself (Robot::choose_action); where they have drifted apart it makes a new
// experience beside the peer's, and the two parts of the map stay apart. The
// merge joins only the places both robots had seen when it was made
// (add_consistent_joins, add_closing_joins), so a meeting that comes later
// (roads: B's first road, which A drives at the end of its recording) was
// never joined.
//
// MapMeetings finds those meetings frame by frame, by the merge's own rules:
//   * The robot is at its own experience of the frame's view, and a peer
//     learned that view (its experience where it learned the template), not
//     linked to ours: a meeting.
//   * It waits, as a switch onto a known experience does (exp_settle_frames,
//     exp_settle_patience_frames), for the frame its view matches best: the
//     robot is at the peer's place then, and the join carries its motion
//     since its own experience.
//   * Where the map already has the peer's experience where the robot sees
//     it (within the evidence's max_translation and max_rotation), the maps
//     agree: the two experiences are joined, as a merge joins the matches
//     that agree with its transform.
//   * Otherwise the peer's place is off where the map has the robot. One
//     such match is no evidence (it may be an alias); a run of min_matches
//     distinct views whose transforms agree, as for a merge, is a loop closure
//     between the maps: every recent meeting that agrees with it is joined,
//     and so are later ones that agree with it.
// No view that either robot saw at more than one place (ambiguous_spread)
// and none the compasses disagree on counts. Fixed memory, no allocation.
#pragma once

#include <array>
#include <cstdint>
#include <utility>
#include <vector>

#include "ratslam/engine.hpp"
#include "ratslam/merge_evidence.hpp"

namespace ratslam {

struct MeetingCounters {
    std::uint32_t joins = 0;          // links joining a peer's experience to ours
    std::uint32_t closing_joins = 0;  // of joins, those of closures (off where the map had the robot)
    std::uint32_t closures = 0;       // runs of meetings that were enough and added a join
    std::uint32_t refused = 0;        // joins the link arena had no room for
};

class MapMeetings {
public:
    explicit MapMeetings(const MergeEvidenceParams& params);

    // After the robot's frame `r` (Robot::process on its merged map). Adds the
    // joins as the robot's own links (so they travel to its peers); returns
    // how many. Bounded work: the frame template's experience list.
    std::uint32_t observe(Robot& robot, const FrameResult& r);
    // At a merge: a place both robots had seen, as the merge matched it (our
    // experience and the peer's, both in the merged map). Those the merge did
    // not join may be the start of a meeting that the robot's next frames
    // complete. Give them oldest of ours first. Returns the joins added.
    std::uint32_t add_merge_match(Robot& robot, std::uint32_t own_experience, std::uint32_t peer_experience);
    // The same for all of a merge's matches (pairs of ours and the peer's, in
    // any order; kNone skipped): sorts them. Off the per-frame path.
    using MergeMatch = std::pair<std::uint32_t, std::uint32_t>;
    std::uint32_t add_merge_matches(Robot& robot, std::vector<MergeMatch>& matches);
    // No frame is coming (the recording is over): a meeting still waiting for
    // a better frame settles on its best so far. Returns the joins added.
    std::uint32_t finish(Robot& robot) { return settle(robot); }
    const MeetingCounters& counters() const { return counters_; }

private:
    // A run's rule counts distinct views and gaps; here a view is our
    // experience's template and a gap is counted in our experiences (the
    // robot's views mostly match its own fresh templates between meetings).
    struct Meeting {
        // own_experience = ours, frame = its sequence number; peer_template =
        // the peer's experience's template (the view that counts).
        MergeCandidate match;
        std::uint32_t peer_experience = kNone;
        LinkGeometry link;     // ours -> the peer's, as the view places it
        bool agrees_with_map = false;
    };
    // Known: the robot's experience is joined to the peer's already, or the
    // meeting agrees with the map and is no run's news.
    enum class Found { None, Known, Meeting };
    Found find(const Robot& robot, const FrameResult& r, Meeting& m) const;
    std::uint32_t learned_at(const SharedMap& map, std::uint32_t templ, std::uint16_t robot) const;
    std::uint32_t consider(Robot& robot, const Meeting& m);
    // A meeting waits for the frame its view matches best: a forward camera
    // sees a place's view from well short of it, and the robot made its
    // experience of the view at the first frame that matched. The join then
    // carries the robot's motion since that experience up to the best frame
    // (lab, fleet: B's experience of A's start, made 0.68 to 0.88 m short of
    // it, was joined to it at zero length on 3 of 24 seeds). With
    // exp_settle_frames 0 a meeting is considered at its first frame, as
    // before. Returns the joins added (by the meeting that stopped waiting).
    std::uint32_t wait_or_settle(Robot& robot, Found found, const Meeting& m);
    std::uint32_t settle(Robot& robot);
    static bool same_pair(const Meeting& a, const Meeting& b);
    bool join(Robot& robot, const Meeting& m, bool closing);
    bool explained(const MergeTransform& g) const;

    // The newest N items, the oldest overwritten.
    template <typename T, std::size_t N>
    struct Newest {
        std::array<T, N> items{};
        std::size_t count = 0, next = 0;
        void push(const T& item) {
            items[next] = item;
            next = (next + 1) % N;
            if (count < N) ++count;
        }
    };

    struct Waiting {
        Meeting best;  // at the frame its view matched best so far
        std::uint32_t frames = 0, frames_since_best = 0;
        bool active = false;
    };
    Waiting waiting_;
    // The meeting settled last (while the robot's frames still find it, no
    // new meeting).
    Meeting settled_;
    MergeEvidence run_;
    // Meetings kept for a run that becomes enough (it may have gaps of
    // max_gap_frames between its min_matches views), and closures kept to
    // recognise their later meetings.
    Newest<Meeting, 64> recent_;
    Newest<MergeTransform, 8> closures_;
    MeetingCounters counters_;
};

}  // namespace ratslam
