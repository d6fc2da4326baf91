#include "ratslam/delta.hpp"

#include <algorithm>
#include <cmath>

namespace ratslam {

namespace {

Delta template_delta(const TemplateStore& store, std::uint32_t i) {
    const TemplateStore::Info& info = store.info(i);
    Delta d;
    d.kind = DeltaKind::Template;
    d.templ.id = info.id;
    d.templ.mean = info.mean;
    d.templ.pc_x = info.pc_x;
    d.templ.pc_y = info.pc_y;
    d.templ.pc_th = info.pc_th;
    d.templ.compass = info.compass;
    d.templ.pixels = store.pixels(i);
    d.templ.cells = static_cast<std::uint32_t>(store.cells());
    return d;
}

Delta experience_delta(const SharedMap& map, std::uint32_t i) {
    const Experience& e = map.experiences().experience(i);
    Delta d;
    d.kind = DeltaKind::Experience;
    d.experience.id = e.id;
    d.experience.template_id = map.templates().info(e.template_index).id;
    d.experience.x = e.x;
    d.experience.y = e.y;
    d.experience.th = e.th;
    d.experience.pc = e.pc;
    d.experience.t_created = e.t_created;
    return d;
}

Delta link_delta(const ExperienceMap& em, std::uint32_t i) {
    const Link& l = em.link(i);
    Delta d;
    d.kind = DeltaKind::Link;
    d.link.id = l.id;
    d.link.from = em.experience(l.from).id;
    d.link.to = em.experience(l.to).id;
    d.link.d = l.d;
    d.link.heading = l.heading;
    d.link.facing = l.facing;
    d.link.dt = l.dt;
    return d;
}

ApplyStatus apply_template(SharedMap& map, const TemplateDelta& d, const MergeTransform& t) {
    TemplateStore& store = map.templates();
    if (store.find(d.id) != kNone) return ApplyStatus::Duplicate;
    if (d.pixels == nullptr || d.cells != static_cast<std::uint32_t>(store.cells())) return ApplyStatus::Invalid;
    const CellPose c = apply_f(t, CellPose{d.pc_x, d.pc_y, d.pc_th});
    TemplateStore::Info info;
    info.id = d.id;
    info.mean = d.mean;
    info.pc_x = c.x;
    info.pc_y = c.y;
    info.pc_th = c.th;
    info.compass = d.compass;
    return store.add(d.id, d.pixels, info) == kNone ? ApplyStatus::Full : ApplyStatus::Applied;
}

ApplyStatus apply_experience(SharedMap& map, const ExperienceDelta& d, const MergeTransform& t) {
    if (map.experiences().find_experience(d.id) != kNone) return ApplyStatus::Duplicate;
    const std::uint32_t templ = map.templates().find(d.template_id);
    if (templ == kNone) return ApplyStatus::Missing;
    Experience e;
    e.id = d.id;
    const MapPose p = apply_g(t, MapPose{d.x, d.y, d.th});
    e.x = p.x;
    e.y = p.y;
    e.th = p.th;
    e.pc = apply_f(t, d.pc);
    e.template_index = templ;
    e.t_created = d.t_created;
    return map.add_experience(e) == kNone ? ApplyStatus::Full : ApplyStatus::Applied;
}

// An experience nothing links to or from yet was just applied from a delta:
// its place is best given by the link that reaches it.
void place_by_link(ExperienceMap& em, std::uint32_t from, std::uint32_t to, const LinkDelta& d) {
    Experience& e = em.experience(to);
    if (e.first_in != kNone || e.first_out != kNone) return;
    const Experience& f = em.experience(from);
    e.x = f.x + d.d * std::cos(f.th + d.heading);
    e.y = f.y + d.d * std::sin(f.th + d.heading);
    e.th = wrap_angle(f.th + d.facing);
}

ApplyStatus apply_link(SharedMap& map, const LinkDelta& d) {
    ExperienceMap& em = map.experiences();
    const std::uint32_t from = em.find_experience(d.from), to = em.find_experience(d.to);
    if (from == kNone || to == kNone) return ApplyStatus::Missing;
    if (from == to || em.linked(from, to)) return ApplyStatus::Duplicate;
    if (em.find_link(d.id) != kNone) return ApplyStatus::Duplicate;
    place_by_link(em, from, to, d);
    return em.add_link(d.id, from, to, LinkGeometry{d.d, d.heading, d.facing}, d.dt) == kNone ? ApplyStatus::Full
                                                                                              : ApplyStatus::Applied;
}


}  // namespace

void collect_deltas(const SharedMap& map, std::uint16_t robot, DeltaCursor& cursor, std::vector<Delta>& out) {
    const TemplateStore& store = map.templates();
    for (; cursor.templates < store.size(); ++cursor.templates)
        if (store.info(cursor.templates).id.robot == robot) out.push_back(template_delta(store, cursor.templates));
    const ExperienceMap& em = map.experiences();
    for (; cursor.experiences < em.size(); ++cursor.experiences)
        if (em.experience(cursor.experiences).id.robot == robot) out.push_back(experience_delta(map, cursor.experiences));
    for (; cursor.links < em.link_count(); ++cursor.links)
        if (em.link(cursor.links).id.robot == robot) out.push_back(link_delta(em, cursor.links));
}

ApplyStatus apply_delta(SharedMap& map, const Delta& d, const MergeTransform& t) {
    switch (d.kind) {
        case DeltaKind::Template: return apply_template(map, d.templ, t);
        case DeltaKind::Experience: return apply_experience(map, d.experience, t);
        case DeltaKind::Link: return apply_link(map, d.link);
        case DeltaKind::Merge: break;
    }
    return ApplyStatus::Invalid;
}

std::uint64_t structure_digest(const SharedMap& map) {
    std::uint64_t sum = 0;
    const TemplateStore& store = map.templates();
    const ExperienceMap& em = map.experiences();
    for (std::uint32_t i = 0; i < em.size(); ++i) sum += mix64(id_key(em.experience(i).id) ^ 0x2000000000000ull);
    for (std::uint32_t i = 0; i < em.link_count(); ++i) {
        std::uint64_t a = id_key(em.experience(em.link(i).from).id), b = id_key(em.experience(em.link(i).to).id);
        if (a > b) std::swap(a, b);
        sum += mix64(mix64(a) ^ b);
    }
    return mix64(sum ^ (std::uint64_t{store.size()} << 40) ^ (std::uint64_t{em.size()} << 20) ^ em.link_count());
}

}  // namespace ratslam
