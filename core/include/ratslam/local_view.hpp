// Local view cells: visual templates and their matching.
//
// A frame becomes a template: crop, block-average downsampling, optional
// global and patch normalisation, then 8-bit quantisation. Templates live in
// one contiguous arena sized at start-up. Matching is the mean absolute
// difference over horizontal shifts (forward camera) or circular shifts
// (panoramic camera, which also yields a relative heading).
#pragma once

#include <atomic>
#include <cmath>
#include <cstdint>
#include <limits>
#include <memory>
#include <vector>

#include "ratslam/id_index.hpp"
#include "ratslam/ids.hpp"
#include "ratslam/image.hpp"
#include "ratslam/params.hpp"
#include "ratslam/sad.hpp"

namespace ratslam {

// A template learned without a compass (TemplateStore::Info::compass).
inline constexpr float kNoTemplateCompass = std::numeric_limits<float>::quiet_NaN();
// What a template's compass may hold: none (NaN) or a heading in [-pi, pi]
// (with the rounding of a float). Map files and peers' deltas are checked by it.
inline bool is_template_compass(float v) { return std::isnan(v) || (v >= -3.1416f && v <= 3.1416f); }

// The shared set V of templates plus their links B to the pose cells.
// Pixels are stored row-major, one template after another.
class TemplateStore {
public:
    struct Info {
        GlobalId id;
        float mean = 0.0f;  // mean intensity in [0, 1]
        // Link B: the pose-cell position (in cells) where it was learned.
        float pc_x = 0.0f, pc_y = 0.0f, pc_th = 0.0f;
        // Head of the list of experiences made with this template.
        std::uint32_t first_experience = kNone;
        // The learning robot's compass heading (Odometry::compass), NaN
        // without one. A world heading: no merge transforms it.
        float compass = kNoTemplateCompass;
    };

    TemplateStore(std::uint32_t capacity, int width, int height);

    std::uint32_t size() const { return size_; }
    std::uint32_t capacity() const { return capacity_; }
    bool full() const { return size_ == capacity_; }
    int width() const { return width_; }
    int height() const { return height_; }
    int cells() const { return width_ * height_; }

    const std::uint8_t* pixels(std::uint32_t index) const {
        return pixels_.data() + static_cast<std::size_t>(index) * static_cast<std::size_t>(cells());
    }
    const Info& info(std::uint32_t index) const { return info_[index]; }
    Info& info(std::uint32_t index) { return info_[index]; }

    // Appends a template; returns its index, or kNone when the arena is full.
    std::uint32_t add(GlobalId id, const std::uint8_t* pixels, const Info& info);
    // Index of a template by its global identity, or kNone (constant time:
    // IdIndex). A template's id is fixed once it is added.
    std::uint32_t find(GlobalId id) const;
    void clear();

private:
    std::uint32_t capacity_;
    int width_, height_;
    std::uint32_t size_ = 0;
    std::vector<std::uint8_t> pixels_;
    std::vector<Info> info_;
    IdIndex index_;
};

struct ViewMatch {
    std::uint32_t index = kNone;  // best template, kNone if there are none
    float error = 1.0f;           // mean absolute difference in [0, 1]
    int shift = 0;                // template columns the view is displaced to the right
    float relative_heading = 0.0f;  // current heading minus the template's (panoramic), rad
};

class WorkerPool;

// Owns the worker threads of a LocalView that matches on several threads. A
// copy starts a pool of its own of the same size (so copies never share
// threads); a moved-from handle has none (its LocalView matches on one thread).
class MatchPoolHandle {
public:
    MatchPoolHandle() = default;
    explicit MatchPoolHandle(unsigned parts);  // parts <= 1: no pool
    MatchPoolHandle(const MatchPoolHandle& other);
    MatchPoolHandle& operator=(const MatchPoolHandle& other);
    MatchPoolHandle(MatchPoolHandle&& other) noexcept;
    MatchPoolHandle& operator=(MatchPoolHandle&& other) noexcept;
    ~MatchPoolHandle();
    WorkerPool* get() const { return pool_.get(); }
    unsigned parts() const;  // 1 without a pool

private:
    std::unique_ptr<WorkerPool> pool_;
};

// Turns frames into templates and matches them. All buffers are sized in the
// constructor; make_template and match do not allocate. With
// vt_match_threads != 1 the constructor also starts the matching threads.
class LocalView {
public:
    LocalView(const LocalViewParams& params, int image_width, int image_height);

    // Computes the current frame's 8-bit template into an internal buffer.
    void make_template(const ImageView& image);
    const std::uint8_t* current() const { return current_.data(); }
    float current_mean() const { return current_mean_; }

