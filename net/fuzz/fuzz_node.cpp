// libFuzzer: a whole Node behind the AEAD. The input is split into messages,
// each sealed with the fleet key (so fuzzed bytes get past authentication and
// reach the replay window, reassembly and every body decoder), then fed in;
// every few, the node polls (answers pulls). Invariant: memory stays fixed.
#include <cstddef>
#include <cstdint>
#include <vector>

#include "ratslam/net/node.hpp"

using namespace ratslam::net;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    static Key key = [] {
        Key k;
        for (std::size_t i = 0; i < kKeySize; ++i) k.bytes[i] = static_cast<std::uint8_t>(i);
        return k;
    }();
    NodeConfig c;
    c.robot = 1;
    c.session = 7;
    c.max_origins = 4;
    c.max_peers = 3;
    c.capacity[0] = c.capacity[1] = c.capacity[2] = 64;
    c.capacity[3] = 8;
    c.reassembly.slots = 4;
    c.reassembly.per_sender = 2;
    Node node(c, key);
    const std::size_t mem = node.memory_bytes();
    std::vector<std::uint8_t> dg(kMaxDatagram);
    std::size_t pos = 0;
    std::int64_t now = 0;
    std::uint64_t counter = 0;
    // Per message: 1 control byte (type, fragment, sender), 1 length byte.
    while (pos + 2 <= size) {
        const std::uint8_t ctl = data[pos];
        const std::size_t len = std::min<std::size_t>(data[pos + 1] * 8u, size - pos - 2);
        pos += 2;
        Header h;
        h.type = static_cast<MsgType>(1 + ctl % 6);
        h.sender = static_cast<std::uint16_t>(2 + (ctl >> 3) % 4);
        h.session = 100 + ((ctl >> 5) & 1);
        h.counter = (ctl & 0x80) ? counter : ++counter;  // sometimes a replay
        h.msg_id = counter / 2;
        h.frag_count = static_cast<std::uint16_t>((ctl & 0x40) ? 2 : 1);
        h.frag_index = static_cast<std::uint16_t>(h.frag_count == 2 ? (counter & 1) : 0);
        const std::size_t n = seal(key, h, {data + pos, std::min(len, kMaxChunk)}, dg);
        pos += len;
        if (n == 0) continue;
        node.receive({dg.data(), n}, Endpoint{h.sender, 1}, now);
        now += 7;
        if ((counter & 3) == 0) node.poll(now, [](const Endpoint*, std::span<const std::uint8_t>) {});
    }
    node.take_received([](const ratslam::Delta&) {});
    if (node.memory_bytes() != mem) __builtin_trap();
    return 0;
}
