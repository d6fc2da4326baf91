#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <vector>

#include "net_test_util.hpp"
#include "ratslam/net/wire.hpp"

using namespace ratslam;
using namespace ratslam::net;

namespace {

std::vector<std::uint8_t> canonical(const Delta& d) {
    std::vector<std::uint8_t> b(4096);
    b.resize(encode_delta_canonical(d, b));
    return b;
}

}  // namespace

TEST(NetWire, HeaderRoundTripIsLittleEndian) {
    Header h;
    h.type = MsgType::Link;
    h.sender = 0x0102;
    h.session = 0x1122334455667788ull;
    h.counter = 0x0A0B0C0D0E0F1011ull;
    h.msg_id = 0xDEADBEEF01234567ull;
    h.frag_index = 1;
    h.frag_count = 3;
    h.body_len = 20;
    h.structure = 0xBEEF;
    std::vector<std::uint8_t> dg(kHeaderSize + 20, 0);
    encode_header(h, dg.data());
    // magic "RSLN", version, type, sender LE
    EXPECT_EQ(dg[0], 'R');
    EXPECT_EQ(dg[1], 'S');
    EXPECT_EQ(dg[2], 'L');
    EXPECT_EQ(dg[3], 'N');
    EXPECT_EQ(dg[4], kVersion);
    EXPECT_EQ(dg[5], 3);
    EXPECT_EQ(dg[6], 0x02);
    EXPECT_EQ(dg[7], 0x01);
    EXPECT_EQ(dg[8], 0x88);
    EXPECT_EQ(dg[15], 0x11);
    EXPECT_EQ(dg[38], 0xEF);  // the structure tag, last
    EXPECT_EQ(dg[39], 0xBE);
    Header g;
    ASSERT_EQ(decode_header(dg, g), Error::Ok);
    EXPECT_EQ(g.type, MsgType::Link);
    EXPECT_EQ(g.sender, 0x0102);
    EXPECT_EQ(g.session, h.session);
    EXPECT_EQ(g.counter, h.counter);
    EXPECT_EQ(g.msg_id, h.msg_id);
    EXPECT_EQ(g.frag_index, 1);
    EXPECT_EQ(g.frag_count, 3);
    EXPECT_EQ(g.body_len, 20);
    EXPECT_EQ(g.structure, 0xBEEF);
}

TEST(NetWire, HeaderRejectsBadInput) {
    Header h;
    h.body_len = 20;
    std::vector<std::uint8_t> dg(kHeaderSize + 20, 0);
    encode_header(h, dg.data());
    Header g;
    EXPECT_EQ(decode_header(std::span(dg).first(kHeaderSize - 1), g), Error::Truncated);
    EXPECT_EQ(decode_header(std::span(dg).first(kHeaderSize + 19), g), Error::BadLength);
    auto bad = dg;
    bad[0] ^= 1;
    EXPECT_EQ(decode_header(bad, g), Error::BadMagic);
    for (const std::uint8_t version : {std::uint8_t{1}, static_cast<std::uint8_t>(kVersion + 1)}) {
        bad = dg;
        bad[4] = version;  // 1: before the structure tag
        EXPECT_EQ(decode_header(bad, g), Error::BadVersion) << int{version};
    }
    bad = dg;
    bad[5] = 7;
    EXPECT_EQ(decode_header(bad, g), Error::BadType);
    bad = dg;
    bad[32] = 5;  // frag_index 5 >= frag_count 1
    EXPECT_EQ(decode_header(bad, g), Error::Malformed);
    std::vector<std::uint8_t> big(kMaxDatagram + 1, 0);
    EXPECT_EQ(decode_header(big, g), Error::Oversized);
}

TEST(NetWire, EveryDeltaKindRoundTrips) {
    const auto px = nettest::make_pixels(600, 7);
    TemplateCodec codec(600, 4096);
    ASSERT_TRUE(codec.ok());
    const Delta in[] = {nettest::make_template(3, 9, px), nettest::make_experience(3, 10),
                        nettest::make_link(3, 11), nettest::make_merge(3, 12, 5)};
    for (const Delta& d : in) {
        std::vector<std::uint8_t> body(2048);
        const std::size_t n = encode_delta(d, codec, body);
        ASSERT_GT(n, 0u);
        std::vector<std::uint8_t> pixels(600);
        Delta out;
        ASSERT_EQ(decode_delta(static_cast<MsgType>(d.kind), std::span(body).first(n), codec, pixels.data(), out),
                  Error::Ok);
        EXPECT_EQ(canonical(out), canonical(d));
        // Every truncation is refused, never read past.
        for (std::size_t cut = 0; cut < n; ++cut) {
            Delta o;
            EXPECT_NE(decode_delta(static_cast<MsgType>(d.kind), std::span(body).first(cut), codec, pixels.data(), o),
                      Error::Ok)
                << "kind " << int(d.kind) << " cut " << cut;
        }
        // Trailing bytes are refused.
        body[n] = 0;
        Delta o;
        EXPECT_NE(decode_delta(static_cast<MsgType>(d.kind), std::span(body).first(n + 1), codec, pixels.data(), o),
                  Error::Ok);
    }
}

