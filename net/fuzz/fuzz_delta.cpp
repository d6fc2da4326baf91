// libFuzzer: the delta body decoders (first byte: kind 1..4), templates
// through zstd with the cell cap. With the first byte's top bit set, the
// input instead makes a valid template body (pixels from the input), then
// overwrites a few of its bytes, so near-valid zstd frames are decoded too.
#include <cstddef>
#include <cstdint>
#include <vector>

#include "ratslam/net/wire.hpp"

using namespace ratslam::net;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    static TemplateCodec codec(600, 4096);
    static std::vector<std::uint8_t> pixels(600), again(4096);
    if (size < 1) return 0;
    if ((data[0] & 0x80) != 0 && size >= 8) {
        std::vector<std::uint8_t> px(600), body(2048);
        if (size > 8)
            for (std::size_t i = 0; i < px.size(); ++i) px[i] = data[8 + i % (size - 8)];
        ratslam::Delta t;
        t.kind = ratslam::DeltaKind::Template;
        t.templ.pixels = px.data();
        t.templ.cells = 600;
        const std::size_t n = encode_delta(t, codec, body);
        if (n == 0) __builtin_trap();
        for (int k = 0; k < 3; ++k) body[(data[1 + 2 * k] * 7u) % n] = data[2 + 2 * k];
        ratslam::Delta out;
        (void)decode_delta(MsgType::Template, {body.data(), n}, codec, pixels.data(), out);
        return 0;
    }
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
