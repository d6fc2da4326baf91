// Sequential sessions of the thesis's experiments (section 3.3.2.4): robot B
// starts from robot A's saved shared structure. B maps in its own frame until
// its views match A's templates in a consistent run (MergeEvidence); then B's
// structure is merged into A's (core/merge.hpp) and B carries on in the shared
// map, relocalising on A's templates and correcting A's part of the map.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "ratslam/engine.hpp"
#include "ratslam/map_meetings.hpp"
#include "ratslam/merge.hpp"
#include "ratslam/merge_evidence.hpp"

namespace ratslam::tools {

struct MergeEvent {
    std::uint64_t frame = 0;
    double t = 0.0;
    GlobalId peer_template, own_template;
    std::uint32_t evidence = 0;      // matches in the run that triggered it
    std::uint32_t inconsistent = 0;  // matches rejected before it
    std::uint32_t joins = 0;         // links joining the maps (the matched view's and every consistent match's)
    std::uint32_t closing_joins = 0;  // of joins, where B's map met A's again after drifting (add_closing_joins)
    bool at_rest = false;  // found by look_back() after the last frame, not by the live evidence
    MergeTransform transform;
    double own_x = 0.0, own_y = 0.0;  // B's experience where it happened, in the shared frame
    GlobalId own_experience, peer_experience;  // the two experiences the merge joined
};

class SharedSession {
public:
    // Loads the peer's map file. Its structure must match `params`; the own
    // robot's id must differ from the peer's. False with `error` on failure.
    bool open(const std::string& path, const Params& params, std::uint16_t own_id, int width, int height,
              const MergeEvidenceParams& evidence, std::string& error);

    // Call after the own robot (on its own map) processed a frame. Returns
    // true when this frame merged: from then on use merged_robot().
    bool after_frame(const Robot& own, const FrameResult& r, double t, std::string& error);

    // At rest, after the recording's last frame, when the live evidence never
    // merged: this robot's map and the peer's are searched for the place both
    // saw, by the offline merge's rule (merge_offline: the robot's
    // experiences, in the order it made them, matched against the peer's
    // templates), as a fleet member looks back at rest. Merges as
    // after_frame() does (the event marked at_rest) and returns true if a
    // run was found; false otherwise, with `error` set if the merge failed.
    bool look_back(const Robot& own, double t, std::string& error);

    // After each frame of the merged robot (merged_robot().process): joins
    // where it meets the peer's places again after the merge (MapMeetings).
    void after_merged_frame(const FrameResult& r);
    // After the recording's last frame: a meeting still waiting for a better
    // frame is joined on its best one (MapMeetings::finish), and the map is
    // relaxed once with those joins (and a merge's made at rest by
    // look_back()), as the next frame would have relaxed it.
    // Returns the joins added.
    std::uint32_t finish();
    MeetingCounters meetings() const { return meetings_ ? meetings_->counters() : MeetingCounters{}; }

    bool merged() const { return merged_ != nullptr; }
    Robot& merged_robot() { return *merged_; }
    const MergeResult& remap() const { return remap_; }
    const MergeEvent& event() const { return event_; }
    // Matches the merge's evidence rejected (the live run's, or the look back's).
    std::uint32_t rejected() const {
        if (merged()) return event_.inconsistent;
        return evidence_ ? evidence_->inconsistent() : 0;
    }
    std::uint16_t peer_robot() const { return peer_robot_; }

private:
    // The own robot's experiences that match the peer's templates, the joins
    // of a merge (and the look back's evidence).
    std::vector<MergeCandidate> own_candidates(const Robot& own) const;
    // Merges the own robot into the peer's map on the run's latest match,
    // joined at every one of `joins` that agrees with it.
    bool merge(const Robot& own, const MergeEvidence& run, const std::vector<MergeCandidate>& joins,
               std::uint64_t frame, double t, bool at_rest, std::string& error);

    Params params_;
    int width_ = 0, height_ = 0;
    std::uint16_t peer_robot_ = 0;
    std::unique_ptr<Engine> peer_;
    std::unique_ptr<MergeEvidence> evidence_;
    std::unique_ptr<Robot> merged_;
    std::unique_ptr<MapMeetings> meetings_;
    MergeResult remap_;
    MergeEvent event_;
};

}  // namespace ratslam::tools
