#include "ratslam/merge_evidence.hpp"

#include <algorithm>
#include <cmath>

namespace ratslam {

bool template_is_ambiguous(const SharedMap& map, std::uint32_t index, double spread) {
    if (spread <= 0.0 || index >= map.templates().size()) return false;
    const ExperienceMap& em = map.experiences();
    const std::uint32_t first = map.templates().info(index).first_experience;
    if (first == kNone) return false;
    const Experience& f = em.experience(first);
    for (std::uint32_t e = em.experience(first).next_same_template; e != kNone; e = em.experience(e).next_same_template) {
        const Experience& x = em.experience(e);
        if (std::hypot(x.x - f.x, x.y - f.y) > spread) return true;
    }
    return false;
}

MergeEvidence::MergeEvidence(const MergeEvidenceParams& params)
    : p_(params), run_(static_cast<std::size_t>(std::max(1, params.min_matches))) {}

MapPose matched_view_pose(const MapPose& robot, float relative_heading) {
    return MapPose{robot.x, robot.y, wrap_angle(robot.th - static_cast<double>(relative_heading))};
}

bool MergeEvidence::agree(const MergeTransform& a, const MergeTransform& b) const {
    return std::hypot(a.tx - b.tx, a.ty - b.ty) <= p_.max_translation &&
           std::fabs(wrap_angle(a.rot - b.rot)) <= p_.max_rotation;
}

void MergeEvidence::miss(std::uint64_t frame) {
    if (count_ > 0 && frame - run_[count_ - 1].frame > static_cast<std::uint64_t>(p_.max_gap_frames)) count_ = 0;
}

bool MergeEvidence::add(const MergeCandidate& c) {
    miss(c.frame);
    if (count_ > 0) {
        if (!agree(run_[0].seen, c.seen)) {
            // A match that contradicts the run: the run was (or this is) an
            // aliased match. Start again from this one.
            ++inconsistent_;
            count_ = 0;
        } else {
            // The same peer view again is no new evidence: keep the newest.
            for (std::size_t i = 0; i < count_; ++i)
                if (run_[i].peer_template == c.peer_template) {
                    run_[i] = c;
                    std::rotate(run_.begin() + static_cast<long>(i), run_.begin() + static_cast<long>(i) + 1,
                                run_.begin() + static_cast<long>(count_));
                    return ready();
                }
        }
    }
    if (count_ == run_.size()) {
        std::rotate(run_.begin(), run_.begin() + 1, run_.end());
        --count_;
    }
    run_[count_++] = c;
    return ready();
}

// One of B's experiences seen as a view: does it match one of A's templates,
// and which transform would that match imply?
bool compass_agrees(float peer_compass, double own_compass, float relative_heading, double tolerance) {
    if (!(tolerance > 0.0) || std::isnan(peer_compass) || std::isnan(own_compass)) return true;
    // The view is the template seen relative_heading further round: the
    // robot faced that much further round than the template's learner.
    const double learner_facing = own_compass - static_cast<double>(relative_heading);
    return std::fabs(wrap_angle(learner_facing - static_cast<double>(peer_compass))) <= tolerance;
}

CompassCheck check_view_compass(double compass, float peer_compass, float peer_relative, float own_compass,
                                float own_relative, double tolerance) {
    CompassCheck c;
    c.agrees = compass_agrees(peer_compass, compass, peer_relative, tolerance) &&
               compass_agrees(own_compass, compass, own_relative, tolerance);
    c.checked = tolerance > 0.0 && !std::isnan(compass) && !std::isnan(peer_compass) && !std::isnan(own_compass);
    return c;
}

bool experience_candidate(const LocalView& matcher, const SharedMap& a, const SharedMap& b, std::uint32_t b_experience,
                          const Params& params, const MergeEvidenceParams& evidence, MergeCandidate& c) {
    const double spread = evidence.ambiguous_spread;
    const Experience& e = b.experiences().experience(b_experience);
    const std::uint32_t b_template = e.template_index;
    const TemplateStore& bt = b.templates();
    const ViewMatch m = matcher.match(bt.pixels(b_template), bt.info(b_template).mean, a.templates());
    if (!peer_view_matches(m, params.lv)) return false;
    if (a.templates().info(m.index).first_experience == kNone) return false;
    // A view either robot saw in more than one place is no evidence of where.
    if (template_is_ambiguous(a, m.index, spread) || template_is_ambiguous(b, b_template, spread)) return false;
    if (!compass_agrees(a.templates().info(m.index).compass, bt.info(b_template).compass, m.relative_heading,
                        evidence.compass_tolerance))
        return false;
    c.frame = b_experience;
    c.peer_template = m.index;
    c.own_template = b_template;
    c.own_experience = b_experience;
    c.error = m.error;
    c.relative_heading = m.relative_heading;
    c.transform = compute_transform(a, m.index, b, b_template, b_experience, params.pc.pc_dim_xy,
                                    params.pc.pc_dim_th, m.relative_heading);
    c.seen = c.transform;
    if (params.em.exp_join_view_turn != 0)
        c.forward_turn =
            matcher.forward_turn(bt.pixels(b_template), a.templates().pixels(m.index), m, params.vo.camera_fov_deg);
    if (params.em.exp_join_along_track != 0)
        c.along = along_track_offset(matcher, a, a.templates().info(m.index).first_experience, b, b_experience);
    return true;
}

bool find_run(const std::vector<MergeCandidate>& candidates, MergeEvidence& run) {
    std::uint32_t next = 0;  // the experience the run has reached
    for (const MergeCandidate& c : candidates) {
        for (; next < c.own_experience; ++next) run.miss(next);
        next = c.own_experience + 1;
        if (run.add(c)) return true;
    }
    return false;
}

bool view_error_minimum(double s_behind, double e_behind, double e_here, double s_ahead, double e_ahead,
                        double& at) {
    if (!(s_behind < 0.0 && s_ahead > 0.0)) return false;
    // The V's slope is the steeper side's: the least lies on the other side.
    const double slope_behind = (e_behind - e_here) / -s_behind, slope_ahead = (e_ahead - e_here) / s_ahead;
    if (e_behind >= e_ahead) {
        if (!(slope_behind > 0.0)) return false;
        at = (s_ahead - (e_ahead - e_here) / slope_behind) / 2.0;
    } else {
        if (!(slope_ahead > 0.0)) return false;
        at = (s_behind + (e_behind - e_here) / slope_ahead) / 2.0;
    }
    at = std::clamp(at, s_behind / 2.0, s_ahead / 2.0);
    return true;
}

namespace {

// An experience's nearest neighbours behind and ahead on its robot's own
// track (kNone: none), and how far along its heading they lie.
struct TrackNeighbours {
    std::uint32_t behind = kNone, ahead = kNone;
    double s_behind = 0.0, s_ahead = 0.0;
};

TrackNeighbours track_neighbours(const ExperienceMap& em, std::uint32_t e) {
    const Experience& x = em.experience(e);
    const double c = std::cos(x.th), s = std::sin(x.th);
    TrackNeighbours n;
    auto consider = [&](std::uint32_t other) {
        const Experience& y = em.experience(other);
        // The robot's own track only, not a join to another robot's place.
        if (y.id.robot != x.id.robot) return;
        const double dx = y.x - x.x, dy = y.y - x.y;
        const double along = c * dx + s * dy, across = -s * dx + c * dy;
        if (std::fabs(across) >= std::fabs(along)) return;
        if (along < 0.0 && (n.behind == kNone || along > n.s_behind)) {
            n.behind = other;
            n.s_behind = along;
        } else if (along > 0.0 && (n.ahead == kNone || along < n.s_ahead)) {
            n.ahead = other;
            n.s_ahead = along;
        }
    };
    for (std::uint32_t l = x.first_out; l != kNone; l = em.link(l).next_out) consider(em.link(l).to);
    for (std::uint32_t l = x.first_in; l != kNone; l = em.link(l).next_in) consider(em.link(l).from);
    return n;
}

// Where `view` (a template's pixels) was seen along the track of `track`'s
// experience `e` from it, by view_error_minimum; false without a neighbour
// either side or a V.
bool seen_along(const LocalView& matcher, const std::uint8_t* view, const SharedMap& track, std::uint32_t e,
                double& at) {
    const ExperienceMap& em = track.experiences();
    const TrackNeighbours n = track_neighbours(em, e);
    if (n.behind == kNone || n.ahead == kNone) return false;
    const TemplateStore& ts = track.templates();
    auto error_at = [&](std::uint32_t x) {
        return static_cast<double>(matcher.error_between(view, ts.pixels(em.experience(x).template_index)));
    };
    return view_error_minimum(n.s_behind, error_at(n.behind), error_at(e), n.s_ahead, error_at(n.ahead), at);
}

}  // namespace

double along_track_offset(const LocalView& matcher, const SharedMap& a, std::uint32_t a_experience,
                          const SharedMap& b, std::uint32_t b_experience) {
    if (a_experience >= a.experiences().size() || b_experience >= b.experiences().size()) return 0.0;
    const std::uint8_t* a_view = a.templates().pixels(a.experiences().experience(a_experience).template_index);
    const std::uint8_t* b_view = b.templates().pixels(b.experiences().experience(b_experience).template_index);
    double sum = 0.0, at = 0.0;
    int estimates = 0;
    // B's view along A's track places B's experience; A's view along B's
    // track places A's, so B's lies as far the other way.
    if (seen_along(matcher, b_view, a, a_experience, at)) {
        sum += at;
        ++estimates;
    }
    if (seen_along(matcher, a_view, b, b_experience, at)) {
        sum -= at;
        ++estimates;
    }
    return estimates == 0 ? 0.0 : sum / estimates;
}

namespace {

// The join from B's experience to A's for candidate `c`: A's lies c.along
// behind B's (ahead, if negative) along its heading, facing back by the
// view's turn. Of zero length (no estimate, or the key off) it points at 0,
// as the thesis's join and every join before exp_join_along_track did, so
// those maps stay bit for bit.
LinkGeometry join_geometry(const MergeCandidate& c) {
    const double facing = -c.forward_turn;
    if (c.along == 0.0) return LinkGeometry{0.0, 0.0, facing};
    return LinkGeometry{std::fabs(c.along), wrap_angle(facing + (c.along > 0.0 ? kPi : 0.0)), facing};
}

// Joins B's experience of every candidate whose g agrees with `g` to A's
// experience of the matched template, but `skip` (B's, in B's map), pairs
// already linked and what does not fit the link arena.
std::uint32_t join_agreeing(SharedMap& merged, const std::vector<MergeCandidate>& candidates,
                            const MergeEvidence& rule, const MergeTransform& g, std::uint32_t skip,
                            const MergeResult& remap) {
    ExperienceMap& em = merged.experiences();
    std::uint32_t next_seq = 0;
    for (std::uint32_t i = 0; i < em.link_count(); ++i)
        if (em.link(i).id.robot == kMergeRobot) next_seq = std::max(next_seq, em.link(i).id.seq + 1);
    std::uint32_t added = 0;
    for (const MergeCandidate& c : candidates) {
        if (c.own_experience == skip || !rule.agree(g, c.transform)) continue;
        const std::uint32_t from = remap.experience_map[c.own_experience];
        const std::uint32_t to = merged.templates().info(c.peer_template).first_experience;
        if (from == kNone || to == kNone || from == to || em.linked(from, to)) continue;
        // One place, B's forward view turned forward_turn further round
        // than A's (0 unless exp_join_view_turn; lab, 24 seeds: the offline
        // joins' facing 3.8 -> 0.8 degrees RMS off the ground truth's), the
        // two experiences c.along apart (0 unless exp_join_along_track).
        if (em.add_link(GlobalId{kMergeRobot, next_seq}, from, to, join_geometry(c), 0.0) == kNone)
            break;
        ++next_seq;
        ++added;
    }
    return added;
}

}  // namespace

// The thesis joins the two maps at the one matched view (eq. 3.23). Every
// other place the two robots both saw, matched with a transform that agrees
// with the merge's, is as good a join: linking them all holds B's part in
// place along the whole overlap instead of pivoting it about one point.
// Returns the number of joins added.
std::uint32_t add_consistent_joins(SharedMap& merged, const std::vector<MergeCandidate>& candidates,
                                   const MergeEvidence& rule, const MergeCandidate& used, const MergeResult& remap) {
    return join_agreeing(merged, candidates, rule, used.transform, used.own_experience, remap);
}

std::uint32_t add_closing_joins(SharedMap& merged, const std::vector<MergeCandidate>& candidates,
                                const MergeEvidenceParams& params, const MergeCandidate& used,
                                const MergeResult& remap, std::vector<MapClosure>& closures) {
    MergeEvidence run(params);
    std::vector<MergeTransform> placed{used.transform};  // the merge's g and each closure's
    std::uint32_t added = 0;
    for (const MergeCandidate& c : candidates) {
        // A match that one of the transforms explains is no new meeting (and
        // no break in one: B may see a known place between two others).
        if (std::any_of(placed.begin(), placed.end(), [&](const MergeTransform& t) { return run.agree(t, c.transform); }))
            continue;
        if (!run.add(c)) continue;
        const MergeCandidate& last = run.latest();
        const std::uint32_t n = join_agreeing(merged, candidates, run, last.transform, kNone, remap);
        placed.push_back(last.transform);
        run.reset();
        if (n == 0) continue;
        MapClosure m;
        m.own_experience = last.own_experience;
        m.peer_experience = merged.templates().info(last.peer_template).first_experience;
        m.joins = n;
        m.transform = last.transform;
        closures.push_back(m);
        added += n;
    }
    return added;
}

}  // namespace ratslam