    // OpenRatSLAM's pre-filter: a stored template is compared only when its
    // mean is within vt_match_threshold + 0.005 of the current template's.
    bool passes_mean_filter(float stored_mean) const { return passes_mean_filter(current_mean_, stored_mean); }
    // Best match of the current template among the stored ones.
    ViewMatch match(const TemplateStore& store) const { return match(current_.data(), current_mean_, store); }
    // Best match of any template of this geometry (for example one stored in
    // another robot's map, when maps are merged offline) among the stored ones.
    ViewMatch match(const std::uint8_t* view, float view_mean, const TemplateStore& store) const;
    // Best match of the current template among those other robots than
    // `robot` learned (a merged map's peers' templates): the same search,
    // skipping `robot`'s own.
    ViewMatch match_others(const TemplateStore& store, std::uint16_t robot) const;
    // Every stored template that `view` matches within `threshold` (its best
    // shift, after the same mean pre-filter as match): up to `max` indices
    // written to `out`, in store order. Returns how many match (which may be
    // more than `max`). No early exit, so it costs a full search: for
    // checking a match that was found, not for every frame.
    std::uint32_t matches_within(const std::uint8_t* view, float view_mean, const TemplateStore& store,
                                 float threshold, std::uint32_t* out, std::uint32_t max) const;
    // The current view's error against one stored template at its best
    // shift (no mean pre-filter): one template's worth of a match.
    float error_against(const TemplateStore& store, std::uint32_t index) const;
    // The same for any template of this geometry (`view`, for example one of
    // another robot's map) against `stored`.
    float error_between(const std::uint8_t* view, const std::uint8_t* stored) const;
    // How far round a forward camera's `view` was turned from the stored
    // template it matched (`m`, from match), which OpenRatSLAM leaves out (its
    // relative_heading is 0 for a forward camera): the view's heading minus
    // the template learner's, rad, positive to the left. The match's column
    // shift, refined between columns by a parabola through the differences
    // one step either side, times the angle a column spans (its share of
    // camera_fov_deg, which spans the image's width). 0 for a panoramic
    // camera, whose match reports its relative_heading, and without a match.
    double forward_turn(const std::uint8_t* view, const std::uint8_t* stored, const ViewMatch& m,
                        double camera_fov_deg) const;
    int image_width() const { return image_width_; }
    int image_height() const { return image_height_; }
    // Mean absolute difference of two templates at a given column offset
    // (forward: stored columns [o, o+X-2S) against current [S, X-S);
    // panoramic: stored column (x+o) mod X against current column x).
    float difference(const std::uint8_t* current, const std::uint8_t* stored, int offset) const;

    // The sum-of-absolute-differences kernel match and difference use
    // (sad.hpp). Both give the same answers; vector is the default, scalar is
    // the reference for tests and benchmarks.
    void use_kernel(SadKernel kernel) { kernel_ = kernel; }
    SadKernel kernel() const { return kernel_; }

    // Threads match uses (vt_match_threads resolved: 0 = one per core). The
    // stored templates are split into that many fixed contiguous ranges, one
    // per thread, and the ranges' best matches are reduced in range order,
    // so the result is the one-thread result, bit for bit. Setting it starts
    // or stops threads (not for the per-frame path).
    unsigned match_threads() const { return pool_.parts(); }
    void set_match_threads(int threads);

    int template_width() const { return tx_; }
    int template_height() const { return ty_; }
    bool panoramic() const { return panoramic_; }

private:
    // Best of the templates [begin, end): the lowest SAD, the first
    // (template, offset) in search order among equals. `shared` (optional) is
    // the lowest SAD any thread has found so far, used as an extra early-exit
    // bound that still lets a tie with it through.
    struct RangeBest {
        std::uint32_t sad = 0xFFFFFFFFu;
        std::uint32_t index = kNone;
        int offset = 0;
    };
    template <typename Sad>
    RangeBest match_range(const std::uint8_t* view, float view_mean, const TemplateStore& store,
                          std::uint32_t begin, std::uint32_t end, std::atomic<std::uint32_t>* shared,
                          Sad sad, int skip_robot) const;
    template <typename Sad>
    static void match_part(void* context, unsigned part) noexcept;
    ViewMatch finish(const RangeBest& best) const;
    bool passes_mean_filter(float view_mean, float stored_mean) const;
    template <typename Sad>
    std::uint32_t sad_at(const std::uint8_t* cur, const std::uint8_t* stored, int offset,
                         std::uint32_t give_up_above, Sad sad) const;
    template <typename Sad>
    // skip_robot: a robot whose templates are skipped (-1: none).
    ViewMatch match_with(const std::uint8_t* view, float view_mean, const TemplateStore& store, Sad sad,
                         int skip_robot) const;
    std::uint32_t sad_with_kernel(const std::uint8_t* cur, const std::uint8_t* stored, int offset,
                                  std::uint32_t give_up_above) const;
    int offset_count() const;
    int offset_value(int k) const;

    LocalViewParams p_;
    int image_width_, image_height_;
    int tx_, ty_;
    int x0_, x1_, y0_, y1_;  // crop window
    int block_w_, block_h_;
    bool panoramic_;
    // OpenRatSLAM's pre-filter: a stored template whose mean differs from the
    // view's by more than this is skipped (the larger threshold, since a
    // peer's templates are matched against vt_peer_match_threshold).
    float mean_gate_;
    std::vector<float> work_;          // tx*ty floats
    std::vector<float> patch_;         // patch normalisation output
    std::vector<std::uint8_t> current_;
    float current_mean_ = 0.0f;
    SadKernel kernel_ = SadKernel::vector;
    MatchPoolHandle pool_;
};

}  // namespace ratslam
