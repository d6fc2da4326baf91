// A borrowed view of an 8-bit greyscale image.
#pragma once

#include <cstdint>

namespace ratslam {

struct ImageView {
    const std::uint8_t* data = nullptr;
    int width = 0;
    int height = 0;
    int stride = 0;  // bytes from one row to the next

    const std::uint8_t* row(int y) const { return data + static_cast<long>(y) * stride; }
};

}  // namespace ratslam
