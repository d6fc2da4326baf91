// One robot of a fleet mapping at the same time as its peers (brain-to-brain
// mapping with simultaneous robots, beyond the thesis' sequential sessions).
//
// The robot maps in its own frame with its own pose cells, always. What it
// learns from a peer arrives only as deltas (delta.hpp):
//   * Until it has merged a peer, it keeps that peer's deltas in a replica of
//     the peer's structure, in the peer's frame, and matches its own views
//     against the replica's templates each frame (MergeEvidence: a run of
//     consistent matches, never one).
//   * When the evidence is enough, it merges the replica into its own map
//     (merge_into with its own map as the base, so its pose cells and frame
//     do not move) and publishes the merge. From then on the peer's deltas go
//     straight into its own map through the merge's (f, g).
//   * A peer's published merge places robots without evidence of one's own:
//     a peer that merged us (its transform inverted), or a robot that a peer
//     we hold merged (the transforms composed).
// Links that name experiences not held yet wait in a bounded queue and are
// applied once both ends are there; so a link of B's that closes a loop onto
// A's experiences corrects A's part of every map that holds both.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "ratslam/delta.hpp"
#include "ratslam/engine.hpp"
#include "ratslam/local_view.hpp"
#include "ratslam/map_meetings.hpp"
#include "ratslam/merge.hpp"
#include "ratslam/merge_evidence.hpp"

namespace ratslam {

struct FleetParams {
    MergeEvidenceParams evidence;
    std::uint32_t max_peers = 8;        // peers beyond this are ignored (counted)
    std::uint32_t max_pending = 20000;  // deltas waiting for what they refer to
    // Beyond the thesis: a run of evidence that is enough must still stand
    // while the robot travels this far (m) before the merge is made.
    // Disagreeing matches meanwhile (beyond confirm_max_disagreeing), or a
    // view of the run that the peer's growing map shows at a second place,
    // cancel it. While maps are young
    // a repeated place looks unique; this gives the repetition time to show.
    double confirm_m = 5.0;
    // The same where every match of the run and of its confirmation was
    // checked by both robots' compasses (MergeCandidate::compass_checked): an
    // alias at another heading is refused match by match, so the run need not
    // wait as long for the repetition to show. `aliased` seeds 1 to 48: no
    // false merge at 2 m (5 true ones); `roads` merges A..E at 2 m, never at 5.
    double confirm_compass_m = 2.0;
    // Meanwhile, matches that disagree with the run's transform cancel it
    // once they are more than this share of those that agree (0: the first
    // disagreeing match cancels).
    double confirm_max_disagreeing = 0.1;
    // The run must keep being seen: travelling this far (m), and for more
    // than the evidence's max_gap_frames, without a match that agrees with it
    // cancels it. Silence is no evidence: in a world of repeated places a
    // false run goes quiet where the places differ.
    double confirm_gap_m = 1.0;
    // This many distinct views in a row that agree among themselves but not
    // with the run are a second place the run's views could be: they cancel
    // it, and carry on as a run of their own (0: off).
    std::uint32_t confirm_rival_views = 2;
    // At rest (idle(): the daemon calls it once its recording is over, the
    // fleet tool also while the other recordings play; and every frame of a
    // robot whose odometry has not moved it for a second, its camera still
    // running), a peer still unmerged is looked for in the maps themselves:
    // each of the peer's experiences is matched against our templates, in
    // the order the peer made them, by the offline merge's rule (`evidence`:
    // min_matches distinct views whose g agree, no ambiguous view, compasses
    // agreeing), this many per tick or still frame (0: off). Where the robots
    // shared a stretch that one drove before the other had learned it,
    // neither robot's live views meet the other's templates for confirm_m of
    // travel (roads: 12 of 24 seeds unmerged). Each is one match as a
    // frame's against the whole template store, so the budget bounds the
    // tick's time.
    std::uint32_t look_back_per_tick = 4;
    // Each frame the robot's view is matched against the templates of every
    // unmerged peer, for evidence: with max_peers peers of vt_max_templates
    // each, eight times its own match against a full store. At most this many
    // peer templates a frame (0: no limit): peers take turns, each frame
    // matching as many as fit, starting where the last frame stopped, and at
    // least one, however large. A peer waiting its turn misses nothing: its
    // run's gaps (max_gap_frames) count only the frames it was matched in, and
    // a confirming run counts all the travel. The default is the template
    // limit's default: the peers' evidence costs a frame at most what the
    // robot's own match does.
    std::uint32_t evidence_templates_per_frame = 20000;
};

struct FleetMerge {
    std::uint16_t peer = 0;
    std::uint16_t via = 0;          // whose merge event placed it (== own id: own evidence)
    std::uint64_t frame = 0;        // own frame count when it happened
    double t = 0.0;
    std::uint32_t evidence = 0;     // consistent matches (own evidence only)
    // Own evidence found at rest in the peer's map (FleetParams::look_back_per_tick),
    // not in the robot's live views.
    bool at_rest = false;
    std::uint32_t joins = 0;        // links joining the maps
    // Of `joins`, those where the peer's map met ours again after drifting,
    // off the merge's transform: a loop closure between the maps
    // (add_closing_joins).
    std::uint32_t closing_joins = 0;
    // The peer's experiences that match our templates where the merge puts
    // them, and those that match elsewhere (a sign of repeated places).
    std::uint32_t overlap_agreeing = 0, overlap_disagreeing = 0;
    MergeTransform transform;       // peer frame -> own frame
    double x = 0.0, y = 0.0;        // own map position of the matched experience
    // The matched experiences (ours, or the robot's we hold that the event
    // named, and the peer's) and when they were made: where the paths met.
    GlobalId own_experience, peer_experience;
    double own_experience_t = 0.0, peer_experience_t = 0.0;
};

// What a fleet robot keeps across a restart besides its map (saved in its map
// file, format 4): which peers it merged and through which transform, the
// peers' templates a merge mapped onto its own, its merge records, and the
// merge events it made (published again after a restart, since the exchange
// does not keep them). A peer not merged yet is not in it: its deltas come
// again and it merges again.
struct FleetState {
    struct MergedPeer {
        std::uint16_t robot = 0;
        MergeTransform to_own;  // peer frames -> own frames
    };
    struct Twin {
        GlobalId theirs, ours;
    };
    std::vector<MergedPeer> merged;
    std::vector<Twin> twins;
    std::vector<FleetMerge> merges;
    std::vector<MergeDelta> own_events;
    std::uint32_t next_merge_seq = 0;
};

struct FleetCounters {
    std::uint64_t applied = 0, duplicates = 0, pending = 0, full = 0, invalid = 0;
    std::uint64_t pending_dropped = 0;  // the pending queue was full
    std::uint64_t peers_refused = 0;    // deltas from a peer beyond max_peers
    // Matches that were no evidence because the robots' compasses said they
    // faced different ways (MergeEvidenceParams::compass_tolerance).
    std::uint64_t compass_disagreeing = 0;
    // Frames an unmerged peer waited its turn (evidence_templates_per_frame).
    std::uint64_t evidence_deferred = 0;
    // Runs of evidence that did not stand (confirm_m), by why:
    std::uint64_t cancelled_disagreeing = 0;  // more disagreeing matches than confirm_max_disagreeing allows
    std::uint64_t cancelled_rival = 0;        // confirm_rival_views agreed on another place
    std::uint64_t cancelled_unseen = 0;       // confirm_gap_m without an agreeing match
    std::uint64_t cancelled_ambiguous = 0;    // the peer's map showed a view of the run at a second place
    std::uint64_t solves_at_rest = 0;         // the map solved by least squares (idle, solve_if_at_rest)
    std::uint64_t merges_cancelled() const {
        return cancelled_disagreeing + cancelled_rival + cancelled_unseen + cancelled_ambiguous;
    }
};

class FleetMember;

// Told of each merge as it is made, with the robot's map just before and just
// after it: for figures of the merge step by step (`ratslam fleet` keeps both
// maps). A merge is a rare event, off the per-frame budget; the daemon sets
// no observer.
class MergeObserver {
public:
    virtual ~MergeObserver() = default;
    virtual void before_merge(const FleetMember& member) = 0;
    virtual void after_merge(const FleetMember& member, const FleetMerge& merge) = 0;
};

class FleetMember {
public:
    FleetMember(const Params& params, std::uint16_t robot_id, int image_width, int image_height,
                const FleetParams& fleet);
    FleetMember(const FleetMember&) = delete;
    FleetMember& operator=(const FleetMember&) = delete;
    ~FleetMember();

