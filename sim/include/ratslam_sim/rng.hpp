// Small deterministic random number generators for the simulator.
//
// Every random draw of the simulator goes through these so that a scenario and
// a seed give the same bytes on every build (std:: distributions are
// implementation-defined and are not used).
#pragma once

#include <cstdint>

namespace ratslam::sim {

// SplitMix64 step: used for seeding and for stateless hashing.
constexpr std::uint64_t splitmix64_next(std::uint64_t& state) {
    state += 0x9E3779B97F4A7C15ULL;
    std::uint64_t z = state;
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
    return z ^ (z >> 31);
}

// Stateless mix of one value (the SplitMix64 finaliser).
constexpr std::uint64_t mix64(std::uint64_t x) {
    std::uint64_t s = x;
    return splitmix64_next(s);
}

// Derives an independent seed for a named stream ("world", "robot A", ...).
constexpr std::uint64_t derive_seed(std::uint64_t seed, std::uint64_t stream) {
    return mix64(mix64(seed) ^ mix64(stream * 0xD1B54A32D192ED03ULL + 1));
}

// Seed from a short text tag (FNV-1a).
constexpr std::uint64_t tag_hash(const char* s) {
    std::uint64_t h = 0xCBF29CE484222325ULL;
    for (; *s != '\0'; ++s) {
        h ^= static_cast<unsigned char>(*s);
        h *= 0x100000001B3ULL;
    }
    return h;
}

// xoshiro256** 1.0 (Blackman & Vigna), seeded through SplitMix64.
class Rng {
public:
    explicit Rng(std::uint64_t seed) {
        std::uint64_t s = seed;
        for (auto& w : s_) w = splitmix64_next(s);
    }

    std::uint64_t next_u64() {
        const std::uint64_t result = rotl(s_[1] * 5, 7) * 9;
        const std::uint64_t t = s_[1] << 17;
        s_[2] ^= s_[0];
        s_[3] ^= s_[1];
        s_[1] ^= s_[2];
        s_[0] ^= s_[3];
        s_[2] ^= t;
        s_[3] = rotl(s_[3], 45);
        return result;
    }

    // Uniform in [0, 1) with 53 random bits.
    double uniform() { return static_cast<double>(next_u64() >> 11) * 0x1.0p-53; }
    // Uniform in [lo, hi).
    double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }
    // Uniform integer in [0, n) (n > 0); the tiny modulo bias is irrelevant here.
    std::uint64_t below(std::uint64_t n) { return next_u64() % n; }
    // Standard normal deviate (Box-Muller, one value per call).
    double gaussian();
    // Cheap approximately normal deviate (sum of four uniforms, unit variance),
    // used for per-pixel noise.
    double gaussian_fast() {
        const double s = uniform() + uniform() + uniform() + uniform();
        return (s - 2.0) * 1.7320508075688772;  // var of sum = 4/12 -> scale sqrt(3)
    }

private:
    static constexpr std::uint64_t rotl(std::uint64_t x, int k) {
        return (x << k) | (x >> (64 - k));
    }
    std::uint64_t s_[4];
};

}  // namespace ratslam::sim
