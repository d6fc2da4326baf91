#include <gtest/gtest.h>

#include <vector>

#include "ratslam/net/reassembly.hpp"

using namespace ratslam::net;

namespace {

std::vector<std::uint8_t> message(std::size_t n) {
    std::vector<std::uint8_t> m(n);
    for (std::size_t i = 0; i < n; ++i) m[i] = static_cast<std::uint8_t>(i * 31 + 7);
    return m;
}

std::span<const std::uint8_t> chunk(const std::vector<std::uint8_t>& m, std::uint16_t i) {
    const std::size_t b = std::size_t{i} * kMaxChunk;
    return std::span(m).subspan(b, std::min(kMaxChunk, m.size() - b));
}

}  // namespace

TEST(NetReassembly, OutOfOrderAndDuplicatedFragments) {
    Reassembler r(ReassemblyConfig{});
    const auto m = message(3 * kMaxChunk + 100);
    const std::uint16_t order[] = {3, 1, 1, 0, 3};
    for (std::uint16_t i : order) {
        const auto res = r.add(1, 9, 5, MsgType::Template, i, 4, chunk(m, i), 0);
        EXPECT_EQ(res.error, Error::Ok);
        EXPECT_FALSE(res.complete);
    }
    const auto res = r.add(1, 9, 5, MsgType::Template, 2, 4, chunk(m, 2), 10);
    ASSERT_TRUE(res.complete);
    EXPECT_TRUE(std::equal(m.begin(), m.end(), res.message.begin(), res.message.end()));
    EXPECT_EQ(r.in_use(), 0u);
}

TEST(NetReassembly, RefusesOversizedAndInconsistentFragments) {
    ReassemblyConfig c;
    c.max_message = 2 * kMaxChunk + 10;
    Reassembler r(c);
    const auto m = message(4 * kMaxChunk);
    EXPECT_EQ(r.add(1, 9, 5, MsgType::Template, 0, 4, chunk(m, 0), 0).error, Error::Oversized);
    EXPECT_EQ(r.add(1, 9, 5, MsgType::Template, 2, 3, std::span(m).first(11), 0).error, Error::Oversized);
    EXPECT_EQ(r.add(1, 9, 5, MsgType::Template, 0, 3, std::span(m).first(10), 0).error, Error::Malformed);
    EXPECT_EQ(r.add(1, 9, 6, MsgType::Template, 0, 3, chunk(m, 0), 0).error, Error::Ok);
    EXPECT_EQ(r.add(1, 9, 6, MsgType::Summary, 1, 3, chunk(m, 1), 0).error, Error::Malformed);
    EXPECT_EQ(r.add(1, 9, 6, MsgType::Template, 1, 2, chunk(m, 1), 0).error, Error::Malformed);
}

TEST(NetReassembly, SlotsAreBoundedTimedOutAndCappedPerSender) {
    ReassemblyConfig c;
    c.slots = 4;
    c.per_sender = 2;
    c.timeout_ms = 100;
    Reassembler r(c);
    const auto m = message(2 * kMaxChunk);
    const std::size_t mem = r.memory_bytes();
    // Sender 1 floods first fragments of distinct messages: it never holds more than 2 slots.
    for (std::uint32_t id = 0; id < 1000; ++id) r.add(1, 9, id, MsgType::Template, 0, 2, chunk(m, 0), 0);
    EXPECT_EQ(r.in_use(), 2u);
    EXPECT_EQ(r.memory_bytes(), mem);
    // Sender 2's message still gets through.
    r.add(2, 3, 0, MsgType::Template, 0, 2, chunk(m, 0), 1);
    EXPECT_TRUE(r.add(2, 3, 0, MsgType::Template, 1, 2, chunk(m, 1), 2).complete);
    // Old partial messages expire.
    r.add(3, 3, 0, MsgType::Template, 0, 2, chunk(m, 0), 500);
    EXPECT_EQ(r.in_use(), 1u);
    EXPECT_GE(r.timeouts(), 2u);
}