    // One camera frame: the robot's own update, then the merge evidence
    // against the peers not merged yet, in turn within
    // FleetParams::evidence_templates_per_frame (and the merge when it is enough);
    // standing still, the look back at rest (FleetParams::look_back_per_tick).
    FrameResult process(const ImageView& image, double t, const Odometry* wheel);
    // The same in two halves, for a caller that runs the engine itself (the
    // daemon's frame loop): engine().process(...), then observe(its result).
    void observe(const FrameResult& r);
    Engine& engine() { return engine_; }

    // A moment without a camera frame (the robot stands still, or its
    // recording is over): the map still relaxes, so what peers sent settles
    // in: whole passes up to a frame's budget (exp_relax_max_updates; at
    // least exp_loops passes), until the map is settled
    // (ExperienceMap::settled); then, with exp_solve_at_rest, the map is
    // solved by least squares on the next call (solve_at_rest: it allocates,
    // off the per-frame path), then nothing until something changes the map.
    // Meanwhile it looks for unmerged peers in their maps
    // (FleetParams::look_back_per_tick), and merges one found there. Returns
    // the link updates (a solve: its steps x links).
    std::uint64_t idle();
    // Between frames: the robot's Robot::solve_if_at_rest (the daemon and the
    // fleet tool call it after each frame), counted in solves_at_rest.
    PoseGraphResult solve_if_at_rest();
    // The map is solved (with exp_solve_at_rest; without, settled) and no
    // peer's map is left to look through.
    bool settled() const {
        const ExperienceMap& em = map().experiences();
        const bool done = em.solved() || (em.settled() && (solved_at_rest_ || params_.em.exp_solve_at_rest == 0));
        return done && !looking_back();
    }
    // An unmerged peer's map is still to be looked through (or again: the
    // robot learned a template since).
    bool looking_back() const;

