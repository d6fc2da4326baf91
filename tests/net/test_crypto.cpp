#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "ratslam/net/crypto.hpp"

using namespace ratslam::net;

namespace {

Key key_of(std::uint8_t seed) {
    Key k;
    for (std::size_t i = 0; i < kKeySize; ++i) k.bytes[i] = static_cast<std::uint8_t>(seed + i * 7);
    return k;
}

std::string write_temp(const std::string& name, const std::string& contents) {
    const std::string path = std::string(::testing::TempDir()) + name;
    std::FILE* f = std::fopen(path.c_str(), "wb");
    std::fwrite(contents.data(), 1, contents.size(), f);
    std::fclose(f);
    return path;
}

}  // namespace

TEST(NetCrypto, SealOpenRoundTripAndTamperDetection) {
    ASSERT_TRUE(crypto_init());
    const Key k = key_of(1);
    Header h;
    h.type = MsgType::Pull;
    h.sender = 4;
    h.session = 0xABCDEF0123456789ull;
    h.counter = 17;
    const std::vector<std::uint8_t> plain = {1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11};
    std::vector<std::uint8_t> dg(kMaxDatagram);
    const std::size_t n = seal(k, h, plain, dg);
    ASSERT_EQ(n, kHeaderSize + plain.size() + kTagSize);
    dg.resize(n);
    Header g;
    ASSERT_EQ(decode_header(dg, g), Error::Ok);
    std::vector<std::uint8_t> out(kMaxDatagram);
    std::size_t len = 0;
    ASSERT_EQ(open(k, g, dg, out.data(), len), Error::Ok);
    ASSERT_EQ(len, plain.size());
    EXPECT_TRUE(std::equal(plain.begin(), plain.end(), out.begin()));
    // Wrong key.
    EXPECT_EQ(open(key_of(2), g, dg, out.data(), len), Error::AuthFailed);
    // Any flipped bit, header (associated data) or body, fails authentication
    // (or the header check).
    for (std::size_t byte = 0; byte < n; ++byte) {
        auto bad = dg;
        bad[byte] ^= 0x10;
        Header b;
        const Error he = decode_header(bad, b);
        if (he != Error::Ok) continue;
        EXPECT_EQ(open(k, b, bad, out.data(), len), Error::AuthFailed) << "byte " << byte;
    }
}

TEST(NetCrypto, SealRefusesOversizedDatagrams) {
    const Key k = key_of(1);
    std::vector<std::uint8_t> plain(kMaxChunk + 1), dg(2 * kMaxDatagram);
    EXPECT_EQ(seal(k, Header{}, plain, dg), 0u);
    plain.resize(kMaxChunk);
    EXPECT_EQ(seal(k, Header{}, plain, dg), kMaxDatagram);
}

TEST(NetCrypto, ReplayWindow) {
    ReplayWindow w;
    EXPECT_TRUE(w.accept(100));
    EXPECT_FALSE(w.accept(100));
    EXPECT_TRUE(w.accept(98));   // late but inside the window
    EXPECT_FALSE(w.accept(98));
    EXPECT_TRUE(w.accept(163));  // 100 is now 63 behind
    EXPECT_FALSE(w.accept(100));
    EXPECT_TRUE(w.accept(101));
    EXPECT_FALSE(w.accept(99));  // 64 behind: outside
    EXPECT_TRUE(w.accept(1000));
    EXPECT_FALSE(w.accept(163));
}

TEST(NetCrypto, KeyParsing) {
    Key k;
    std::string err;
    std::vector<std::uint8_t> raw(32);
    for (int i = 0; i < 32; ++i) raw[i] = static_cast<std::uint8_t>(i);
    ASSERT_TRUE(parse_key(raw, k, err));
    EXPECT_EQ(k.bytes[31], 31);
    std::string hex;
    for (int i = 0; i < 32; ++i) {
        char b[3];
        std::snprintf(b, sizeof b, "%02X", 255 - i);
        hex += b;
    }
    std::string hexnl = hex + "\n";
    ASSERT_TRUE(parse_key(std::span(reinterpret_cast<const std::uint8_t*>(hexnl.data()), hexnl.size()), k, err));
    EXPECT_EQ(k.bytes[0], 255);
    EXPECT_EQ(k.bytes[31], 224);
    std::string bad = hex;
    bad[5] = 'g';
    EXPECT_FALSE(parse_key(std::span(reinterpret_cast<const std::uint8_t*>(bad.data()), bad.size()), k, err));
    EXPECT_NE(err.find("hex"), std::string::npos);
    EXPECT_FALSE(parse_key(std::span(raw).first(31), k, err));
    EXPECT_NE(err.find("32 raw bytes or 64 hex"), std::string::npos);
}

TEST(NetCrypto, KeyFromFileAndCredential) {
    Key k;
    std::string err;
    std::string hex(64, 'a');
    const std::string path = write_temp("fleet.key", hex + "\n");
    ASSERT_TRUE(load_key_file(path, k, err)) << err;
    EXPECT_EQ(k.bytes[0], 0xAA);
    EXPECT_FALSE(load_key_file(path + ".missing", k, err));
    EXPECT_NE(err.find("cannot open"), std::string::npos);

    ::unsetenv("CREDENTIALS_DIRECTORY");
    EXPECT_FALSE(load_key_credential("fleet.key", k, err));
    EXPECT_NE(err.find("CREDENTIALS_DIRECTORY"), std::string::npos);
    std::string dir = ::testing::TempDir();
    if (!dir.empty() && dir.back() == '/') dir.pop_back();
    ::setenv("CREDENTIALS_DIRECTORY", dir.c_str(), 1);
    k = Key{};
    ASSERT_TRUE(load_key_credential("fleet.key", k, err)) << err;
    EXPECT_EQ(k.bytes[31], 0xAA);
    EXPECT_FALSE(load_key_credential("../etc/passwd", k, err));
    ::unsetenv("CREDENTIALS_DIRECTORY");
}
