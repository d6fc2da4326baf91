#include "shared_session.hpp"

#include <cmath>
#include <cstdio>
#include <vector>

#include "ratslam/map_file.hpp"
#include "ratslam_io/files.hpp"

namespace ratslam::tools {

namespace {

// The merge placed this robot in the peer's frame only as well as the
// evidence agreed (max_translation): its first closures there may correct
// that much more than its own drift, so the loop-closure gate allows it.
void widen_closure_gate(Robot& robot, double merge_uncertainty_m) {
    const double per_m = robot.params().em.exp_closure_gate_per_m;
    if (robot.params().em.exp_closure_gate_m <= 0.0 || per_m <= 0.0) return;
    Robot::State s = robot.state();
    s.travel_since_known += merge_uncertainty_m / per_m;
    robot.restore(s);
}

}  // namespace

bool SharedSession::open(const std::string& path, const Params& params, std::uint16_t own_id, int width,
                         int height, const MergeEvidenceParams& evidence, std::string& error) {
    params_ = params;
    width_ = width;
    height_ = height;
    std::string bytes;
    if (!io::read_file(path, bytes, error)) return false;
    const auto* data = reinterpret_cast<const std::uint8_t*>(bytes.data());
    MapInfo info;
    if (!read_map_info(data, bytes.size(), info, error)) {
        error = path + ": " + error;
        return false;
    }
    if (info.robot == own_id) {
        error = path + ": the shared map was made by robot " + std::to_string(info.robot) +
                "; give this robot another --robot-id";
        return false;
    }
    peer_robot_ = info.robot;
    // The shared map holds the peer's structure and, after the merge, ours:
    // the configured capacities must hold both (merge_into says if not).
    peer_ = std::make_unique<Engine>(params, info.robot, width, height);
    if (!decode_map(data, bytes.size(), peer_->robot(), width, height, error)) {
        error = path + ": " + error;
        return false;
    }
    evidence_ = std::make_unique<MergeEvidence>(evidence);
    return true;
}

bool SharedSession::after_frame(const Robot& own, const FrameResult& r, double t, std::string& error) {
    if (merged()) return false;
    const std::uint64_t frame = own.counters().frames - 1;
    // Does this view match one of the peer's templates? The own robot's local
    // view still holds this frame's template.
    const ViewMatch m = own.local_view().match(peer_->map().templates());
    const std::uint32_t own_template = r.view.index;
    const bool usable = peer_view_matches(m, params_.lv) &&
                        r.experience != kNone &&
                        own.map().experiences().experience(r.experience).template_index == own_template &&
                        peer_->map().templates().info(m.index).first_experience != kNone &&
                        // A view either robot saw in more than one place is no evidence of where.
                        !template_is_ambiguous(peer_->map(), m.index, evidence_->params().ambiguous_spread) &&
                        !template_is_ambiguous(own.map(), own_template, evidence_->params().ambiguous_spread) &&
                        // Seen facing another way: a scene that only looks alike.
                        check_view_compass(r.odometry.compass, peer_->map().templates().info(m.index).compass,
                                           m.relative_heading, own.map().templates().info(own_template).compass,
                                           r.view.relative_heading, evidence_->params().compass_tolerance)
                            .agrees;
    if (!usable) {
        evidence_->miss(frame);
        return false;
    }
    MergeCandidate c;
    c.frame = frame;
    c.peer_template = m.index;
    c.own_template = own_template;
    c.own_experience = r.experience;
    c.error = m.error;
    c.relative_heading = m.relative_heading;
    c.transform = compute_transform(peer_->map(), m.index, own.map(), own_template, r.experience, params_.pc.pc_dim_xy,
                                    params_.pc.pc_dim_th, m.relative_heading);
    // The evidence: where we are as we see the view, onto the peer's experience.
    const SharedMap& peer = peer_->map();
    c.seen = c.transform;
    map_transform(matched_view_pose(own.map_pose(), m.relative_heading),
                  pose_of(peer.experiences().experience(peer.templates().info(m.index).first_experience)), c.seen);
    if (!evidence_->add(c)) return false;
    return merge(own, *evidence_, own_candidates(own), frame, t, false, error);
}

std::vector<MergeCandidate> SharedSession::own_candidates(const Robot& own) const {
    // Every experience this robot made so far, matched against the peer's
    // templates (experience_candidate), in the order it made them.
    const LocalView matcher(params_.lv, width_, height_);
    std::vector<MergeCandidate> out;
    for (std::uint32_t x = 0; x < own.map().experiences().size(); ++x) {
        MergeCandidate c;
        if (experience_candidate(matcher, peer_->map(), own.map(), x, params_, evidence_->params(), c))
            out.push_back(c);
    }
    return out;
}

bool SharedSession::look_back(const Robot& own, double t, std::string& error) {
    if (merged() || peer_ == nullptr) return false;
    // The offline merge's rule (merge_offline): this robot's experiences, in
    // the order it made them, stand for its frames.
    const std::vector<MergeCandidate> candidates = own_candidates(own);
    MergeEvidence run(evidence_->params());
    if (!find_run(candidates, run)) return false;
    const std::uint64_t frame = own.counters().frames > 0 ? own.counters().frames - 1 : 0;
    return merge(own, run, candidates, frame, t, true, error);
}

bool SharedSession::merge(const Robot& own, const MergeEvidence& run, const std::vector<MergeCandidate>& joins,
                          std::uint64_t frame, double t, bool at_rest, std::string& error) {
    const MergeCandidate& e = run.latest();
    const std::uint32_t peer_experience = peer_->map().templates().info(e.peer_template).first_experience;
    if (!merge_into(peer_->map(), own.map(), e.peer_template, e.own_template, e.own_experience, peer_experience,
                    e.transform, remap_, error))
        return false;
    // Every consistent match joins the maps too, then every run of matches
    // where B's map met A's again after drifting (closing joins): in that
    // order, as the offline merge does.
    event_.joins = 1 + add_consistent_joins(peer_->map(), joins, run, e, remap_);
    std::vector<MapClosure> closures;
    event_.closing_joins = add_closing_joins(peer_->map(), joins, run.params(), e, remap_, closures);
    event_.joins += event_.closing_joins;
    merged_ = std::make_unique<Robot>(params_, own.id(), peer_->map(), width_, height_);
    if (!move_robot(own, *merged_, e.transform, remap_, error)) {
        merged_.reset();
        return false;
    }
    widen_closure_gate(*merged_, run.params().max_translation);
    // The places both saw that the merge did not join may be where the maps
    // meet again, a meeting the next frames complete (MapMeetings).
    meetings_ = std::make_unique<MapMeetings>(run.params());
    std::vector<MapMeetings::MergeMatch> matched;  // ours, the peer's
    for (const MergeCandidate& j : joins)
        matched.emplace_back(remap_.experience_map[j.own_experience],
                             peer_->map().templates().info(j.peer_template).first_experience);
    meetings_->add_merge_matches(*merged_, matched);
    event_.frame = frame;
    event_.t = t;
    event_.at_rest = at_rest;
    event_.peer_template = peer_->map().templates().info(e.peer_template).id;
    event_.own_template = own.map().templates().info(e.own_template).id;
    event_.evidence = static_cast<std::uint32_t>(run.count());
    event_.inconsistent = run.inconsistent();
    event_.transform = e.transform;
    const Experience& where = peer_->map().experiences().experience(remap_.experience_map[e.own_experience]);
    event_.own_x = where.x;
    event_.own_y = where.y;
    event_.own_experience = where.id;
    event_.peer_experience = peer_->map().experiences().experience(peer_experience).id;
    return true;
}

void SharedSession::after_merged_frame(const FrameResult& r) {
    if (merged_ != nullptr && meetings_ != nullptr) meetings_->observe(*merged_, r);
}

std::uint32_t SharedSession::finish() {
    if (merged_ == nullptr || meetings_ == nullptr) return 0;
    const std::uint32_t joins = meetings_->finish(*merged_);
    // A frame relaxes what the frame before it joined; no frame follows the
    // last, so these joins (and a merge's made at rest) get the relaxation a
    // frame would have given them before the map is written.
    if (joins > 0 || event_.at_rest) merged_->map().experiences().relax_bounded(params_.em.exp_loops);
    return joins;
}

}  // namespace ratslam::tools
