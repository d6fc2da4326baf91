// When to merge two robots' maps: never on one match. A merge needs a run of
// matches of distinct views whose map transforms g agree (a geometric
// consistency check); until then the peer stays in its own frame.
#pragma once

#include <cstdint>
#include <vector>

#include "ratslam/angles.hpp"
#include "ratslam/engine.hpp"
#include "ratslam/merge.hpp"

namespace ratslam {

struct MergeEvidenceParams {
    int min_matches = 5;             // distinct matched views needed
    int max_gap_frames = 10;         // frames without a match that still continue a run
    double max_translation = 1.0;    // m: g of every match within this of the run's first
    double max_rotation = 0.26;      // rad (15 degrees)
    // A template whose experiences lie further apart than this (m, in its
    // map) was seen at more than one place: a match on it says nothing about
    // where the robots are, so it is no evidence (0 = every template counts).
    double ambiguous_spread = 2.0;
    // Beyond the thesis: where both robots have a compass, a match of views
    // seen facing headings further apart than this (rad; the view's relative
    // heading taken off for a panoramic camera) is no evidence: the two
    // robots faced different ways, so the scenes only look alike (`aliased`:
    // every false merge with --confirm-m 2 or 3 was of views 90 to 180
    // degrees apart). 0 = no check. A compass indoors is off by tens of
    // degrees near steel: the default leaves that room.
    double compass_tolerance = 0.785;  // 45 degrees
};

// Does a view's best match against a peer's templates count when merging?
// Held to vt_peer_match_threshold (else vt_match_threshold): another camera's
// light raises every error of the peer's templates.
inline bool peer_view_matches(const ViewMatch& m, const LocalViewParams& lv) {
    return m.index != kNone && m.error <= static_cast<float>(peer_match_threshold(lv));
}

// compass_tolerance from degrees (--compass-deg, [fleet] merge_compass_deg).
inline double compass_tolerance_from_deg(double deg) { return deg * kPi / 180.0; }

// Do the compass headings of two robots' views agree? `peer_compass` is the
// heading of the robot that learned the matched template when it learned it,
// `own_compass` the matching robot's when it saw its view, and
// `relative_heading` the view's heading minus the template's (panoramic). True
// if either heading is unknown (NaN) or `tolerance` is 0.
bool compass_agrees(float peer_compass, double own_compass, float relative_heading, double tolerance);

// A robot's view, seen facing `compass` (NaN: no compass), matched the peer's
// template learned facing `peer_compass` (at `peer_relative` heading) and its
// own template learned facing `own_compass` (at `own_relative`). The match is
// evidence only if both agree: a view that matches our own template learned
// facing elsewhere is an alias of our own (`aliased` seed 8 merged falsely at
// --confirm-m 1 with the peer's template checked alone). `checked`: every
// heading was known and the check on.
struct CompassCheck {
    bool agrees = true;
    bool checked = false;
};
CompassCheck check_view_compass(double compass, float peer_compass, float peer_relative, float own_compass,
                                float own_relative, double tolerance);

// Was template `index` of `map` seen at places further apart than `spread`
// metres? (Walks the template's experience list: off the per-frame path.)
bool template_is_ambiguous(const SharedMap& map, std::uint32_t index, double spread);

// One frame's match of this robot's view against a peer's template.
struct MergeCandidate {
    std::uint64_t frame = 0;
    std::uint32_t peer_template = kNone;  // in the peer's map
    std::uint32_t own_template = kNone;   // in this robot's map
    std::uint32_t own_experience = kNone; // this robot's experience of own_template
    float error = 0.0f;
    float relative_heading = 0.0f;
    // The merge's transform: g takes the matched experiences onto each other
    // (the peer's experience of its template and ours of our template).
    MergeTransform transform;
    // The same f, with g placing the peer's experience where this robot was
    // when its view matched (matched_view_pose). The evidence compares these:
    // our template may have been learned a turn or half a metre before the
    // view that matched, and on a bend g from our template's experience is
    // off by that turn (lab seed 2: 14 degrees between a robot's matches of
    // one stretch, which broke every run). For an experience seen as a view
    // (experience_candidate) it equals `transform`.
    MergeTransform seen;
    // Both robots' compasses read a heading for this match, and they agreed
    // (compass_agrees with a tolerance; false when either had no compass).
    bool compass_checked = false;
    // How far round our forward camera's view was from the peer's template
    // (LocalView::forward_turn, rad, with exp_join_view_turn; else and for a
    // panoramic camera 0): a join from our experience to the peer's faces
    // back by it.
    double forward_turn = 0.0;
    // Where our experience lies along the peer's experience's heading from
    // it (m, positive ahead), as the two robots' views place it
    // (along_track_offset); the join from ours to the peer's spans it.
    // experience_candidate fills it; 0 otherwise (a join of zero length).
    double along = 0.0;
};

// Where this robot's match places the view it matched: the robot's map pose
// turned back by the match's relative heading (a panoramic view is the
// template seen that much further round; 0 for other cameras).
MapPose matched_view_pose(const MapPose& robot, float relative_heading);

// Collects the evidence; fixed memory (min_matches slots), no allocation after
// construction.
class MergeEvidence {
public:
    explicit MergeEvidence(const MergeEvidenceParams& params);

    // A frame with a match. Returns true when the run is now long enough.
    bool add(const MergeCandidate& c);
    // A frame without a match.
    void miss(std::uint64_t frame);
    void reset() { count_ = 0; }

