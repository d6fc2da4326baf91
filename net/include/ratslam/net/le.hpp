// Little-endian byte writer and reader: one byte at a time, shifts only, so the
// encoding does not depend on the host's byte order or struct layout.
#pragma once

#include <bit>
#include <cstddef>
#include <cstdint>
#include <span>

namespace ratslam::net {

class Writer {
public:
    explicit Writer(std::span<std::uint8_t> out) : p_(out.data()), cap_(out.size()) {}
    void u8(std::uint8_t v) {
        if (n_ + 1 > cap_) { ok_ = false; return; }
        p_[n_++] = v;
    }
    void u16(std::uint16_t v) { put(v, 2); }
    void u32(std::uint32_t v) { put(v, 4); }
    void u64(std::uint64_t v) { put(v, 8); }
    void i32(std::int32_t v) { put(static_cast<std::uint32_t>(v), 4); }
    void f32(float v) { put(std::bit_cast<std::uint32_t>(v), 4); }
    void f64(double v) { put(std::bit_cast<std::uint64_t>(v), 8); }
    void bytes(const std::uint8_t* b, std::size_t n) {
        if (n > cap_ - n_) { ok_ = false; return; }
        for (std::size_t i = 0; i < n; ++i) p_[n_ + i] = b[i];
        n_ += n;
    }
    std::uint8_t* cursor() { return p_ + n_; }
    std::size_t room() const { return cap_ - n_; }
    void skip(std::size_t n) {
        if (n > cap_ - n_) { ok_ = false; return; }
        n_ += n;
    }
    bool ok() const { return ok_; }
    std::size_t size() const { return n_; }

private:
    void put(std::uint64_t v, int bytes) {
        if (static_cast<std::size_t>(bytes) > cap_ - n_) { ok_ = false; return; }
        for (int i = 0; i < bytes; ++i) p_[n_++] = static_cast<std::uint8_t>(v >> (8 * i));
    }
    std::uint8_t* p_;
    std::size_t cap_;
    std::size_t n_ = 0;
    bool ok_ = true;
};

// Reads past the end give 0 and clear ok(); the caller checks ok() once.
class Reader {
public:
    explicit Reader(std::span<const std::uint8_t> in) : p_(in.data()), n_(in.size()) {}
    std::uint8_t u8() { return static_cast<std::uint8_t>(get(1)); }
    std::uint16_t u16() { return static_cast<std::uint16_t>(get(2)); }
    std::uint32_t u32() { return static_cast<std::uint32_t>(get(4)); }
    std::uint64_t u64() { return get(8); }
    std::int32_t i32() { return static_cast<std::int32_t>(static_cast<std::uint32_t>(get(4))); }
    float f32() { return std::bit_cast<float>(static_cast<std::uint32_t>(get(4))); }
    double f64() { return std::bit_cast<double>(get(8)); }
    // A view of the next n bytes (empty and !ok() if fewer remain).
    std::span<const std::uint8_t> take(std::size_t n) {
        if (n > n_ - pos_) { ok_ = false; pos_ = n_; return {}; }
        std::span<const std::uint8_t> s(p_ + pos_, n);
        pos_ += n;
        return s;
    }
    bool ok() const { return ok_; }
    std::size_t remaining() const { return n_ - pos_; }

private:
    std::uint64_t get(int bytes) {
        if (static_cast<std::size_t>(bytes) > n_ - pos_) { ok_ = false; pos_ = n_; return 0; }
        std::uint64_t v = 0;
        for (int i = 0; i < bytes; ++i) v |= static_cast<std::uint64_t>(p_[pos_++]) << (8 * i);
        return v;
    }
    const std::uint8_t* p_;
    std::size_t n_;
    std::size_t pos_ = 0;
    bool ok_ = true;
};

}  // namespace ratslam::net
