// libFuzzer: the delta body decoders (first byte: kind 1..4), templates
// through zstd with the cell cap.
#include <cstddef>
#include <cstdint>
#include <vector>

#include "ratslam/net/wire.hpp"

using namespace ratslam::net;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    static TemplateCodec codec(600, 4096);
    static std::vector<std::uint8_t> pixels(600), again(4096);
    if (size < 1) return 0;
    const auto type = static_cast<MsgType>(1 + data[0] % 4);
    ratslam::Delta d;
    if (decode_delta(type, {data + 1, size - 1}, codec, pixels.data(), d) == Error::Ok) {
        // What decodes re-encodes and decodes to the same canonical bytes.
        std::vector<std::uint8_t> a(1024), b(1024), body(2048);
        const std::size_t na = encode_delta_canonical(d, a);
        const std::size_t n = encode_delta(d, codec, body);
        if (n == 0) __builtin_trap();
        ratslam::Delta e;
        if (decode_delta(type, {body.data(), n}, codec, again.data(), e) != Error::Ok) __builtin_trap();
        const std::size_t nb = encode_delta_canonical(e, b);
        if (na != nb) __builtin_trap();
        for (std::size_t i = 0; i < na; ++i)
            if (a[i] != b[i]) __builtin_trap();
    }
    return 0;
}