    // Appends what this robot created since the last call, merge events last.
    // Template deltas point into this robot's map until its next frame.
    void publish(std::vector<Delta>& out);
    // A peer's delta (its own items; the robot's own echo is ignored).
    void receive(const Delta& d);

    std::uint16_t id() const { return engine_.robot().id(); }
    Robot& robot() { return engine_.robot(); }
    const Robot& robot() const { return engine_.robot(); }
    const SharedMap& map() const { return engine_.map(); }
    bool merged_with(std::uint16_t peer) const;
    const std::vector<FleetMerge>& merges() const { return merges_; }

    // The state to save with the map (FleetState), and to take back after a
    // restart once the map is restored (decode_map): merged peers' deltas then
    // go straight into the map again, and this robot's merge events are
    // published again. False, with `error` naming what, when the state does
    // not fit this robot (a peer that is this robot, more peers than
    // max_peers, transforms of other pose-cell dimensions, twins the map does
    // not hold, events not this robot's); nothing is changed then. Call it on
    // a member that has heard no peer yet. Allocates; off the per-frame path.
    FleetState saved_state() const;
    bool restore_state(const FleetState& state, std::string& error);
    const FleetCounters& counters() const { return counters_; }
    // nullptr: none (the default). Not owned; must outlive its use here.
    void set_merge_observer(MergeObserver* observer) { observer_ = observer; }
    std::uint32_t rejected_matches() const;  // matches that broke a run of evidence
    // Joins found after a merge, where this robot met a peer's places again.
    const MeetingCounters& meetings() const { return meetings_.counters(); }

private:
    struct Peer;
    Peer* peer(std::uint16_t robot, bool create);
    ApplyStatus apply(Peer& p, const Delta& d);
    void keep_pending(const Delta& d);
    void retry_pending(std::size_t budget);
    // The frame's evidence against the unmerged peers whose turn it is.
    void gather_evidence_in_turn(const FrameResult& r);
    void gather_evidence(Peer& p, const FrameResult& r);
    // At rest: up to look_back_per_tick of unmerged peers' experiences
    // matched against our templates; merges where a run is enough.
    void look_back();
    bool look_back_at(Peer& p, std::uint32_t& budget);
    void start_confirming(Peer& p);
    void confirm_match(Peer& p, const MergeCandidate& c);
    bool rival_stands(const Peer& p) const;
    // Ends a confirming run, counting why (`why`: one of counters_.cancelled_*);
    // cancel_candidate also drops the evidence.
    void stop_confirming(Peer& p, std::uint64_t& why);
    void cancel_candidate(Peer& p, std::uint64_t& why);
    // Does the current view match templates of `map` learned at places
    // further apart than `spread`?
    bool view_is_ambiguous(const SharedMap& map, float threshold, double spread);
    bool merge_peer(Peer& p, std::uint32_t own_template, std::uint32_t own_experience, std::uint32_t peer_template,
                    std::uint32_t peer_experience, const MergeTransform& t, std::uint16_t via, std::uint32_t evidence,
                    bool at_rest);
    bool try_merge_event(const MergeDelta& m);  // false: neither robot is held yet
    static std::uint32_t template_of(const SharedMap& map, GlobalId templ, std::uint32_t experience);
    void handle_merge_event(const MergeDelta& m);
    void retry_events();
    void rename_joins(std::uint32_t first_link);
    // Our template a merge mapped the peer's `templ` onto, or nullptr.
    const GlobalId* twin_of(GlobalId templ) const;

    Params params_;
    FleetParams fleet_;
    Engine engine_;
    LocalView matcher_;  // matches a replica's experiences against our templates when merging
    MapMeetings meetings_;
    std::vector<std::unique_ptr<Peer>> peers_;
    std::vector<std::uint32_t> similar_;     // matches_within's output (sized at start)
    std::vector<Delta> pending_;             // link and experience deltas waiting (reserved)
    std::vector<MergeDelta> pending_events_; // merge events neither of whose robots we hold yet
    std::vector<FleetMerge> merges_;
    using Twin = FleetState::Twin;
    std::vector<Twin> twins_;  // peers' templates a merge mapped onto ours
    std::vector<MergeDelta> own_events_;          // every merge event this robot made
    std::vector<MergeDelta> unpublished_merges_;
    std::size_t retry_cursor_ = 0;
    DeltaCursor cursor_;
    std::uint32_t next_merge_seq_ = 0;
    std::uint64_t frame_ = 0;
    std::size_t evidence_turn_ = 0;  // the peer the next frame's evidence starts with
    bool solved_at_rest_ = false;  // idle() tried to solve the settled map since it last changed
    double t_ = 0.0;
    FleetCounters counters_;
    MergeObserver* observer_ = nullptr;
};

}  // namespace ratslam
