#include "ratslam/fleet.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include "ratslam/pose_graph.hpp"

namespace ratslam {

struct FleetMember::Peer {
    // A peer merged already (restored from a fleet state) needs no replica.
    Peer(std::uint16_t id, const Params& params, const MergeEvidenceParams& evidence_params, bool with_replica = true)
        : robot(id),
          replica(with_replica ? std::make_unique<SharedMap>(params) : nullptr),
          evidence(evidence_params),
          look_back(evidence_params) {
        run.reserve(static_cast<std::size_t>(std::max(1, evidence_params.min_matches)));
    }

    std::uint16_t robot;
    // The peer's structure in its own frames, until it is merged (then freed).
    std::unique_ptr<SharedMap> replica;
    MergeEvidence evidence;
    // Frames whose view was matched against this peer's templates: the clock
    // of its evidence's gap rules, so that waiting a turn is no gap.
    std::uint64_t evidence_frames = 0;
    bool merged = false;
    MergeTransform to_own;  // peer frames -> own frames, once merged
    // A run of evidence that was enough, standing for confirm_m of travel.
    bool confirming = false;
    double confirm_travel = 0.0;
    // When the last match that agreed with the run came: travel and frame.
    double confirm_last_agreeing = 0.0;
    std::uint64_t confirm_last_agreeing_frame = 0;  // evidence_frames
    std::uint32_t confirm_agreeing = 0, confirm_disagreeing = 0;  // matches meanwhile
    // Every match of the run and every agreeing one since was compass-checked:
    // the run need stand only confirm_compass_m.
    bool compass_checked = false;
    // The closest match (lowest view error) of the run and of those that
    // agreed meanwhile: the merge is made on it.
    MergeCandidate best;
    MergeCandidate candidate;
    std::vector<MergeCandidate> run;  // reserved for min_matches
    // At rest: the run of the peer's experiences matching our templates,
    // the next one to match, and our template count when the look began
    // (kNone: not begun). New experiences of the peer's continue the run;
    // a template of ours it has not been matched against starts it again.
    MergeEvidence look_back;
    std::uint32_t look_back_next = 0;
    std::uint32_t look_back_templates = kNone;
};

namespace {

// Pending deltas retried per frame (the rest wait for the next frame): a
// retry looks its references up, linear in the map, so this bounds the work.
constexpr std::size_t kRetriesPerFrame = 64;
// A view that matches more templates than this is ambiguous by itself.
constexpr std::size_t kMaxSimilarViews = 32;

}  // namespace

FleetMember::FleetMember(const Params& params, std::uint16_t robot_id, int image_width, int image_height,
                         const FleetParams& fleet)
    : params_(params),
      fleet_(fleet),
      engine_(params, robot_id, image_width, image_height),
      matcher_(params.lv, image_width, image_height),
      meetings_(fleet.evidence) {
    pending_.reserve(fleet.max_pending);
    similar_.resize(kMaxSimilarViews);
    peers_.reserve(fleet.max_peers);
}

FleetMember::~FleetMember() = default;

bool FleetMember::merged_with(std::uint16_t robot) const {
    for (const auto& p : peers_)
        if (p->robot == robot) return p->merged;
    return false;
}

std::uint32_t FleetMember::rejected_matches() const {
    std::uint32_t n = 0;
    for (const auto& p : peers_) n += p->evidence.inconsistent();
    return n;
}

FleetMember::Peer* FleetMember::peer(std::uint16_t robot, bool create) {
    if (robot == id()) return nullptr;
    for (auto& p : peers_)
        if (p->robot == robot) return p.get();
    if (!create) return nullptr;
    if (peers_.size() >= fleet_.max_peers) {
        ++counters_.peers_refused;
        return nullptr;
    }
    // A peer's replica is sized like our own map, once, when it is first heard.
    peers_.push_back(std::make_unique<Peer>(robot, params_, fleet_.evidence));
    return peers_.back().get();
}

FrameResult FleetMember::process(const ImageView& image, double t, const Odometry* wheel) {
    const FrameResult r = engine_.process(image, t, wheel);
    observe(r);
    return r;
}

void FleetMember::observe(const FrameResult& r) {
    frame_ = engine_.robot().counters().frames;
    t_ = engine_.robot().state().t_prev;
    gather_evidence_in_turn(r);
    // Before any merge the map holds no peer's experience to meet.
    if (!merges_.empty()) meetings_.observe(engine_.robot(), r);
    // At rest though its camera keeps sending frames (Robot::at_rest): it
    // looks back at its unmerged peers' maps as idle() does.
    if (engine_.robot().at_rest()) look_back();
    retry_pending(kRetriesPerFrame);
}

void FleetMember::gather_evidence_in_turn(const FrameResult& r) {
    // A merge may add peers (events it lets in): those wait for the next frame.
    const std::size_t n = peers_.size();
    const std::uint64_t budget = fleet_.evidence_templates_per_frame;
    std::uint64_t spent = 0;
    bool matched_one = false, budget_spent = false;
    std::size_t next_turn = evidence_turn_;
    for (std::size_t k = 0; k < n; ++k) {
        const std::size_t i = (evidence_turn_ + k) % n;
        Peer& p = *peers_[i];
        if (p.merged) continue;
        // A run stands the robot's travel, whether or not its peer is matched now.
        if (p.confirming) p.confirm_travel += std::fabs(r.odometry.vtrans * r.dt);
        const std::uint32_t size = p.replica->templates().size();
        if (budget_spent || (matched_one && budget != 0 && spent + size > budget)) {
            if (!budget_spent) next_turn = i;
            budget_spent = true;
            ++counters_.evidence_deferred;
            continue;
        }
        gather_evidence(p, r);
        spent += size;
        matched_one = true;
    }
    evidence_turn_ = budget_spent ? next_turn : 0;
}

void FleetMember::look_back() {
    std::uint32_t budget = fleet_.look_back_per_tick;
    for (const auto& p : peers_)
        if (budget == 0 || look_back_at(*p, budget)) return;  // a merge: the peers' list may have changed
}

// The offline merge's evidence (merge_offline), streamed: the peer's
// experiences in the order they were made stand for its frames.
bool FleetMember::look_back_at(Peer& p, std::uint32_t& budget) {
    if (p.merged || !p.replica) return false;
    const SharedMap& mine = engine_.map();
    const SharedMap& theirs = *p.replica;
    if (p.look_back_templates != mine.templates().size()) {
        p.look_back_templates = mine.templates().size();
        p.look_back_next = 0;
        p.look_back.reset();
    }
    for (; budget > 0 && p.look_back_next < theirs.experiences().size(); --budget) {
        const std::uint32_t e = p.look_back_next++;
        MergeCandidate c;
        if (!experience_candidate(matcher_, mine, theirs, e, params_, p.look_back.params(), c)) {
            p.look_back.miss(e);
            continue;
        }
        if (!p.look_back.add(c)) continue;
        const MergeCandidate m = p.look_back.latest();  // merge_peer frees the replica
        --budget;
        if (merge_peer(p, m.peer_template, mine.templates().info(m.peer_template).first_experience, m.own_template,
                       m.own_experience, m.transform, id(), static_cast<std::uint32_t>(p.look_back.count()), true))
            return true;
        p.look_back.reset();  // the map is full (counted): a run must be found again before the next try
        return false;
    }
    return false;
}

bool FleetMember::looking_back() const {
    if (fleet_.look_back_per_tick == 0) return false;
    for (const auto& p : peers_)
        if (!p->merged && p->replica &&
            (p->look_back_templates != map().templates().size() ||
             p->look_back_next < p->replica->experiences().size()))
            return true;
    return false;
}

std::uint64_t FleetMember::idle() {
    meetings_.finish(engine_.robot());
    look_back();
    retry_pending(kRetriesPerFrame);
    ExperienceMap& em = engine_.robot().map().experiences();
    // Solved (here, or standing still before its recording ended): relaxing
    // would only move it off its optimum.
    if (em.solved()) return 0;
    if (em.settled()) {
        // Relaxation has done what it can: the map is solved once, until
        // something changes it (solve_at_rest; exp_solve_at_rest). Its work
        // counts as a pass over the links a step.
        if (solved_at_rest_) return 0;
        solved_at_rest_ = true;
        const PoseGraphResult r = solve_at_rest(em, params_.em);
        if (!r.solved) return 0;
        ++counters_.solves_at_rest;
        return static_cast<std::uint64_t>(r.iterations) * em.link_count();
    }
    solved_at_rest_ = false;
    // At rest, a tick may spend what a frame may (exp_relax_max_updates; with
    // no limit, exp_loops passes): the map settles in seconds, then costs
    // nothing until something new arrives.
    const std::uint64_t budget = params_.em.exp_relax_max_updates;
    return em.relax_at_rest(budget > 0 ? budget
                                       : static_cast<std::uint64_t>(std::max(params_.em.exp_loops, 1)) *
                                             em.link_count());
}

PoseGraphResult FleetMember::solve_if_at_rest() {
    const PoseGraphResult r = engine_.robot().solve_if_at_rest();
    if (r.solved) ++counters_.solves_at_rest;
    return r;
}

void FleetMember::publish(std::vector<Delta>& out) {
    collect_deltas(engine_.map(), id(), cursor_, out);
    for (const MergeDelta& m : unpublished_merges_) {
        Delta d;
        d.kind = DeltaKind::Merge;
        d.merge = m;
        out.push_back(d);
    }
    unpublished_merges_.clear();
}

void FleetMember::receive(const Delta& d) {
    const std::uint16_t origin = d.id().robot;
    if (origin == id()) return;
    Peer* p = peer(origin, true);
    if (p == nullptr) return;
    if (d.kind == DeltaKind::Merge) {
        handle_merge_event(d.merge);
        return;
    }
    const ApplyStatus s = apply(*p, d);
    if (s == ApplyStatus::Missing) keep_pending(d);
}

const GlobalId* FleetMember::twin_of(GlobalId templ) const {
    for (const Twin& t : twins_)
        if (t.theirs == templ) return &t.ours;
    return nullptr;
}

ApplyStatus FleetMember::apply(Peer& p, const Delta& d) {
    ApplyStatus s;
    if (!p.merged) {
        s = apply_delta(*p.replica, d, identity_transform(params_.pc.pc_dim_xy, params_.pc.pc_dim_th));
    } else if (d.kind == DeltaKind::Template && twin_of(d.templ.id) != nullptr) {
        // A merge keeps our twin of the matched view; the peer's, sent
        // again, is no new template.
        s = ApplyStatus::Duplicate;
    } else if (d.kind == DeltaKind::Experience && twin_of(d.experience.template_id) != nullptr) {
        // An experience of the peer's twin is an experience of ours.
        Delta moved = d;
        moved.experience.template_id = *twin_of(d.experience.template_id);
        s = apply_delta(engine_.map(), moved, p.to_own);
    } else {
        s = apply_delta(engine_.map(), d, p.to_own);
    }
    switch (s) {
        case ApplyStatus::Applied: ++counters_.applied; break;
        case ApplyStatus::Duplicate: ++counters_.duplicates; break;
        case ApplyStatus::Missing: break;
        case ApplyStatus::Full: ++counters_.full; break;
        case ApplyStatus::Invalid: ++counters_.invalid; break;
    }
    return s;
}

void FleetMember::keep_pending(const Delta& d) {
    // Only experiences and links wait: a template refers to nothing, and a
    // template delta's pixels would not outlive this call.
    if (d.kind != DeltaKind::Experience && d.kind != DeltaKind::Link) return;
    if (pending_.size() >= fleet_.max_pending) {
        ++counters_.pending_dropped;
        return;
    }
    pending_.push_back(d);
    ++counters_.pending;
}

void FleetMember::retry_pending(std::size_t budget) {
    // Round robin from where the last budgeted retry stopped.
    for (std::size_t tried = 0; tried < budget && !pending_.empty(); ++tried) {
        if (retry_cursor_ >= pending_.size()) retry_cursor_ = 0;
        const Delta d = pending_[retry_cursor_];
        Peer* p = peer(d.id().robot, false);
        const ApplyStatus s = p == nullptr ? ApplyStatus::Invalid : apply(*p, d);
        if (s == ApplyStatus::Missing) {
            ++retry_cursor_;
        } else {
            pending_[retry_cursor_] = pending_.back();
            pending_.pop_back();
        }
    }
}

bool FleetMember::view_is_ambiguous(const SharedMap& map, float threshold, double spread) {
    if (spread <= 0.0) return false;
    const LocalView& view = engine_.robot().local_view();
    const std::uint32_t n = view.matches_within(view.current(), view.current_mean(), map.templates(), threshold,
                                                similar_.data(), static_cast<std::uint32_t>(similar_.size()));
    if (n > similar_.size()) return true;
    const ExperienceMap& em = map.experiences();
    const Experience* first = nullptr;
    for (std::uint32_t k = 0; k < n; ++k)
        for (std::uint32_t e = map.templates().info(similar_[k]).first_experience; e != kNone;
             e = em.experience(e).next_same_template) {
            const Experience& x = em.experience(e);
            if (first == nullptr) first = &x;
            else if (std::hypot(x.x - first->x, x.y - first->y) > spread) return true;
        }
    return false;
}

void FleetMember::gather_evidence(Peer& p, const FrameResult& r) {
    const Robot& own = engine_.robot();
    const SharedMap& mine = engine_.map();
    const SharedMap& theirs = *p.replica;
    const double spread = p.evidence.params().ambiguous_spread;
    ++p.evidence_frames;
    if (p.confirming) {
        // The peer's map grew meanwhile: a view of the run that it has now
        // seen at another place was no evidence after all.
        for (const MergeCandidate& c : p.run)
            if (template_is_ambiguous(theirs, c.peer_template, spread)) {
                cancel_candidate(p, counters_.cancelled_ambiguous);
                break;
            }
    }
    const ViewMatch m = own.local_view().match(theirs.templates());
    const std::uint32_t own_template = r.view.index;
    const float threshold = static_cast<float>(peer_match_threshold(params_.lv));
    const bool matched = peer_view_matches(m, params_.lv) && own_template != kNone;
    // Seen facing another way: a scene that only looks alike.
    const CompassCheck facing =
        matched ? check_view_compass(r.odometry.compass, theirs.templates().info(m.index).compass, m.relative_heading,
                                     mine.templates().info(own_template).compass, r.view.relative_heading,
                                     p.evidence.params().compass_tolerance)
                : CompassCheck{};
    if (!facing.agrees) ++counters_.compass_disagreeing;
    const bool usable = matched && facing.agrees && r.experience != kNone &&
                        own_template != kNone &&
                        mine.experiences().experience(r.experience).template_index == own_template &&
                        theirs.templates().info(m.index).first_experience != kNone &&
                        !template_is_ambiguous(theirs, m.index, spread) &&
                        !template_is_ambiguous(mine, own_template, spread) &&
                        // In a world of repeated places the view matches several templates
                        // learned at different places, none of them ambiguous alone while
                        // the maps are young: no evidence either.
                        !view_is_ambiguous(theirs, threshold, spread) && !view_is_ambiguous(mine, threshold, spread);
    if (!usable) {
        p.evidence.miss(p.evidence_frames);
    } else {
        MergeCandidate c;
        c.frame = p.evidence_frames;
        c.peer_template = m.index;
        c.own_template = own_template;
        c.own_experience = theirs.templates().info(m.index).first_experience;  // the peer's experience of it
        c.error = m.error;
        c.compass_checked = facing.checked;
        // The peer's view minus our template's heading: both are measured
        // against our current view.
        c.relative_heading = r.view.relative_heading - m.relative_heading;
        c.transform = compute_transform(mine, own_template, theirs, m.index, c.own_experience,
                                        params_.pc.pc_dim_xy, params_.pc.pc_dim_th, c.relative_heading);
        // The evidence: the peer's experience placed where we are as we see it.
        c.seen = c.transform;
        map_transform(pose_of(theirs.experiences().experience(c.own_experience)),
                      matched_view_pose(own.map_pose(), m.relative_heading), c.seen);
        if (p.confirming) confirm_match(p, c);
        const bool enough = p.evidence.add(c);
        // Not cancel_candidate: the rival is evidence of its own.
        if (p.confirming && rival_stands(p)) stop_confirming(p, counters_.cancelled_rival);
        if (enough && !p.confirming) start_confirming(p);
    }
    // A run that has gone unseen has not stood the travel, only not been
    // contradicted. A fast robot covers the gap in a few frames; missing as
    // many frames as a run may (max_gap_frames) is no silence.
    if (p.confirming && p.confirm_travel - p.confirm_last_agreeing > fleet_.confirm_gap_m &&
        p.evidence_frames - p.confirm_last_agreeing_frame > static_cast<std::uint64_t>(p.evidence.params().max_gap_frames))
        cancel_candidate(p, counters_.cancelled_unseen);
    if (!p.confirming || p.confirm_travel < (p.compass_checked ? fleet_.confirm_compass_m : fleet_.confirm_m)) return;
    const MergeCandidate e = p.best;
    // This robot never rolls its pose cells, so f need not be whole cells:
    // fitted to g, a peer's experiences stay as near their pose cells as ours.
    MergeTransform t = e.transform;
    const TemplateStore::Info& ours = mine.templates().info(e.own_template);
    const TemplateStore::Info& peers = theirs.templates().info(e.peer_template);
    const int dim_th = params_.pc.pc_dim_th;
    const double frame_turn =
        map_turn_from_cells(mine.experiences().experience(ours.first_experience), dim_th) -
        map_turn_from_cells(theirs.experiences().experience(e.own_experience), dim_th);
    fit_f_to_g(t, static_cast<double>(ours.pc_x) - peers.pc_x, static_cast<double>(ours.pc_y) - peers.pc_y,
               frame_turn);
    p.confirming = false;
    merge_peer(p, e.own_template, ours.first_experience, e.peer_template, e.own_experience, t, id(),
               static_cast<std::uint32_t>(p.run.size()), false);
}

void FleetMember::start_confirming(Peer& p) {
    // Enough evidence: now it must stand while we travel on.
    p.confirming = true;
    p.confirm_travel = p.confirm_last_agreeing = 0.0;
    p.confirm_last_agreeing_frame = p.evidence_frames;
    p.confirm_agreeing = p.confirm_disagreeing = 0;
    p.candidate = p.evidence.latest();
    p.best = p.candidate;
    for (std::size_t i = 0; i < p.evidence.count(); ++i)
        if (p.evidence.at(i).error < p.best.error) p.best = p.evidence.at(i);
    p.run.clear();
    p.compass_checked = true;
    for (std::size_t i = 0; i < p.evidence.count(); ++i) {
        p.run.push_back(p.evidence.at(i));
        p.compass_checked = p.compass_checked && p.evidence.at(i).compass_checked;
    }
}

void FleetMember::confirm_match(Peer& p, const MergeCandidate& c) {
    const bool agrees = p.evidence.agree(p.candidate.seen, c.seen);
    (agrees ? p.confirm_agreeing : p.confirm_disagreeing)++;
    if (agrees) {
        p.confirm_last_agreeing = p.confirm_travel;
        p.confirm_last_agreeing_frame = p.evidence_frames;
        p.compass_checked = p.compass_checked && c.compass_checked;
        if (c.error < p.best.error) p.best = c;
    }
    // One stray match among many that agree is noise (a view met twice on a
    // long route); more than the allowed share says the run was an alias.
    if (p.confirm_disagreeing > fleet_.confirm_max_disagreeing * p.confirm_agreeing)
        cancel_candidate(p, counters_.cancelled_disagreeing);
}

bool FleetMember::rival_stands(const Peer& p) const {
    // A disagreeing match restarts the evidence (MergeEvidence::add), so
    // while its first match disagrees with the run, the evidence is the rival.
    const MergeEvidence& e = p.evidence;
    return fleet_.confirm_rival_views > 0 && e.count() >= fleet_.confirm_rival_views &&
           !e.agree(p.candidate.seen, e.at(0).seen);
}

void FleetMember::stop_confirming(Peer& p, std::uint64_t& why) {
    p.confirming = false;
    p.run.clear();
    ++why;
}

void FleetMember::cancel_candidate(Peer& p, std::uint64_t& why) {
    stop_confirming(p, why);
    p.evidence.reset();
}

bool FleetMember::merge_peer(Peer& p, std::uint32_t own_template, std::uint32_t own_experience,
                             std::uint32_t peer_template, std::uint32_t peer_experience, const MergeTransform& t,
                             std::uint16_t via, std::uint32_t evidence, bool at_rest) {
    SharedMap& mine = engine_.map();
    const SharedMap& theirs = *p.replica;
    // Every place both saw joins the maps too, as in the offline merge: those
    // matched consistently with t, and runs of matches that agree among
    // themselves where the maps meet again after drifting (a loop closure
    // between them; roads, --confirm-m 3: the map 0.796 m without, 0.385 m
    // with). Found before the merge, in the peer's indices.
    std::vector<MergeCandidate> joins;
    std::uint32_t agreeing = 0, disagreeing = 0;
    for (std::uint32_t x = 0; x < theirs.experiences().size(); ++x) {
        MergeCandidate j;
        if (!experience_candidate(matcher_, mine, theirs, x, params_, p.evidence.params(), j))
            continue;
        joins.push_back(j);
        (p.evidence.agree(t, j.transform) ? agreeing : disagreeing)++;
    }
    if (observer_ != nullptr) observer_->before_merge(*this);
    const std::uint32_t first_new_link = mine.experiences().link_count();
    MergeResult remap;
    std::string error;
    if (!merge_into(mine, theirs, own_template, peer_template, peer_experience, own_experience, t, remap, error)) {
        ++counters_.full;
        p.evidence.reset();
        return false;
    }
    MergeCandidate used;
    used.own_experience = peer_experience;
    used.transform = t;
    std::vector<MapClosure> closures;
    const std::uint32_t consistent = (remap.join_link != kNone ? 1u : 0u) +
                                     add_consistent_joins(mine, joins, p.evidence, used, remap);
    const std::uint32_t closing = add_closing_joins(mine, joins, p.evidence.params(), used, remap, closures);
    rename_joins(first_new_link);
    // The places both saw that the merge did not join may be where the maps
    // meet again, a meeting the next frames complete (MapMeetings).
    std::vector<MapMeetings::MergeMatch> matched;  // ours, the peer's
    for (const MergeCandidate& j : joins)
        matched.emplace_back(mine.templates().info(j.peer_template).first_experience, remap.experience_map[j.own_experience]);
    meetings_.add_merge_matches(engine_.robot(), matched);
    for (std::uint32_t j = 0; j < theirs.templates().size(); ++j) {
        const std::uint32_t to = remap.template_map[j];
        if (to != kNone && !(mine.templates().info(to).id == theirs.templates().info(j).id))
            twins_.push_back(Twin{theirs.templates().info(j).id, mine.templates().info(to).id});
    }

    FleetMerge record;
    record.peer = p.robot;
    record.via = via;
    record.frame = frame_;
    record.t = t_;
    record.evidence = evidence;
    record.at_rest = at_rest;
    record.joins = consistent + closing;
    record.closing_joins = closing;
    record.overlap_agreeing = agreeing;
    record.overlap_disagreeing = disagreeing;
    record.transform = t;
    const Experience& where = mine.experiences().experience(own_experience);
    record.x = where.x;
    record.y = where.y;
    record.own_experience = where.id;
    record.own_experience_t = where.t_created;
    record.peer_experience = theirs.experiences().experience(peer_experience).id;
    record.peer_experience_t = theirs.experiences().experience(peer_experience).t_created;
    merges_.push_back(record);
    if (observer_ != nullptr) observer_->after_merge(*this, record);

    MergeDelta event;
    event.id = GlobalId{id(), next_merge_seq_++};
    event.merged = p.robot;
    event.transform = t;
    event.merger_template = mine.templates().info(own_template).id;
    event.merged_template = theirs.templates().info(peer_template).id;
    event.merger_experience = where.id;
    event.merged_experience = theirs.experiences().experience(peer_experience).id;
    unpublished_merges_.push_back(event);
    own_events_.push_back(event);

    p.merged = true;
    p.to_own = t;
    p.replica.reset();
    // What waited for this peer's experiences can go in now; so can merge
    // events that placed robots relative to this one.
    retry_pending(pending_.size());
    retry_events();
    return true;
}

FleetState FleetMember::saved_state() const {
    FleetState s;
    for (const auto& p : peers_)
        if (p->merged) s.merged.push_back(FleetState::MergedPeer{p->robot, p->to_own});
    s.twins = twins_;
    s.merges = merges_;
    s.own_events = own_events_;
    s.next_merge_seq = next_merge_seq_;
    return s;
}

bool FleetMember::restore_state(const FleetState& s, std::string& error) {
    auto fail = [&](const std::string& what) {
        error = "fleet state: " + what;
        return false;
    };
    auto name = [](GlobalId id) { return std::to_string(id.robot) + ":" + std::to_string(id.seq); };
    if (!peers_.empty() || !merges_.empty()) return fail("the robot has heard peers already");
    if (s.merged.size() > fleet_.max_peers)
        return fail(std::to_string(s.merged.size()) + " merged peers, more than max_peers (" +
                    std::to_string(fleet_.max_peers) + ")");
    for (std::size_t i = 0; i < s.merged.size(); ++i) {
        const FleetState::MergedPeer& m = s.merged[i];
        const std::string peer_name = "merged peer robot " + std::to_string(m.robot);
        if (m.robot == id()) return fail(peer_name + " is this robot");
        for (std::size_t j = 0; j < i; ++j)
            if (s.merged[j].robot == m.robot) return fail(peer_name + " is listed twice");
        if (m.to_own.dim_xy != params_.pc.pc_dim_xy || m.to_own.dim_th != params_.pc.pc_dim_th)
            return fail(peer_name + ": its transform is for other pose-cell dimensions than pc_dim_xy " +
                        std::to_string(params_.pc.pc_dim_xy) + ", pc_dim_th " + std::to_string(params_.pc.pc_dim_th));
    }
    for (const Twin& t : s.twins)
        if (map().templates().find(t.ours) == kNone) return fail("twin template " + name(t.ours) + " is not in the map");
    for (const MergeDelta& e : s.own_events)
        if (e.id.robot != id() || e.id.seq >= s.next_merge_seq)
            return fail("merge event " + name(e.id) + " is not this robot's, or is numbered past next_merge_seq " +
                        std::to_string(s.next_merge_seq));
    for (const FleetState::MergedPeer& m : s.merged) {
        peers_.push_back(std::make_unique<Peer>(m.robot, params_, fleet_.evidence, false));
        peers_.back()->merged = true;
        peers_.back()->to_own = m.to_own;
    }
    twins_ = s.twins;
    merges_ = s.merges;
    own_events_ = s.own_events;
    unpublished_merges_ = s.own_events;
    next_merge_seq_ = s.next_merge_seq;
    return true;
}

void FleetMember::rename_joins(std::uint32_t first_link) {
    // merge_into and add_consistent_joins number their joins as kMergeRobot's;
    // in a fleet each robot's joins travel as its own links, so they are
    // renumbered in this robot's link sequence (no two robots' joins collide).
    ExperienceMap& em = engine_.map().experiences();
    Robot::State s = engine_.robot().state();
    for (std::uint32_t i = first_link; i < em.link_count(); ++i)
        if (em.link(i).id.robot == kMergeRobot) em.rename_link(i, GlobalId{id(), s.next_link_seq++});
    engine_.robot().restore(s);
}

// The event's template in `map`, or, when the map holds it under another id,
// the template of the event's experience (it made that experience): a merge
// unites the matched view with its twin, so a robot that merged the event's
// merger at the same view holds the merger's template as its own. (roads,
// 3 robots, 0.2 s latency: B merges A and C at one view; A, holding B, could
// not find B's template and never merged C.)
std::uint32_t FleetMember::template_of(const SharedMap& map, GlobalId templ, std::uint32_t experience) {
    const std::uint32_t found = map.templates().find(templ);
    if (found != kNone || experience == kNone) return found;
    return map.experiences().experience(experience).template_index;
}

bool FleetMember::try_merge_event(const MergeDelta& m) {
    const std::uint16_t merger = m.id.robot, merged = m.merged;
    const SharedMap& mine = engine_.map();
    // Which of the two robots we hold in our own frame decides the transform
    // to the other: held_to_own takes the held robot's frames onto ours.
    Peer* target = nullptr;
    MergeTransform to_own;
    GlobalId own_side_template, own_side_experience, other_template, other_experience;
    auto held = [&](std::uint16_t robot) { return robot == id() || merged_with(robot); };
    auto transform_of = [&](std::uint16_t robot) {
        return robot == id() ? identity_transform(params_.pc.pc_dim_xy, params_.pc.pc_dim_th) : peer(robot, false)->to_own;
    };
    if (held(merged) && !held(merger)) {
        // The merger put `merged` into its frame: ours is reached through merged.
        target = peer(merger, true);
        to_own = compose(transform_of(merged), inverse(m.transform));
        own_side_template = m.merged_template;
        own_side_experience = m.merged_experience;
        other_template = m.merger_template;
        other_experience = m.merger_experience;
    } else if (held(merger) && !held(merged)) {
        target = peer(merged, true);
        to_own = compose(transform_of(merger), m.transform);
        own_side_template = m.merger_template;
        own_side_experience = m.merger_experience;
        other_template = m.merged_template;
        other_experience = m.merged_experience;
    } else {
        // Both held (nothing to do) or neither (not yet).
        return held(merged) && held(merger);
    }
    if (target == nullptr) return true;  // beyond max_peers: give up on it
    const SharedMap& theirs = *target->replica;
    const std::uint32_t a_experience = mine.experiences().find_experience(own_side_experience);
    const std::uint32_t b_experience = theirs.experiences().find_experience(other_experience);
    const std::uint32_t a_template = template_of(mine, own_side_template, a_experience);
    const std::uint32_t b_template = template_of(theirs, other_template, b_experience);
    if (a_template == kNone || a_experience == kNone || b_template == kNone || b_experience == kNone) return false;
    merge_peer(*target, a_template, a_experience, b_template, b_experience, to_own, merger, 0, false);
    return true;
}

void FleetMember::handle_merge_event(const MergeDelta& m) {
    if (try_merge_event(m)) return;
    if (pending_events_.size() >= fleet_.max_pending) {
        ++counters_.pending_dropped;
        return;
    }
    for (const MergeDelta& e : pending_events_)
        if (e.id == m.id) return;
    pending_events_.push_back(m);
}

void FleetMember::retry_events() {
    // A merge here may make other events usable, which may merge again: the
    // recursion ends because each merge removes one robot from the unheld.
    for (std::size_t i = 0; i < pending_events_.size();) {
        const MergeDelta m = pending_events_[i];
        pending_events_.erase(pending_events_.begin() + static_cast<long>(i));
        if (!try_merge_event(m)) {
            pending_events_.insert(pending_events_.begin() + static_cast<long>(i), m);
            ++i;
        } else {
            i = 0;  // the list may have changed under us
        }
    }
}

}  // namespace ratslam
