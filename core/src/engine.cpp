#include "ratslam/engine.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "ratslam/angles.hpp"

namespace ratslam {

namespace {

void notify(StageObserver* observer, Stage stage) {
    if (observer != nullptr) observer->stage_done(stage);
}
}  // namespace

SharedMap::SharedMap(const Params& params)
    : templates_(params.lv.vt_max_templates, params.lv.template_x_size, params.lv.template_y_size),
      experiences_(params.em) {}

std::uint32_t SharedMap::add_experience(const Experience& e) {
    const std::uint32_t index = experiences_.add_experience(e);
    if (index == kNone) return kNone;
    // Thread onto the end of the template's list, so lists stay in creation order.
    TemplateStore::Info& info = templates_.info(e.template_index);
    if (info.first_experience == kNone) {
        info.first_experience = index;
    } else {
        std::uint32_t last = info.first_experience;
        while (experiences_.experience(last).next_same_template != kNone)
            last = experiences_.experience(last).next_same_template;
        experiences_.experience(last).next_same_template = index;
    }
    return index;
}

void SharedMap::clear() {
    templates_.clear();
    experiences_.clear();
}

MapPose compose(const Experience& e, const RelativePose& r) {
    const double c = std::cos(e.th), s = std::sin(e.th);
    return MapPose{e.x + c * r.dx - s * r.dy, e.y + s * r.dx + c * r.dy, wrap_angle(e.th + r.dth)};
}

Experience Robot::map_origin() const {
    // Before its first experience (or after losing track) the robot dead
    // reckons from the map's origin, facing exp_initial_em_deg.
    Experience origin;
    origin.th = wrap_angle(p_.em.exp_initial_em_deg * kPi / 180.0);
    return origin;
}

MapPose Robot::map_pose() const {
    if (pose_.experience == kNone) return compose(map_origin(), pose_);
    return compose(map_.experiences().experience(pose_.experience), pose_);
}

void Robot::lose_track() {
    // Keep the map pose the robot had (so an island it starts lies where dead
    // reckoning left it), but as an offset from the origin: no experience.
    const MapPose m = map_pose();
    const Experience origin = map_origin();
    const double c = std::cos(origin.th), s = std::sin(origin.th);
    pose_ = RelativePose{kNone, c * m.x + s * m.y, -s * m.x + c * m.y, wrap_angle(m.th - origin.th)};
    pending_ = PendingSwitch{};
    time_since_experience_ = 0.0;
    travel_since_known_ = std::numeric_limits<double>::infinity();
}

Robot::Robot(const Params& params, std::uint16_t robot_id, SharedMap& map, int image_width, int image_height)
    : p_(params),
      id_(robot_id),
      map_(map),
      local_view_(params.lv, image_width, image_height),
      pose_cells_(params.pc),
      vo_(params.vo, image_width, image_height),
      decay_(params.lv.vt_max_templates, static_cast<float>(params.pc.vt_active_decay)),
      decay_frame_(params.lv.vt_max_templates, 0) {
    best_ = pose_cells_.best();
}

bool Robot::is_own_newest(std::uint32_t templ) const {
    // The newest templates this robot made itself do not inject (OpenRatSLAM
    // hard-codes 10 and, below 10 templates, wraps an unsigned subtraction so
    // that every template injects; here nothing this recent ever does).
    const GlobalId id = map_.templates().info(templ).id;
    if (id.robot != id_) return false;
    return next_template_seq_ - id.seq <= static_cast<std::uint32_t>(std::max(0, p_.pc.pc_vt_no_inject_newest));
}

std::uint32_t Robot::select_template(const ViewMatch& match, bool& created) {
    created = false;
    TemplateStore& store = map_.templates();
    if (match.index != kNone && match.error <= static_cast<float>(p_.lv.vt_match_threshold)) return match.index;
    if (store.full()) {
        // Arena full: no new template; the frame takes its best match.
        ++counters_.templates_refused;
        return match.index;
    }
    TemplateStore::Info info;
    info.mean = local_view_.current_mean();
    // Link B: the pose-cell position where the template is learned.
    info.pc_x = best_.x;
    info.pc_y = best_.y;
    info.pc_th = best_.th;
    info.compass = static_cast<float>(compass_);
    const std::uint32_t index = store.add(GlobalId{id_, next_template_seq_++}, local_view_.current(), info);
    decay_[index] = static_cast<float>(p_.pc.vt_active_decay);
    decay_frame_[index] = frame_;
    ++counters_.templates_created;
    created = true;
    return index;
}

void Robot::inject_view(std::uint32_t index, float relative_heading) {
    if (is_own_newest(index)) return;
    // Lazy restore: the decay falls by pc_vt_restore every frame since it
    // was last set, never below vt_active_decay; then this activation adds
    // vt_active_decay. Same result as OpenRatSLAM's loop over every
    // template every frame, in O(1).
    const double active = p_.pc.vt_active_decay;
    const double elapsed = static_cast<double>(frame_ - decay_frame_[index]);
    const double restored = std::max(active, static_cast<double>(decay_[index]) - p_.pc.pc_vt_restore * elapsed);
    const double decay = restored + active;
    decay_[index] = static_cast<float>(decay);
    decay_frame_[index] = frame_;
    const double energy = p_.pc.pc_vt_inject_energy * (30.0 - std::exp(1.2 * decay)) / 30.0;
    if (energy <= 0.0) return;
    const TemplateStore::Info& info = map_.templates().info(index);
    CellPose where{info.pc_x, info.pc_y,
                   info.pc_th + static_cast<float>(relative_heading * pose_cells_.dim_th() / (2.0 * kPi))};
    pose_cells_.inject(where, static_cast<float>(energy));
}

void Robot::dead_reckon(const Odometry& odo, double dt) {
    // In the current experience's frame: turn, then move along the new heading.
    pose_.dth = wrap_angle(pose_.dth + odo.vrot * dt);
    pose_.dx += odo.vtrans * dt * std::cos(pose_.dth);
    pose_.dy += odo.vtrans * dt * std::sin(pose_.dth);
    time_since_experience_ += dt;
    travel_since_known_ += std::fabs(odo.vtrans * dt);
}

std::uint32_t Robot::create_experience(std::uint32_t templ, double t) {
    Experience e;
    e.id = GlobalId{id_, next_experience_seq_};
    e.pc = best_;
    e.template_index = templ;
    e.t_created = t;
    const MapPose m = map_pose();
    e.x = m.x;
    e.y = m.y;
    e.th = m.th;
    const std::uint32_t index = map_.add_experience(e);
    if (index == kNone) {
        ++counters_.experiences_refused;
        return kNone;
    }
    ++next_experience_seq_;
    ++counters_.experiences_created;
    if (pose_.experience != kNone) link_from_current(index);
    pose_ = RelativePose{index, 0.0, 0.0, 0.0};
    time_since_experience_ = 0.0;
    return index;
}

bool Robot::link_from_current(std::uint32_t target) {
    // The link records the motion dead-reckoned since the current experience
    // (in its own frame) and the time it took.
    const LinkGeometry g{std::hypot(pose_.dx, pose_.dy), std::atan2(pose_.dy, pose_.dx), pose_.dth};
    return add_own_link(pose_.experience, target, g, time_since_experience_);
}

bool Robot::add_join(std::uint32_t from, std::uint32_t to, const LinkGeometry& g) {
    return add_own_link(from, to, g, 0.0);
}

bool Robot::add_own_link(std::uint32_t from, std::uint32_t to, const LinkGeometry& g, double dt) {
    if (map_.experiences().add_link(GlobalId{id_, next_link_seq_}, from, to, g, dt) == kNone) {
        ++counters_.links_refused;
        return false;
    }
    ++next_link_seq_;
    ++counters_.links_created;
    return true;
}

void Robot::link_to(std::uint32_t target, FrameResult& result) {
    const std::uint32_t from = pose_.experience;
    // A new link between two existing experiences closes a loop; relaxation
    // then pulls its two ends into agreement.
    if (!map_.experiences().linked(from, target) && link_from_current(target)) {
        ++counters_.loop_closures;
        result.loop_closure = true;
        result.closure_from = from;
        result.closure_to = target;
    }
    pose_ = RelativePose{target, 0.0, 0.0, 0.0};
    time_since_experience_ = 0.0;
    travel_since_known_ = 0.0;
}

bool Robot::closure_passes_gate(std::uint32_t target) const {
    if (p_.em.exp_closure_gate_m <= 0.0) return true;
    // Lost track since: where the map has the robot says nothing.
    if (!std::isfinite(travel_since_known_)) return true;
    const ExperienceMap& em = map_.experiences();
    if (em.linked(pose_.experience, target)) return true;  // a step along known ground
    const MapPose here = map_pose();
    const Experience& there = em.experience(target);
    const double correction = std::hypot(there.x - here.x, there.y - here.y);
    return correction <= p_.em.exp_closure_gate_m + p_.em.exp_closure_gate_per_m * travel_since_known_;
}

bool Robot::pending_doubtful() const {
    // Only the robot's own views: a peer's camera sees the place under other
    // light, which raises every error of its templates (simulated circle:
    // views of the very place at 0.05, the robot's own at 0.02).
    return p_.em.exp_doubtful_match > 0.0 && pending_.error >= static_cast<float>(p_.em.exp_doubtful_match) &&
           map_.templates().info(pending_.templ).id.robot == id_;
}

bool Robot::short_of_peer_place() const {
    // A peer's view errors cannot tell where its place is (pending_doubtful),
    // but its map can: two of its places lie as its own odometry had them.
    if (!(p_.em.exp_doubtful_peer_m > 0.0) || pending_.at_best.experience == kNone) return false;
    const ExperienceMap& em = map_.experiences();
    const Experience& here = em.experience(pending_.at_best.experience);
    const Experience& there = em.experience(pending_.target);
    if (there.id.robot == id_ || here.id.robot != there.id.robot) return false;
    const MapPose at = compose(here, pending_.at_best);
    return std::hypot(there.x - at.x, there.y - at.y) > p_.em.exp_doubtful_peer_m;
}

bool Robot::target_leads_to(std::uint32_t templ) const {
    // One of the target's outgoing links ends on an experience of `templ`:
    // the view has moved on the way the map goes on from the target.
    const ExperienceMap& em = map_.experiences();
    for (std::uint32_t l = em.experience(pending_.target).first_out; l != kNone; l = em.link(l).next_out)
        if (em.experience(em.link(l).to).template_index == templ) return true;
    return false;
}

void Robot::drop_doubtful(FrameResult& result) {
    ++counters_.switches_doubted;
    result.switch_doubted = true;
    pending_ = PendingSwitch{};
}

Robot::WaitOutcome Robot::pending_outcome(const FrameResult& result) {
    // Waits while the matched template's view error keeps falling, whichever
    // template matches best meanwhile; a novel view ends the wait. A frame
    // that matches it no better ends the wait once another template matches
    // the view best (the robot has passed the place), or after
    // exp_settle_patience_frames such frames in a row (the error does not
    // fall smoothly on the way to the place).
    //
    // A doubtful wait (exp_doubtful_match) is a view seen from short of its
    // place: it waits on, unbounded by the frames or the patience, while its
    // template still matches the view best (the error falls once the robot
    // gets there), and what ends it otherwise drops it, unless the view has
    // moved on to a template the target leads to.
    const bool doubtful = pending_doubtful();
    if (result.new_template) return doubtful ? WaitOutcome::Drop : WaitOutcome::Settle;
    if (!doubtful && pending_.frames >= static_cast<std::uint32_t>(p_.em.exp_settle_frames)) return WaitOutcome::Settle;
    const float error = local_view_.error_against(map_.templates(), pending_.templ);
    ++pending_.frames;
    if (!(error < pending_.error)) {
        if (result.view.index != pending_.templ)
            return doubtful && !target_leads_to(result.view.index) ? WaitOutcome::Drop : WaitOutcome::Settle;
        ++pending_.frames_since_best;
        if (doubtful) return WaitOutcome::Wait;
        return pending_.frames_since_best < static_cast<std::uint32_t>(p_.em.exp_settle_patience_frames)
                   ? WaitOutcome::Wait
                   : WaitOutcome::Settle;
    }
    pending_.frames_since_best = 0;
    pending_.error = error;
    pending_.at_best = pose_;
    pending_.time_at_best = time_since_experience_;
    return WaitOutcome::Wait;
}

bool Robot::still_here(std::uint32_t templ) const {
    // The frame's view matches the current experience's own template best:
    // the robot has not left that place yet.
    return templ != kNone && templ == map_.experiences().experience(pose_.experience).template_index;
}

double Robot::travel_past_first_sight(const RelativePose& at, std::uint32_t target) const {
    // A forward camera sees a view along a stretch of the route short of
    // where the view was learned, and the robot makes its second experience
    // of the view at the first frame the view matches (lab: up to 0.9 m
    // short). Stepping onto that experience later along a link the map has,
    // at the frame the view matches best, the robot is as far past it as its
    // odometry since the link's start says: put on it, the robot would lose
    // that much travel, and the next link would say so (lab seed 23's robot
    // A lost 1.1 m on a step back onto its second experience of its start
    // view; its map 0.36 m, 0.04 m with the travel kept). A closure's new
    // link, an experience made where its view was learned and a panoramic
    // view (matched at its place only) put the robot on the experience, as
    // OpenRatSLAM does.
    if (p_.em.exp_step_keeps_travel == 0 || p_.lv.vt_panoramic != 0) return 0.0;
    const ExperienceMap& em = map_.experiences();
    if (!em.linked(at.experience, target)) return 0.0;
    const Experience& there = em.experience(target);
    if (where_learned(there.template_index) == target) return 0.0;
    const MapPose here = compose(em.experience(at.experience), at);
    const double past = std::cos(there.th) * (here.x - there.x) + std::sin(there.th) * (here.y - there.y);
    return std::max(past, 0.0);
}

std::uint32_t Robot::where_learned(std::uint32_t templ) const {
    // The first experience of the template's learner: the one made with it.
    const ExperienceMap& em = map_.experiences();
    const std::uint16_t learner = map_.templates().info(templ).id.robot;
    for (std::uint32_t e = map_.templates().info(templ).first_experience; e != kNone;
         e = em.experience(e).next_same_template)
        if (em.experience(e).id.robot == learner) return e;
    return kNone;
}

Action Robot::settle_switch(FrameResult& result) {
    if (pending_.target == pose_.experience) {  // only a crafted state or a merge could make it so
        pending_ = PendingSwitch{};
        return Action::None;
    }
    // The motion since the best match, in the robot's frame at that match,
    // carries over onto the target experience.
    const RelativePose best = pending_.at_best;
    const double c = std::cos(best.dth), s = std::sin(best.dth);
    const double ex = pose_.dx - best.dx, ey = pose_.dy - best.dy;
    const double past = travel_past_first_sight(best, pending_.target);
    result.travel_kept = past;
    const RelativePose after{pending_.target, past + c * ex + s * ey, -s * ex + c * ey, wrap_angle(pose_.dth - best.dth)};
    const double time_after = time_since_experience_ - pending_.time_at_best;
    const std::uint32_t target = pending_.target;
    pose_ = best;
    time_since_experience_ = pending_.time_at_best;
    pending_ = PendingSwitch{};
    link_to(target, result);
    pose_ = after;
    time_since_experience_ = time_after;
    travel_since_known_ = std::hypot(after.dx, after.dy);  // on known ground since the best match
    return result.loop_closure ? Action::LinkExperience : Action::SetExperience;
}

Action Robot::switch_to(std::uint32_t target, std::uint32_t templ, float error, FrameResult& result) {
    if (p_.em.exp_settle_frames <= 0) {
        link_to(target, result);
        return result.loop_closure ? Action::LinkExperience : Action::SetExperience;
    }
    pending_ = PendingSwitch{target, templ, error, pose_, time_since_experience_, 0, 0};
    return Action::None;
}

std::uint32_t Robot::nearest_experience(std::uint32_t templ, float& delta) const {
    const ExperienceMap& em = map_.experiences();
    std::uint32_t nearest = kNone;
    for (std::uint32_t e = map_.templates().info(templ).first_experience; e != kNone;
         e = em.experience(e).next_same_template) {
        const float d = pose_cells_.distance(best_, em.experience(e).pc);
        if (nearest == kNone || d < delta) {
            nearest = e;
            delta = d;
        }
    }
    return nearest;
}

Action Robot::relocalise(std::uint32_t templ, double t) {
    // No current experience (the first frame, or the robot lost track): a
    // known view whose experience the pose cells agree with places the
    // robot there, with no link, since no motion is known to lead there.
    float delta = 0.0f;
    const std::uint32_t nearest = nearest_experience(templ, delta);
    if (nearest != kNone && delta < static_cast<float>(p_.pc.exp_delta_pc_threshold)) {
        pose_ = RelativePose{nearest, 0.0, 0.0, 0.0};
        time_since_experience_ = 0.0;
        travel_since_known_ = 0.0;
        return Action::SetExperience;
    }
    return create_experience(templ, t) != kNone ? Action::CreateExperience : Action::None;
}

Action Robot::choose_action(std::uint32_t templ, float error, double t, FrameResult& result) {
    // A waiting switch is settled (or dropped) first; the frame's own template
    // is then handled as usual from where that leaves the robot.
    Action settled = Action::None;
    if (pending_.target != kNone) {
        const WaitOutcome outcome = pending_outcome(result);
        if (outcome == WaitOutcome::Wait) return Action::None;
        if (outcome == WaitOutcome::Drop) {
            drop_doubtful(result);
        } else if (still_here(templ)) {
            pending_ = PendingSwitch{};
        } else if (short_of_peer_place()) {
            drop_doubtful(result);
        } else {
            settled = settle_switch(result);
        }
    }
    if (templ == kNone) return settled;
    const ExperienceMap& em = map_.experiences();
    const std::uint32_t first = map_.templates().info(templ).first_experience;
    if (first == kNone) return create_experience(templ, t) != kNone ? Action::CreateExperience : settled;
    if (pose_.experience == kNone) return relocalise(templ, t);
    const float threshold = static_cast<float>(p_.pc.exp_delta_pc_threshold);
    const float delta = pose_cells_.distance(best_, em.experience(pose_.experience).pc);
    if (delta <= threshold && templ == prev_template_) return settled;

    // The template's experience nearest in pose-cell space.
    float nearest_delta = 0.0f;
    const std::uint32_t nearest = nearest_experience(templ, nearest_delta);
    if (nearest_delta < threshold) {
        if (nearest == pose_.experience) return settled;
        if (closure_passes_gate(nearest)) {
            const Action a = switch_to(nearest, templ, error, result);
            return a != Action::None ? a : settled;
        }
        ++counters_.closures_gated;
        result.closure_gated = true;
    }
    // No experience of this template near: a new place, unless the view is
    // still the current experience's own (exp_stay_on_same_view), where the
    // robot has only moved along the stretch that view is seen from.
    if (p_.em.exp_stay_on_same_view != 0 && still_here(templ)) return settled;
    return create_experience(templ, t) != kNone ? Action::CreateExperience : settled;
}

FrameResult Robot::process(const ImageView& image, double t, const Odometry* wheel, StageObserver* observer) {
    FrameResult result;
    // The motion reported with a frame covers the interval since the previous
    // one; the first frame (or a clock that went backwards) moves nothing.
    result.dt = (has_t_prev_ && t > t_prev_) ? t - t_prev_ : 0.0;
    t_prev_ = t;
    has_t_prev_ = true;

    const bool visual = wheel == nullptr || wheel->visual;
    if (visual) {
        result.odometry = vo_.process(image, result.dt);
        notify(observer, Stage::VisualOdometry);
    } else {
        result.odometry = *wheel;
    }
    // Across a gap neither the wheels nor the change of image say how far
    // the robot went (visual odometry still takes this frame as its reference).
    const bool gap = gap_next_;
    gap_next_ = false;
    if (gap) result.odometry = Odometry{};
    result.odometry.visual = visual;
    // A compass reads the heading, whatever the gap or the source of motion.
    compass_ = wheel != nullptr ? wheel->compass : kNoCompass;
    result.odometry.compass = compass_;
    // It heads visual odometry's turns too (the wheels come fused already).
    if (gap) compass_heading_.restart();
    else if (visual)
        result.odometry.vrot = compass_heading_.fuse(result.odometry.vrot, compass_, result.dt, p_.vo.compass_gain_per_s);

    local_view_.make_template(image);
    result.view = local_view_.match(map_.templates());
    const std::uint32_t templ = select_template(result.view, result.new_template);
    if (result.new_template) {
        result.view.index = templ;
        result.view.relative_heading = 0.0f;
        result.view.shift = 0;
    }
    notify(observer, Stage::LocalView);
    if (gap) {
        // A switch still waiting for its best match is made at the best match
        // before the gap: the motion up to there is known, and nothing after
        // the gap says where the robot went. A doubtful one is dropped: the
        // robot never got to its place.
        if (pending_.target != kNone) {
            if (pending_doubtful() || short_of_peer_place())
                drop_doubtful(result);
            else
                settle_switch(result);
        }
        // The same view on both sides of the gap: the robot has not left its
        // experience's place (a recording replayed from where it ended).
        result.lost_track = pose_.experience == kNone || !still_here(templ);
        if (result.lost_track) lose_track();
    }

    if (templ != kNone && !result.new_template) inject_view(templ, result.view.relative_heading);
    pose_cells_.step(result.odometry.vtrans, result.odometry.vrot, result.dt);
    best_ = pose_cells_.best();
    result.pose_cell = best_;
    notify(observer, Stage::PoseCells);

    dead_reckon(result.odometry, result.dt);
    // Across a gap the robot may have been carried: it has not stood still.
    still_s_ = !gap && standing_still(result.odometry) ? still_s_ + result.dt : 0.0;
    if (still_s_ == 0.0) next_solve_s_ = solve_gap_s_ = kAtRestAfterS;
    result.action = choose_action(templ, result.view.error, t, result);
    result.link_updates = map_.experiences().relax_bounded(p_.em.exp_loops);
    result.experience = pose_.experience;
    prev_template_ = templ;
    notify(observer, Stage::ExperienceMap);

    ++frame_;
    ++counters_.frames;
    return result;
}

bool Robot::solve_due() const {
    const ExperienceMap& em = map_.experiences();
    return p_.em.exp_solve_at_rest != 0 && still_s_ >= next_solve_s_ && !em.solved() && em.link_count() > 0;
}

PoseGraphResult Robot::solve_if_at_rest() {
    if (!solve_due()) return {};
    // A solve that fails (a singular system) waits its turn as well.
    next_solve_s_ = still_s_ + solve_gap_s_;
    solve_gap_s_ *= 2.0;
    return solve_at_rest(map_.experiences(), p_.em);
}

Robot::State Robot::state() const {
    State s;
    s.pose = pose_;
    s.best = best_;
    s.prev_template = prev_template_;
    s.time_since_experience = time_since_experience_;
    s.travel_since_known = travel_since_known_;
    s.t_prev = t_prev_;
    s.has_t_prev = has_t_prev_;
    s.frame = frame_;
    s.counters = counters_;
    s.next_template_seq = next_template_seq_;
    s.next_experience_seq = next_experience_seq_;
    s.next_link_seq = next_link_seq_;
    s.pending = pending_;
    return s;
}

void Robot::restore(const State& s) {
    pose_ = s.pose;
    best_ = s.best;
    prev_template_ = s.prev_template;
    time_since_experience_ = s.time_since_experience;
    travel_since_known_ = s.travel_since_known;
    t_prev_ = s.t_prev;
    has_t_prev_ = s.has_t_prev;
    frame_ = s.frame;
    counters_ = s.counters;
    next_template_seq_ = s.next_template_seq;
    next_experience_seq_ = s.next_experience_seq;
    next_link_seq_ = s.next_link_seq;
    pending_ = s.pending;
}

}  // namespace ratslam
