#include "ratslam/net/wire.hpp"

#include <zstd.h>

#include <cmath>

#include "ratslam/net/le.hpp"

namespace ratslam::net {

const char* to_string(Error e) {
    switch (e) {
        case Error::Ok: return "ok";
        case Error::Truncated: return "truncated";
        case Error::BadMagic: return "bad magic";
        case Error::BadVersion: return "bad version";
        case Error::BadType: return "bad message type";
        case Error::BadLength: return "bad length";
        case Error::Oversized: return "oversized";
        case Error::AuthFailed: return "authentication failed";
        case Error::Replay: return "replayed";
        case Error::Malformed: return "malformed";
        case Error::Decompress: return "decompression failed";
        case Error::PeerSlotsFull: return "peer slots full";
        case Error::StoreFull: return "store full";
        case Error::OtherStructure: return "another template or pose-cell geometry";
        case Error::NoSpace: return "no space";
        case Error::Count: break;
    }
    return "unknown";
}

void encode_header(const Header& h, std::uint8_t* out) {
    Writer w(std::span<std::uint8_t>(out, kHeaderSize));
    w.u32(kMagic);
    w.u8(h.version);
    w.u8(static_cast<std::uint8_t>(h.type));
    w.u16(h.sender);
    w.u64(h.session);
    w.u64(h.counter);
    w.u64(h.msg_id);
    w.u16(h.frag_index);
    w.u16(h.frag_count);
    w.u16(h.body_len);
    w.u16(h.structure);
}

Error decode_header(std::span<const std::uint8_t> datagram, Header& h) {
    if (datagram.size() > kMaxDatagram) return Error::Oversized;
    if (datagram.size() < kHeaderSize) return Error::Truncated;
    Reader r(datagram.first(kHeaderSize));
    if (r.u32() != kMagic) return Error::BadMagic;
    h.version = r.u8();
    if (h.version != kVersion) return Error::BadVersion;
    const std::uint8_t type = r.u8();
    if (type < 1 || type > 6) return Error::BadType;
    h.type = static_cast<MsgType>(type);
    h.sender = r.u16();
    h.session = r.u64();
    h.counter = r.u64();
    h.msg_id = r.u64();
    h.frag_index = r.u16();
    h.frag_count = r.u16();
    h.body_len = r.u16();
    h.structure = r.u16();
    if (!r.ok()) return Error::Truncated;
    if (h.frag_count < 1 || h.frag_count > kMaxFragments || h.frag_index >= h.frag_count) return Error::Malformed;
    if (h.body_len != datagram.size() - kHeaderSize) return Error::BadLength;
    if (h.body_len < kTagSize) return Error::Truncated;
    return Error::Ok;
}

// ---- templates ----------------------------------------------------------

TemplateCodec::TemplateCodec(std::uint32_t cells, std::uint32_t max_cells, int level)
    : cctx_(ZSTD_createCCtx()),
      dctx_(ZSTD_createDCtx()),
      filtered_(cells <= max_cells ? cells : 0),
      cells_(cells),
      max_cells_(max_cells),
      level_(level) {
    if (dctx_ != nullptr) {
        // Bounds the decoder's window (memory) whatever a frame asks for: a
        // template's frame never needs more than its content size.
        ZSTD_DCtx_setParameter(dctx_, ZSTD_d_windowLogMax, 20);
    }
}

TemplateCodec::~TemplateCodec() {
    ZSTD_freeCCtx(cctx_);
    ZSTD_freeDCtx(dctx_);
}

std::size_t TemplateCodec::compress_bound() const { return ZSTD_compressBound(cells_); }

std::size_t TemplateCodec::compress(const std::uint8_t* pixels, std::uint8_t* out, std::size_t cap) {
    if (!ok()) return 0;
    std::uint8_t prev = 0;
    for (std::uint32_t i = 0; i < cells_; ++i) {
        filtered_[i] = static_cast<std::uint8_t>(pixels[i] - prev);
        prev = pixels[i];
    }
    const std::size_t n = ZSTD_compressCCtx(cctx_, out, cap, filtered_.data(), cells_, level_);
    return ZSTD_isError(n) ? 0 : n;
}

Error TemplateCodec::decompress(std::span<const std::uint8_t> in, std::uint8_t* out) {
    if (!ok()) return Error::Decompress;
    // The cap is checked on the frame's declared size before decompressing.
    const unsigned long long declared = ZSTD_getFrameContentSize(in.data(), in.size());
    if (declared == ZSTD_CONTENTSIZE_ERROR) return Error::Decompress;
    if (declared == ZSTD_CONTENTSIZE_UNKNOWN) return Error::Malformed;
    if (declared > max_cells_) return Error::Oversized;
    if (declared != cells_) return Error::Malformed;
    const std::size_t frame = ZSTD_findFrameCompressedSize(in.data(), in.size());
    if (ZSTD_isError(frame)) return Error::Decompress;
    if (frame != in.size()) return Error::Malformed;  // one frame, nothing after it
    const std::size_t n = ZSTD_decompressDCtx(dctx_, out, cells_, in.data(), in.size());
    if (ZSTD_isError(n) || n != cells_) return Error::Decompress;
    std::uint8_t prev = 0;
    for (std::uint32_t i = 0; i < cells_; ++i) {
        out[i] = static_cast<std::uint8_t>(out[i] + prev);
        prev = out[i];
    }
    return Error::Ok;
}

// ---- deltas -------------------------------------------------------------

namespace {

void put_id(Writer& w, GlobalId id) {
    w.u16(id.robot);
    w.u32(id.seq);
}
GlobalId get_id(Reader& r) {
    GlobalId id;
    id.robot = r.u16();
    id.seq = r.u32();
    return id;
}

// Fields common to the wire and the canonical form (all but template pixels).
void put_fields(Writer& w, const Delta& d) {
    switch (d.kind) {
        case DeltaKind::Template: {
            const TemplateDelta& t = d.templ;
            put_id(w, t.id);
            w.f32(t.mean);
            w.f32(t.pc_x);
            w.f32(t.pc_y);
            w.f32(t.pc_th);
            w.f32(t.compass);
            w.u32(t.cells);
            break;
        }
        case DeltaKind::Experience: {
            const ExperienceDelta& e = d.experience;
            put_id(w, e.id);
            put_id(w, e.template_id);
            w.f64(e.x);
            w.f64(e.y);
            w.f64(e.th);
            w.f32(e.pc.x);
            w.f32(e.pc.y);
            w.f32(e.pc.th);
            w.f64(e.t_created);
            break;
        }
        case DeltaKind::Link: {
            const LinkDelta& l = d.link;
            put_id(w, l.id);
            put_id(w, l.from);
            put_id(w, l.to);
            w.f64(l.d);
            w.f64(l.heading);
            w.f64(l.facing);
            w.f64(l.dt);
            break;
        }
        case DeltaKind::Merge: {
            const MergeDelta& m = d.merge;
            put_id(w, m.id);
            w.u16(m.merged);
            w.i32(m.transform.dx);
            w.i32(m.transform.dy);
            w.i32(m.transform.dth);
            w.f64(m.transform.rot);
            w.f64(m.transform.tx);
            w.f64(m.transform.ty);
            w.i32(m.transform.dim_xy);
            w.i32(m.transform.dim_th);
            w.f32(m.transform.pivot_x);
            w.f32(m.transform.pivot_y);
            put_id(w, m.merger_template);
            put_id(w, m.merged_template);
            put_id(w, m.merger_experience);
            put_id(w, m.merged_experience);
            break;
        }
    }
}

bool finite(double v) { return std::isfinite(v); }

}  // namespace

std::size_t encode_delta(const Delta& d, TemplateCodec& codec, std::span<std::uint8_t> out) {
    Writer w(out);
    put_fields(w, d);
    if (d.kind == DeltaKind::Template) {
        if (d.templ.cells != codec.cells() || d.templ.pixels == nullptr) return 0;
        // u32 compressed length, then the zstd frame.
        std::uint8_t* len_at = w.cursor();
        w.skip(4);
        if (!w.ok()) return 0;
        const std::size_t n = codec.compress(d.templ.pixels, w.cursor(), w.room());
        if (n == 0) return 0;
        Writer lw(std::span<std::uint8_t>(len_at, 4));
        lw.u32(static_cast<std::uint32_t>(n));
        w.skip(n);
    }
    return w.ok() ? w.size() : 0;
}

Error decode_delta(MsgType t, std::span<const std::uint8_t> body, TemplateCodec& codec, std::uint8_t* pixels,
                   Delta& out) {
    Reader r(body);
    out = Delta{};
    switch (t) {
        case MsgType::Template: {
            out.kind = DeltaKind::Template;
            TemplateDelta& tp = out.templ;
            tp.id = get_id(r);
            tp.mean = r.f32();
            tp.pc_x = r.f32();
            tp.pc_y = r.f32();
            tp.pc_th = r.f32();
            tp.compass = r.f32();
            tp.cells = r.u32();
            const std::uint32_t len = r.u32();
            if (!r.ok()) return Error::Truncated;
            if (!finite(tp.mean) || !finite(tp.pc_x) || !finite(tp.pc_y) || !finite(tp.pc_th) ||
                !is_template_compass(tp.compass))
                return Error::Malformed;
            if (tp.cells != codec.cells()) return Error::Malformed;
            if (len != r.remaining()) return Error::BadLength;
            const std::span<const std::uint8_t> frame = r.take(len);
            const Error e = codec.decompress(frame, pixels);
            if (e != Error::Ok) return e;
            tp.pixels = pixels;
            return Error::Ok;
        }
        case MsgType::Experience: {
            out.kind = DeltaKind::Experience;
            ExperienceDelta& e = out.experience;
            e.id = get_id(r);
            e.template_id = get_id(r);
            e.x = r.f64();
            e.y = r.f64();
            e.th = r.f64();
            e.pc.x = r.f32();
            e.pc.y = r.f32();
            e.pc.th = r.f32();
            e.t_created = r.f64();
            if (!r.ok()) return Error::Truncated;
            if (r.remaining() != 0) return Error::Malformed;
            if (!finite(e.x) || !finite(e.y) || !finite(e.th) || !finite(e.pc.x) || !finite(e.pc.y) ||
                !finite(e.pc.th) || !finite(e.t_created))
                return Error::Malformed;
            return Error::Ok;
        }
        case MsgType::Link: {
            out.kind = DeltaKind::Link;
            LinkDelta& l = out.link;
            l.id = get_id(r);
            l.from = get_id(r);
            l.to = get_id(r);
            l.d = r.f64();
            l.heading = r.f64();
            l.facing = r.f64();
            l.dt = r.f64();
            if (!r.ok()) return Error::Truncated;
            if (r.remaining() != 0) return Error::Malformed;
            if (!finite(l.d) || !finite(l.heading) || !finite(l.facing) || !finite(l.dt)) return Error::Malformed;
            return Error::Ok;
        }
        case MsgType::Merge: {
            out.kind = DeltaKind::Merge;
            MergeDelta& m = out.merge;
            m.id = get_id(r);
            m.merged = r.u16();
            m.transform.dx = r.i32();
            m.transform.dy = r.i32();
            m.transform.dth = r.i32();
            m.transform.rot = r.f64();
            m.transform.tx = r.f64();
            m.transform.ty = r.f64();
            m.transform.dim_xy = r.i32();
            m.transform.dim_th = r.i32();
            m.transform.pivot_x = r.f32();
            m.transform.pivot_y = r.f32();
            m.merger_template = get_id(r);
            m.merged_template = get_id(r);
            m.merger_experience = get_id(r);
            m.merged_experience = get_id(r);
            if (!r.ok()) return Error::Truncated;
            if (r.remaining() != 0) return Error::Malformed;
            const MergeTransform& f = m.transform;
            if (!finite(f.rot) || !finite(f.tx) || !finite(f.ty) || !finite(f.pivot_x) || !finite(f.pivot_y))
                return Error::Malformed;
            if (f.dim_xy < 0 || f.dim_th < 0 || f.dx < 0 || f.dy < 0 || f.dth < 0 ||
                (f.dim_xy > 0 && (f.dx >= f.dim_xy || f.dy >= f.dim_xy)) || (f.dim_th > 0 && f.dth >= f.dim_th))
                return Error::Malformed;
            return Error::Ok;
        }
        case MsgType::Summary:
        case MsgType::Pull: break;
    }
    return Error::BadType;
}

std::size_t encode_delta_canonical(const Delta& d, std::span<std::uint8_t> out) {
    Writer w(out);
    w.u8(static_cast<std::uint8_t>(d.kind));
    put_fields(w, d);
    if (d.kind == DeltaKind::Template && d.templ.pixels != nullptr) w.bytes(d.templ.pixels, d.templ.cells);
    return w.ok() ? w.size() : 0;
}

// ---- summary and pull ---------------------------------------------------

std::size_t encoded_summary_size(const Summary& s) { return 2 + std::size_t{s.count} * (2 + 4 * kKinds); }

std::size_t encode_summary(const Summary& s, std::span<std::uint8_t> out) {
    if (s.count > kMaxSummaryOrigins) return 0;
    Writer w(out);
    w.u16(s.count);
    for (std::uint16_t i = 0; i < s.count; ++i) {
        w.u16(s.entries[i].origin);
        for (int k = 0; k < kKinds; ++k) w.u32(s.entries[i].high_water[k]);
    }
    return w.ok() ? w.size() : 0;
}

Error decode_summary(std::span<const std::uint8_t> body, Summary& out) {
    Reader r(body);
    out.count = r.u16();
    if (!r.ok()) return Error::Truncated;
    if (out.count > kMaxSummaryOrigins) return Error::Oversized;
    for (std::uint16_t i = 0; i < out.count; ++i) {
        out.entries[i].origin = r.u16();
        for (int k = 0; k < kKinds; ++k) out.entries[i].high_water[k] = r.u32();
        if (!r.ok()) {
            out.count = 0;
            return Error::Truncated;
        }
        if (i > 0 && out.entries[i].origin <= out.entries[i - 1].origin) {
            out.count = 0;
            return Error::Malformed;
        }
    }
    if (r.remaining() != 0) {
        out.count = 0;
        return Error::Malformed;
    }
    return Error::Ok;
}

std::size_t encode_pull(const Pull& p, std::span<std::uint8_t> out) {
    Writer w(out);
    w.u16(p.origin);
    w.u8(static_cast<std::uint8_t>(p.kind));
    w.u32(p.first);
    w.u64(p.want);
    return w.ok() ? w.size() : 0;
}

Error decode_pull(std::span<const std::uint8_t> body, Pull& out) {
    Reader r(body);
    out.origin = r.u16();
    const std::uint8_t kind = r.u8();
    out.first = r.u32();
    out.want = r.u64();
    if (!r.ok()) return Error::Truncated;
    if (r.remaining() != 0) return Error::Malformed;
    if (kind < 1 || kind > 4) return Error::Malformed;
    out.kind = static_cast<DeltaKind>(kind);
    if (out.want == 0) return Error::Malformed;
    if (out.first > 0xFFFFFFFFu - 64) return Error::Malformed;
    return Error::Ok;
}

}  // namespace ratslam::net
