// The fleet's pre-shared key and the AEAD of every datagram:
// XChaCha20-Poly1305 (libsodium crypto_aead_xchacha20poly1305_ietf), the whole
// clear-text header as associated data.
//
// Nonce (24 bytes) = the sender's session id (8 bytes LE, drawn at random with
// randombytes_buf when the daemon starts) + the datagram's counter (8 bytes LE,
// from 0, +1 per datagram within the session) + 8 zero bytes. Within a session
// the counter never repeats; across restarts the session id is new, and two
// random 64-bit ids collide with probability ~2^-64 per pair, so nonces do not
// repeat under one key without persisting any state across restarts. The
// header carries both, so a receiver rebuilds the nonce from what it
// authenticates.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <string>

#include "ratslam/net/wire.hpp"

namespace ratslam::net {

inline constexpr std::size_t kKeySize = 32;
struct Key {
    std::uint8_t bytes[kKeySize] = {};
};

// sodium_init(); false if libsodium cannot be used. Idempotent.
bool crypto_init();
// A random 64-bit session id (libsodium's CSPRNG): for the daemon, not the engine.
std::uint64_t random_session_id();

// The key file holds 32 raw bytes, or 64 hex digits (surrounding whitespace,
// such as a trailing newline, ignored). Keys never come from the command line:
// a file path, or a systemd credential (LoadCredential=NAME:/path in the unit;
// the file is then $CREDENTIALS_DIRECTORY/NAME). On failure `error` says why.
bool parse_key(std::span<const std::uint8_t> contents, Key& key, std::string& error);
bool load_key_file(const std::string& path, Key& key, std::string& error);
bool load_key_credential(const std::string& name, Key& key, std::string& error);

// Writes header (with body_len set from the plaintext) + ciphertext + tag into
// out; returns the datagram size, 0 if out is too small or over kMaxDatagram.
std::size_t seal(const Key& key, Header h, std::span<const std::uint8_t> plain, std::span<std::uint8_t> out);
// Authenticates the datagram (header decoded by decode_header) and decrypts
// its body into `plain` (room for h.body_len - kTagSize bytes). The tag is
// verified before anything is decrypted; on AuthFailed `plain` is garbage.
Error open(const Key& key, const Header& h, std::span<const std::uint8_t> datagram, std::uint8_t* plain,
           std::size_t& plain_len);

// Sliding window over a sender's counters: the highest seen and a bitmap of
// the 64 below it. accept() after authentication only, so forged packets
// cannot move the window.
class ReplayWindow {
public:
    // True (and recorded) if `counter` was not seen and is within the window.
    bool accept(std::uint64_t counter);
    void reset() { started_ = false; top_ = 0; bits_ = 0; }

private:
    bool started_ = false;
    std::uint64_t top_ = 0;
    std::uint64_t bits_ = 0;  // bit i: top_ - i seen
};

}  // namespace ratslam::net