    const MergeEvidenceParams& params() const { return p_; }
    bool ready() const { return count_ >= static_cast<std::size_t>(p_.min_matches); }
    std::size_t count() const { return count_; }
    // The run so far, oldest first (count() entries).
    const MergeCandidate& at(std::size_t i) const { return run_[i]; }
    const MergeCandidate& latest() const { return run_[count_ - 1]; }
    // Matches that broke a run because their g disagreed (rejected evidence).
    std::uint32_t inconsistent() const { return inconsistent_; }

    // Do two map transforms agree within the tolerances? (The run compares
    // its candidates' `seen`.)
    bool agree(const MergeTransform& a, const MergeTransform& b) const;

private:
    MergeEvidenceParams p_;
    std::vector<MergeCandidate> run_;
    std::size_t count_ = 0;
    std::uint32_t inconsistent_ = 0;
};

// Offline evidence, for a merge of two whole maps (and for the joins after a
// merge): B's experience `b_experience` seen as a view. True, with `c` filled
// (its frame = b_experience), when it matches one of A's templates within
// vt_match_threshold, neither template is ambiguous (evidence.ambiguous_spread)
// and the two templates' compass headings agree (evidence.compass_tolerance).
// `matcher` must have the maps' template geometry. Off the per-frame path.
bool experience_candidate(const LocalView& matcher, const SharedMap& a, const SharedMap& b, std::uint32_t b_experience,
                          const Params& params, const MergeEvidenceParams& evidence, MergeCandidate& c);
// The offline merge's run over a whole map: `candidates` (experience_candidate's,
// in the order of B's experiences) stand for B's frames, and the experiences
// between two of them for frames that matched nothing (a gap of
// max_gap_frames is counted in experiences). Feeds them to `run` until it is
// enough: true then, run.latest() the merge's match.
bool find_run(const std::vector<MergeCandidate>& candidates, MergeEvidence& run);

// Beyond the thesis: where along the track a matched pair of experiences
// lie from each other. Two robots learn a stretch's templates wherever their
// previous template stopped matching, so the experiences of one view stand
// anywhere up to half a template's spacing apart (lab, offline merge, 24
// seeds: 0.127 m RMS along the track, 0.005 m across it), and a join of zero
// length pulls them together by that much. The views say more: a view's
// error against the templates of a track's consecutive experiences falls
// towards the place it was seen and rises past it. The least of a V (two
// lines of opposite, equal slope) through the errors behind, at and ahead of
// the matched experience (at s_behind < 0, 0 and s_ahead > 0) is where the
// view was seen; it is kept within half the spacing either side (beyond, the
// neighbour's view would have matched better). False when the errors do not
// fall towards 0 (no V).
bool view_error_minimum(double s_behind, double e_behind, double e_here, double s_ahead, double e_ahead,
                        double& at);
// Where B's experience `b_experience` lies along A's experience
// `a_experience`'s heading from it (m, positive ahead): the mean of the two
// robots' estimates, each from view_error_minimum along one track (B's view
// against A's experience and its two neighbours on A's track; A's view
// against B's experience and its neighbours, negated), 0 when neither track
// has a neighbour either side. A track's neighbours are the experiences its
// robot's own links join to the experience, the nearest behind and the
// nearest ahead along its heading (further along than across). Four
// template comparisons; off the per-frame path.
double along_track_offset(const LocalView& matcher, const SharedMap& a, std::uint32_t a_experience,
                          const SharedMap& b, std::uint32_t b_experience);

// The thesis joins two maps at the one matched view (eq. 3.23). Every other
// place both robots saw, matched with a transform that agrees with the
// merge's (`rule`), is as good a join: linking them all holds B's part in
// place along the whole overlap instead of pivoting it about one point.
// `candidates` index B's experiences in B's map, `remap` is the merge's.
// Adds a link for each, spanning the match's `along` and facing back by its
// forward_turn (skipping the one `used`, pairs already linked, and stopping
// if the link arena is full); returns how many.
std::uint32_t add_consistent_joins(SharedMap& merged, const std::vector<MergeCandidate>& candidates,
                                   const MergeEvidence& rule, const MergeCandidate& used, const MergeResult& remap);

// Where two merged maps meet again (beyond the thesis). A match whose g
// disagrees with the merge's may still be true: B came back to places of
// A's after both had drifted, and the merge's g, right where the maps met,
// is wrong there by the drift (roads seed 1: B's last 3 m run along A's
// first road, 3.6 m and 51 degrees from where the merge's g puts them). A
// run of such matches that agree among themselves, by the rule of the
// merge's own evidence (`params`: min_matches distinct views whose g agree,
// no ambiguous view), is a loop closure between the maps.
struct MapClosure {
    std::uint32_t own_experience = kNone;   // in B's map: where the run became enough
    std::uint32_t peer_experience = kNone;  // in the merged map: A's experience it matched
    std::uint32_t joins = 0;                // zero-length links added for it
    MergeTransform transform;               // the run's g
};
// Finds such runs among `candidates` (B's matches in the order B made them,
// as for add_consistent_joins) that agree with neither the merge's g (`used`)
// nor an earlier closure's, and joins every candidate that agrees with each
// run as add_consistent_joins does; relaxation then closes the loops. Appends
// each closure that added a join to `closures`; returns the joins added.
// Off the per-frame path (allocates).
std::uint32_t add_closing_joins(SharedMap& merged, const std::vector<MergeCandidate>& candidates,
                                const MergeEvidenceParams& params, const MergeCandidate& used,
                                const MergeResult& remap, std::vector<MapClosure>& closures);

}  // namespace ratslam
