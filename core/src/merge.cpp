#include "ratslam/merge.hpp"

#include <algorithm>
#include <cmath>
#include <unordered_map>

#include "ratslam/angles.hpp"
#include "ratslam/local_view.hpp"

namespace ratslam {

namespace {

int wrap_int(long v, int n) {
    if (n <= 0) return 0;
    const long r = v % n;
    return static_cast<int>(r < 0 ? r + n : r);
}

float wrap_float(double v, int n) {
    if (n <= 0) return 0.0f;
    double r = std::fmod(v, static_cast<double>(n));
    if (r < 0.0) r += n;
    float out = static_cast<float>(r);
    // Rounding to float can land exactly on n.
    if (out >= static_cast<float>(n) || out < 0.0f) out = 0.0f;
    return out;
}

int round_cells(double v, int n) { return wrap_int(std::lround(v), n); }

// Where B's experiences and links go, worked out before `a` is touched.
struct Plan {
    std::uint32_t new_templates = 0, new_experiences = 0, new_links = 0;
    std::vector<bool> template_new, experience_new, link_new;
    bool join = false;
};

bool fail(std::string& error, const char* message) {
    error = message;
    return false;
}

bool check_arguments(const SharedMap& a, const SharedMap& b, std::uint32_t a_template, std::uint32_t b_template,
                     std::uint32_t b_experience, std::uint32_t a_experience, std::string& error) {
    const TemplateStore& at = a.templates();
    const TemplateStore& bt = b.templates();
    if (at.width() != bt.width() || at.height() != bt.height())
        return fail(error, "merge: template sizes differ between the two maps");
    if (a_template >= at.size()) return fail(error, "merge: a_template is not a template of map A");
    if (b_template >= bt.size()) return fail(error, "merge: b_template is not a template of map B");
    if (a_experience >= a.experiences().size()) return fail(error, "merge: a_experience is not an experience of map A");
    if (b_experience >= b.experiences().size()) return fail(error, "merge: b_experience is not an experience of map B");
    const ExperienceMap& be = b.experiences();
    for (std::uint32_t j = 0; j < be.size(); ++j)
        if (be.experience(j).template_index >= bt.size())
            return fail(error, "merge: map B has an experience without a valid template");
    for (std::uint32_t j = 0; j < be.link_count(); ++j)
        if (be.link(j).from >= be.size() || be.link(j).to >= be.size())
            return fail(error, "merge: map B has a link with an invalid endpoint");
    return true;
}

bool same_pair(std::uint32_t a0, std::uint32_t a1, std::uint32_t b0, std::uint32_t b1) {
    return (a0 == b0 && a1 == b1) || (a0 == b1 && a1 == b0);
}

// Remaps B's indices into the merged map and counts what is new, without
// changing `a`.
void plan_merge(const SharedMap& a, const SharedMap& b, std::uint32_t a_template, std::uint32_t b_template,
                std::uint32_t b_experience, std::uint32_t a_experience, Plan& plan, MergeResult& out) {
    const TemplateStore& at = a.templates();
    const TemplateStore& bt = b.templates();
    const ExperienceMap& ae = a.experiences();
    const ExperienceMap& be = b.experiences();

    // Templates (eq. 3.11): the matched one maps onto A's template k; any
    // GlobalId A has already maps onto that template; the rest are appended
    // in B's order.
    std::unordered_map<std::uint64_t, std::uint32_t> ids;
    ids.reserve(static_cast<std::size_t>(at.size()) + bt.size());
    for (std::uint32_t i = 0; i < at.size(); ++i) ids.emplace(id_key(at.info(i).id), i);
    out.template_map.assign(bt.size(), kNone);
    plan.template_new.assign(bt.size(), false);
    out.template_map[b_template] = a_template;
    for (std::uint32_t j = 0; j < bt.size(); ++j) {
        if (j == b_template) continue;
        const auto it = ids.find(id_key(bt.info(j).id));
        if (it != ids.end()) {
            out.template_map[j] = it->second;
            continue;
        }
        const std::uint32_t index = at.size() + plan.new_templates++;
        ids.emplace(id_key(bt.info(j).id), index);
        out.template_map[j] = index;
        plan.template_new[j] = true;
    }

    // Experiences (eq. 3.21): the same rule by GlobalId.
    ids.clear();
    for (std::uint32_t i = 0; i < ae.size(); ++i) ids.emplace(id_key(ae.experience(i).id), i);
    out.experience_map.assign(be.size(), kNone);
    plan.experience_new.assign(be.size(), false);
    for (std::uint32_t j = 0; j < be.size(); ++j) {
        const auto it = ids.find(id_key(be.experience(j).id));
        if (it != ids.end()) {
            out.experience_map[j] = it->second;
            continue;
        }
        const std::uint32_t index = ae.size() + plan.new_experiences++;
        ids.emplace(id_key(be.experience(j).id), index);
        out.experience_map[j] = index;
        plan.experience_new[j] = true;
    }

    // Links (eq. 3.22): skipped when A has the GlobalId already. Join links
    // of earlier merges are numbered per map, so those are recognised by
    // their endpoints instead.
    ids.clear();
    for (std::uint32_t i = 0; i < ae.link_count(); ++i)
        if (ae.link(i).id.robot != kMergeRobot) ids.emplace(id_key(ae.link(i).id), i);
    out.link_map.assign(be.link_count(), kNone);
    plan.link_new.assign(be.link_count(), false);
    for (std::uint32_t j = 0; j < be.link_count(); ++j) {
        const Link& l = be.link(j);
        const std::uint32_t from = out.experience_map[l.from], to = out.experience_map[l.to];
        if (l.id.robot == kMergeRobot) {
            if (from < ae.size() && to < ae.size() && ae.linked(from, to)) continue;
        } else {
            const auto it = ids.find(id_key(l.id));
            if (it != ids.end()) continue;
            ids.emplace(id_key(l.id), ae.link_count() + plan.new_links);
        }
        out.link_map[j] = ae.link_count() + plan.new_links++;
        plan.link_new[j] = true;
    }

    // The join (eq. 3.23), unless the two are one experience or linked.
    const std::uint32_t q = out.experience_map[b_experience];
    plan.join = q != a_experience && !(q < ae.size() && ae.linked(q, a_experience));
    for (std::uint32_t j = 0; plan.join && j < be.link_count(); ++j)
        if (plan.link_new[j] &&
            same_pair(out.experience_map[be.link(j).from], out.experience_map[be.link(j).to], q, a_experience))
            plan.join = false;
}

std::uint32_t next_join_seq(const SharedMap& a, const SharedMap& b) {
    std::uint32_t next = 0;
    for (const SharedMap* m : {&a, &b}) {
        const ExperienceMap& em = m->experiences();
        for (std::uint32_t i = 0; i < em.link_count(); ++i)
            if (em.link(i).id.robot == kMergeRobot) next = std::max(next, em.link(i).id.seq + 1);
    }
    return next;
}

bool check_remap(const Robot::State& s, std::size_t decay_size, const PoseCells& pc, const MergeTransform& t,
                 const MergeResult& remap, std::string& error) {
    if (pc.dim_xy() != t.dim_xy || pc.dim_th() != t.dim_th)
        return fail(error, "shift_robot: the transform's pose-cell dimensions differ from the robot's");
    if (s.pose.experience != kNone && s.pose.experience >= remap.experience_map.size())
        return fail(error, "shift_robot: the robot's current experience is not in the merge's remap");
    if (s.prev_template != kNone && s.prev_template >= remap.template_map.size())
        return fail(error, "shift_robot: the robot's previous template is not in the merge's remap");
    if (s.pending.target != kNone &&
        (s.pending.target >= remap.experience_map.size() || s.pending.templ >= remap.template_map.size()))
        return fail(error, "shift_robot: the robot's pending switch is not in the merge's remap");
    for (std::uint32_t index : remap.template_map)
        if (index != kNone && index >= decay_size)
            return fail(error, "shift_robot: a merged template index exceeds the robot's template capacity");
    return true;
}

// Moves a robot's private state by f and the remap; arguments checked.
void apply_shift(Robot& robot, Robot::State s, const std::vector<float>& decay,
                 const std::vector<std::uint64_t>& decay_frame, const MergeTransform& t, const MergeResult& remap) {
    PoseCells& pc = robot.pose_cells();
    // The activity packet sits at the robot's best estimate: roll it by the
    // whole cells that take the estimate where f takes it (f turns offsets
    // from its pivot, so that is not (dx, dy) unless the robot is at the pivot).
    const CellPose moved = apply_f(t, s.best);
    pc.roll(round_cells(static_cast<double>(moved.x) - s.best.x, t.dim_xy),
            round_cells(static_cast<double>(moved.y) - s.best.y, t.dim_xy), t.dth);
    s.best = moved;
    if (s.pose.experience != kNone) s.pose.experience = remap.experience_map[s.pose.experience];
    if (s.prev_template != kNone) s.prev_template = remap.template_map[s.prev_template];
    if (s.pending.target != kNone) {
        // The switch waits on in the merged map: its pose is relative to the
        // current experience, which keeps its own frame.
        s.pending.target = remap.experience_map[s.pending.target];
        s.pending.templ = remap.template_map[s.pending.templ];
        s.pending.at_best.experience = s.pose.experience;
    }
    robot.restore(s);

    // View-cell activity: the robot's values for its old templates go to
    // their merged indices; every other template starts fresh, as in the
    // Robot constructor.
    std::vector<float>& out_decay = robot.template_decay();
    std::vector<std::uint64_t>& out_frame = robot.template_decay_frame();
    std::fill(out_decay.begin(), out_decay.end(), static_cast<float>(robot.params().pc.vt_active_decay));
    std::fill(out_frame.begin(), out_frame.end(), std::uint64_t{0});
    for (std::size_t j = 0; j < remap.template_map.size() && j < decay.size(); ++j) {
        const std::uint32_t index = remap.template_map[j];
        if (index == kNone) continue;
        out_decay[index] = decay[j];
        out_frame[index] = decay_frame[j];
    }
}
}  // namespace

MapPose apply_g(const MergeTransform& t, const MapPose& p) {
    const double c = std::cos(t.rot), s = std::sin(t.rot);
    return MapPose{c * p.x - s * p.y + t.tx, s * p.x + c * p.y + t.ty, wrap_angle(p.th + t.rot)};
}

void apply_h(const MergeTransform& t, double& x, double& y) {
    const double c = std::cos(t.rot), s = std::sin(t.rot);
    const double rx = c * x - s * y, ry = s * x + c * y;
    x = rx;
    y = ry;
}

CellPose apply_f(const MergeTransform& t, CellPose c) {
    // The offset from the pivot the short way round the torus.
    const double half = 0.5 * t.dim_xy;
    double ox = wrap_float(static_cast<double>(c.x) - t.pivot_x + half, t.dim_xy) - half;
    double oy = wrap_float(static_cast<double>(c.y) - t.pivot_y + half, t.dim_xy) - half;
    const double turn = t.dth + static_cast<double>(t.fine_th);
    if (turn != 0.0) {
        const double a = 2.0 * kPi * turn / t.dim_th, ca = std::cos(a), sa = std::sin(a);
        const double rx = ca * ox - sa * oy, ry = sa * ox + ca * oy;
        ox = rx;
        oy = ry;
    }
    return CellPose{wrap_float(static_cast<double>(t.pivot_x) + t.dx + static_cast<double>(t.fine_x) + ox, t.dim_xy),
                    wrap_float(static_cast<double>(t.pivot_y) + t.dy + static_cast<double>(t.fine_y) + oy, t.dim_xy),
                    wrap_float(static_cast<double>(c.th) + turn, t.dim_th)};
}

MergeTransform identity_transform(int dim_xy, int dim_th) {
    MergeTransform t;
    t.dim_xy = dim_xy;
    t.dim_th = dim_th;
    return t;
}

namespace {

// f's whole shift, fractions included.
double total_x(const MergeTransform& t) { return t.dx + static_cast<double>(t.fine_x); }
double total_y(const MergeTransform& t) { return t.dy + static_cast<double>(t.fine_y); }
double total_th(const MergeTransform& t) { return t.dth + static_cast<double>(t.fine_th); }

// Splits a shift into whole cells in [0, n) and the fraction in [-0.5, 0.5].
void set_shift(double v, int n, int& whole, float& fine) {
    const long r = std::lround(v);
    whole = wrap_int(r, n);
    fine = static_cast<float>(v - static_cast<double>(r));
}

}  // namespace

MergeTransform inverse(const MergeTransform& t) {
    MergeTransform r = identity_transform(t.dim_xy, t.dim_th);
    // f(c) = p + d + R(c - p), so c = (p + d) - d + R^-1(c' - (p + d)).
    r.pivot_x = wrap_float(static_cast<double>(t.pivot_x) + total_x(t), t.dim_xy);
    r.pivot_y = wrap_float(static_cast<double>(t.pivot_y) + total_y(t), t.dim_xy);
    set_shift(-total_x(t), t.dim_xy, r.dx, r.fine_x);
    set_shift(-total_y(t), t.dim_xy, r.dy, r.fine_y);
    set_shift(-total_th(t), t.dim_th, r.dth, r.fine_th);
    // g(p) = R p + t, so p = R^-1 (p' - t).
    r.rot = wrap_angle(-t.rot);
    const double c = std::cos(r.rot), s = std::sin(r.rot);
    r.tx = -(c * t.tx - s * t.ty);
    r.ty = -(s * t.tx + c * t.ty);
    return r;
}

MergeTransform compose(const MergeTransform& second, const MergeTransform& first) {
    MergeTransform r = identity_transform(first.dim_xy, first.dim_th);
    // g: R2 (R1 p + t1) + t2.
    r.rot = wrap_angle(first.rot + second.rot);
    const double c2 = std::cos(second.rot), s2 = std::sin(second.rot);
    r.tx = c2 * first.tx - s2 * first.ty + second.tx;
    r.ty = s2 * first.tx + c2 * first.ty + second.ty;
    // f: about the first's pivot p1, second(first(c)) = second(first(p1)) + R(c - p1),
    // R turning by both heading shifts.
    set_shift(total_th(first) + total_th(second), first.dim_th, r.dth, r.fine_th);
    const CellPose p1{first.pivot_x, first.pivot_y, 0.0f};
    const CellPose image = apply_f(second, apply_f(first, p1));
    const double half = 0.5 * first.dim_xy;
    r.pivot_x = p1.x;
    r.pivot_y = p1.y;
    set_shift(wrap_float(static_cast<double>(image.x) - p1.x + half, first.dim_xy) - half, first.dim_xy, r.dx,
              r.fine_x);
    set_shift(wrap_float(static_cast<double>(image.y) - p1.y + half, first.dim_xy) - half, first.dim_xy, r.dy,
              r.fine_y);
    return r;
}

void fit_f_to_g(MergeTransform& t, double shift_x, double shift_y, double frame_turn) {
    const double half_th = 0.5 * t.dim_th;
    const double cells_turn = wrap_angle(t.rot - frame_turn) * t.dim_th / (2.0 * kPi);
    const double turn = wrap_float(cells_turn + half_th, t.dim_th) - half_th;
    set_shift(turn, t.dim_th, t.dth, t.fine_th);
    const double half = 0.5 * t.dim_xy;
    set_shift(wrap_float(shift_x + half, t.dim_xy) - half, t.dim_xy, t.dx, t.fine_x);
    set_shift(wrap_float(shift_y + half, t.dim_xy) - half, t.dim_xy, t.dy, t.fine_y);
}

double map_turn_from_cells(const Experience& e, int dim_th) {
    return wrap_angle(e.th - static_cast<double>(e.pc.th) * 2.0 * kPi / dim_th);
}

void map_transform(const MapPose& q, const MapPose& r, MergeTransform& t) {
    // H rotates by theta_r - theta_q (see merge.hpp for the sign), then
    // g(p) = H (p - p_q) + p_r = H p + (p_r - H p_q).
    t.rot = wrap_angle(r.th - q.th);
    double hx = q.x, hy = q.y;
    apply_h(t, hx, hy);
    t.tx = r.x - hx;
    t.ty = r.y - hy;
}

void map_transform(const Experience& e_q, const Experience& e_r, MergeTransform& t) {
    map_transform(pose_of(e_q), pose_of(e_r), t);
}

MergeTransform compute_transform(const SharedMap& a, std::uint32_t a_template, const SharedMap& b,
                                 std::uint32_t b_template, std::uint32_t b_experience, int dim_xy, int dim_th,
                                 float relative_heading) {
    MergeTransform t;
    t.dim_xy = dim_xy;
    t.dim_th = dim_th;
    if (a_template >= a.templates().size() || b_template >= b.templates().size()) return t;
    // f (eq. 3.8): B's link for the matched view must activate the cells of
    // A's. The view B saw at heading psi_b is A's template seen
    // relative_heading later in heading, so in A's cells it stands at
    // pc_th_a + relative_heading (in cells), as Robot::inject_view does.
    const TemplateStore::Info& ia = a.templates().info(a_template);
    const TemplateStore::Info& ib = b.templates().info(b_template);
    const double rel_cells = static_cast<double>(relative_heading) * dim_th / (2.0 * kPi);
    t.dx = round_cells(static_cast<double>(ia.pc_x) - ib.pc_x, dim_xy);
    t.dy = round_cells(static_cast<double>(ia.pc_y) - ib.pc_y, dim_xy);
    t.dth = round_cells(static_cast<double>(ia.pc_th) + rel_cells - ib.pc_th, dim_th);
    t.pivot_x = ib.pc_x;
    t.pivot_y = ib.pc_y;
    // g (eq. 3.18-3.19): e_q onto e_r, the first experience of A's template.
    const std::uint32_t r = ia.first_experience;
    if (b_experience >= b.experiences().size() || r == kNone || r >= a.experiences().size()) return t;
    map_transform(b.experiences().experience(b_experience), a.experiences().experience(r), t);
    return t;
}

bool merge_into(SharedMap& a, const SharedMap& b, std::uint32_t a_template, std::uint32_t b_template,
                std::uint32_t b_experience, std::uint32_t a_experience, const MergeTransform& t, MergeResult& out,
                std::string& error) {
    out = MergeResult{};
    error.clear();
    if (&a == &b) return fail(error, "merge: a map cannot be merged into itself");
    if (t.dim_xy <= 0 || t.dim_th <= 0) return fail(error, "merge: the transform has no pose-cell dimensions");
    if (!check_arguments(a, b, a_template, b_template, b_experience, a_experience, error)) return false;

    Plan plan;
    plan_merge(a, b, a_template, b_template, b_experience, a_experience, plan, out);
    TemplateStore& at = a.templates();
    ExperienceMap& ae = a.experiences();
    const std::uint64_t links_needed = std::uint64_t{plan.new_links} + (plan.join ? 1u : 0u);
    bool ok = true;
    if (std::uint64_t{at.size()} + plan.new_templates > at.capacity())
        ok = fail(error, "merge: the template arena of map A is too small");
    else if (std::uint64_t{ae.size()} + plan.new_experiences > ae.capacity())
        ok = fail(error, "merge: the experience arena of map A is too small");
    else if (std::uint64_t{ae.link_count()} + links_needed > ae.link_capacity())
        ok = fail(error, "merge: the link arena of map A is too small");
    if (!ok) {
        out = MergeResult{};
        return false;
    }
    const std::uint32_t join_seq = next_join_seq(a, b);

    // V and B (eq. 3.11, 3.13).
    const TemplateStore& bt = b.templates();
    for (std::uint32_t j = 0; j < bt.size(); ++j) {
        if (!plan.template_new[j]) continue;
        TemplateStore::Info info = bt.info(j);
        info.first_experience = kNone;
        const CellPose c = apply_f(t, CellPose{info.pc_x, info.pc_y, info.pc_th});
        info.pc_x = c.x;
        info.pc_y = c.y;
        info.pc_th = c.th;
        out.template_map[j] = at.add(info.id, bt.pixels(j), info);
        ++out.templates_added;
    }

    // G (eq. 3.21-3.23).
    const ExperienceMap& be = b.experiences();
    for (std::uint32_t j = 0; j < be.size(); ++j) {
        if (!plan.experience_new[j]) continue;
        Experience e = be.experience(j);
        const MapPose p = apply_g(t, pose_of(e));
        e.x = p.x;
        e.y = p.y;
        e.th = p.th;
        e.pc = apply_f(t, e.pc);
        e.template_index = out.template_map[e.template_index];
        out.experience_map[j] = a.add_experience(e);
        ++out.experiences_added;
    }
    for (std::uint32_t j = 0; j < be.link_count(); ++j) {
        if (!plan.link_new[j]) continue;
        const Link& l = be.link(j);
        out.link_map[j] = ae.add_link(l.id, out.experience_map[l.from], out.experience_map[l.to],
                                      LinkGeometry{l.d, l.heading, l.facing}, l.dt);
        ++out.links_added;
    }
    if (plan.join) {
        out.join_link = ae.add_link(GlobalId{kMergeRobot, join_seq}, out.experience_map[b_experience], a_experience,
                                    LinkGeometry{0.0, 0.0, 0.0}, 0.0);
        ++out.links_added;
    }
    return true;
}

bool shift_robot(Robot& robot, const MergeTransform& t, const MergeResult& remap, std::string& error) {
    error.clear();
    const Robot::State s = robot.state();
    if (!check_remap(s, robot.template_decay().size(), robot.pose_cells(), t, remap, error)) return false;
    const std::vector<float> decay = robot.template_decay();
    const std::vector<std::uint64_t> decay_frame = robot.template_decay_frame();
    apply_shift(robot, s, decay, decay_frame, t, remap);
    return true;
}

bool move_robot(const Robot& from, Robot& to, const MergeTransform& t, const MergeResult& remap,
                std::string& error) {
    error.clear();
    if (&from == &to) return shift_robot(to, t, remap, error);
    if (from.id() != to.id()) return fail(error, "move_robot: the two robots have different ids");
    if (from.pose_cells().dim_xy() != to.pose_cells().dim_xy() ||
        from.pose_cells().dim_th() != to.pose_cells().dim_th())
        return fail(error, "move_robot: the two robots' pose cells differ in size");
    const Robot::State s = from.state();
    if (!check_remap(s, to.template_decay().size(), to.pose_cells(), t, remap, error)) return false;

    std::copy(from.pose_cells().activity(), from.pose_cells().activity() + from.pose_cells().cell_count(),
              to.pose_cells().activity());
    const VisualOdometry& vo = from.visual_odometry();
    to.visual_odometry().restore(vo.primed(), vo.trans_profile(), vo.rot_profile());
    apply_shift(to, s, from.template_decay(), from.template_decay_frame(), t, remap);
    return true;
}

bool is_join(const ExperienceMap& map, const Link& l) {
    return l.dt == 0.0 && map.experience(l.from).id.robot != map.experience(l.to).id.robot;
}

std::vector<std::uint32_t> parallel_link_counts(const ExperienceMap& map) {
    // Places by union-find over the joins (path halving).
    std::vector<std::uint32_t> place(map.size());
    for (std::uint32_t i = 0; i < map.size(); ++i) place[i] = i;
    auto find = [&place](std::uint32_t i) {
        while (place[i] != i) i = place[i] = place[place[i]];
        return i;
    };
    for (std::uint32_t i = 0; i < map.link_count(); ++i) {
        const Link& l = map.link(i);
        if (is_join(map, l)) place[find(l.from)] = find(l.to);
    }
    // Each link's unordered pair of places (joins: none), counted.
    constexpr std::uint64_t kJoin = ~std::uint64_t{0};
    std::vector<std::uint64_t> pair(map.link_count(), kJoin);
    std::unordered_map<std::uint64_t, std::uint32_t> between;
    for (std::uint32_t i = 0; i < map.link_count(); ++i) {
        const Link& l = map.link(i);
        if (is_join(map, l)) continue;
        const std::uint64_t p = find(l.from), q = find(l.to);
        pair[i] = p < q ? p << 32 | q : q << 32 | p;
        ++between[pair[i]];
    }
    std::vector<std::uint32_t> counts(map.link_count(), 1);
    for (std::uint32_t i = 0; i < map.link_count(); ++i)
        if (pair[i] != kJoin) counts[i] = between[pair[i]];
    return counts;
}

}  // namespace ratslam