TEST(NetWire, ATemplatesCompassIsAHeadingOrNone) {
    const auto px = nettest::make_pixels(600, 7);
    TemplateCodec codec(600, 4096);
    std::vector<std::uint8_t> pixels(600);
    const struct {
        float compass;
        Error expected;
    } cases[] = {{-1.25f, Error::Ok},        {std::nanf(""), Error::Ok},        {3.1416f, Error::Ok},
                 {3.2f, Error::Malformed}, {-7.0f, Error::Malformed}, {INFINITY, Error::Malformed}};
    for (const auto& c : cases) {
        Delta d = nettest::make_template(3, 9, px);
        d.templ.compass = c.compass;
        std::vector<std::uint8_t> body(2048);
        const std::size_t n = encode_delta(d, codec, body);
        ASSERT_GT(n, 0u);
        Delta out;
        EXPECT_EQ(decode_delta(MsgType::Template, std::span(body).first(n), codec, pixels.data(), out), c.expected)
            << c.compass;
        if (c.expected != Error::Ok) continue;
        if (std::isnan(c.compass)) EXPECT_TRUE(std::isnan(out.templ.compass));
        else EXPECT_EQ(out.templ.compass, c.compass);
    }
}

TEST(NetWire, TemplatesCompress) {
    const auto px = nettest::make_pixels(600, 1);
    TemplateCodec codec(600, 4096);
    std::vector<std::uint8_t> body(2048);
    const std::size_t n = encode_delta(nettest::make_template(1, 0, px), codec, body);
    EXPECT_GT(n, 30u);
    EXPECT_LT(n, 600u);
}

TEST(NetWire, TemplateSizeCapCheckedBeforeDecompressing) {
    // A frame that declares more pixels than the cap, or a different count
    // from the configured one, is refused on its declared size.
    const auto big = nettest::make_pixels(8000, 2);
    TemplateCodec wide(8000, 8000);
    std::vector<std::uint8_t> body(20000);
    const std::size_t n = encode_delta(nettest::make_template(1, 0, big), wide, body);
    ASSERT_GT(n, 0u);
    // Rewrite the cells field (offset 26, after the compass) to 600 so only
    // the frame lies.
    body[26] = 600 & 0xFF;
    body[27] = 600 >> 8;
    body[28] = 0;
    body[29] = 0;
    TemplateCodec small(600, 4096);
    std::vector<std::uint8_t> pixels(600);
    Delta out;
    EXPECT_EQ(decode_delta(MsgType::Template, std::span(body).first(n), small, pixels.data(), out), Error::Oversized);
    TemplateCodec other(600, 10000);
    EXPECT_EQ(decode_delta(MsgType::Template, std::span(body).first(n), other, pixels.data(), out), Error::Malformed);
    // A template of the wrong cell count is not encoded.
    EXPECT_EQ(encode_delta(nettest::make_template(1, 0, big), small, body), 0u);
}

TEST(NetWire, NonFiniteNumbersRefused) {
    TemplateCodec codec(600, 4096);
    Delta d = nettest::make_experience(1, 1);
    d.experience.x = std::numeric_limits<double>::quiet_NaN();
    std::vector<std::uint8_t> body(256);
    const std::size_t n = encode_delta(d, codec, body);
    Delta out;
    EXPECT_EQ(decode_delta(MsgType::Experience, std::span(body).first(n), codec, nullptr, out), Error::Malformed);
}

TEST(NetWire, SummaryAndPullRoundTrip) {
    Summary s;
    s.count = 3;
    for (int i = 0; i < 3; ++i) {
        s.entries[i].origin = static_cast<std::uint16_t>(i * 2 + 1);
        for (int k = 0; k < kKinds; ++k) s.entries[i].high_water[k] = static_cast<std::uint32_t>(i * 100 + k);
    }
    std::vector<std::uint8_t> b(2048);
    const std::size_t n = encode_summary(s, b);
    ASSERT_EQ(n, encoded_summary_size(s));
    Summary t;
    ASSERT_EQ(decode_summary(std::span(b).first(n), t), Error::Ok);
    ASSERT_EQ(t.count, 3);
    EXPECT_EQ(t.entries[2].origin, 5);
    EXPECT_EQ(t.entries[2].high_water[3], 203u);
    EXPECT_EQ(decode_summary(std::span(b).first(n - 1), t), Error::Truncated);
    // Unsorted origins are not canonical.
    std::swap(s.entries[0], s.entries[1]);
    encode_summary(s, b);
    EXPECT_EQ(decode_summary(std::span(b).first(n), t), Error::Malformed);
    // Too many origins.
    b[0] = 0xFF;
    b[1] = 0xFF;
    EXPECT_EQ(decode_summary(std::span(b).first(n), t), Error::Oversized);

    Pull p{7, DeltaKind::Link, 40, 0x8000000000000005ull};
    ASSERT_EQ(encode_pull(p, b), kPullSize);
    Pull q;
    ASSERT_EQ(decode_pull(std::span(b).first(kPullSize), q), Error::Ok);
    EXPECT_EQ(q.origin, 7);
    EXPECT_EQ(q.kind, DeltaKind::Link);
    EXPECT_EQ(q.first, 40u);
    EXPECT_EQ(q.want, 0x8000000000000005ull);
    EXPECT_EQ(decode_pull(std::span(b).first(kPullSize - 1), q), Error::Truncated);
    b[2] = 9;  // kind
    EXPECT_EQ(decode_pull(std::span(b).first(kPullSize), q), Error::Malformed);
    encode_pull(Pull{7, DeltaKind::Link, 40, 0}, b);  // wants nothing
    EXPECT_EQ(decode_pull(std::span(b).first(kPullSize), q), Error::Malformed);
}
