// Quadrature decoding of a wheel encoder's two channels A and B.
//
// The channels are 90 degrees apart, so their state (A, B) walks the Gray
// code 00 -> 01 -> 11 -> 10 -> 00 one way and backwards the other; each
// step is one count ("x4" decoding: four counts per slot of the disc). A step
// that changes both bits at once cannot be told forwards from backwards: at
// least one edge was missed, and it is counted as invalid instead of guessed.
#pragma once

#include <cstdint>

namespace ratslam::drivers {

struct QuadratureCounts {
    std::int64_t count = 0;        // forward steps minus backward steps
    std::uint64_t invalid = 0;     // both channels changed at once
    std::uint64_t missed = 0;      // an edge event that did not change its channel's level
};

class QuadratureDecoder {
public:
    // `a`, `b`: the channel levels at start (read from the lines when they are requested).
    explicit QuadratureDecoder(bool a = false, bool b = false) : state_(pack(a, b)) {}

    // A new sample of both levels. Returns the step: +1, -1, or 0 (no change, or invalid).
    int update(bool a, bool b);

    // An edge event on one channel (0 = A, 1 = B): rising edges set the level,
    // falling edges clear it. An edge to the level the channel already has means
    // the opposite edge before it was missed; that counts as missed (and, as two
    // steps that cancel or do not, cannot be counted either way).
    int edge(int channel, bool rising);

    const QuadratureCounts& counts() const { return counts_; }
    bool a() const { return state_ & 2u; }
    bool b() const { return state_ & 1u; }

private:
    static std::uint8_t pack(bool a, bool b) {
        return static_cast<std::uint8_t>((a ? 2u : 0u) | (b ? 1u : 0u));
    }
    std::uint8_t state_;
    QuadratureCounts counts_;
};

}  // namespace ratslam::drivers
