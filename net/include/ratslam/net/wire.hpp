// The wire format of robot-to-robot sharing (docs/network.md): an explicit,
// versioned, little-endian encoding, written and read byte by byte (never by
// copying structs), every read bounds-checked. Socket-free and clock-free.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include "ratslam/delta.hpp"

struct ZSTD_CCtx_s;
struct ZSTD_DCtx_s;

namespace ratslam::net {

// Why a datagram or a message was refused (also the index of the drop counters).
enum class Error : std::uint8_t {
    Ok = 0,
    Truncated,      // shorter than its fields say
    BadMagic,       // not one of ours
    BadVersion,     // a protocol version we do not speak
    BadType,        // unknown message type
    BadLength,      // a length field disagrees with the datagram
    Oversized,      // larger than a cap (datagram, message, template)
    AuthFailed,     // AEAD tag wrong: wrong key, corrupted or forged
    Replay,         // counter already seen or too old for the window
    Malformed,      // fields out of range, trailing bytes, non-finite numbers
    Decompress,     // zstd refused the template pixels
    PeerSlotsFull,  // a new sender and no free peer slot
    StoreFull,      // a delta beyond the store's preallocated capacity
    OtherStructure, // a peer of another template or pose-cell geometry (structure tag)
    NoSpace,        // an output buffer too small (encoder side)
    Count
};
const char* to_string(Error e);

inline constexpr std::uint32_t kMagic = 0x4E4C5352u;  // bytes 'R' 'S' 'L' 'N'
inline constexpr std::uint8_t kVersion = 3;  // 2: the structure tag; 3: templates' compass
inline constexpr std::size_t kHeaderSize = 40;
inline constexpr std::size_t kTagSize = 16;  // Poly1305
inline constexpr std::size_t kMaxDatagram = 1200;
// Plaintext bytes of one fragment: what is left of a datagram.
inline constexpr std::size_t kMaxChunk = kMaxDatagram - kHeaderSize - kTagSize;
inline constexpr std::uint16_t kMaxFragments = 64;  // one bit each in a reassembly slot
inline constexpr std::size_t kMaxSummaryOrigins = 64;

enum class MsgType : std::uint8_t { Template = 1, Experience = 2, Link = 3, Merge = 4, Summary = 5, Pull = 6 };
inline constexpr int kKinds = 4;  // DeltaKind 1..4 = MsgType 1..4

// A delta's message id is its identity, (kind, origin, seq): a delta is sent
// again (to answer a pull) as the same bytes under the same id, so the
// fragments of several sendings complete one reassembly slot together. Other
// messages count up from 2^63 within the session.
inline constexpr std::uint64_t delta_message_id(DeltaKind k, GlobalId id) {
    return (std::uint64_t{static_cast<std::uint8_t>(k)} << 48) | (std::uint64_t{id.robot} << 32) | id.seq;
}
inline constexpr std::uint64_t kOtherMessageIds = std::uint64_t{1} << 63;
inline constexpr int kind_index(DeltaKind k) { return static_cast<int>(k) - 1; }

// The clear-text header; the AEAD authenticates all of it (associated data).
struct Header {
    std::uint8_t version = kVersion;
    MsgType type = MsgType::Summary;
    std::uint16_t sender = 0;       // robot id
    std::uint64_t session = 0;      // random at each start (nonce prefix)
    std::uint64_t counter = 0;      // per session, +1 per datagram (nonce suffix, replay window)
    std::uint64_t msg_id = 0;       // reassembly key, see delta_message_id()
    std::uint16_t frag_index = 0;   // < frag_count
    std::uint16_t frag_count = 1;   // 1..kMaxFragments
    std::uint16_t body_len = 0;     // ciphertext bytes after the header, tag included
    std::uint16_t structure = 0;    // the sender's structure_tag (core/params.hpp)
};
void encode_header(const Header& h, std::uint8_t* out);  // writes kHeaderSize bytes
// Checks the datagram's size (Truncated / Oversized), magic, version, type, the
// fragment fields and that body_len is exactly what follows the header.
Error decode_header(std::span<const std::uint8_t> datagram, Header& h);

struct SummaryEntry {
    std::uint16_t origin = 0;
    std::uint32_t high_water[kKinds] = {};  // contiguous seqs held from 0, per kind
};
// What a robot holds: origins in strictly increasing order (canonical).
struct Summary {
    std::uint16_t count = 0;
    SummaryEntry entries[kMaxSummaryOrigins];
};
// "Send me the deltas (origin, kind, first + i) for each bit i set in want":
// a window of 64 seqs, so one pull asks for every hole in it.
struct Pull {
    std::uint16_t origin = 0;
    DeltaKind kind = DeltaKind::Template;
    std::uint32_t first = 0;
    std::uint64_t want = 0;  // != 0
};
inline constexpr std::size_t kPullSize = 15;

// zstd compression of 8-bit template pixels, with preallocated contexts. The
// pixels are first turned into differences from the previous pixel (mod 256,
// the first from 0), which makes smooth views compress; decoding undoes it. A
// template must have exactly `cells` pixels; `cells` may not exceed `max_cells`,
// the cap on the decompressed size checked before any decompression.
class TemplateCodec {
public:
    TemplateCodec(std::uint32_t cells, std::uint32_t max_cells, int level = 3);
    ~TemplateCodec();
    TemplateCodec(const TemplateCodec&) = delete;
    TemplateCodec& operator=(const TemplateCodec&) = delete;

    bool ok() const { return cctx_ != nullptr && dctx_ != nullptr && cells_ != 0 && cells_ <= max_cells_; }
    std::uint32_t cells() const { return cells_; }
    std::size_t compress_bound() const;
    // Returns the compressed size, 0 on failure.
    std::size_t compress(const std::uint8_t* pixels, std::uint8_t* out, std::size_t cap);
    // Exactly cells() bytes into out, or an error: frame content size unknown,
    // different from cells() or over the cap (Oversized), trailing bytes (Malformed).
    Error decompress(std::span<const std::uint8_t> in, std::uint8_t* out);

private:
    ZSTD_CCtx_s* cctx_ = nullptr;
    ZSTD_DCtx_s* dctx_ = nullptr;
    std::vector<std::uint8_t> filtered_;
    std::uint32_t cells_, max_cells_;
    int level_;
};

// Body of a delta message (type = its kind). Returns bytes written, 0 when
// `out` is too small or the template has the wrong cell count.
std::size_t encode_delta(const Delta& d, TemplateCodec& codec, std::span<std::uint8_t> out);
// Decodes a body of type t (1..4); template pixels go to `pixels` (codec.cells()
// bytes) and out.templ.pixels points there.
Error decode_delta(MsgType t, std::span<const std::uint8_t> body, TemplateCodec& codec, std::uint8_t* pixels,
                   Delta& out);

std::size_t encoded_summary_size(const Summary& s);
std::size_t encode_summary(const Summary& s, std::span<std::uint8_t> out);
Error decode_summary(std::span<const std::uint8_t> body, Summary& out);
std::size_t encode_pull(const Pull& p, std::span<std::uint8_t> out);
Error decode_pull(std::span<const std::uint8_t> body, Pull& out);

// The fields of a delta in canonical form, pixels raw (no compression): what
// the store's digest hashes. Returns bytes written, 0 if out is too small.
std::size_t encode_delta_canonical(const Delta& d, std::span<std::uint8_t> out);

}  // namespace ratslam::net
