// Small synthetic inputs for the engine's tests.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

#include "ratslam/image.hpp"
#include "ratslam/params.hpp"

namespace ratslam::testing {

// An experience map of 100 experiences and 200 links: room for any small test.
inline ExperienceMapParams small_map_params() {
    ExperienceMapParams p;
    p.exp_max_experiences = 100;
    p.exp_max_links = 200;
    return p;
}

// Deterministic 64-bit generator (splitmix64).
class Rng {
public:
    explicit Rng(std::uint64_t seed) : s_(seed) {}
    std::uint64_t next() {
        std::uint64_t z = (s_ += 0x9E3779B97F4A7C15ull);
        z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
        z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
        return z ^ (z >> 31);
    }
    double uniform() { return static_cast<double>(next() >> 11) * (1.0 / 9007199254740992.0); }
    int below(int n) { return static_cast<int>(next() % static_cast<std::uint64_t>(n)); }

private:
    std::uint64_t s_;
};

struct Image {
    int width = 0, height = 0;
    std::vector<std::uint8_t> pixels;
    ImageView view() const { return ImageView{pixels.data(), width, height, width}; }
    std::uint8_t& at(int x, int y) { return pixels[static_cast<std::size_t>(y * width + x)]; }
};

inline Image random_image(int w, int h, std::uint64_t seed, int lo = 20, int hi = 235) {
    Rng rng(seed);
    Image img{w, h, std::vector<std::uint8_t>(static_cast<std::size_t>(w * h))};
    for (auto& p : img.pixels) p = static_cast<std::uint8_t>(lo + rng.below(hi - lo + 1));
    return img;
}

// Columns circularly shifted right by k: out[x] = in[x - k].
inline Image shift_columns(const Image& in, int k) {
    Image out = in;
    for (int y = 0; y < in.height; ++y)
        for (int x = 0; x < in.width; ++x) {
            int src = ((x - k) % in.width + in.width) % in.width;
            out.pixels[static_cast<std::size_t>(y * in.width + x)] = in.pixels[static_cast<std::size_t>(y * in.width + src)];
        }
    return out;
}

// The image `levels` grey levels brighter (clipped at white): another camera's light.
inline Image brighter(const Image& in, int levels) {
    Image out = in;
    for (auto& p : out.pixels) p = static_cast<std::uint8_t>(std::min(255, p + levels));
    return out;
}

// A smooth scene, periodic across the width (so a panoramic view of it
// wraps), seen turned so that it lies `shift_px` pixels further right:
// sub-pixel shifts resample it, as a camera turned between two columns would.
inline Image smooth_scene(int w, int h, double shift_px) {
    constexpr double kTau = 6.283185307179586;
    Image img{w, h, std::vector<std::uint8_t>(static_cast<std::size_t>(w * h))};
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            const double u = kTau * (x - shift_px) / w;
            const double v = 128.0 + 55.0 * std::sin(3.0 * u + 0.4 * y) + 35.0 * std::sin(7.0 * u + 1.0) +
                             20.0 * std::cos(11.0 * u - 0.3 * y);
            img.at(x, y) = static_cast<std::uint8_t>(std::clamp(v, 0.0, 255.0));
        }
    return img;
}

inline Image add_noise(const Image& in, std::uint64_t seed, int amplitude) {
    Rng rng(seed);
    Image out = in;
    for (auto& p : out.pixels) {
        int v = p + rng.below(2 * amplitude + 1) - amplitude;
        p = static_cast<std::uint8_t>(v < 0 ? 0 : (v > 255 ? 255 : v));
    }
    return out;
}

}  // namespace ratslam::testing
