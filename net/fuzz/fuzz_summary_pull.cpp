// libFuzzer: the summary and pull decoders (first byte picks which).
#include <cstddef>
#include <cstdint>

#include "ratslam/net/wire.hpp"

using namespace ratslam::net;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    if (size < 1) return 0;
    std::uint8_t out[2048];
    if (data[0] & 1) {
        static Summary s;
        if (decode_summary({data + 1, size - 1}, s) == Error::Ok) {
            const std::size_t n = encode_summary(s, out);
            if (n != size - 1) __builtin_trap();
        }
    } else {
        Pull p;
        if (decode_pull({data + 1, size - 1}, p) == Error::Ok) {
            if (encode_pull(p, out) != kPullSize) __builtin_trap();
        }
    }
    return 0;
}
