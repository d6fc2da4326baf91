#include "ratslam/net/reassembly.hpp"

#include <bit>

namespace ratslam::net {

Reassembler::Reassembler(const ReassemblyConfig& config)
    : config_(config), slots_(config.slots), storage_(config.slots * config.max_message) {}

std::size_t Reassembler::in_use() const {
    std::size_t n = 0;
    for (const Slot& s : slots_) n += s.used ? 1 : 0;
    return n;
}

Reassembler::Result Reassembler::add(std::uint16_t sender, std::uint64_t session, std::uint64_t msg_id, MsgType type,
                                     std::uint16_t index, std::uint16_t count, std::span<const std::uint8_t> chunk,
                                     std::int64_t now_ms) {
    Result r;
    if (count < 2 || count > kMaxFragments || index >= count || slots_.empty()) {
        r.error = Error::Malformed;
        return r;
    }
    if ((std::size_t{count} - 1) * kMaxChunk + 1 > config_.max_message) {
        r.error = Error::Oversized;
        return r;
    }
    const bool last = index + 1 == count;
    if (last ? (chunk.empty() || chunk.size() > kMaxChunk) : chunk.size() != kMaxChunk) {
        r.error = Error::Malformed;
        return r;
    }
    if (last && (std::size_t{count} - 1) * kMaxChunk + chunk.size() > config_.max_message) {
        r.error = Error::Oversized;
        return r;
    }

    // Expire, find this message's slot, and note candidates for eviction.
    std::size_t found = slots_.size(), free_slot = slots_.size(), oldest = slots_.size(),
                sender_oldest = slots_.size(), sender_slots = 0;
    for (std::size_t i = 0; i < slots_.size(); ++i) {
        Slot& s = slots_[i];
        if (s.used && now_ms - s.started > config_.timeout_ms) {
            s.used = false;
            ++timeouts_;
        }
        if (!s.used) {
            if (free_slot == slots_.size()) free_slot = i;
            continue;
        }
        if (s.sender == sender && s.session == session && s.msg_id == msg_id) found = i;
        if (oldest == slots_.size() || s.started < slots_[oldest].started) oldest = i;
        if (s.sender == sender) {
            ++sender_slots;
            if (sender_oldest == slots_.size() || s.started < slots_[sender_oldest].started) sender_oldest = i;
        }
    }
    if (found == slots_.size()) {
        std::size_t use = free_slot;
        if (sender_slots >= config_.per_sender) {
            use = sender_oldest;  // a sender at its cap only ever evicts its own
            ++evictions_;
        } else if (use == slots_.size()) {
            use = oldest;
            ++evictions_;
        }
        Slot& s = slots_[use];
        s = Slot{};
        s.used = true;
        s.sender = sender;
        s.session = session;
        s.msg_id = msg_id;
        s.type = type;
        s.count = count;
        s.started = now_ms;
        found = use;
    }
    Slot& s = slots_[found];
    if (s.type != type || s.count != count) {
        r.error = Error::Malformed;
        return r;
    }
    const std::uint64_t bit = std::uint64_t{1} << index;
    if ((s.have & bit) != 0) return r;  // duplicate fragment
    std::uint8_t* base = storage_.data() + found * config_.max_message;
    std::uint8_t* dst = base + std::size_t{index} * kMaxChunk;
    for (std::size_t i = 0; i < chunk.size(); ++i) dst[i] = chunk[i];
    s.have |= bit;
    if (last) s.length = (std::size_t{count} - 1) * kMaxChunk + chunk.size();
    if (std::popcount(s.have) == count) {
        s.used = false;
        r.complete = true;
        r.message = std::span<const std::uint8_t>(base, s.length);
    }
    return r;
}

}  // namespace ratslam::net
