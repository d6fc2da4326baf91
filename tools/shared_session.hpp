// Sequential sessions of the thesis's experiments (section 3.3.2.4): robot B
// starts from robot A's saved shared structure. B maps in its own frame until
// its views match A's templates in a consistent run (MergeEvidence); then B's
// structure is merged into A's (core/merge.hpp) and B carries on in the shared
// map, relocalising on A's templates and correcting A's part of the map.
#pragma once

#include <cstdint>
#include <memory>
#include <string>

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

    // After each frame of the merged robot (merged_robot().process): joins
    // where it meets the peer's places again after the merge (MapMeetings).
    void after_merged_frame(const FrameResult& r);
    // After the recording's last frame: a meeting still waiting for a better
    // frame is joined on its best one (MapMeetings::finish), and the map is
    // relaxed once with those joins, as the next frame would have relaxed it.
    // Returns the joins added.
    std::uint32_t finish();
    MeetingCounters meetings() const { return meetings_ ? meetings_->counters() : MeetingCounters{}; }

    bool merged() const { return merged_ != nullptr; }
    Robot& merged_robot() { return *merged_; }
    const MergeResult& remap() const { return remap_; }
    const MergeEvent& event() const { return event_; }
    std::uint32_t rejected() const { return evidence_ ? evidence_->inconsistent() : 0; }
    std::uint16_t peer_robot() const { return peer_robot_; }

private:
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
