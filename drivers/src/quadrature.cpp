#include "ratslam_drivers/quadrature.hpp"

namespace ratslam::drivers {

namespace {

// kStep[old][new] for states packed as (A << 1) | B. Forward is A leading B:
// 00 -> 10 -> 11 -> 01 -> 00. kInvalid marks the two-bit changes.
constexpr int kInvalid = 2;
constexpr int kStep[4][4] = {
    //        new: 00        01        10        11
    /* 00 */ {0, -1, +1, kInvalid},
    /* 01 */ {+1, 0, kInvalid, -1},
    /* 10 */ {-1, kInvalid, 0, +1},
    /* 11 */ {kInvalid, +1, -1, 0},
};

}  // namespace

int QuadratureDecoder::update(bool a, bool b) {
    const std::uint8_t next = pack(a, b);
    const int step = kStep[state_][next];
    state_ = next;
    if (step == kInvalid) {
        ++counts_.invalid;
        return 0;
    }
    counts_.count += step;
    return step;
}

int QuadratureDecoder::edge(int channel, bool rising) {
    const bool on_a = channel == 0;
    if ((on_a ? a() : b()) == rising) {
        ++counts_.missed;
        return 0;
    }
    return on_a ? update(rising, b()) : update(a(), rising);
}

}  // namespace ratslam::drivers
