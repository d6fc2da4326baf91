// Inputs for the benchmarks: the St Lucia 2007 configuration, synthetic
// 640x480 camera frames and pre-filled template stores. Everything is
// deterministic (fixed seeds) so two runs measure the same work.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "ratslam/engine.hpp"

namespace ratslam::bench {

inline constexpr int kWidth = 640;
inline constexpr int kHeight = 480;
inline constexpr double kDt = 0.1;  // 10 Hz camera

// OpenRatSLAM's config_stlucia.txt (the same keys and values as
// tests/io/data/config_stlucia.txt); everything else keeps its default
// (pc_dim_th 36, vt_max_templates 20000, ...).
inline Params st_lucia_params() {
    Params p;
    p.lv.image_crop_x_min = 40;
    p.lv.image_crop_x_max = 600;
    p.lv.image_crop_y_min = 150;
    p.lv.image_crop_y_max = 300;
    p.lv.template_x_size = 60;
    p.lv.template_y_size = 10;
    p.lv.vt_shift_match = 5;
    p.lv.vt_step_match = 1;
    p.lv.vt_match_threshold = 0.085;
    p.lv.vt_normalisation = 0.4;
    p.pc.vt_active_decay = 1.0;
    p.pc.pc_vt_restore = 0.04;
    p.pc.pc_dim_xy = 30;
    p.pc.pc_dim_th = 36;
    p.pc.pc_vt_inject_energy = 0.15;
    p.pc.pc_cell_x_size = 2.0;
    p.pc.exp_delta_pc_threshold = 1.0;
    p.em.exp_loops = 20;
    p.vo.vtrans_image_x_min = 195;
    p.vo.vtrans_image_x_max = 475;
    p.vo.vtrans_image_y_min = 270;
    p.vo.vtrans_image_y_max = 430;
    p.vo.vrot_image_x_min = 195;
    p.vo.vrot_image_x_max = 475;
    p.vo.vrot_image_y_min = 75;
    p.vo.vrot_image_y_max = 240;
    p.vo.camera_fov_deg = 53.0;
    p.vo.camera_hz = 10.0;
    p.vo.vtrans_scaling = 1000.0;
    p.vo.vtrans_max = 20.0;
    return p;
}

// splitmix64: small, fast, the same sequence everywhere.
class Rng {
public:
    explicit Rng(std::uint64_t seed) : state_(seed) {}
    std::uint64_t next() {
        std::uint64_t z = (state_ += 0x9E3779B97F4A7C15ull);
        z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
        z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
        return z ^ (z >> 31);
    }
    // Uniform in [0, 1).
    double uniform() { return static_cast<double>(next() >> 11) * (1.0 / 9007199254740992.0); }
    // Uniform in [lo, hi].
    int between(int lo, int hi) {
        return lo + static_cast<int>(next() % static_cast<std::uint64_t>(hi - lo + 1));
    }

private:
    std::uint64_t state_;
};

inline std::uint8_t clamp_byte(int v) { return static_cast<std::uint8_t>(std::clamp(v, 0, 255)); }

struct Image {
    int width = 0, height = 0;
    std::vector<std::uint8_t> pixels;
    ImageView view() const { return ImageView{pixels.data(), width, height, width}; }
};

// Uniform noise: what make_template costs does not depend on the content.
inline Image random_image(int width, int height, std::uint64_t seed) {
    Rng rng(seed);
    Image img{width, height, std::vector<std::uint8_t>(static_cast<std::size_t>(width) * static_cast<std::size_t>(height))};
    for (std::uint8_t& p : img.pixels) p = static_cast<std::uint8_t>(rng.next() >> 56);
    return img;
}

// A camera turning on the spot inside a 360-degree street scene. The scene is
// one strip exactly 360 degrees wide at the configured field of view
// (360/53*640 = 4347 columns), stored with its first 640 columns repeated at
// the end, so every frame is a plain ImageView into it: no per-frame copy.
// Frame i looks at columns [7i, 7i + 640) mod 4347, so visual odometry sees
// the scene slide 7 columns per frame (0.1 rad/s at 10 Hz) and after 621
// frames the robot is back where it started: the same views come round
// again and the engine recognises them (template matches, loop closures).
// The scene has structure at template scale: facades of random width and
// shade with rows of windows, below a sky of slowly varying brightness.
class Panorama {
public:
    static constexpr int kShiftPerFrame = 7;

