#include "ratslam/map_file.hpp"

#include <array>
#include <cmath>
#include <cstdio>
#include <cstring>

namespace ratslam {

namespace {

constexpr std::array<std::uint8_t, 8> kMagic = {'R', 'A', 'T', 'S', 'L', 'A', 'M', 0x1a};
constexpr std::size_t kHeaderSize = 8 + 4 + 4 + 8;
constexpr std::size_t kTrailerSize = 4;

std::array<std::uint32_t, 256> make_crc_table() {
    std::array<std::uint32_t, 256> table{};
    for (std::uint32_t i = 0; i < 256; ++i) {
        std::uint32_t c = i;
        for (int k = 0; k < 8; ++k) c = (c & 1u) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
        table[i] = c;
    }
    return table;
}

class Writer {
public:
    void u8(std::uint8_t v) { out_.push_back(v); }
    void u16(std::uint16_t v) { put(v, 2); }
    void u32(std::uint32_t v) { put(v, 4); }
    void u64(std::uint64_t v) { put(v, 8); }
    void i32(int v) { u32(static_cast<std::uint32_t>(v)); }
    void f32(float v) {
        std::uint32_t bits;
        std::memcpy(&bits, &v, 4);
        u32(bits);
    }
    void f64(double v) {
        std::uint64_t bits;
        std::memcpy(&bits, &v, 8);
        u64(bits);
    }
    void bytes(const std::uint8_t* p, std::size_t n) { out_.insert(out_.end(), p, p + n); }
    std::vector<std::uint8_t>& buffer() { return out_; }

private:
    void put(std::uint64_t v, int n) {
        for (int i = 0; i < n; ++i) out_.push_back(static_cast<std::uint8_t>(v >> (8 * i)));
    }
    std::vector<std::uint8_t> out_;
};

// Bounds-checked reader: once a read runs past the end, every later read
// returns zero and ok() is false.
class Reader {
public:
    Reader(const std::uint8_t* p, std::size_t n) : p_(p), n_(n) {}
    bool ok() const { return ok_; }
    std::size_t remaining() const { return n_ - pos_; }
    std::uint8_t u8() { return static_cast<std::uint8_t>(get(1)); }
    std::uint16_t u16() { return static_cast<std::uint16_t>(get(2)); }
    std::uint32_t u32() { return static_cast<std::uint32_t>(get(4)); }
    std::uint64_t u64() { return get(8); }
    int i32() { return static_cast<int>(u32()); }
    float f32() {
        const std::uint32_t bits = u32();
        float v;
        std::memcpy(&v, &bits, 4);
        return v;
    }
    double f64() {
        const std::uint64_t bits = u64();
        double v;
        std::memcpy(&v, &bits, 8);
        return v;
    }
    const std::uint8_t* bytes(std::size_t n) {
        if (!ok_ || n > remaining()) {
            ok_ = false;
            return nullptr;
        }
        const std::uint8_t* p = p_ + pos_;
        pos_ += n;
        return p;
    }

private:
    std::uint64_t get(int n) {
        if (!ok_ || static_cast<std::size_t>(n) > remaining()) {
            ok_ = false;
            return 0;
        }
        std::uint64_t v = 0;
        for (int i = 0; i < n; ++i) v |= static_cast<std::uint64_t>(p_[pos_ + static_cast<std::size_t>(i)]) << (8 * i);
        pos_ += static_cast<std::size_t>(n);
        return v;
    }
    const std::uint8_t* p_;
    std::size_t n_;
    std::size_t pos_ = 0;
    bool ok_ = true;
};

void write_id(Writer& w, GlobalId id) {
    w.u16(id.robot);
    w.u32(id.seq);
}
GlobalId read_id(Reader& r) {
    GlobalId id;
    id.robot = r.u16();
    id.seq = r.u32();
    return id;
}
void write_cell(Writer& w, CellPose c) {
    w.f32(c.x);
    w.f32(c.y);
    w.f32(c.th);
}
CellPose read_cell(Reader& r) {
    CellPose c;
    c.x = r.f32();
    c.y = r.f32();
    c.th = r.f32();
    return c;
}

void write_counters(Writer& w, const RobotCounters& c) {
    w.u64(c.frames);
    w.u32(c.templates_created);
    w.u32(c.experiences_created);
    w.u32(c.links_created);
    w.u32(c.loop_closures);
    w.u32(c.templates_refused);
    w.u32(c.experiences_refused);
    w.u32(c.links_refused);
    w.u32(c.closures_gated);
}
RobotCounters read_counters(Reader& r) {
    RobotCounters c;
    c.frames = r.u64();
    c.templates_created = r.u32();
    c.experiences_created = r.u32();
    c.links_created = r.u32();
    c.loop_closures = r.u32();
    c.templates_refused = r.u32();
    c.experiences_refused = r.u32();
    c.links_refused = r.u32();
    c.closures_gated = r.u32();
    return c;
}

// The pending switch's best pose is relative to the robot's current
// experience (pose.experience), so that index is not written twice.
void write_pending(Writer& w, const PendingSwitch& p) {
    w.u32(p.target);
    w.u32(p.templ);
    w.f32(p.error);
    w.f64(p.at_best.dx);
    w.f64(p.at_best.dy);
    w.f64(p.at_best.dth);
    w.f64(p.time_at_best);
    w.u32(p.frames);
}
PendingSwitch read_pending(Reader& r) {
    PendingSwitch p;
    p.target = r.u32();
    p.templ = r.u32();
    p.error = r.f32();
    p.at_best.dx = r.f64();
    p.at_best.dy = r.f64();
    p.at_best.dth = r.f64();
    p.time_at_best = r.f64();
    p.frames = r.u32();
    return p;
}

void write_floats(Writer& w, const std::vector<float>& v) {
    w.u32(static_cast<std::uint32_t>(v.size()));
    for (float f : v) w.f32(f);
}

bool read_floats(Reader& r, std::vector<float>& v, std::size_t limit) {
    const std::uint32_t n = r.u32();
    if (!r.ok() || n > limit || n > r.remaining() / 4) return false;
    v.resize(n);
    for (float& f : v) f = r.f32();
    return r.ok();
}

void write_transform(Writer& w, const MergeTransform& t) {
    w.i32(t.dx);
    w.i32(t.dy);
    w.i32(t.dth);
    w.f64(t.rot);
    w.f64(t.tx);
    w.f64(t.ty);
    w.i32(t.dim_xy);
    w.i32(t.dim_th);
    for (float f : {t.pivot_x, t.pivot_y, t.fine_x, t.fine_y, t.fine_th}) w.f32(f);
}
MergeTransform read_transform(Reader& r) {
    MergeTransform t;
    t.dx = r.i32();
    t.dy = r.i32();
    t.dth = r.i32();
    t.rot = r.f64();
    t.tx = r.f64();
    t.ty = r.f64();
    t.dim_xy = r.i32();
    t.dim_th = r.i32();
    for (float* f : {&t.pivot_x, &t.pivot_y, &t.fine_x, &t.fine_y, &t.fine_th}) *f = r.f32();
    return t;
}
constexpr std::size_t kTransformBytes = 3 * 4 + 3 * 8 + 2 * 4 + 5 * 4;
constexpr std::size_t kIdBytes = 6;

void write_merge(Writer& w, const FleetMerge& m) {
    w.u16(m.peer);
    w.u16(m.via);
    w.u64(m.frame);
    w.f64(m.t);
    w.u32(m.evidence);
    w.u32(m.joins);
    w.u32(m.overlap_agreeing);
    w.u32(m.overlap_disagreeing);
    write_transform(w, m.transform);
    w.f64(m.x);
    w.f64(m.y);
    write_id(w, m.own_experience);
    write_id(w, m.peer_experience);
    w.f64(m.own_experience_t);
    w.f64(m.peer_experience_t);
    w.u32(m.closing_joins);
    w.u8(m.at_rest ? 1 : 0);
}
FleetMerge read_merge(Reader& r, std::uint32_t version) {
    FleetMerge m;
    m.peer = r.u16();
    m.via = r.u16();
    m.frame = r.u64();
    m.t = r.f64();
    m.evidence = r.u32();
    m.joins = r.u32();
    m.overlap_agreeing = r.u32();
    m.overlap_disagreeing = r.u32();
    m.transform = read_transform(r);
    m.x = r.f64();
    m.y = r.f64();
    m.own_experience = read_id(r);
    m.peer_experience = read_id(r);
    m.own_experience_t = r.f64();
    m.peer_experience_t = r.f64();
    m.closing_joins = version >= 6 ? r.u32() : 0;  // not recorded before
    m.at_rest = version >= 8 && r.u8() != 0;        // none made at rest before
    return m;
}
std::size_t merge_bytes(std::uint32_t version) {
    return 2 + 2 + 8 + 8 + 4 * 4 + kTransformBytes + 8 + 8 + 2 * kIdBytes + 8 + 8 + (version >= 6 ? 4 : 0) +
           (version >= 8 ? 1 : 0);
}

void write_event(Writer& w, const MergeDelta& e) {
    write_id(w, e.id);
    w.u16(e.merged);
    write_transform(w, e.transform);
    for (const GlobalId& id : {e.merger_template, e.merged_template, e.merger_experience, e.merged_experience})
        write_id(w, id);
}
MergeDelta read_event(Reader& r) {
    MergeDelta e;
    e.id = read_id(r);
    e.merged = r.u16();
    e.transform = read_transform(r);
    for (GlobalId* id : {&e.merger_template, &e.merged_template, &e.merger_experience, &e.merged_experience})
        *id = read_id(r);
    return e;
}
constexpr std::size_t kEventBytes = kIdBytes + 2 + kTransformBytes + 4 * kIdBytes;

// Version 4: a flag, then the fleet state when there is one.
void write_fleet(Writer& w, const FleetState* f) {
    w.u8(f != nullptr ? 1 : 0);
    if (f == nullptr) return;
    w.u32(f->next_merge_seq);
    w.u32(static_cast<std::uint32_t>(f->merged.size()));
    for (const FleetState::MergedPeer& m : f->merged) {
        w.u16(m.robot);
        write_transform(w, m.to_own);
    }
    w.u32(static_cast<std::uint32_t>(f->twins.size()));
    for (const FleetState::Twin& t : f->twins) {
        write_id(w, t.theirs);
        write_id(w, t.ours);
    }
    w.u32(static_cast<std::uint32_t>(f->merges.size()));
    for (const FleetMerge& m : f->merges) write_merge(w, m);
    w.u32(static_cast<std::uint32_t>(f->own_events.size()));
    for (const MergeDelta& e : f->own_events) write_event(w, e);
}

// A count of entries of `bytes` each that the rest of the payload can hold.
bool read_count(Reader& r, std::size_t bytes, std::uint32_t& n) {
    n = r.u32();
    return r.ok() && n <= r.remaining() / bytes;
}

bool read_fleet(Reader& r, std::uint32_t version, FleetState& f, std::string& error) {
    f = FleetState{};
    if (r.u8() == 0) return r.ok();
    auto overrun = [&] {
        error = "corrupted map file: the fleet state's counts run past the file";
        return false;
    };
    f.next_merge_seq = r.u32();
    std::uint32_t n = 0;
    if (!read_count(r, 2 + kTransformBytes, n)) return overrun();
    f.merged.resize(n);
    for (FleetState::MergedPeer& m : f.merged) {
        m.robot = r.u16();
        m.to_own = read_transform(r);
    }
    if (!read_count(r, 2 * kIdBytes, n)) return overrun();
    f.twins.resize(n);
    for (FleetState::Twin& t : f.twins) {
        t.theirs = read_id(r);
        t.ours = read_id(r);
    }
    if (!read_count(r, merge_bytes(version), n)) return overrun();
    f.merges.resize(n);
    for (FleetMerge& m : f.merges) m = read_merge(r, version);
    if (!read_count(r, kEventBytes, n)) return overrun();
    f.own_events.resize(n);
    for (MergeDelta& e : f.own_events) e = read_event(r);
    return r.ok();
}

struct Header {
    std::uint16_t robot;
    int image_width, image_height, template_x_size, template_y_size, pc_dim_xy, pc_dim_th, vt_panoramic;
    std::uint32_t templates, experiences, links;
    std::uint64_t frames;
    double pc_cell_x_size;  // since version 5; 0 before
};

void write_header(Writer& w, const Header& h) {
    w.u16(h.robot);
    w.i32(h.image_width);
    w.i32(h.image_height);
    w.i32(h.template_x_size);
    w.i32(h.template_y_size);
    w.i32(h.pc_dim_xy);
    w.i32(h.pc_dim_th);
    w.i32(h.vt_panoramic);
    w.u32(h.templates);
    w.u32(h.experiences);
    w.u32(h.links);
    w.u64(h.frames);
    w.f64(h.pc_cell_x_size);
}

Header read_header(Reader& r, std::uint32_t version) {
    Header h;
    h.robot = r.u16();
    h.image_width = r.i32();
    h.image_height = r.i32();
    h.template_x_size = r.i32();
    h.template_y_size = r.i32();
    h.pc_dim_xy = r.i32();
    h.pc_dim_th = r.i32();
    h.vt_panoramic = r.i32();
    h.templates = r.u32();
    h.experiences = r.u32();
    h.links = r.u32();
    h.frames = r.u64();
    h.pc_cell_x_size = version >= 5 ? r.f64() : 0.0;
    return h;
}

// Validates the envelope; on success points `payload` at the payload.
bool open_envelope(const std::uint8_t* data, std::size_t size, std::uint32_t& version, Reader& payload,
                   std::string& error) {
    if (size < kHeaderSize + kTrailerSize || std::memcmp(data, kMagic.data(), kMagic.size()) != 0) {
        error = size < kMagic.size() || std::memcmp(data, kMagic.data(), kMagic.size()) != 0
                    ? "not a RatSLAM map file (bad magic)"
                    : "truncated map file (no room for a header)";
        return false;
    }
    Reader head(data + kMagic.size(), kHeaderSize - kMagic.size());
    version = head.u32();
    head.u32();  // flags
    const std::uint64_t payload_size = head.u64();
    if (version < kOldestMapFormatVersion || version > kMapFormatVersion) {
        error = "unsupported map file version " + std::to_string(version) + " (this build reads versions " +
                std::to_string(kOldestMapFormatVersion) + " to " + std::to_string(kMapFormatVersion) + ")";
        return false;
    }
    if (payload_size != size - kHeaderSize - kTrailerSize) {
        error = "truncated or padded map file: the header announces " + std::to_string(payload_size) +
                " payload bytes, the file holds " +
                std::to_string(size < kHeaderSize + kTrailerSize ? 0 : size - kHeaderSize - kTrailerSize);
        return false;
    }
    Reader trailer(data + size - kTrailerSize, kTrailerSize);
    const std::uint32_t stored = trailer.u32();
    if (stored != crc32(data, size - kTrailerSize)) {
        error = "corrupted map file: checksum mismatch";
        return false;
    }
    payload = Reader(data + kHeaderSize, static_cast<std::size_t>(payload_size));
    return true;
}

}  // namespace

std::uint32_t crc32(const std::uint8_t* data, std::size_t size) {
    static const std::array<std::uint32_t, 256> table = make_crc_table();
    std::uint32_t c = 0xFFFFFFFFu;
    for (std::size_t i = 0; i < size; ++i) c = table[(c ^ data[i]) & 0xFFu] ^ (c >> 8);
    return c ^ 0xFFFFFFFFu;
}

std::vector<std::uint8_t> encode_map(const Robot& robot, int image_width, int image_height, const FleetState* fleet) {
    const SharedMap& map = robot.map();
    const TemplateStore& store = map.templates();
    const ExperienceMap& em = map.experiences();
    const Params& p = robot.params();
    const Robot::State s = robot.state();

    Writer w;
    w.bytes(kMagic.data(), kMagic.size());
    w.u32(kMapFormatVersion);
    w.u32(0);
    w.u64(0);  // payload size, patched below

    write_header(w, Header{robot.id(), image_width, image_height, p.lv.template_x_size, p.lv.template_y_size,
                           p.pc.pc_dim_xy, p.pc.pc_dim_th, p.lv.vt_panoramic, store.size(), em.size(),
                           em.link_count(), s.frame, p.pc.pc_cell_x_size});
    for (std::uint32_t i = 0; i < store.size(); ++i) {
        const TemplateStore::Info& t = store.info(i);
        write_id(w, t.id);
        w.f32(t.mean);
        w.f32(t.pc_x);
        w.f32(t.pc_y);
        w.f32(t.pc_th);
        w.f32(t.compass);
        w.u32(t.first_experience);
        w.bytes(store.pixels(i), static_cast<std::size_t>(store.cells()));
    }
    for (std::uint32_t i = 0; i < em.size(); ++i) {
        const Experience& e = em.experience(i);
        write_id(w, e.id);
        w.f64(e.x);
        w.f64(e.y);
        w.f64(e.th);
        write_cell(w, e.pc);
        w.u32(e.template_index);
        w.f64(e.t_created);
        w.u32(e.next_same_template);
        w.u32(e.first_out);
        w.u32(e.first_in);
    }
    for (std::uint32_t i = 0; i < em.link_count(); ++i) {
        const Link& l = em.link(i);
        write_id(w, l.id);
        w.u32(l.from);
        w.u32(l.to);
        w.f64(l.d);
        w.f64(l.heading);
        w.f64(l.facing);
        w.f64(l.dt);
        w.u32(l.next_out);
        w.u32(l.next_in);
    }
    w.u64(em.relax_cursor());
    // The robot's own state.
    w.u32(s.pose.experience);
    w.f64(s.pose.dx);
    w.f64(s.pose.dy);
    w.f64(s.pose.dth);
    write_cell(w, s.best);
    w.u32(s.prev_template);
    w.f64(s.time_since_experience);
    w.f64(s.travel_since_known);
    w.f64(s.t_prev);
    w.u8(s.has_t_prev ? 1 : 0);
    write_counters(w, s.counters);
    w.u32(s.next_template_seq);
    w.u32(s.next_experience_seq);
    w.u32(s.next_link_seq);
    write_pending(w, s.pending);
    const PoseCells& pc = robot.pose_cells();
    for (std::size_t i = 0; i < pc.cell_count(); ++i) w.f32(pc.activity()[i]);
    for (std::uint32_t i = 0; i < store.size(); ++i) {
        w.f32(robot.template_decay()[i]);
        w.u64(robot.template_decay_frame()[i]);
    }
    const VisualOdometry& vo = robot.visual_odometry();
    w.u8(vo.primed() ? 1 : 0);
    write_floats(w, vo.trans_profile());
    write_floats(w, vo.rot_profile());
    write_fleet(w, fleet);
    const CompassHeading& heading = robot.compass_heading();
    w.u8(heading.started() ? 1 : 0);
    w.f64(heading.heading());
    w.u32(robot.state().pending.frames_since_best);
    w.u32(robot.state().counters.switches_doubted);

    std::vector<std::uint8_t>& out = w.buffer();
    const std::uint64_t payload = out.size() - kHeaderSize;
    for (int i = 0; i < 8; ++i) out[16 + static_cast<std::size_t>(i)] = static_cast<std::uint8_t>(payload >> (8 * i));
    const std::uint32_t crc = crc32(out.data(), out.size());
    for (int i = 0; i < 4; ++i) out.push_back(static_cast<std::uint8_t>(crc >> (8 * i)));
    return std::move(out);
}

bool read_map_info(const std::uint8_t* data, std::size_t size, MapInfo& info, std::string& error) {
    Reader payload(nullptr, 0);
    std::uint32_t version = 0;
    if (!open_envelope(data, size, version, payload, error)) return false;
    const Header h = read_header(payload, version);
    if (!payload.ok()) {
        error = "truncated map file header";
        return false;
    }
    info = MapInfo{version,       h.robot,     h.image_width, h.image_height, h.template_x_size, h.template_y_size,
                   h.pc_dim_xy,   h.pc_dim_th, h.vt_panoramic, h.templates,   h.experiences,     h.links,
                   h.frames,      h.pc_cell_x_size};
    return true;
}

namespace {

// The lists a map file stores (each experience's outgoing and incoming
// links, each template's experiences) must hold every entry once, in the
// right list: a list that loops, or skips or repeats an entry, would make a
// walk of it (linked(), the template lists) never end or miss links.
bool lists_consistent(const std::vector<TemplateStore::Info>& infos, const std::vector<Experience>& exps,
                      const std::vector<Link>& links, std::string& error) {
    std::vector<std::uint8_t> seen_out(links.size(), 0), seen_in(links.size(), 0), seen_exp(exps.size(), 0);
    for (std::uint32_t i = 0; i < exps.size(); ++i) {
        for (std::uint32_t l = exps[i].first_out; l != kNone; l = links[l].next_out)
            if (links[l].from != i || seen_out[l]++ != 0) {
                error = "corrupted map file: experience " + std::to_string(i) + "'s outgoing links";
                return false;
            }
        for (std::uint32_t l = exps[i].first_in; l != kNone; l = links[l].next_in)
            if (links[l].to != i || seen_in[l]++ != 0) {
                error = "corrupted map file: experience " + std::to_string(i) + "'s incoming links";
                return false;
            }
    }
    for (std::uint32_t l = 0; l < links.size(); ++l)
        if (seen_out[l] == 0 || seen_in[l] == 0) {
            error = "corrupted map file: link " + std::to_string(l) + " is on no list";
            return false;
        }
    for (std::uint32_t t = 0; t < infos.size(); ++t)
        for (std::uint32_t e = infos[t].first_experience; e != kNone; e = exps[e].next_same_template)
            if (exps[e].template_index != t || seen_exp[e]++ != 0) {
                error = "corrupted map file: template " + std::to_string(t) + "'s experiences";
                return false;
            }
    for (std::uint32_t e = 0; e < exps.size(); ++e)
        if (seen_exp[e] == 0) {
            error = "corrupted map file: experience " + std::to_string(e) + " is on no template's list";
            return false;
        }
    return true;
}

// The shared structure's geometry (structure_keys) the file was made with
// must be the configuration's: templates of another size, or pose cells of
// another shape or size (metres per cell: read as a map of another scale),
// would be misread. Before version 5 the cell size is not recorded.
bool same_structure(const Header& h, std::uint32_t version, const Params& config, std::string& error) {
    Params made = config;
    made.lv.template_x_size = h.template_x_size;
    made.lv.template_y_size = h.template_y_size;
    made.lv.vt_panoramic = h.vt_panoramic;
    made.pc.pc_dim_xy = h.pc_dim_xy;
    made.pc.pc_dim_th = h.pc_dim_th;
    if (version >= 5) made.pc.pc_cell_x_size = h.pc_cell_x_size;
    const StructureDifference d = structure_difference(made, config);
    if (d.name == nullptr) return true;
    char text[160];
    std::snprintf(text, sizeof text, "map file was made with %s = %g, the configuration has %g", d.name, d.a, d.b);
    error = text;
    return false;
}

}  // namespace

bool decode_map(const std::uint8_t* data, std::size_t size, Robot& robot, int image_width, int image_height,
                std::string& error, FleetState* fleet) {
    Reader r(nullptr, 0);
    std::uint32_t version = 0;
    if (!open_envelope(data, size, version, r, error)) return false;
    const Header h = read_header(r, version);
    const Params& p = robot.params();
    SharedMap& map = robot.map();
    auto mismatch = [&](const char* what, long file, long config) {
        error = std::string("map file was made with ") + what + " = " + std::to_string(file) +
                ", the configuration has " + std::to_string(config);
        return false;
    };
    if (!r.ok()) {
        error = "truncated map file header";
        return false;
    }
    if (!same_structure(h, version, p, error)) return false;
    if (h.image_width != image_width) return mismatch("an image width", h.image_width, image_width);
    if (h.image_height != image_height) return mismatch("an image height", h.image_height, image_height);
    if (h.templates > map.templates().capacity()) return mismatch("templates (more than vt_max_templates)", h.templates, map.templates().capacity());
    if (h.experiences > map.experiences().capacity())
        return mismatch("experiences (more than exp_max_experiences)", h.experiences, map.experiences().capacity());
    if (h.links > map.experiences().link_capacity())
        return mismatch("links (more than exp_max_links)", h.links, map.experiences().link_capacity());

    // Decode into temporaries first, so a bad file changes nothing.
    const std::size_t cells = static_cast<std::size_t>(p.lv.template_x_size * p.lv.template_y_size);
    if (static_cast<std::uint64_t>(h.templates) * cells > r.remaining()) {
        error = "truncated map file: templates";
        return false;
    }
    std::vector<TemplateStore::Info> infos(h.templates);
    std::vector<std::uint8_t> pixels(static_cast<std::size_t>(h.templates) * cells);
    for (std::uint32_t i = 0; i < h.templates; ++i) {
        TemplateStore::Info& t = infos[i];
        t.id = read_id(r);
        t.mean = r.f32();
        t.pc_x = r.f32();
        t.pc_y = r.f32();
        t.pc_th = r.f32();
        if (version >= 7) t.compass = r.f32();  // before: none
        t.first_experience = r.u32();
        const std::uint8_t* px = r.bytes(cells);
        if (px == nullptr) break;
        if (!is_template_compass(t.compass)) {
            error = "corrupted map file: template " + std::to_string(i) + "'s compass heading is " +
                    std::to_string(t.compass) + " rad, not in [-pi, pi]";
            return false;
        }
        std::memcpy(pixels.data() + static_cast<std::size_t>(i) * cells, px, cells);
    }
    auto bad_index = [&](std::uint32_t v, std::uint32_t n) { return v != kNone && v >= n; };
    std::vector<Experience> exps;
    if (r.ok()) exps.resize(h.experiences);
    for (std::uint32_t i = 0; r.ok() && i < h.experiences; ++i) {
        Experience& e = exps[i];
        e.id = read_id(r);
        e.x = r.f64();
        e.y = r.f64();
        e.th = r.f64();
        e.pc = read_cell(r);
        e.template_index = r.u32();
        e.t_created = r.f64();
        e.next_same_template = r.u32();
        e.first_out = r.u32();
        e.first_in = r.u32();
        if (e.template_index >= h.templates || bad_index(e.next_same_template, h.experiences) ||
            bad_index(e.first_out, h.links) || bad_index(e.first_in, h.links)) {
            error = "corrupted map file: experience " + std::to_string(i) + " refers outside the map";
            return false;
        }
    }
    std::vector<Link> links;
    if (r.ok()) links.resize(h.links);
    for (std::uint32_t i = 0; r.ok() && i < h.links; ++i) {
        Link& l = links[i];
        l.id = read_id(r);
        l.from = r.u32();
        l.to = r.u32();
        l.d = r.f64();
        l.heading = r.f64();
        l.facing = r.f64();
        l.dt = r.f64();
        l.next_out = r.u32();
        l.next_in = r.u32();
        if (l.from >= h.experiences || l.to >= h.experiences || bad_index(l.next_out, h.links) ||
            bad_index(l.next_in, h.links)) {
            error = "corrupted map file: link " + std::to_string(i) + " refers outside the map";
            return false;
        }
    }
    const std::uint64_t relax_cursor = r.u64();
    if (r.ok() && relax_cursor > h.links) {
        error = "corrupted map file: the relaxation cursor is past the links";
        return false;
    }
    for (const TemplateStore::Info& t : infos)
        if (bad_index(t.first_experience, h.experiences)) {
            error = "corrupted map file: a template refers outside the map";
            return false;
        }
    if (r.ok() && !lists_consistent(infos, exps, links, error)) return false;
    Robot::State s;
    s.pose.experience = r.u32();
    s.pose.dx = r.f64();
    s.pose.dy = r.f64();
    s.pose.dth = r.f64();
    s.best = read_cell(r);
    s.prev_template = r.u32();
    s.time_since_experience = r.f64();
    s.travel_since_known = r.f64();
    s.t_prev = r.f64();
    s.has_t_prev = r.u8() != 0;
    s.counters = read_counters(r);
    s.next_template_seq = r.u32();
    s.next_experience_seq = r.u32();
    s.next_link_seq = r.u32();
    if (version >= 3) {
        s.pending = read_pending(r);
        s.pending.at_best.experience = s.pose.experience;
    }
    s.frame = s.counters.frames;
    const std::size_t n_cells = robot.pose_cells().cell_count();
    std::vector<float> activity(n_cells);
    for (float& v : activity) v = r.f32();
    std::vector<float> decay(h.templates);
    std::vector<std::uint64_t> decay_frame(h.templates);
    for (std::uint32_t i = 0; i < h.templates; ++i) {
        decay[i] = r.f32();
        decay_frame[i] = r.u64();
    }
    const bool primed = r.u8() != 0;
    std::vector<float> trans, rot;
    const bool profiles_ok = read_floats(r, trans, static_cast<std::size_t>(image_width)) &&
                             read_floats(r, rot, static_cast<std::size_t>(image_width));
    if (!r.ok() || !profiles_ok) {
        error = "truncated map file";
        return false;
    }
    FleetState fleet_state;
    if (version >= 4 && !read_fleet(r, version, fleet_state, error)) {
        if (error.empty()) error = "truncated map file: the fleet state";
        return false;
    }
    bool heading_started = false;  // before version 9: none (the next compass reading sets it)
    double heading = 0.0;
    if (version >= 9) {
        heading_started = r.u8() != 0;
        heading = r.f64();
        if (!r.ok()) {
            error = "truncated map file: visual odometry's compass heading";
            return false;
        }
        if (!(std::fabs(heading) <= kPi)) {
            error = "corrupted map file: visual odometry's compass heading is " + std::to_string(heading) +
                    " rad, not in [-pi, pi]";
            return false;
        }
    }
    if (version >= 10) {  // before: a waiting switch's patience starts afresh
        s.pending.frames_since_best = r.u32();
        if (!r.ok()) {
            error = "truncated map file: the waiting switch's frames since its best match";
            return false;
        }
        if (s.pending.frames_since_best > s.pending.frames) {
            error = "corrupted map file: the waiting switch has " + std::to_string(s.pending.frames_since_best) +
                    " frames since its best match but waited " + std::to_string(s.pending.frames);
            return false;
        }
    }
    if (version >= 11) {  // before: none counted
        s.counters.switches_doubted = r.u32();
        if (!r.ok()) {
            error = "truncated map file: the count of doubtful switches dropped";
            return false;
        }
    }
    if (r.remaining() != 0) {
        error = "corrupted map file: " + std::to_string(r.remaining()) + " unexpected bytes at the end";
        return false;
    }
    if (bad_index(s.pose.experience, h.experiences) || bad_index(s.prev_template, h.templates) ||
        bad_index(s.pending.target, h.experiences) || bad_index(s.pending.templ, h.templates) ||
        (s.pending.target == kNone) != (s.pending.templ == kNone) ||
        (s.pending.target != kNone && s.pose.experience == kNone)) {
        error = "corrupted map file: the robot state refers outside the map";
        return false;
    }

    // Commit.
    map.clear();
    for (std::uint32_t i = 0; i < h.templates; ++i)
        map.templates().add(infos[i].id, pixels.data() + static_cast<std::size_t>(i) * cells, infos[i]);
    ExperienceMap& em = map.experiences();
    for (const Experience& e : exps) em.experience(em.add_experience(e)).next_same_template = e.next_same_template;
    // add_link threads the link lists in its own order; the stored order is
    // restored once all are in.
    for (const Link& l : links) em.add_link(l.id, l.from, l.to, LinkGeometry{l.d, l.heading, l.facing}, l.dt);
    for (std::uint32_t i = 0; i < h.links; ++i) {
        em.link(i).next_out = links[i].next_out;
        em.link(i).next_in = links[i].next_in;
    }
    for (std::uint32_t i = 0; i < h.experiences; ++i) {
        em.experience(i).first_out = exps[i].first_out;
        em.experience(i).first_in = exps[i].first_in;
    }
    em.set_relax_cursor(static_cast<std::size_t>(relax_cursor));
    std::copy(activity.begin(), activity.end(), robot.pose_cells().activity());
    std::copy(decay.begin(), decay.end(), robot.template_decay().begin());
    std::copy(decay_frame.begin(), decay_frame.end(), robot.template_decay_frame().begin());
    robot.visual_odometry().restore(primed, trans, rot);
    robot.compass_heading().restore(heading_started, heading);
    robot.restore(s);
    if (fleet != nullptr) *fleet = std::move(fleet_state);
    return true;
}

}  // namespace ratslam
