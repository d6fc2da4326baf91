// Reassembly of fragmented messages into a fixed number of slots, all
// preallocated: each slot holds one message of at most max_message bytes,
// expires after timeout_ms, and a sender may hold at most per_sender slots.
// Only authenticated fragments reach it (the AEAD is per datagram), so
// outsiders cannot occupy slots at all; a fleet member flooding fragments
// only evicts its own oldest slots once at its cap.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include "ratslam/net/wire.hpp"

namespace ratslam::net {

struct ReassemblyConfig {
    std::size_t slots = 16;
    std::size_t max_message = 16 * kMaxChunk;
    std::int64_t timeout_ms = 3000;
    std::size_t per_sender = 8;
};

class Reassembler {
public:
    explicit Reassembler(const ReassemblyConfig& config);

    struct Result {
        Error error = Error::Ok;
        bool complete = false;
        std::span<const std::uint8_t> message;  // valid until the next add()
    };
    // One fragment (fragment `index` of `count`): non-last fragments carry
    // exactly kMaxChunk bytes, the last 1..kMaxChunk. Oversized if the message
    // could exceed max_message; Malformed if the fragment disagrees with its
    // slot (type, count, size). Duplicates are ignored.
    Result add(std::uint16_t sender, std::uint64_t session, std::uint64_t msg_id, MsgType type, std::uint16_t index,
               std::uint16_t count, std::span<const std::uint8_t> chunk, std::int64_t now_ms);

    std::size_t in_use() const;
    std::uint64_t evictions() const { return evictions_; }
    std::uint64_t timeouts() const { return timeouts_; }
    std::size_t memory_bytes() const { return storage_.capacity() + slots_.capacity() * sizeof(Slot); }

private:
    struct Slot {
        bool used = false;
        std::uint16_t sender = 0;
        std::uint64_t session = 0;
        std::uint64_t msg_id = 0;
        MsgType type = MsgType::Summary;
        std::uint16_t count = 0;
        std::uint64_t have = 0;  // one bit per fragment
        std::size_t length = 0;  // known once the last fragment arrived
        std::int64_t started = 0;
    };
    ReassemblyConfig config_;
    std::vector<Slot> slots_;
    std::vector<std::uint8_t> storage_;
    std::uint64_t evictions_ = 0, timeouts_ = 0;
};

}  // namespace ratslam::net
