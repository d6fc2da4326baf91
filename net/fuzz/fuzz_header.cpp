// libFuzzer: the datagram header decoder.
#include <cstddef>
#include <cstdint>

#include "ratslam/net/wire.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    ratslam::net::Header h;
    const auto e = ratslam::net::decode_header({data, size}, h);
    if (e == ratslam::net::Error::Ok) {
        // What decodes re-encodes to the same bytes.
        std::uint8_t out[ratslam::net::kHeaderSize];
        ratslam::net::encode_header(h, out);
        for (std::size_t i = 0; i < ratslam::net::kHeaderSize; ++i)
            if (out[i] != data[i]) __builtin_trap();
    }
    return 0;
}
