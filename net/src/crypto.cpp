#include "ratslam/net/crypto.hpp"

#include <sodium.h>

#include <cstdio>
#include <cstdlib>

namespace ratslam::net {

bool crypto_init() { return sodium_init() >= 0; }

std::uint64_t random_session_id() {
    std::uint64_t v = 0;
    randombytes_buf(&v, sizeof v);
    return v;
}

namespace {

int hex_value(std::uint8_t c) {
    if (c >= '0' && c <= '9') return c - '0';
    if (c >= 'a' && c <= 'f') return c - 'a' + 10;
    if (c >= 'A' && c <= 'F') return c - 'A' + 10;
    return -1;
}

bool is_space(std::uint8_t c) { return c == ' ' || c == '\n' || c == '\r' || c == '\t'; }

void make_nonce(const Header& h, std::uint8_t* nonce) {
    for (int i = 0; i < 8; ++i) nonce[i] = static_cast<std::uint8_t>(h.session >> (8 * i));
    for (int i = 0; i < 8; ++i) nonce[8 + i] = static_cast<std::uint8_t>(h.counter >> (8 * i));
    for (int i = 16; i < 24; ++i) nonce[i] = 0;
}

static_assert(crypto_aead_xchacha20poly1305_ietf_NPUBBYTES == 24);
static_assert(crypto_aead_xchacha20poly1305_ietf_ABYTES == kTagSize);
static_assert(crypto_aead_xchacha20poly1305_ietf_KEYBYTES == kKeySize);

}  // namespace

bool parse_key(std::span<const std::uint8_t> contents, Key& key, std::string& error) {
    if (contents.size() == kKeySize) {
        for (std::size_t i = 0; i < kKeySize; ++i) key.bytes[i] = contents[i];
        return true;
    }
    std::size_t b = 0, e = contents.size();
    while (b < e && is_space(contents[b])) ++b;
    while (e > b && is_space(contents[e - 1])) --e;
    if (e - b != 2 * kKeySize) {
        error = "key must be 32 raw bytes or 64 hex digits (got " + std::to_string(contents.size()) + " bytes)";
        return false;
    }
    for (std::size_t i = 0; i < kKeySize; ++i) {
        const int hi = hex_value(contents[b + 2 * i]), lo = hex_value(contents[b + 2 * i + 1]);
        if (hi < 0 || lo < 0) {
            error = "key is 64 characters but not all hex digits";
            return false;
        }
        key.bytes[i] = static_cast<std::uint8_t>(hi * 16 + lo);
    }
    return true;
}

bool load_key_file(const std::string& path, Key& key, std::string& error) {
    std::FILE* f = std::fopen(path.c_str(), "rb");
    if (f == nullptr) {
        error = "cannot open key file " + path;
        return false;
    }
    std::uint8_t buf[256];
    const std::size_t n = std::fread(buf, 1, sizeof buf, f);
    const bool failed = std::ferror(f) != 0;
    std::fclose(f);
    if (failed) {
        error = "cannot read key file " + path;
        return false;
    }
    const bool ok = parse_key(std::span<const std::uint8_t>(buf, n), key, error);
    sodium_memzero(buf, sizeof buf);
    if (!ok) error = path + ": " + error;
    return ok;
}

bool load_key_credential(const std::string& name, Key& key, std::string& error) {
    const char* dir = std::getenv("CREDENTIALS_DIRECTORY");
    if (dir == nullptr || *dir == '\0') {
        error = "CREDENTIALS_DIRECTORY is not set (no systemd LoadCredential= for " + name + ")";
        return false;
    }
    if (name.empty() || name.find('/') != std::string::npos || name == "." || name == "..") {
        error = "bad credential name '" + name + "'";
        return false;
    }
    return load_key_file(std::string(dir) + "/" + name, key, error);
}

std::size_t seal(const Key& key, Header h, std::span<const std::uint8_t> plain, std::span<std::uint8_t> out) {
    const std::size_t total = kHeaderSize + plain.size() + kTagSize;
    if (total > kMaxDatagram || total > out.size()) return 0;
    h.body_len = static_cast<std::uint16_t>(plain.size() + kTagSize);
    encode_header(h, out.data());
    std::uint8_t nonce[24];
    make_nonce(h, nonce);
    unsigned long long clen = 0;
    crypto_aead_xchacha20poly1305_ietf_encrypt(out.data() + kHeaderSize, &clen, plain.data(), plain.size(),
                                               out.data(), kHeaderSize, nullptr, nonce, key.bytes);
    return kHeaderSize + static_cast<std::size_t>(clen);
}

Error open(const Key& key, const Header& h, std::span<const std::uint8_t> datagram, std::uint8_t* plain,
           std::size_t& plain_len) {
    if (datagram.size() != kHeaderSize + h.body_len || h.body_len < kTagSize) return Error::BadLength;
    std::uint8_t nonce[24];
    make_nonce(h, nonce);
    unsigned long long mlen = 0;
    if (crypto_aead_xchacha20poly1305_ietf_decrypt(plain, &mlen, nullptr, datagram.data() + kHeaderSize,
                                                   h.body_len, datagram.data(), kHeaderSize, nonce,
                                                   key.bytes) != 0)
        return Error::AuthFailed;
    plain_len = static_cast<std::size_t>(mlen);
    return Error::Ok;
}

bool ReplayWindow::accept(std::uint64_t counter) {
    if (!started_) {
        started_ = true;
        top_ = counter;
        bits_ = 1;
        return true;
    }
    if (counter > top_) {
        const std::uint64_t shift = counter - top_;
        bits_ = shift >= 64 ? 1 : (bits_ << shift) | 1;
        top_ = counter;
        return true;
    }
    const std::uint64_t back = top_ - counter;
    if (back >= 64) return false;
    const std::uint64_t bit = std::uint64_t{1} << back;
    if ((bits_ & bit) != 0) return false;
    bits_ |= bit;
    return true;
}

}  // namespace ratslam::net