    Panorama(const VisualOdometryParams& vo, std::uint64_t seed)
        : period_(static_cast<int>(std::lround(360.0 / vo.camera_fov_deg * kWidth))),
          stride_(period_ + kWidth),
          pixels_(static_cast<std::size_t>(stride_) * kHeight) {
        Rng rng(seed);
        std::vector<int> shade(static_cast<std::size_t>(period_)), roof(static_cast<std::size_t>(period_)),
            window(static_cast<std::size_t>(period_));
        for (int x = 0; x < period_;) {
            const int run = rng.between(6, 60);
            const int s = rng.between(30, 170), r = rng.between(60, 260), w = rng.between(0, 1);
            for (int k = 0; k < run && x < period_; ++k, ++x) {
                shade[static_cast<std::size_t>(x)] = s;
                roof[static_cast<std::size_t>(x)] = r;
                window[static_cast<std::size_t>(x)] = w && (k / 5) % 2 == 1;
            }
        }
        for (int y = 0; y < kHeight; ++y) {
            std::uint8_t* row = pixels_.data() + static_cast<std::size_t>(y) * static_cast<std::size_t>(stride_);
            for (int x = 0; x < period_; ++x) {
                const std::size_t i = static_cast<std::size_t>(x);
                int v;
                if (y < roof[i]) {
                    v = 190 + static_cast<int>(30.0 * std::sin(6.2831853 * x / period_));  // sky
                } else if (y > 400) {
                    v = 70;  // road
                } else {
                    v = shade[i];
                    if (window[i] && (y / 12) % 3 == 0) v += 60;
                }
                row[x] = clamp_byte(v + rng.between(-12, 12));
            }
            std::copy(row, row + kWidth, row + period_);
        }
    }

    ImageView frame(std::uint64_t i) const {
        const std::uint64_t offset = (i * kShiftPerFrame) % static_cast<std::uint64_t>(period_);
        return ImageView{pixels_.data() + offset, kWidth, kHeight, stride_};
    }
    int frames_per_lap() const { return (period_ + kShiftPerFrame - 1) / kShiftPerFrame; }

private:
    int period_, stride_;
    std::vector<std::uint8_t> pixels_;
};

// Template contents as vt_normalisation produces them: cells of random
// brightness scaled so that their mean is `target_mean`, clipped to [0, 1],
// quantised to 8 bits. Info.mean is the stored template's true mean.
inline void make_stored_template(Rng& rng, double target_mean, std::vector<std::uint8_t>& cells,
                                 TemplateStore::Info& info) {
    std::vector<double> raw(cells.size());
    double sum = 0.0;
    for (double& v : raw) {
        v = 0.1 + 0.8 * rng.uniform();
        sum += v;
    }
    const double gain = target_mean / (sum / static_cast<double>(raw.size()));
    std::uint32_t total = 0;
    for (std::size_t i = 0; i < raw.size(); ++i) {
        const double v = std::clamp(raw[i] * gain, 0.0, 1.0);
        cells[i] = static_cast<std::uint8_t>(std::lround(v * 255.0));
        total += cells[i];
    }
    info = TemplateStore::Info{};
    info.mean = static_cast<float>(total) / (255.0f * static_cast<float>(cells.size()));
}

// Appends `count` templates to `store`. close_means: every mean is the
// query's (the mean pre-filter lets all of them through, which is also what
// vt_normalisation does to real templates); otherwise means are uniform in
// [0.05, 0.95] and the filter discards most of them.
inline void fill_store(TemplateStore& store, std::uint32_t count, bool close_means, float query_mean,
                       std::uint64_t seed) {
    Rng rng(seed);
    std::vector<std::uint8_t> cells(static_cast<std::size_t>(store.cells()));
    TemplateStore::Info info;
    for (std::uint32_t t = 0; t < count; ++t) {
        const double mean = close_means ? static_cast<double>(query_mean) : 0.05 + 0.9 * rng.uniform();
        make_stored_template(rng, mean, cells, info);
        store.add(GlobalId{0, store.size()}, cells.data(), info);
    }
}

// How many stored templates pass the mean pre-filter of LocalView::match
// (|mean - query mean| <= vt_match_threshold + 0.005, the margin being
// kMeanFilterMargin in core/src/local_view.cpp). For the counters only.
inline std::uint32_t passing_mean_filter(const TemplateStore& store, const LocalView& query) {
    std::uint32_t n = 0;
    for (std::uint32_t t = 0; t < store.size(); ++t)
        if (query.passes_mean_filter(store.info(t).mean)) ++n;
    return n;
}

}  // namespace ratslam::bench
